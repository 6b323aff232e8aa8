"""Free-path NLP (``nlp.path = "free"``) per robot and objective, measured in one process.

``rows()`` gives one row per (robot, objective): converged (found, status ok, and the
free motion itself rather than the give-way to the line), IPOPT status and iterations,
IPOPT seconds, the whole warm plan (second call, the built solver cached), the first
call's build, the objective against the fixed path's own optimum of the same objective,
and whether every limit holds on the verification grid (joint ranges and the robot's
LinearLimits by :func:`crossing.free_path.grid_checks.grid_limit_violation`, the robot's own
workspace check at every sample, limits.effort and limits.velocity re-verified). Then
IPOPT time and iterations against the number of intervals (five-bar, min effort), and
the five-bar's free minimum time under 0.3435 N m against the fixed path's true
time-optimal bound (:data:`FIXED_TIME_OPTIMAL`).

Times are wall-clock (and the process's CPU, every thread) on whatever machine runs it,
with the 1-minute load average beside them; compare them as ratios in one run. The warm
plan is the second call of the same problem (the best of the second to fourth when they
take under QUICK_REPEAT_S): the built solver is cached, and the first
solve of each level of intervals starts from the effort bounds the first call's
refinement ended with (same optimum, see crossing/free_path/solve.py).
"""

from __future__ import annotations

import time

import numpy as np

FIXED_TIME_OPTIMAL = 1.5974
"""Five-bar, thesis line, |tau| <= 0.3435 N m: the fixed path's time-optimal duration [s]
(a fine-grid time-optimal parameterisation of that path, crossing/time_optimal.py on
branch h-topp)."""

CASES = [
    ("five_bar_thesis", "effort", []),
    ("five_bar_thesis", "time", ["limits.effort=0.3435"]),
    ("five_bar_thesis", "peak", []),
    ("three_rrr_line", "effort", []),
    ("three_rrr_line", "time", ["@limit"]),
    ("three_rrr_line", "peak", []),
    ("paminsa_thesis", "effort", []),
    ("paminsa_thesis", "time", ["@limit"]),
    ("paminsa_thesis", "peak", []),
]
"""(problem, nlp.objective, extra --set); ``@limit``: limits.effort = the per-actuator
peaks of the problem's own default law (so that min time has a bound to meet). Every
robot at its problem's default 40 intervals (the issue's targets); the full run adds
:data:`FULL_CASES`."""
FULL_CASES = [
    ("three_rrr_line", "effort", ["nlp.nodes=8"]),
    ("three_rrr_line", "time", ["nlp.nodes=8", "@limit"]),
    ("three_rrr_line", "peak", ["nlp.nodes=8"]),
    ("paminsa_thesis", "effort", ["nlp.nodes=8"]),
    ("paminsa_thesis", "time", ["nlp.nodes=8", "@limit"]),
    ("paminsa_thesis", "peak", ["nlp.nodes=8"]),
]
"""Rows of the full run only: the 3-RRR and the PAMINSA at 8 intervals."""
TARGET_S = {"five_bar": 0.5, "three_rrr": 10.0, "paminsa": 10.0}
"""Warm plan targets of issue 12 [s], everything included, by robot."""

QUICK_REPEAT_S = 2.0
"""Warm plans faster than this are timed 3 times, the fastest reported (with its CPU)."""

INTERVALS = (8, 16, 32, 64)
QUICK_INTERVALS = (8, 16, 32)


def _limit_from_default(name: str) -> str:
    import crossing

    p = crossing.load_problem(name)
    sol = crossing.plan(p, p.method)
    pk = np.asarray(sol.trajectory.peak_effort, float)
    return "limits.effort=[" + ",".join(f"{v:.6g}" for v in pk) + "]"


def _sets(name: str, objective: str, extra: list[str]) -> list[str]:
    out = ["plan.method=nlp", f"nlp.objective={objective}"]
    for e in extra:
        out.append(_limit_from_default(name) if e == "@limit" else e)
    return out


