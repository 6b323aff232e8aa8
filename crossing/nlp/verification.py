"""The one re-verification block of an NLP result (fixed and free path alike).

Everything here is recomputed by the numeric core from the sampled trajectory, never
taken from the NLP: the crossing residual, the instants on the locus, the excess over
``limits.*``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from crossing.nlp.limits import limit_violations
from crossing.sampling import locus_times, residual_of_law

__all__ = ["Verified", "verify_sampled", "EXCESS_WARNING"]

EXCESS_WARNING = 1e-3
"""Relative excess over limits.* (re-verified) above which the solution warns."""


@dataclass
class Verified:
    """What the core recomputed on a sampled NLP result.

    Attributes:
        residual: ``n . RNEA`` at ts [N or N m]; locus: instants on the locus [s];
        violation, violation_rel: largest excess over the limits (units of the limit, -);
        warnings: remarks (limits exceeded between NLP grid points).
    """

    residual: float
    locus: list[float]
    violation: float
    violation_rel: float
    warnings: list[str] = field(default_factory=list)


def verify_sampled(mech, path, law, traj, ts: float, limits, where: str) -> Verified:
    """Re-verify ``traj`` (samples of ``law`` on ``path``) with numeric Pinocchio.

    ``limits``: anything with ``effort_limit`` and ``velocity_limit`` (the problem);
    ``where``: "grid points" or "nodes", for the warning.
    """
    k = int(np.argmin(np.abs(traj.t - ts)))
    residual = residual_of_law(mech, path, law, ts, traj.q_full[k])
    locus = locus_times(mech, path, law, traj)
    viol, rel = limit_violations(traj, limits)
    notes = []
    if rel > EXCESS_WARNING:
        notes.append(
            f"the re-verified limits are exceeded by {rel:.2%} between NLP {where}; raise nlp.nodes"
        )
    return Verified(float(residual), locus, viol, rel, notes)
