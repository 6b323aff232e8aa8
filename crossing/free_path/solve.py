"""Steps 2-3 of the free-path plan: solve with the deviation homotopy, then refine.

:func:`solve_and_refine` runs the loop of :func:`crossing.free_path.pipeline.plan_free`:

1. build (or reuse) the NLP of the current intervals and solve it inside a box around
   the warm path (:func:`solve_homotopy`);
2. sample the result with the numeric core; where ``limits.effort`` / ``limits.velocity``
   are exceeded between the nodes by a little (:data:`OVERSHOOT_GRID`), re-solve with the
   bounds tightened by the measured ratio (:func:`crossing.nlp.result.refine_limits`);
3. where they are exceeded by more (or still, after those re-solves), or a joint limit,
   a ``LinearLimit`` or the Type 2 locus is met between the nodes
   (:func:`crossing.free_path.grid_checks.check_motion`), double the intervals of
   the segment where it happened and solve from there (up to
   :data:`GRID_REFINEMENTS` times); on trees too big to expand (no locus-side rows) a
   motion meeting the locus besides ts is first solved again in the narrower boxes of
   :data:`TRUST_BIG_TREE_LOCUS`; on those trees, carry the first
   :data:`BIG_TREE_INTERVALS`-interval solution to ``nlp.nodes`` intervals likewise.

What a solved motion is checked for on the grid (the samples, the locus met besides ts,
the joint and linear limits, the overshoot of ``limits.*``) is
:mod:`crossing.free_path.grid_checks`; this module decides what to solve next from
its answers (the homotopy's boxes, the tightenings, the doublings, the memo).

A re-plan of the same problem starts each solve from the effort bounds its last
refinement ended with at those intervals (:data:`_BOUNDS`): the same optimum, without
the re-solves that found the bounds (verified, and refined again if needed, as always).
Jumping straight to the intervals a grid refinement ended with was tried and dropped:
from the fixed-path warm start instead of the coarse solution it reaches another local
optimum (five-bar, min time, 16 intervals: 1.5571 s against 1.5495 s).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from crossing.errors import UnreachablePoseError
from crossing.free_path.grid_checks import check_motion, grid_sampler, other_crossings
from crossing.free_path.transcription import build_free_path
from crossing.free_path.warm import warm_states_from
from crossing.nlp.result import REFINE_MAX, refine_limits
from crossing.path import TimedPath

__all__ = [
    "BIG_TREE_INTERVALS",
    "GRID_REFINEMENTS",
    "OVERSHOOT_GRID",
    "TRUST_BIG_TREE",
    "TRUST_BIG_TREE_LOCUS",
    "TRUST_SMALL_TREE",
    "Outcome",
    "solve_and_refine",
    "solve_homotopy",
]

TRUST_SMALL_TREE: tuple[float | None, ...] = (1.0,)
"""The deviation homotopy on trees with the locus-side rows (nv <= EXPAND_MAX_NV): the
control points stay within these fractions of the chord of the warm start's (None: the
loose box of :mod:`crossing.free_path.transcription`); the next box is tried, warm, only while the
solution touches the current one. Measured (8 intervals on the 3-RRR, 40 on the
five-bar): starting at 1 chord gives the optimum a 0.25-chord box then 1 chord gave, to
1e-9, in 16-24 iterations instead of 26-47."""
TRUST_BIG_TREE: tuple[float | None, ...] = (0.25,)
"""The same on trees without the locus-side rows (the PAMINSA): a wider box mostly buys
extra crossings (PAMINSA: 4 more at 1 chord, 24 iterations thrown away)."""
TRUST_BIG_TREE_LOCUS: tuple[float, ...] = (0.1, 0.04)
"""Narrower boxes tried, in turn and from the same warm start, when the optimum of a tree
without the locus-side rows meets the Type 2 locus besides ts: nothing in that NLP keeps
its nodes on their side, and doubling the intervals from a motion that goes across and
back keeps it there. Measured (PAMINSA, 8 intervals, effort): from the fixed-path warm
start's optimum of integral tau^2 228045 (which IPOPT reaches instead of the 227676 one
from round-off: s* moved by 1.6e-14 by another root finder, or the fixed NLP's initial
law scaled by 1 + 1e-15), the 0.25-chord optimum crosses the locus and back at t = 0.78
and 0.93 s and three doublings keep it (refused); the 0.1-chord box gives 227833, one
crossing (0.04 chord: 227946)."""
GRID_REFINEMENTS = 3
"""Re-solves with twice the intervals of a segment where a limit broke between the
nodes, before the motion is refused."""
BIG_TREE_INTERVALS = 8
"""Intervals of the first solve on trees too big to expand (nv > EXPAND_MAX_NV): the
solution is then carried to nlp.nodes intervals (continuation on the intervals)."""
OVERSHOOT_GRID = 0.03
"""Relative excess of a re-verified effort or velocity peak over its limit above which
the intervals are doubled where it happened, rather than the bounds tightened: a bound
tightened by more costs the optimum what a finer grid keeps (PAMINSA, min time, 8
intervals: 23 % on the second actuator, tf 0.875 -> 0.990 s)."""
TIGHTENINGS = 1
"""Bound tightenings per level of intervals while the grid may still be refined (then
:data:`crossing.nlp.result.REFINE_MAX`), on trees small enough to expand; trees too big
to expand get REFINE_MAX at every level (a doubling costs them more than a re-solve)."""
_BOUNDS: OrderedDict = OrderedDict()
"""(problem numbers, split, intervals) -> the effort bounds its last refinement ended with."""


@dataclass
class Outcome:
    """What the solve-and-refine loop ended with.

    Attributes:
        res: the last NlpResult (iterations and solve_time summed over every solve).
        traj: its core-sampled trajectory (None: refused, see ``bad``).
        bad: why the motion was refused (None: it holds every limit on the grid).
        setup: the FreePathSetup of the last solve; q_ref: (nq,) reference configuration
            of the grid checks (the angle branch of the LinearLimits).
        build_s, first_build_s, verify_s: seconds of building, of the first build (0
            when cached), of sampling.
        refinements: bound tightenings; grid_refinements: interval doublings.
        trail: one line per solve ("n1+n2 intervals: k it").
        iterations, solve_s: IPOPT iterations and seconds over every solve.
    """

    res: Any
    traj: Any
    bad: str | None
    setup: Any
    build_s: float = 0.0
    first_build_s: float = 0.0
    verify_s: float = 0.0
    refinements: int = 0
    grid_refinements: int = 0
    trail: list[str] = field(default_factory=list)
    iterations: int = 0
    solve_s: float = 0.0


def solve_homotopy(solver, steps) -> list:
    """Solve inside a box around the warm path, widened while the solution touches it.

    Args:
        solver: a built :class:`crossing.free_path.solver.FreePathSolver`.
        steps: the boxes (fractions of the chord, None: loose), narrowest first.

    Returns:
        The solved results, widest box first: when the widest one fails verification
        (a limit or an extra crossing between samples), the narrower one may stand. A
        single failed result when no box gave a solution.
    """
    res = solver.solve(trust=steps[0])
    done = [res]
    for nxt in steps[1:]:
        if not (res.ok and res.details["at_trust"]):
            break
        r2 = solver.resolve(res, trust=nxt)
        if not r2.ok:
            break  # the last box's optimum stands (valid, and no worse than the line)
        res = r2
        done.append(res)
    if not res.ok and steps[0] is not None:
        res = solver.solve(trust=None)  # a box too small for the limits: try without
        done.append(res)
    total_it = sum(r.iterations for r in done)
    total_s = sum(r.solve_time for r in done)
    good = [r for r in done if r.ok][::-1] or [res]
    return [replace(r, iterations=total_it, solve_time=total_s) for r in good]


def _memo_key(setup, fingerprint) -> tuple:
    """The numbers that decide a free-path optimum at given intervals (see _BOUNDS)."""

    def t(v):
        return None if v is None else tuple(np.round(np.atleast_1d(v), 12).tolist())

    return (
        fingerprint, setup.objective, t(setup.start), t(setup.end), t(setup.tf), t(setup.ts),
        t(setup.ts_guess), t(setup.crossing_speed), t(setup.effort_limit),
        t(setup.velocity_limit), t(setup.crossing_point), setup.n_intervals, setup.split,
    )  # fmt: skip


def _remember(memo: OrderedDict, key, value) -> None:
    memo[key] = value
    while len(memo) > 32:
        memo.popitem(last=False)


def solve_and_refine(problem, mech, setup, q_ref, fingerprint: str) -> Outcome:
    """Steps 2-3 of the free-path plan (see the module docstring).

    Args:
        problem: the problem (``nlp.nodes``, ``limits.*``, ``plan.samples``).
        mech: its mechanism.
        setup: the first solve's :class:`crossing.free_path.statement.FreePathSetup`.
        q_ref: (nq,) reference configuration of the grid checks (None: the first sample).
        fingerprint: digest of the robot model (keys the remembered bounds).

    Raises:
        UnreachablePoseError: the first NLP cannot even be set up from the warm start.
    """
    lim = problem.effort_limit
    n_total = int(problem.nlp_nodes)
    out = Outcome(None, None, None, setup)
    first_key = _memo_key(setup, fingerprint)
    while True:
        key = (first_key, setup.split, setup.n_intervals)  # this problem at these intervals
        start_bounds = _BOUNDS.get(key) if lim is not None else None
        run_setup = setup if start_bounds is None else replace(setup, effort_limit=start_bounds)
        t0 = time.perf_counter()
        try:
            solver = build_free_path(run_setup)
        except UnreachablePoseError as e:
            if out.res is None:
                raise
            out.bad = f"{out.bad or ''} (refining it failed: {e})"
            out.traj = None
            break
        out.build_s += time.perf_counter() - t0
        steps = TRUST_SMALL_TREE if getattr(solver.draft, "n_side", 0) else TRUST_BIG_TREE
        cands = solve_homotopy(solver, steps)  # step 2
        res = cands[0]
        if out.res is None:
            out.first_build_s = res.build_time
        out.res, out.setup = res, setup
        out.iterations += res.iterations
        out.solve_s += res.solve_time
        out.trail.append(f"{res.intervals[0]}+{res.intervals[1]} intervals: {res.iterations} it")
        if not res.ok:
            break
        coarse = sum(res.intervals) < n_total
        res, where, sides, walked = _refine_level(  # step 3, at these intervals
            problem, mech, solver, cands, out, q_ref, start_bounds, coarse
        )
        if not getattr(solver.draft, "n_side", 0):  # no locus-side rows: guard the locus
            res, where, sides, walked = _narrower_boxes(
                problem, mech, solver, (res, where, sides, walked), out, q_ref, start_bounds,
                coarse,
            )  # fmt: skip
        if not res.ok:
            break
        if lim is not None and res.effort_limit is not None:
            _remember(_BOUNDS, key, np.array(res.effort_limit, float))
        if where is None and not coarse:
            break
        if where is not None and out.grid_refinements >= GRID_REFINEMENTS:
            n_g = out.grid_refinements
            out.bad = f"{where.message} between the NLP nodes after {n_g} refinements"
            out.traj = None
            break
        if where is not None:
            out.grid_refinements += 1
        doubled = sides if where is not None else None
        setup = _next_level(mech, setup, res, doubled, walked, n_total)
    out.res = replace(out.res, iterations=out.iterations, solve_time=out.solve_s)
    return out


def _narrower_boxes(problem, mech, solver, level, out, q_ref, start_bounds, coarse: bool):
    """A level's result on a tree without the locus-side rows, once it holds the locus.

    ``level`` is :func:`_refine_level`'s ``(result, violation, sides, walked)``. While
    the sampled motion meets the Type 2 locus besides ts, the level is solved again from
    the same warm start in the next, narrower box of :data:`TRUST_BIG_TREE_LOCUS` (the
    warm path meets the locus once: close enough to it, so does the motion); the first
    result that meets it only at ts stands, else ``level`` does (its violation then
    doubles the intervals as before). Nothing is solved when ``level`` meets it only at ts.
    """
    res = level[0]
    for trust in TRUST_BIG_TREE_LOCUS:
        cur = res.details.get("trust")
        if not res.ok or not other_crossings(out.traj) or (cur is not None and trust >= cur):
            break
        kept = (out.res, out.traj, out.bad)
        cand = solver.solve(trust=trust)
        out.iterations += cand.iterations
        out.solve_s += cand.solve_time
        out.trail.append(f"{cand.intervals[0]}+{cand.intervals[1]} intervals, {trust:g} chord: "
                         f"{cand.iterations} it")  # fmt: skip
        if not cand.ok:
            continue
        narrow = _refine_level(problem, mech, solver, [cand], out, q_ref, start_bounds, coarse)
        if narrow[0].ok and not other_crossings(out.traj):
            return narrow
        out.res, out.traj, out.bad = kept
    return level


def _refine_level(problem, mech, solver, cands, out, q_ref, start_bounds, coarse: bool):
    """Step 3 at one level of intervals: sample, tighten the bounds, check the grid.

    Args:
        problem: the problem.
        mech: its mechanism.
        solver: the level's built NLP.
        cands: its solved results, widest box first (:func:`solve_homotopy`): a
            narrower box's result stands when it alone holds.
        out: the :class:`Outcome`, updated in place (result, samples, counters).
        q_ref: (nq,) reference configuration of the grid checks.
        start_bounds: (na,) effort bounds the level was solved with, remembered from
            the last plan of this problem (None: the problem's limits).
        coarse: a level below nlp.nodes on the way there (only its joint and locus
            checks count: the limits are the last level's).

    Returns:
        ``(result, violation or None, (before ts, after ts), sampled (t, q))``.
    """
    lim, vlim = problem.effort_limit, problem.velocity_limit
    sample = grid_sampler(problem, mech)
    if coarse:
        t1 = time.perf_counter()
        out.traj, out.bad = sample(cands[0])
        out.verify_s += time.perf_counter() - t1
        return (cands[0], *check_motion(mech, cands[0], out.traj, q_ref, None, None))
    grid_left = out.grid_refinements < GRID_REFINEMENTS
    # bounds known from the last plan: no re-solve; else one tightening per level while
    # the grid may be refined (a second one mostly chases the overshoot to another
    # node: five-bar, 16 intervals, 3 re-solves and still 0.09 % over)
    # on trees too big to expand a doubling costs several solves' worth (PAMINSA, min
    # time, 40 intervals: 25+15 -> 50+30 -> 100+60 for a 0.3-1 % excess, minutes), so
    # there the bounds are tightened up to REFINE_MAX times before the grid is refined
    big = not getattr(solver.draft, "n_side", 0)
    per_level = REFINE_MAX if big else TIGHTENINGS
    n_max = 0 if start_bounds is not None else (per_level if grid_left else REFINE_MAX)
    for cand in cands:
        trust = cand.details["trust"]
        res, traj, bad, n_ref, t_v = refine_limits(
            cand,
            lambda prev, e, v, tr=trust: solver.resolve(prev, e, v, trust=tr),
            sample,
            lim,
            vlim,
            max_refinements=n_max,
            start_effort=start_bounds,
            stop_above=OVERSHOOT_GRID if grid_left else None,
        )
        out.iterations += res.iterations - cand.iterations
        out.solve_s += res.solve_time - cand.solve_time
        out.res, out.traj, out.bad = res, traj, bad
        out.refinements += n_ref
        out.verify_s += t_v
        if not res.ok:
            return res, None, (False, False), None
        limits = (lim, vlim) if grid_left else (None, None)
        where, sides, walked = check_motion(mech, res, traj, q_ref, *limits)
        if where is None:
            break
    return res, where, sides, walked


def _next_level(mech, setup, res, sides, walked, n_total: int):
    """The next solve's setup, warm from ``res`` (continuation on the intervals).

    The segments flagged in ``sides`` (before ts, after ts) get twice their intervals;
    ``sides`` None: both are scaled up to ``n_total`` (nlp.nodes).
    """
    n1, n2 = res.intervals
    if sides is not None:
        n1, n2 = (2 * n1 if sides[0] else n1), (2 * n2 if sides[1] else n2)
    else:
        scale = n_total / (n1 + n2)
        n1, n2 = max(2, round(n1 * scale)), max(2, n_total - max(2, round(n1 * scale)))
    return replace(
        setup,
        split=(n1, n2),
        n_intervals=n1 + n2,
        tf=res.tf if setup.objective == "time" else setup.tf,
        ts_guess=res.ts,
        warm_motion=res.law,
        warm_states=_timed_states(mech, res, walked),
    )


def _timed_states(mech, res, walked):
    """``state_at(t)`` along the motion of a free-path result, guided by (t, q) samples."""
    tp = TimedPath(res.law, res.tf)
    return warm_states_from(mech, tp, tp.law, walked)
