"""Free-path NLP (``nlp.path = "free"``) per robot and objective, measured in one process.

``rows()`` gives one row per (robot, objective): converged (found, status ok, and the
free motion itself rather than the give-way to the line), IPOPT status and iterations,
IPOPT seconds, the whole warm plan (second call, the built solver cached), the first
call's build, the objective against the fixed path's own optimum of the same objective,
and whether every limit holds on the verification grid (joint ranges and the robot's
LinearLimits by :func:`crossing.nlp.free_checks.grid_limit_violation`, the robot's own
workspace check at every sample, limits.effort and limits.velocity re-verified). Then
IPOPT time and iterations against the number of intervals (five-bar, min effort), and
the five-bar's free minimum time under 0.3435 N m against the fixed path's true
time-optimal bound (:data:`FIXED_TIME_OPTIMAL`).

Times are wall-clock on whatever machine runs it; compare them as ratios in one run.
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
    ("paminsa_thesis", "effort", ["nlp.nodes=8"]),
    ("paminsa_thesis", "time", ["nlp.nodes=8", "@limit"]),
    ("paminsa_thesis", "peak", ["nlp.nodes=8"]),
]
"""(problem, nlp.objective, extra --set); ``@limit``: limits.effort = the per-actuator
peaks of the problem's own default law (so that min time has a bound to meet)."""

INTERVALS = (8, 16, 32, 64)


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
    from crossing.nlp.free_checks import grid_limit_violation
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


def _case(name: str, objective: str, extra: list[str]) -> dict:
    import crossing
    from crossing.methods._nlp_free import objective_value

    sets = _sets(name, objective, extra)
    fixed = crossing.plan(crossing.load_problem(name, sets), "nlp")
    p = crossing.load_problem(name, sets + ["nlp.path=free"])
    t0 = time.perf_counter()
    first = crossing.plan(p, "nlp")
    first_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = crossing.plan(p, "nlp")
    warm_s = time.perf_counter() - t0
    ex, tm = sol.extra, sol.timings or {}
    free_v = objective_value(sol, objective) if sol.trajectory is not None else float("nan")
    fixed_v = objective_value(fixed, objective) if fixed.trajectory is not None else float("nan")
    return {
        "robot": name,
        "objective": objective,
        "converged": bool(sol.found and sol.status == "ok" and ex.get("path") == "free"),
        "status": sol.status,
        "ipopt_status": ex.get("ipopt_status"),
        "iterations": ex.get("iterations"),
        "intervals": ex.get("intervals"),
        "ipopt_s": round(float(tm.get("nlp_solve", float("nan"))), 3),
        "warm_plan_s": round(warm_s, 3),
        "first_plan_s": round(first_s, 3),
        "first_build_s": round(float((first.timings or {}).get("nlp_first_build", 0.0)), 3),
        "objective_free": free_v,
        "objective_fixed": fixed_v,
        "ratio_to_fixed": free_v / fixed_v if fixed_v == fixed_v and fixed_v else None,
        "limits_verified_on_grid": _limits_hold(sol, p),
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


def rows(cases=None, intervals=INTERVALS) -> list[dict]:
    """Every row: the cases (default :data:`CASES`), the interval sweep, the time bound."""
    out = [_case(*c) for c in (CASES if cases is None else cases)]
    out += interval_rows(intervals)
    out.append(time_optimal_row())
    return out


if __name__ == "__main__":  # pragma: no cover - manual run
    import json
    import sys

    sel = None
    if len(sys.argv) > 1:
        sel = [c for c in CASES if c[0] in sys.argv[1:]]
    for r in rows(sel, () if sel else INTERVALS):
        print(json.dumps(r, default=str), flush=True)
