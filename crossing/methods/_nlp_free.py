"""``nlp`` with ``nlp.path = "free"``: warm start, solve, re-verification (orchestration).

The transcription is :mod:`crossing.nlp.free`; the warm start
(:mod:`crossing.methods._free_warm`) is the fixed-path NLP solution along the problem's
line, or along a path through a locus point (:func:`crossing.methods._nlp_fixed.plan_fixed`,
called directly: no planning round trip).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import replace

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import CrossingError, ProblemError, UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.methods._free_warm import (
    _checked_crossing_point,
    _checked_end,
    _free_kind_warm,
    _warm_fixed,
)
from crossing.nlp.free import (
    EXPAND_MAX_NV,
    FreePathSetup,
    build_free_path,
    warm_states_from,
)
from crossing.nlp.free_checks import GridViolation, grid_limit_violation
from crossing.nlp.result import failure_hint, refine_limits
from crossing.nlp.symbolic import SymbolicMechanism
from crossing.nlp.verification import verify_sampled
from crossing.path import LinePath, TimedPath, ViaPath
from crossing.sampling import sample_law, sample_times
from crossing.solution import INVALID_MOTION, refused, sampled_solution

__all__ = [
    "BIG_TREE_INTERVALS",
    "GRID_REFINEMENTS",
    "TRUST_STEPS",
    "WALL_TIME",
    "objective_value",
    "plan_free",
]

TRUST_STEPS: tuple[float | None, ...] = (0.25, 1.0)
"""The deviation homotopy: the control points stay within these fractions of the chord
of the warm start's (None: the loose box of :mod:`crossing.nlp.free`); the next step is
taken, warm, only while the solution touches the current box."""
GRID_REFINEMENTS = 3
"""Re-solves with twice the intervals of a segment where a joint or linear limit broke
between the nodes, before the motion is refused."""
BIG_TREE_INTERVALS = 8
"""Intervals of the first solve on trees too big to expand (nv > EXPAND_MAX_NV): the
solution is then carried to nlp.nodes intervals (continuation on the intervals)."""
WALL_TIME = 600.0
"""IPOPT wall-time guard per solve [s]: past it the plan ends solver_failed and says so."""
ANALYSIS_SCAN = 41
"""Poses of the core's crossing analysis scan along the free motion (the crossing is
refined by root finding; every sample is checked for other crossings afterwards)."""
_SYMBOLIC: OrderedDict = OrderedDict()


def _symbolic(mech) -> SymbolicMechanism:
    """The symbolic twin of ``mech``, reused while the same mechanism object is planned."""
    key = id(mech)
    hit = _SYMBOLIC.get(key)
    if hit is not None and hit.mech is mech:
        return hit
    sm = SymbolicMechanism(mech)
    _SYMBOLIC[key] = sm
    while len(_SYMBOLIC) > 4:
        _SYMBOLIC.popitem(last=False)
    return sm


def _guide(traj):
    """(t, q) of a sampled motion, the mode guide of the warm states (None: none)."""
    return None if traj is None else (traj.t, traj.q_full)


def _timed_states(mech, res, walked):
    """``state_at(t)`` along the motion of a free-path result, guided by (t, q) samples."""
    tp = TimedPath(res.law, res.tf)
    return warm_states_from(mech, tp, tp.law, walked)


def _solve_homotopy(solver, setup) -> list:
    """Solve inside a box around the warm path, widened while the solution touches it.

    Returns:
        The solved results, widest box first: when the widest one fails verification
        (a limit or an extra crossing between samples), the narrower one may stand. A
        single failed result when no box gave a solution.
    """
    res = solver.solve(trust=TRUST_STEPS[0])
    done = [res]
    # without the locus-side rows (big trees) a wider box mostly buys extra crossings
    # (PAMINSA: 4 more at 1 chord, 24 iterations thrown away): keep the first box
    steps = TRUST_STEPS[1:] if getattr(solver.draft, "n_side", 0) else ()
    for nxt in steps:
        if not (res.ok and res.details["at_trust"]):
            break
        r2 = solver.resolve(res, trust=nxt)
        if not r2.ok:
            break  # the last box's optimum stands (valid, and no worse than the line)
        res = r2
        done.append(res)
    if not res.ok and TRUST_STEPS[0] is not None:
        res = solver.solve(trust=None)  # a box too small for the limits: try without
        done.append(res)
    total_it = sum(r.iterations for r in done)
    total_s = sum(r.solve_time for r in done)
    good = [r for r in done if r.ok][::-1] or [res]
    return [replace(r, iterations=total_it, solve_time=total_s) for r in good]


def _scan_points(s_cross: float, n: int = 201) -> int:
    """A scan size whose uniform grid keeps clear of the crossing's ``s``.

    The indicator is ~0 there and its sign, re-evaluated from another start, may flip:
    Brent's bracket then fails.
    """
    for m in range(n, n - 20, -1):
        g = s_cross * (m - 1)
        if abs(g - round(g)) > 1e-3:
            return m
    return n


def _other_crossings(traj) -> list[float]:
    """Instants (between samples) where ``traj`` meets the locus besides the crossing."""
    if traj is None:
        return []
    v = np.asarray(traj.type2, float).copy()
    if traj.crossing_index is not None:
        v[traj.crossing_index] = 0.0
    k = np.flatnonzero(v[:-1] * v[1:] < 0)
    return [float(0.5 * (traj.t[i] + traj.t[i + 1])) for i in k]


def _grid_break(mech, res, traj, q_ref):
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


def _fail(status, message, ana, ts, timings, extra, law=None):
    return refused(
        "nlp",
        status,
        message,
        analysis=ana,
        crossing_time=ts,
        law=law,
        timings=timings,
        extra=extra,
    )


def plan_free(problem, mech, path):
    """The ``nlp`` method with ``nlp.path = "free"`` (see the module docstring)."""
    from crossing.methods._nlp_fixed import freed_timing_warning

    if not problem.nlp_enforce_crossing:
        raise ProblemError(
            "nlp.enforce_crossing = false is a fixed-path diagnostic (it shows the pole along "
            'the given line); use it with nlp.path = "fixed"',
            key="nlp.enforce_crossing",
        )
    point = None
    if problem.nlp_crossing_point is not None:
        point = _checked_crossing_point(mech, np.asarray(problem.nlp_crossing_point, float))
    ind_a = _checked_end(mech, problem.path_start, "path.start")
    ind_b = _checked_end(mech, problem.path_end, "path.end")
    if problem.path_kind == "free" and ind_a * ind_b > 0:
        raise ProblemError(
            f"path.kind = free: path.start = {np.asarray(problem.path_start).tolist()} and "
            f"path.end = {np.asarray(problem.path_end).tolist()} are in the same assembly "
            f"mode (Type 2 indicator {ind_a:.3g} and {ind_b:.3g}): a motion crossing the "
            "locus once ends in the other; move path.end across the locus",
            key="path.end",
            value=np.asarray(problem.path_end).tolist(),
        )
    timings: dict[str, float] = {}
    obj = problem.nlp_objective
    t0 = time.perf_counter()
    start, end = np.asarray(problem.path_start, float), np.asarray(problem.path_end, float)
    chord = LinePath(start, end)
    warm_pb = problem.with_overrides({"nlp.crossing_point": None})
    # big trees start at BIG_TREE_INTERVALS intervals: a warm law as coarse (measured on
    # the PAMINSA, min peak: the 40-node law's start, jerk 1.7e3 m/s^3, took 892 iterations
    # and failed; from the 8-node law 24 + 28 iterations, converged)
    coarse = mech.nv > EXPAND_MAX_NV and int(problem.nlp_nodes) > BIG_TREE_INTERVALS
    if coarse:
        warm_pb = warm_pb.with_overrides({"nlp.nodes": BIG_TREE_INTERVALS})
    if problem.path_kind == "free":
        line, warm, warm_name = _free_kind_warm(warm_pb, mech, chord, point)
    else:
        line = path
        warm, warm_name = _warm_fixed(warm_pb, mech, line)
    timings["warm_start"] = time.perf_counter() - t0
    extra: dict = {"objective": obj, "path": "free", "warm_start": warm_name}
    if isinstance(line, ViaPath):
        extra["warm_path_via"] = np.asarray(line.via).tolist()
    if warm_name is None:
        return _fail(
            warm.status,
            f"nlp ({obj}, free path): no warm start: the fixed-path NLP failed ({warm.message})",
            warm.analysis,
            warm.crossing_time,
            timings,
            extra,
        )
    law, tf0, ts0 = warm.law, float(warm.extra["tf"]), float(warm.extra["ts"])
    nt = start.size

    def warm_motion(t, k):
        """Task motion of the warm law along its path (a line or a parabola: x_sss = 0)."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        s = np.atleast_1d(np.asarray(law(tt, 0), float))
        if k == 0:
            out = np.array([np.asarray(line(si), float) for si in s]).reshape(len(tt), nt)
        else:
            tan = np.array([np.asarray(line.tangent(si), float) for si in s]).reshape(len(tt), nt)
            cur = np.array([np.asarray(line.curvature(si), float) for si in s]).reshape(-1, nt)
            sd = [np.atleast_1d(np.asarray(law(tt, j), float))[:, None] for j in (1, 2, 3)[:k]]
            if k == 1:
                out = tan * sd[0]
            elif k == 2:
                out = tan * sd[1] + cur * sd[0] ** 2
            else:
                out = tan * sd[2] + 3.0 * cur * sd[0] * sd[1]
        return out[0] if scalar else out

    t0 = time.perf_counter()
    sm = _symbolic(mech)
    timings["symbolic"] = time.perf_counter() - t0
    fixed_ts = obj != "time" and problem.crossing_time is not None
    n_total = int(problem.nlp_nodes)
    big = sm.nv > EXPAND_MAX_NV
    n_first = min(n_total, BIG_TREE_INTERVALS) if big else n_total
    setup = FreePathSetup(
        sm=sm,
        start=np.asarray(problem.path_start, float),
        end=np.asarray(problem.path_end, float),
        objective=obj,
        tf=tf0 if obj == "time" else float(problem.duration),
        ts=problem.crossing_time if fixed_ts else None,
        ts_guess=ts0,
        crossing_speed=problem.crossing_speed if obj != "time" else None,
        effort_limit=problem.effort_limit,
        velocity_limit=problem.velocity_limit,
        n_intervals=n_first,
        warm_motion=warm_motion,
        warm_states=warm_states_from(mech, line, law, _guide(warm.trajectory)),
        crossing_point=point,
        max_wall_time=WALL_TIME,
        q_start=None if warm.trajectory is None else warm.trajectory.q_full[0],
        q_end=None if warm.trajectory is None else warm.trajectory.q_full[-1],
    )
    lim = problem.effort_limit
    vlim = problem.velocity_limit

    def sample(res):
        tpath = TimedPath(res.law, res.tf)
        times, _ = sample_times(res.tf, problem.samples, res.ts)
        try:
            traj = sample_law(mech, tpath, tpath.law, times, crossing_time=res.ts)
        except UnreachablePoseError as e:
            return None, str(e)
        return traj, None

    q_ref = warm.trajectory.q_full[0] if warm.trajectory is not None else None
    t_build = t_solve = t_ver = 0.0
    iters, refinements, grid_refinements, first_build = 0, 0, 0, None
    trail: list[str] = []
    res = traj = bad = None
    while True:
        t0 = time.perf_counter()
        try:
            solver = build_free_path(setup)
        except UnreachablePoseError as e:
            if res is None:
                raise
            bad = f"{bad or ''} (refining it failed: {e})"
            break
        t_build += time.perf_counter() - t0
        cands = _solve_homotopy(solver, setup)
        res = cands[0]
        if first_build is None:
            first_build = res.build_time
        iters += res.iterations
        t_solve += res.solve_time
        trail.append(f"{res.intervals[0]}+{res.intervals[1]} intervals: {res.iterations} it")
        if not res.ok:
            break
        for cand in cands:  # widest box first; a narrower one stands if it alone holds
            res = cand
            trust = res.details["trust"]
            res, traj, bad, n_ref, t_v = refine_limits(
                res,
                lambda prev, e, v, tr=trust, sv=solver: sv.resolve(prev, e, v, trust=tr),
                sample,
                lim,
                vlim,
            )
            refinements += n_ref
            t_ver += t_v
            if not res.ok:
                break
            where, sides, walked = _grid_break(mech, res, traj, q_ref)
            others = _other_crossings(traj)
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
                break
        if not res.ok:
            break
        want_more = sum(res.intervals) < n_total
        if where is None and not want_more:
            break
        if where is not None and grid_refinements >= GRID_REFINEMENTS:
            bad = f"{where.message} between the NLP nodes after {grid_refinements} refinements"
            traj = None
            break
        # continuation on the intervals: more where a limit broke, else up to nlp.nodes
        n1, n2 = res.intervals
        if where is not None:
            grid_refinements += 1
            n1, n2 = (2 * n1 if sides[0] else n1), (2 * n2 if sides[1] else n2)
        else:
            scale = n_total / (n1 + n2)
            n1, n2 = max(2, round(n1 * scale)), max(2, n_total - max(2, round(n1 * scale)))
        setup = replace(
            setup,
            split=(n1, n2),
            n_intervals=n1 + n2,
            tf=res.tf if obj == "time" else setup.tf,
            ts_guess=res.ts,
            warm_motion=res.law,
            warm_states=_timed_states(mech, res, walked),
        )
    res = replace(res, iterations=iters, solve_time=t_solve)
    head = (
        f"nlp ({obj}, free path): IPOPT {res.ipopt_status} after {res.iterations} "
        f"iterations in {res.solve_time * 1e3:.1f} ms"
    )
    extra.update(
        ipopt_status=res.ipopt_status,
        iterations=res.iterations,
        solve_time=res.solve_time,
        objective_value=res.objective_value,
        n_variables=res.n_variables,
        n_constraints=res.n_constraints,
        intervals=res.intervals,
        nodes=res.details["nodes"],
        refinements=refinements,
        ts=res.ts,
        tf=res.tf,
    )
    timings["nlp_build"] = t_build
    timings["nlp_first_build"] = first_build or 0.0
    timings["nlp_solve"] = res.solve_time
    timings["verify"] = t_ver
    extra.update(
        grid_refinements=grid_refinements,
        continuation=trail,
        trust=res.details.get("trust"),
        cached=res.cached,
    )
    if not res.ok:
        if res.ipopt_status == "Maximum_WallTime_Exceeded":
            head += f" (the wall-time guard of {WALL_TIME:g} s stopped it: lower nlp.nodes)"
        return _fail(
            res.status,
            head + failure_hint(lim, vlim),
            warm.analysis,
            res.ts,
            timings,
            extra,
        )
    motion = res.law
    ts, tf = res.ts, res.tf
    tpath = TimedPath(motion, tf)
    if traj is None:
        return _fail(
            INVALID_MOTION,
            f"{head}; motion refused: {bad}",
            warm.analysis,
            ts,
            timings,
            extra,
            tpath.law,
        )
    # the numeric core, independently of the NLP
    try:
        ana = analyse_crossing(mech, tpath, 1.0 / tf, _scan_points(ts / tf, ANALYSIS_SCAN))
    except (CrossingError, ValueError) as e:  # ValueError: a root bracket lost in scipy
        return _fail(INVALID_MOTION, f"{head}; motion refused: {e}", warm.analysis, ts,
                     timings, extra, tpath.law)  # fmt: skip
    k = traj.crossing_index
    v = verify_sampled(mech, tpath, tpath.law, traj, ts, problem, "nodes")
    residual, viol, rel = v.residual, v.violation, v.violation_rel
    # same assembly / working mode as the NLP (the core's continuation from t = 0)
    branch = float(np.max(np.abs(traj.q_full[k] - res.details["q_crossing"])))
    if branch > 1e-6:
        return _fail(
            INVALID_MOTION,
            f"{head}; the NLP's configuration at the crossing differs from the core's "
            f"continuation by {branch:.3g} (another assembly or working mode); raise nlp.nodes",
            ana, ts, timings, extra, tpath.law,
        )  # fmt: skip
    d = setup.end - setup.start
    xd_x = motion(ts, 1)
    dev = np.array(
        [np.linalg.norm(x - chord(np.clip((x - setup.start) @ d / (d @ d), 0, 1))) for x in traj.x]
    )
    extra.update(
        max_violation=viol,
        max_violation_rel=rel,
        crossing_residual=float(residual),
        peak_effort=traj.peak_effort.tolist(),
        effort_integral=traj.effort_integral,
        crossing_point=motion(ts, 0).tolist(),
        crossing_velocity=xd_x.tolist(),
        crossing_speed=float(d @ xd_x / (d @ d)),
        crossing_effort_nlp=res.details["tau_crossing"].tolist(),
        branch_gap=branch,
        max_path_deviation=float(np.max(dev)),
        warm_objective=float(warm.extra.get("objective_value", np.nan)),
    )
    pk = ", ".join(f"{v:.4g}" for v in traj.peak_effort)
    message = (
        f"{head}; crosses the Type 2 locus at t = {ts:.6g} s at x = "
        + np.array2string(motion(ts, 0), precision=5)
        + f" (chord rate {extra['crossing_speed']:.4g} 1/s), tf = {tf:.6g} s, peak |tau| = "
        f"{pk}, integral tau^2 = {traj.effort_integral:.6g}, largest distance from the line "
        f"{extra['max_path_deviation']:.3g} m, re-verified max violation = {viol:.3g}, "
        f"residual = {residual:.2e}"
    )
    notes = v.warnings + freed_timing_warning(problem)
    sol = sampled_solution(
        "nlp",
        message,
        traj,
        law=tpath.law,
        analysis=ana,
        crossing_time=ts,
        crossing_residual=float(residual),
        locus=v.locus,
        timings=timings,
        warnings=notes,
        refusal=f"{head}; ",
        extra=extra,
    )
    if not sol.found:
        return sol
    if obj == "time" or coarse:  # the line's own optimum (min time: TOPP-RA), not the warm's
        from crossing.methods._nlp_fixed import plan_fixed

        best = plan_fixed(problem.with_overrides({"nlp.path": "fixed"}), mech, line)
        warm = best if best.found and best.status == "ok" else warm
    return _no_worse_than(sol, warm, problem)


