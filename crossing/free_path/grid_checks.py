"""What a solved free-path motion is checked for on the verification grid (step 3).

The refinement loop of :mod:`crossing.free_path.solve` samples every solved motion
with the numeric core (:func:`grid_sampler`) and asks of the samples, between the NLP's
nodes (:func:`check_motion`):

* does it meet the Type 2 locus besides the planned crossing (:func:`other_crossings`)?
* does it break a joint range or a ``LinearLimit`` (:func:`grid_break`, on the limit
  arithmetic of :func:`grid_limit_violation`: the exact limits, no margin, on given
  joint samples, and the worst excess as a :class:`GridViolation`)?
* does an effort or velocity peak still exceed ``limits.*`` after the bound tightenings
  (:func:`_overshoot`)?

and on which side of ts, so that the loop knows which segment's intervals to double.
The NLP bounds the joint positions and the linear limits at its nodes only; between
nodes the motion may break them, which these checks find on the samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing.errors import UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.nlp.limits import joint_position_bounds
from crossing.nlp.result import REFINE_RTOL
from crossing.path import TimedPath
from crossing.sampling import sample_law, sample_times

__all__ = [
    "GRID_TOL",
    "GridViolation",
    "check_motion",
    "grid_break",
    "grid_limit_violation",
    "grid_sampler",
    "other_crossings",
]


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


def other_crossings(traj) -> list[float]:
    """Instants (between samples) where ``traj`` meets the locus besides the crossing."""
    if traj is None:
        return []
    v = np.asarray(traj.type2, float).copy()
    if traj.crossing_index is not None:
        v[traj.crossing_index] = 0.0
    k = np.flatnonzero(v[:-1] * v[1:] < 0)
    return [float(0.5 * (traj.t[i] + traj.t[i + 1])) for i in k]


def grid_break(mech, res, traj, q_ref):
    """The worst joint or linear limit the sampled motion breaks, and where.

    Returns:
        ``(worst or None, (before ts, after ts), (t, q))``: the worst
        :class:`GridViolation` (None: all hold), whether one breaks before / after the
        crossing (the segments to refine), and the sampled joint motion checked.

    ``traj`` None means the core refused a sample (a workspace limit): the poses are then
    solved again without the workspace check, each from the NLP's nearest node
    configuration (the NLP's mode), to find which limit broke, and when.
    """
    if traj is not None:
        times, q = traj.t, traj.q_full
    else:
        times, _ = sample_times(res.tf, 401, res.ts)
        qn = res.details["q_nodes"]
        tn = np.asarray(res.details["t_nodes"])
        keep, qs = [], []
        for k, t in enumerate(times):
            guess = qn[int(np.argmin(np.abs(tn - t)))]
            try:
                qs.append(solve_pose(mech, res.law(t, 0), guess, check_workspace=False).q)
                keep.append(k)
            except UnreachablePoseError:
                continue
        if not qs:
            return None, (False, False), None
        times, q = times[keep], np.array(qs)
    worst = grid_limit_violation(mech, times, q, q_ref)
    if worst is None:
        return None, (False, False), (times, q)
    first = times <= res.ts
    sides = tuple(
        bool(np.any(m)) and grid_limit_violation(mech, times[m], q[m], q_ref) is not None
        for m in (first, ~first)
    )
    return worst, sides, (times, q)


def _overshoot(traj, res, effort_limit, velocity_limit):
    """A :class:`GridViolation` when a sampled peak still exceeds its limit.

    By more than REFINE_RTOL, after :func:`crossing.nlp.result.refine_limits`: more than
    it tightens away.

    Returns ``(violation or None, (before ts, after ts))``.
    """
    if traj is None:
        return None, (False, False)
    worst, where = None, np.zeros(len(traj.t), bool)
    for values, lim, what in ((traj.tau, effort_limit, "limits.effort"),
                              (traj.qd, velocity_limit, "limits.velocity")):  # fmt: skip
        if lim is None:
            continue
        ratio = np.abs(values) / np.asarray(lim, float)[None, :]
        over = np.any(ratio > 1 + REFINE_RTOL, axis=1)
        if not np.any(over):
            continue
        where |= over
        k = int(np.argmax(np.max(ratio, axis=1)))
        excess = float(np.max(ratio[k]) - 1)
        if worst is None or excess > worst.excess:
            msg = f"{what} exceeded by {100 * excess:.3g} % at t = {traj.t[k]:.6g} s"
            worst = GridViolation(msg, float(traj.t[k]), excess, what)
    if worst is None:
        return None, (False, False)
    first = traj.t <= res.ts
    return worst, (bool(np.any(where & first)), bool(np.any(where & ~first)))


def grid_sampler(problem, mech):
    """``sample(result) -> (trajectory or None, refusal or None)`` on the problem's grid."""

    def sample(res):
        tpath = TimedPath(res.law, res.tf)
        times, _ = sample_times(res.tf, problem.samples, res.ts)
        try:
            return sample_law(mech, tpath, tpath.law, times, crossing_time=res.ts), None
        except UnreachablePoseError as e:
            return None, str(e)

    return sample


def check_motion(mech, res, traj, q_ref, lim, vlim):
    """Step 3's checks of a refined result: ``(violation or None, (before, after), walked)``.

    Args:
        mech: the mechanism.
        res: the solved NlpResult (``ts``, ``tf``, ``law``, ``details``).
        traj: its core-sampled trajectory (None: the core refused a sample).
        q_ref: (nq,) reference configuration of the linear limits' angle branch.
        lim: (na,) effort limit [N m or N] checked for overshoot (None: not checked).
        vlim: (na,) velocity limit [rad/s or m/s] likewise.

    Returns:
        The worst violation (a limit, or the locus met besides ts; overshoot only when
        nothing else breaks), whether it happens before / after ts, and the sampled
        ``(t, q)`` joint motion (None when no pose could be solved).
    """
    where, sides, walked = grid_break(mech, res, traj, q_ref)
    others = other_crossings(traj)
    if others and where is None:
        where = GridViolation(
            "the motion meets the Type 2 locus at t = "
            + ", ".join(f"{t:.6g}" for t in others)
            + f" s besides the planned ts = {res.ts:.6g} s",
            others[0],
            1.0,
            "Type 2 locus",
        )
    if others:
        sides = (
            sides[0] or any(t <= res.ts for t in others),
            sides[1] or any(t > res.ts for t in others),
        )
    if where is None:
        where, sides = _overshoot(traj, res, lim, vlim)
    return where, sides, walked
