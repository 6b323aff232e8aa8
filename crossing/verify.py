"""Independent re-verification of a sampled trajectory with numeric Pinocchio.

Whatever produced a trajectory (polynomial law, NLP), this recomputes from its task
motion alone (x, xd, xdd columns) the joint motion, the efforts through the closure and
the crossing residual, and compares them with what the trajectory claims.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing.dynamics import crossing_residual, efforts
from crossing.kinematics import motion_state
from crossing.mechanism import ClosedLoopMechanism
from crossing.trajectory import Trajectory

__all__ = ["LIMIT_RTOL", "LimitExcess", "Verification", "limit_excesses", "verify_trajectory"]

LIMIT_RTOL = 1e-4
"""The tolerance on ``limits.effort`` and ``limits.velocity``, relative to each limit: the
one place it is set. A plan whose re-sampled peak |tau| or |qd| of an actuator exceeds
its limit by more than this fraction of it is never ``ok`` (:func:`crossing.planning.plan`
says so); within it, the plan's message names the excess and the tolerance. The
time-optimal timing re-solves with tightened bounds until its re-sampled peaks are
within it (``crossing.time_optimal.REFINE_RTOL``, the same value)."""


@dataclass(frozen=True)
class LimitExcess:
    """An actuator's peak over its limit.

    Attributes:
        key: ``limits.effort`` or ``limits.velocity``.
        actuator: the actuator's name.
        peak: the sampled peak |tau| [N m or N] or |qd| [rad/s or m/s].
        limit: the limit [same unit].
        relative: ``(peak - limit) / limit`` [-], > 0.
    """

    key: str
    actuator: str
    peak: float
    limit: float
    relative: float

    def describe(self) -> str:
        """``limits.effort: q1 0.3437 > 0.3435 (relative 5.8e-04)``."""
        return (
            f"{self.key}: {self.actuator} {self.peak:.4g} > {self.limit:.4g} "
            f"(relative {self.relative:.2g})"
        )


def limit_excesses(
    traj: Trajectory, effort_limit: np.ndarray | None, velocity_limit: np.ndarray | None
) -> list[LimitExcess]:
    """Every actuator whose sampled peak exceeds its limit (any excess), largest first.

    Args:
        traj: the sampled motion (``tau``, ``qd`` (N, na)).
        effort_limit: (na,) ``limits.effort`` [N m or N], or None.
        velocity_limit: (na,) ``limits.velocity`` [rad/s or m/s], or None.
    """
    out = []
    for key, lim, values in (
        ("limits.effort", effort_limit, traj.tau),
        ("limits.velocity", velocity_limit, traj.qd),
    ):
        if lim is None:
            continue
        peak = np.max(np.abs(np.asarray(values, float)), axis=0)
        for name, p, v in zip(traj.actuator_names, peak, np.asarray(lim, float), strict=True):
            if p > v:
                out.append(LimitExcess(key, name, float(p), float(v), float((p - v) / v)))
    return sorted(out, key=lambda e: -e.relative)


@dataclass(frozen=True)
class Verification:
    """Result of :func:`verify_trajectory`.

    Attributes:
        effort_rel_error: max over regular samples of |tau - tau_recomputed| / max|tau|.
        crossing_residual: |n . RNEA| at the crossing sample [N or N m] (None if none).
        closure_residual: max closure residual of the recomputed joint positions [m].
        checked: number of samples recomputed.
    """

    effort_rel_error: float
    crossing_residual: float | None
    closure_residual: float
    checked: int


def verify_trajectory(
    mech: ClosedLoopMechanism, traj: Trajectory, skip_near_crossing: float = 1e-9
) -> Verification:
    """Recompute efforts and the crossing residual of ``traj`` from its task motion.

    Samples within ``skip_near_crossing`` [s] of the crossing instant are compared only
    through the residual (the direct solve is singular there).
    """
    scale = max(float(np.max(np.abs(traj.tau))), 1e-12)
    err, clos = 0.0, 0.0
    res = None
    q = None
    tc = traj.t[traj.crossing_index] if traj.crossing_index is not None else None
    for k in range(len(traj.t)):
        st = motion_state(mech, traj.x[k], traj.xd[k], traj.xdd[k], q, check_workspace=False)
        q = st.q
        clos = max(clos, float(np.max(np.abs(st.kin.closure))) if st.kin.closure.size else 0.0)
        if tc is not None and abs(traj.t[k] - tc) <= skip_near_crossing:
            res = abs(crossing_residual(mech, st.kin, st.qd, st.qdd))
            continue
        tau = efforts(mech, st).tau
        err = max(err, float(np.max(np.abs(tau - traj.tau[k]))) / scale)
    return Verification(
        effort_rel_error=err, crossing_residual=res, closure_residual=clos, checked=len(traj.t)
    )
