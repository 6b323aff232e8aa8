"""Steps 4-5 of the free-path plan: verify by the numeric core, then the give-way rule.

:func:`verified_solution` turns the refined NLP result into a Solution from the core's
own samples (never from the NLP): the crossing analysis along the free motion, the
crossing residual, the limits, the assembly and working mode at the crossing.
:func:`no_worse_than` compares it with the line's own optimum of the same objective
(a safety net: the free NLP starts from that optimum, so it should only improve on it).
"""

from __future__ import annotations

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import CrossingError
from crossing.nlp.effort_weights import effort_weights_text, weighted_effort_integral
from crossing.nlp.result import failure_hint, freed_timing_warning
from crossing.nlp.verification import verify_sampled
from crossing.path import LinePath, TimedPath
from crossing.solution import INVALID_MOTION, refused, sampled_solution

__all__ = ["ANALYSIS_SCAN", "fail", "no_worse_than", "objective_value", "verified_solution"]

ANALYSIS_SCAN = 41
"""Poses of the core's crossing analysis scan along the free motion (the crossing is
refined by root finding; every sample is checked for other crossings afterwards)."""


def fail(status, message, ana, ts, timings, extra, law=None):
    """A refused free-path Solution (no trajectory, no CSV)."""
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


def verified_solution(problem, mech, out, warm, extra: dict, timings: dict, wall_time: float):
    """The Solution of a refined free-path result (:class:`~crossing.free_path.solve.Outcome`).

    Args:
        problem: the problem.
        mech: its mechanism.
        out: the solve-and-refine outcome.
        warm: the :class:`~crossing.free_path.warm.WarmStart` (its analysis reported on failure).
        extra: the Solution's ``extra``, filled in place.
        timings: the Solution's ``timings`` [s], filled in place.
        wall_time: IPOPT's wall-time guard [s] (named when it stopped the solve).
    """
    res, traj, obj = out.res, out.traj, problem.nlp_objective
    lim, vlim = problem.effort_limit, problem.velocity_limit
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
        refinements=out.refinements,
        ts=res.ts,
        tf=res.tf,
        grid_refinements=out.grid_refinements,
        continuation=out.trail,
        trust=res.details.get("trust"),
        cached=res.cached,
    )
    timings.update(
        nlp_build=out.build_s,
        nlp_first_build=out.first_build_s or 0.0,
        nlp_solve=res.solve_time,
        verify=out.verify_s,
    )
    wa = warm.solution.analysis
    if not res.ok:
        if res.ipopt_status == "Maximum_WallTime_Exceeded":
            head += f" (the wall-time guard of {wall_time:g} s stopped it: lower nlp.nodes)"
        return fail(res.status, head + failure_hint(lim, vlim), wa, res.ts, timings, extra)
    motion, ts, tf = res.law, res.ts, res.tf
    tpath = TimedPath(motion, tf)
    if traj is None:
        return fail(INVALID_MOTION, f"{head}; motion refused: {out.bad}", wa, ts, timings,
                    extra, tpath.law)  # fmt: skip
    # the numeric core, independently of the NLP
    try:
        ana = analyse_crossing(mech, tpath, 1.0 / tf, _scan_points(ts / tf, ANALYSIS_SCAN))
    except (CrossingError, ValueError) as e:  # ValueError: a root bracket lost in scipy
        return fail(INVALID_MOTION, f"{head}; motion refused: {e}", wa, ts, timings, extra,
                    tpath.law)  # fmt: skip
    k = traj.crossing_index
    v = verify_sampled(mech, tpath, tpath.law, traj, ts, problem, "nodes")
    # same assembly / working mode as the NLP (the core's continuation from t = 0)
    branch = float(np.max(np.abs(traj.q_full[k] - res.details["q_crossing"])))
    if branch > 1e-6:
        return fail(
            INVALID_MOTION,
            f"{head}; the NLP's configuration at the crossing differs from the core's "
            f"continuation by {branch:.3g} (another assembly or working mode); raise nlp.nodes",
            ana, ts, timings, extra, tpath.law,
        )  # fmt: skip
    start, end = out.setup.start, out.setup.end
    chord = LinePath(start, end)
    d = end - start
    xd_x = motion(ts, 1)
    u = np.clip((traj.x - start) @ d / (d @ d), 0.0, 1.0)
    dev = np.linalg.norm(traj.x - (chord.start[None, :] + u[:, None] * d[None, :]), axis=1)
    extra.update(
        max_violation=v.violation,
        max_violation_rel=v.violation_rel,
        crossing_residual=float(v.residual),
        peak_effort=traj.peak_effort.tolist(),
        effort_integral=traj.effort_integral,
        crossing_point=motion(ts, 0).tolist(),
        crossing_velocity=xd_x.tolist(),
        crossing_speed=float(d @ xd_x / (d @ d)),
        crossing_effort_nlp=res.details["tau_crossing"].tolist(),
        branch_gap=branch,
        max_path_deviation=float(np.max(dev)),
        warm_objective=float(warm.solution.extra.get("objective_value", np.nan)),
    )
    weights_text = effort_weights_text(extra, traj)
    pk = ", ".join(f"{p:.4g}" for p in traj.peak_effort)
    message = (
        f"{head}; crosses the Type 2 locus at t = {ts:.6g} s at x = "
        + np.array2string(motion(ts, 0), precision=5)
        + f" (chord rate {extra['crossing_speed']:.4g} 1/s), tf = {tf:.6g} s, peak |tau| = "
        f"{pk}, integral tau^2 = {traj.effort_integral:.6g}{weights_text}, largest distance "
        "from the line "
        f"{extra['max_path_deviation']:.3g} m, re-verified max violation = {v.violation:.3g}, "
        f"residual = {v.residual:.2e}"
    )
    return sampled_solution(
        "nlp",
        message,
        traj,
        law=tpath.law,
        analysis=ana,
        crossing_time=ts,
        crossing_residual=float(v.residual),
        locus=v.locus,
        timings=timings,
        warnings=v.warnings + freed_timing_warning(problem),
        refusal=f"{head}; ",
        extra=extra,
    )


