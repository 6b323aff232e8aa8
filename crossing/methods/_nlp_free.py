"""``nlp`` with ``nlp.path = "free"``: warm start, solve, re-verification (orchestration).

The transcription is :mod:`crossing.nlp.free`; the warm start is the fixed-path NLP
solution along the problem's line (:func:`crossing.methods._nlp_fixed.plan_fixed`, called
directly: no planning round trip).
"""

from __future__ import annotations

import time

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import NotSingularError, ProblemError, UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.nlp.free import (
    CROSSING_POINT_SINGULAR,
    FreePathSetup,
    build_free_path,
    warm_states_from,
)
from crossing.nlp.result import failure_hint, refine_limits
from crossing.nlp.symbolic import SymbolicMechanism
from crossing.nlp.verification import verify_sampled
from crossing.path import TimedPath
from crossing.sampling import sample_law, sample_times
from crossing.singularity import type2_indicator
from crossing.solution import INVALID_MOTION, refused, sampled_solution

__all__ = ["plan_free"]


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


def _checked_crossing_point(mech, point: np.ndarray) -> np.ndarray:
    """``nlp.crossing_point`` if it is a reachable pose on the Type 2 locus, else raise."""
    kin = solve_pose(mech, point)  # UnreachablePoseError names the pose and the fix
    ind = type2_indicator(mech, kin)
    if abs(ind) > CROSSING_POINT_SINGULAR:
        raise NotSingularError(
            f"nlp.crossing_point = {point.tolist()} is not on the Type 2 locus (indicator "
            f"{ind:.3g}, singular below {CROSSING_POINT_SINGULAR:g}); give a point of the "
            "locus (`crossing check` prints where a line meets it) or set it to none",
            point=point.tolist(),
            indicator=ind,
        )
    return point


def _warm_fixed(problem, mech, path):
    """Fixed-path NLP solution for the warm start (same objective, then plain effort)."""
    from crossing.methods._nlp_fixed import plan_fixed

    fixed_pb = problem.with_overrides({"nlp.path": "fixed"})
    sol = plan_fixed(fixed_pb, mech, path, time_optimal=False)  # the NLP's own spline law
    if sol.found and sol.status == "ok":
        return sol, f"fixed-path nlp ({problem.nlp_objective})"
    relaxed = fixed_pb.with_overrides(
        {"nlp.objective": "effort", "limits.effort": None, "limits.velocity": None}
    )
    sol2 = plan_fixed(relaxed, mech, path)
    if sol2.found and sol2.status == "ok":
        return sol2, "fixed-path nlp (effort, no limits)"
    return sol, None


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
    timings: dict[str, float] = {}
    obj = problem.nlp_objective
    t0 = time.perf_counter()
    warm, warm_name = _warm_fixed(problem.with_overrides({"nlp.crossing_point": None}), mech, path)
    timings["warm_start"] = time.perf_counter() - t0
    extra: dict = {"objective": obj, "path": "free", "warm_start": warm_name}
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
    line = path

    def warm_motion(t, k):
        if k == 3:  # a line has no curvature: the jerk is the tangent times s_ddd
            return line.tangent(0.0) * float(law(t, 3))
        s, sd, sdd = float(law(t, 0)), float(law(t, 1)), float(law(t, 2))
        return line.motion(s, sd, sdd)[k]

    t0 = time.perf_counter()
    sm = SymbolicMechanism(mech)
    timings["symbolic"] = time.perf_counter() - t0
    fixed_ts = obj != "time" and problem.crossing_time is not None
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
        n_intervals=int(problem.nlp_nodes),
        warm_motion=warm_motion,
        warm_states=warm_states_from(mech, line, law),
        crossing_point=point,
    )
    solver = build_free_path(setup)
    lim = problem.effort_limit

    def sample(res):
        tpath = TimedPath(res.law, res.tf)
        times, _ = sample_times(res.tf, problem.samples, res.ts)
        try:
            return sample_law(mech, tpath, tpath.law, times, crossing_time=res.ts), None
        except UnreachablePoseError as e:
            return None, str(e)

    res, traj, bad, refinements, t_ver = refine_limits(
        solver.solve(), solver.resolve, sample, lim, None
    )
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
    timings["nlp_build"] = res.build_time
    timings["nlp_solve"] = res.solve_time
    timings["verify"] = t_ver
    if not res.ok:
        return _fail(
            res.status,
            head + failure_hint(lim, None),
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
    ana = analyse_crossing(mech, tpath, 1.0 / tf)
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
        [np.linalg.norm(x - line(np.clip((x - setup.start) @ d / (d @ d), 0, 1))) for x in traj.x]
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
    if obj == "time":  # the line's true minimum time (TOPP-RA), not the warm start's
        from crossing.methods._nlp_fixed import plan_fixed

        best = plan_fixed(problem.with_overrides({"nlp.path": "fixed"}), mech, path)
        warm = best if best.found and best.status == "ok" else warm
    return _no_worse_than(sol, warm, problem)


def _score(sol, objective: str) -> float:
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
    free_v, fixed_v = _score(sol, obj), _score(warm, obj)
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
