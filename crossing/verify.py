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

__all__ = ["Verification", "verify_trajectory"]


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
