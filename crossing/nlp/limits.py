"""Actuator and joint limits of sampled motions (timing-independent checks included)."""

from __future__ import annotations

import numpy as np

from crossing._poses import path_poses

__all__ = [
    "limit_violations",
    "joint_position_bounds",
    "joint_limit_violation",
    "path_joint_limits",
]


def limit_violations(traj, problem) -> tuple[float, float]:
    """Largest excess of a sampled motion over the problem's actuator limits.

    Args:
        traj: a :class:`~crossing.trajectory.Trajectory` (``tau`` and ``qd``: (N, na)).
        problem: anything with ``effort_limit`` and ``velocity_limit``, each an (na,)
            array [N m or N; rad/s or m/s] or None (a :class:`~crossing.problem.Problem`).

    Returns:
        ``(absolute, relative)``: the largest ``|tau| - limit`` or ``|q_d| - limit`` over
        samples and actuators, in the units of the limit, and the largest such excess
        divided by its limit [-]; both clipped at 0 (0: every sample within its limits).
    """
    viol, rel = 0.0, 0.0
    for values, lim in ((traj.tau, problem.effort_limit), (traj.qd, problem.velocity_limit)):
        if lim is None:
            continue
        lim = np.asarray(lim, float)
        v = np.abs(np.asarray(values, float)) - lim
        viol = max(viol, float(np.max(v)))
        rel = max(rel, float(np.max(v / lim)))
    return max(viol, 0.0), max(rel, 0.0)


def joint_position_bounds(mech) -> tuple[np.ndarray, np.ndarray]:
    """(nq,) lower and upper joint position limits of the Pinocchio model [rad, m].

    Pinocchio's default "no limit" (+-DBL_MAX, anything beyond 1e10) becomes +-inf.
    """
    lo = np.asarray(mech.model.lowerPositionLimit, float).copy()
    hi = np.asarray(mech.model.upperPositionLimit, float).copy()
    lo[~np.isfinite(lo) | (lo < -1e10)] = -np.inf
    hi[~np.isfinite(hi) | (hi > 1e10)] = np.inf
    return lo, hi


def _joint_name(mech, iq: int) -> str:
    m = mech.model
    for j in range(1, m.njoints):
        if m.idx_qs[j] <= iq < m.idx_qs[j] + m.nqs[j]:
            return str(m.names[j])
    return f"q[{iq}]"


def joint_limit_violation(mech, q, where=None, tol: float = 1e-9) -> str | None:
    """A message for the first sample of ``q`` outside the model's finite joint limits.

    Args:
        mech: the mechanism (its ``model`` carries the limits).
        q: (N, nq) joint positions of the tree [rad, m] (e.g. ``Trajectory.q_full``).
        where: (N,) labels of the samples for the message (e.g. ``"s = 0.3"``), optional.
        tol: accepted excess [rad, m].

    Returns:
        None when every sample is within the limits (or the model sets none).
    """
    lo, hi = joint_position_bounds(mech)
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return None
    q = np.atleast_2d(np.asarray(q, float))
    bad = (q < lo - tol) | (q > hi + tol)
    if not np.any(bad):
        return None
    k, iq = (int(v) for v in np.argwhere(bad)[0])
    at = f" at {where[k]}" if where is not None else f" at sample {k}"
    n_bad = int(np.sum(np.any(bad, axis=0)))
    return (
        f"joint {_joint_name(mech, iq)} reaches {q[k, iq]:.6g}{at}, outside its limits "
        f"[{lo[iq]:.6g}, {hi[iq]:.6g}] of the model ({n_bad} joint(s) out of limits)"
    )


def path_joint_limits(mech, path, n: int = 201) -> str | None:
    """A message when the fixed path leaves the model's joint limits (timing-independent).

    Checked on ``n`` uniform path parameters; None when within limits or none are set.
    """
    lo, hi = joint_position_bounds(mech)
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return None
    ss = np.linspace(0.0, 1.0, n)
    kins = path_poses(mech, np.array([path(float(s)) for s in ss]), check_workspace=False)
    return joint_limit_violation(mech, np.array([k.q for k in kins]), [f"s = {s:.4g}" for s in ss])