def _limits_hold(sol, problem) -> bool:
    import crossing
    from crossing.free_path.grid_checks import grid_limit_violation
    from crossing.nlp.limits import limit_violations

    if sol.trajectory is None:
        return False
    mech = crossing.build_mechanism(problem)
    tr = sol.trajectory
    if grid_limit_violation(mech, tr.t, tr.q_full, tr.q_full[0]) is not None:
        return False
    if any(mech.check_workspace(q, x) for q, x in zip(tr.q_full, tr.x, strict=True)):
        return False
    return limit_violations(tr, problem)[1] <= 1e-4


def _load() -> float:
    import os

    return round(os.getloadavg()[0], 2)


def _timed(fn):
    """``(result, wall seconds, CPU seconds of the process, every thread)``."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _target(name: str) -> float | None:
    return next((v for k, v in TARGET_S.items() if name.startswith(k)), None)


def _case(name: str, objective: str, extra: list[str]) -> dict:
    import crossing
    from crossing.free_path.verify import objective_value

    sets = _sets(name, objective, extra)
    fixed = crossing.plan(crossing.load_problem(name, sets), "nlp")
    p = crossing.load_problem(name, sets + ["nlp.path=free"])
    first, first_s, _ = _timed(lambda: crossing.plan(p, "nlp"))
    sol, warm_s, warm_cpu = _timed(lambda: crossing.plan(p, "nlp"))
    calls = 1
    while warm_s < QUICK_REPEAT_S and calls < 3:  # the best of 3 on a shared machine
        again, w, c = _timed(lambda: crossing.plan(p, "nlp"))
        calls += 1
        if w < warm_s:
            sol, warm_s, warm_cpu = again, w, c
    ex, tm = sol.extra, sol.timings or {}
    w = ex.get("effort_weights")  # "effort": both under the free plan's weights
    free_v = objective_value(sol, objective, w) if sol.trajectory is not None else float("nan")
    fixed_v = objective_value(fixed, objective, w) if fixed.trajectory is not None else float("nan")
    target = _target(name)
    ratio = free_v / fixed_v if fixed_v == fixed_v and fixed_v else None
    return {
        "robot": name,
        "objective": objective,
        "nodes": f"{p.nlp_nodes}" + (" (quick)" if p.nlp_nodes < 40 else ""),
        "converged": bool(sol.found and sol.status == "ok" and ex.get("path") == "free"),
        "status": sol.status,
        "iterations": ex.get("iterations"),
        "intervals": ex.get("intervals"),
        "refinements": f"{ex.get('refinements')} bounds, {ex.get('grid_refinements')} grid",
        "ipopt_s": round(float(tm.get("nlp_solve", float("nan"))), 3),
        "warm_plan_s": round(warm_s, 3),
        "warm_plan_cpu_s": round(warm_cpu, 3),
        "warm_calls": calls,
        "target_s": target,
        "target_met": None if target is None else bool(warm_s <= target or warm_cpu <= target),
        "first_plan_s": round(first_s, 3),
        "first_build_s": round(float((first.timings or {}).get("nlp_first_build", 0.0)), 3),
        "effort_weights_from": ex.get("effort_weights_from"),
        "objective_free": free_v,
        "objective_fixed": fixed_v,
        "fixed_by": "TOPP-RA" if objective == "time" else "fixed-path NLP",
        "ratio_to_fixed": ratio,
        "free_le_fixed": None if ratio is None else bool(ratio <= 1 + 1e-6),
        "limits_verified_on_grid": _limits_hold(sol, p),
        "load_1min": _load(),
    }


def interval_rows(intervals=INTERVALS) -> list[dict]:
    """IPOPT time and iterations against the intervals (five-bar, min effort, warm)."""
    import crossing

    out = []
    for n in intervals:
        p = crossing.load_problem("five_bar_thesis", ["nlp.path=free", f"nlp.nodes={n}"])
        crossing.plan(p, "nlp")  # builds
        sol = crossing.plan(p, "nlp")
        out.append(
            {
                "robot": "five_bar_thesis",
                "objective": "effort",
                "intervals_total": n,
                "iterations": sol.extra.get("iterations"),
                "ipopt_s": round(float(sol.timings.get("nlp_solve", float("nan"))), 4),
                "n_variables": sol.extra.get("n_variables"),
                "converged": bool(sol.found and sol.status == "ok"),
            }
        )
    return out


def time_optimal_row() -> dict:
    """Five-bar free min time under 0.3435 N m against the fixed path's true bound."""
    import crossing

    p = crossing.load_problem(
        "five_bar_thesis", ["nlp.path=free", "nlp.objective=time", "limits.effort=0.3435"]
    )
    sol = crossing.plan(p, "nlp")
    tf = float(sol.trajectory.t[-1]) if sol.trajectory is not None else float("nan")
    return {
        "target": "five-bar free min time < fixed path's time-optimal bound (0.3435 N m)",
        "free_tf_s": tf,
        "fixed_time_optimal_s": FIXED_TIME_OPTIMAL,
        "ratio": tf / FIXED_TIME_OPTIMAL,
        "met": bool(tf < FIXED_TIME_OPTIMAL),
    }


