"""Limits of a sampled free-path motion on the verification grid, not only at the nodes.

The free-path NLP bounds the joint positions and the robot's linear workspace limits
(:class:`crossing.mechanism.LinearLimit`) at its nodes; between nodes the motion may
break them. :func:`grid_limit_violation` checks every sample of the re-verified
trajectory against the exact limits (no margin) and says where the worst excess is, so
that the planner can refine the spline there before refusing the motion.

Only the limit arithmetic on given joint samples lives here (the NLP layer). Turning a
solved result into those samples and every other check of the refinement (the locus
met besides ts, the overshoot of ``limits.*``) is
:mod:`crossing.methods._free_grid_checks`, one layer up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing.nlp.limits import joint_position_bounds

__all__ = ["GridViolation", "grid_limit_violation", "GRID_TOL"]

GRID_TOL = 1e-9
"""Accepted excess over a joint or linear limit on the grid [rad or m]."""


@dataclass(frozen=True)
class GridViolation:
    """The worst broken joint or linear limit of a sampled motion.

    Attributes:
        message: one line naming the limit, the value, the bounds and the instant.
        t: instant of the worst excess [s]; excess: by how much [rad or m].
        name: the joint or the linear limit.
    """

    message: str
    t: float
    excess: float
    name: str


def _joint_names(mech) -> list[str]:
    m = mech.model
    names = [f"q[{i}]" for i in range(m.nq)]
    for j in range(1, m.njoints):
        for k in range(m.nqs[j]):
            names[m.idx_qs[j] + k] = str(m.names[j])
    return names


def grid_limit_violation(mech, t, q, q_ref=None, tol: float = GRID_TOL) -> GridViolation | None:
    """The worst excess of a sampled joint motion over the joint and linear limits.

    The model's finite joint limits and the robot's
    :class:`~crossing.mechanism.LinearLimit` s, exact (no margin); None when every sample
    holds.

    Args:
        mech: the mechanism (``model`` joint limits, ``linear_limits``).
        t: (N,) sample instants [s].
        q: (N, nq) joint positions [rad, m].
        q_ref: (nq,) configuration picking the angle branch of the linear limits
            (default: the first sample).
        tol: accepted excess [rad or m].
    """
    t = np.asarray(t, float)
    q = np.atleast_2d(np.asarray(q, float))
    worst: GridViolation | None = None
    lo, hi = joint_position_bounds(mech)
    ex = np.maximum(lo - q, q - hi)  # (N, nq), -inf where unbounded
    ex[~np.isfinite(ex)] = -np.inf
    if ex.size and np.max(ex) > tol:
        k, i = np.unravel_index(int(np.argmax(ex)), ex.shape)
        name = _joint_names(mech)[i]
        worst = GridViolation(
            f"joint {name} reaches {q[k, i]:.6g} at t = {t[k]:.6g} s, outside its limits "
            f"[{lo[i]:.6g}, {hi[i]:.6g}] of the model",
            float(t[k]),
            float(ex[k, i]),
            name,
        )
    if mech.linear_limits is not None:
        lin = list(mech.linear_limits(q[0] if q_ref is None else q_ref))
        if lin:
            A = np.array([lim.row for lim in lin])
            lo_l = np.array([lim.lower for lim in lin])
            hi_l = np.array([lim.upper for lim in lin])
            v = q @ A.T
            exl = np.maximum(lo_l - v, v - hi_l)
            if np.max(exl) > tol and (worst is None or np.max(exl) > worst.excess):
                k, i = np.unravel_index(int(np.argmax(exl)), exl.shape)
                worst = GridViolation(
                    f"{lin[i].name} reaches {v[k, i]:.6g} at t = {t[k]:.6g} s, outside "
                    f"[{lo_l[i]:.6g}, {hi_l[i]:.6g}]",
                    float(t[k]),
                    float(exl[k, i]),
                    lin[i].name,
                )
    return worst