def objective_value(sol, objective: str) -> float:
    """The objective of a verified solution, recomputed on its samples."""
    tr = sol.trajectory
    if objective == "time":
        return float(tr.t[-1])
    if objective == "peak":
        return float(np.max(tr.peak_effort))
    return float(tr.effort_integral)


def _no_worse_than(sol, warm, problem):
    """The free-path result, or the fixed-path warm start when that one scores better.

    The line is one of the free motions, so the free optimum can only be lower; a local
    optimum that is worse (measured: min time 0.912 s against 0.879 s on a vertical line
    of the five-bar) is replaced by the warm start, and the solution says so.
    """
    if (
        warm.trajectory is None
        or warm.status != "ok"
        or problem.nlp_objective != warm.extra.get("objective")
        or problem.nlp_crossing_point is not None  # the line need not cross there
    ):
        return sol
    obj = problem.nlp_objective
    free_v, fixed_v = objective_value(sol, obj), objective_value(warm, obj)
    if free_v <= fixed_v * (1 + 1e-6):
        return sol
    note = (
        f"the free-path NLP ended in a local optimum worse than its warm start ({obj}: "
        f"{free_v:.6g} against {fixed_v:.6g} on the problem's line): the line's solution is "
        "returned (raise nlp.nodes or change timing.* to explore)"
    )
    warm.warnings = list(warm.warnings) + [note]
    warm.extra = dict(warm.extra, path="free (line kept)", free_path_result=free_v)
    warm.message = f"{warm.message}; {note}"
    return warm