def objective_value(sol, objective: str, weights=None) -> float:
    """The objective of a verified solution, recomputed on its samples.

    ``weights``: (na,) weights of ``"effort"`` (None: the solution's own
    ``extra["effort_weights"]``, else all 1).
    """
    tr = sol.trajectory
    if objective == "time":
        return float(tr.t[-1])
    if objective == "peak":
        return float(np.max(tr.peak_effort))
    if weights is None:
        weights = (sol.extra or {}).get("effort_weights")
    return weighted_effort_integral(tr.t, tr.tau, weights)


def no_worse_than(sol, best, problem):
    """The free-path result, or the line's optimum ``best`` when that one scores better.

    The line is one of the free motions, so the free optimum can only be lower; a local
    optimum that is worse is replaced by the line's solution, and the solution says so
    (``extra["path"] = "free (line kept)"``). ``best`` is the fixed path's own optimum
    of the same objective (for ``time``, the TOPP-RA time optimum of the line).
    """
    if (
        best is None
        or best.trajectory is None
        or best.status != "ok"
        or problem.nlp_objective != best.extra.get("objective")
        or problem.nlp_crossing_point is not None  # the line need not cross there
    ):
        return sol
    obj = problem.nlp_objective
    w = sol.extra.get("effort_weights")  # both on the free path's weights
    free_v, fixed_v = objective_value(sol, obj, w), objective_value(best, obj, w)
    sol.extra["fixed_objective"] = fixed_v
    if free_v <= fixed_v * (1 + 1e-6):
        return sol
    note = (
        f"the free-path NLP ended in a local optimum worse than its warm start ({obj}: "
        f"{free_v:.6g} against {fixed_v:.6g} on the problem's line): the line's solution is "
        "returned (raise nlp.nodes or change timing.* to explore)"
    )
    best.warnings = list(best.warnings) + [note]
    best.extra = dict(best.extra, path="free (line kept)", free_path_result=free_v)
    best.message = f"{best.message}; {note}"
    return best
