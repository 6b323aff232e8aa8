"""What a solved free-path motion is checked for on the verification grid (step 3).

The refinement loop of :mod:`crossing.methods._free_solve` samples every solved motion
with the numeric core (:func:`grid_sampler`) and asks of the samples, between the NLP's
nodes (:func:`check_motion`):

* does it meet the Type 2 locus besides the planned crossing (:func:`other_crossings`)?
* does it break a joint range or a ``LinearLimit`` (:func:`grid_break`, on top of
  :func:`crossing.nlp.free_checks.grid_limit_violation`)?
* does an effort or velocity peak still exceed ``limits.*`` after the bound tightenings
  (:func:`_overshoot`)?

and on which side of ts, so that the loop knows which segment's intervals to double.

Not to be confused with :mod:`crossing.nlp.free_checks`: that module, in the NLP layer,
holds only the limit arithmetic on given joint samples (:class:`GridViolation`,
:func:`grid_limit_violation`); this one, in the methods layer, turns a solved NLP result
into samples (re-solving the poses when the core refused one) and runs every check of
the refinement on them.
"""

from __future__ import annotations

import numpy as np

from crossing.errors import UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.nlp.free_checks import GridViolation, grid_limit_violation
from crossing.nlp.result import REFINE_RTOL
from crossing.path import TimedPath
from crossing.sampling import sample_law, sample_times

__all__ = ["check_motion", "grid_break", "grid_sampler", "other_crossings"]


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