MODE_CHANGES = [
    (
        "five_bar_thesis",
        ["path.start=[-0.28,-0.04]", "path.end=[-0.16,0.02]", "nlp.nodes=12"],
    ),
    (
        "three_rrr_line",
        ["path.start=[0.06,0.04,-0.45]", "path.end=[-0.05,0.06,-1.0]", "nlp.nodes=8"]
        + ["timing.crossing_time=none", "timing.crossing_speed=none"],
    ),
]
"""``path.kind = "free"``: start and end in opposite assembly modes (docs/free_path.md)."""


def mode_change_rows(cases=MODE_CHANGES) -> list[dict]:
    """``path.kind = "free"`` per robot: converged, one crossing, from one mode to the other."""
    import crossing
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    out = []
    for name, extra in cases:
        p = crossing.load_problem(name, ["nlp.path=free", "path.kind=free", *extra])
        mech = crossing.build_mechanism(p)
        signs = [
            float(np.sign(type2_indicator(mech, solve_pose(mech, np.asarray(x, float)))))
            for x in (p.path_start, p.path_end)
        ]
        sol, wall, _ = _timed(lambda p=p: crossing.plan(p, "nlp"))
        tr = sol.trajectory
        ok = bool(sol.found and sol.status == "ok" and sol.extra.get("path") == "free")
        out.append(
            {
                "robot": name,
                "mode_change": f"{p.path_start.tolist()} -> {p.path_end.tolist()}",
                "converged": ok,
                "warm_start": "via " + str(np.round(sol.extra["warm_path_via"], 4).tolist())
                if "warm_path_via" in sol.extra
                else "the line",
                "crossings": None if tr is None else len(sol.locus_times),
                "modes_start_end": None
                if tr is None
                else [float(np.sign(tr.type2[0])), float(np.sign(tr.type2[-1]))],
                "modes_given": signs,
                "crossing_point": sol.extra.get("crossing_point"),
                "limits_verified_on_grid": _limits_hold(sol, p),
                "plan_s": round(wall, 3),
                "load_1min": _load(),
            }
        )
    return out


def rows(cases=None, intervals=None, quick: bool = True) -> list[dict]:
    """Every row: the cases, the interval sweep, the five-bar's time bound.

    Args:
        cases: (problem, objective, extra sets) rows (None: :data:`CASES`, plus
            :data:`FULL_CASES` unless ``quick``).
        intervals: totals of the interval sweep (None: :data:`QUICK_INTERVALS` when
            ``quick``, else :data:`INTERVALS`).
        quick: the interval sweep without its 64-interval point and no 8-interval rows
            (every robot is still planned at its default intervals).
    """
    if cases is None:
        cases = CASES if quick else CASES + FULL_CASES
    if intervals is None:
        intervals = QUICK_INTERVALS if quick else INTERVALS
    out = [_case(*c) for c in cases]
    out += interval_rows(intervals)
    out.append(time_optimal_row())
    out += mode_change_rows()
    return out


if __name__ == "__main__":  # pragma: no cover - manual run
    import json
    import sys

    sel = None
    if len(sys.argv) > 1:
        sel = [c for c in CASES + FULL_CASES if c[0] in sys.argv[1:]]
    for r in rows(sel, () if sel else None):
        print(json.dumps(r, default=str), flush=True)
