"""Time-optimal benchmark: the project's TOPP through the crossing against plain TOPP-RA.

For each shipped crossing problem (five-bar under |tau| <= 0.3435 N m; PAMINSA under the
peaks of its piecewise law, per actuator) this runs, in one process:

- ours: :func:`crossing.time_optimal.plan_time_optimal` (crossing exact: ``s*`` on the
  grid, the crossing condition and the finite limit there), re-verified by the core;
- an independent reference: plain ``toppra`` (its own ``SplineInterpolator`` path over
  the task coordinates, its ``SecondOrderConstraint`` from an inverse-dynamics callback
  built on the core's ``motion_state`` + ``efforts``, its interpolation discretisation,
  its own forward pass) on uniform grids that skip the pole (no grid point within a
  quarter stage of ``s*``, no crossing condition imposed: the stiff rows next to the pole
  enforce it in the limit), Richardson-extrapolated over the two finest grids (the
  time converges at first order in the stage length);

and reports the ratio of the times (target: ours within 0.1 % of the extrapolated
reference) and of the solve times (target: ours <= the finest reference solve; the
solve times exclude the coefficient evaluations of both, which are per path and cached).
"""

from __future__ import annotations

import sys
import time

import numpy as np

import crossing
from crossing.path import LinePath

#: reference grid sizes (stages); the last two are extrapolated
REFERENCE_GRIDS = (1000, 2000, 4000)
#: solves timed per case (median reported), both methods
REPEATS = 3
#: target of the issue: ours within this relative distance of the reference
TIME_RTOL = 1e-3


def _cases() -> list[tuple[str, list[str]]]:
    """(problem, overrides) of the benchmark: the issue's limits."""
    base = crossing.load_problem("paminsa_thesis")
    peaks = crossing.plan(base).trajectory.peak_effort
    lim = "[" + ",".join(repr(float(v)) for v in peaks) + "]"
    common = ["nlp.objective=time", "plan.method=nlp"]
    return [
        ("five_bar_thesis", ["limits.effort=0.3435", *common]),
        ("paminsa_thesis", [f"limits.effort={lim}", *common]),
    ]


def reference_toppra(problem, mech, path, n: int, s_star: float) -> dict:
    """Plain TOPP-RA on ``n`` uniform stages (pole neighbourhood skipped): time, solve time."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    from crossing.dynamics import efforts
    from crossing.kinematics import motion_state

    x0, x1 = np.asarray(path.start, float), np.asarray(path.end, float)
    spline = toppra.SplineInterpolator([0.0, 0.5, 1.0], np.array([x0, 0.5 * (x0 + x1), x1]))
    last = {"x": None, "q": None}

    def inv_dyn(x, xd, xdd):
        guess = last["q"]
        if last["x"] is None or np.linalg.norm(x - last["x"]) > 0.05:
            guess = None  # a sweep restarts: the robot's own IK guess
        st = motion_state(mech, x, xd, xdd, guess, check_workspace=False)
        last["x"], last["q"] = np.array(x), st.q
        return efforts(mech, st).tau

    lim = np.asarray(problem.effort_limit, float)
    taulim = np.column_stack([-lim, lim])
    pc = toppra.constraint.SecondOrderConstraint.joint_torque_constraint(
        inv_dyn, taulim, np.zeros(len(lim)), discretization_scheme=1
    )
    pc.dof = len(x0)  # the constraint's path is the task pose, its output the efforts
    grid = np.linspace(0.0, 1.0, n + 1)
    grid = grid[(np.abs(grid - s_star) > 0.25 / n) | (grid == 0.0) | (grid == 1.0)]
    t0 = time.perf_counter()
    algo = toppra.algorithm.TOPPRA([pc], spline, gridpoints=grid, solver_wrapper="seidel")
    t_coef = time.perf_counter() - t0
    solves = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        _, sd, _ = algo.compute_parameterization(0.0, 0.0)
        solves.append(time.perf_counter() - t0)
    t_solve = float(np.median(solves))
    if sd is None or np.any(~np.isfinite(sd)):
        return {"n": n, "ok": False, "tf": None, "solve_time": t_solve, "coef_time": t_coef}
    tf = float(np.sum(2 * np.diff(grid) / np.maximum(sd[1:] + sd[:-1], 1e-300)))
    return {"n": n, "ok": True, "tf": tf, "solve_time": t_solve, "coef_time": t_coef}


def rows(grids: tuple[int, ...] = REFERENCE_GRIDS, n_grid: int | None = None) -> list[dict]:
    """One row per problem: ours beside the extrapolated plain TOPP-RA reference.

    Keys: problem, tf (ours) [s], tf_reference (extrapolated) [s], time_ratio
    (ours / reference), within_target (|ratio - 1| <= TIME_RTOL), solve_time (ours, median
    of REPEATS warm solves) [s], solve_time_first (inside the first plan) [s],
    solve_time_reference (finest grid, median of REPEATS) [s], solve_ratio, grid_stages,
    coefficient_time [s], max_violation_rel, crossing_residual, reference (per-grid tf and
    solve times).
    """
    from crossing.time_optimal import (
        DEFAULT_GRID,
        cached_path_coefficients,
        plan_time_optimal,
        solve_topp,
    )

    out = []
    for name, sets in _cases():
        p = crossing.load_problem(name, sets)
        mech = crossing.build_mechanism(p)
        path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
        sol = plan_time_optimal(p, mech, path, n_grid or DEFAULT_GRID)
        ex = sol.extra
        # warm solves on the cached path coefficients (what a re-plan of the path costs)
        co, _ = cached_path_coefficients(p, mech, path, ex["grid_stages"], sol.analysis)
        warm = [solve_topp(co, p.effort_limit, p.velocity_limit) for _ in range(REPEATS)]
        solve_warm = float(np.median([w.solve_time for w in warm]))
        refs = [reference_toppra(p, mech, path, n, ex["s_star"]) for n in grids]
        ok = [r for r in refs if r["ok"]]
        t_ref = None
        if len(ok) >= 2:
            a, b = ok[-2], ok[-1]
            r = a["n"] / b["n"]  # T(n) = T* + C/n  =>  T* = (T_b - r T_a) / (1 - r)
            t_ref = (b["tf"] - r * a["tf"]) / (1 - r)
        ratio = None if (t_ref is None or not sol.found) else ex["tf"] / t_ref
        s_ref = ok[-1]["solve_time"] if ok else None
        out.append(
            {
                "problem": name,
                "found": sol.found,
                "tf": ex.get("tf"),
                "tf_reference": t_ref,
                "time_ratio": ratio,
                "within_target": None if ratio is None else abs(ratio - 1) <= TIME_RTOL,
                "solve_time": solve_warm,
                "solve_time_first": ex.get("solve_time"),
                "solve_time_reference": s_ref,
                "solve_ratio": None if s_ref is None else solve_warm / s_ref,
                "grid_stages": ex.get("grid_stages"),
                "coefficient_time": ex.get("coefficient_time"),
                "max_violation_rel": ex.get("max_violation_rel"),
                "crossing_residual": ex.get("crossing_residual"),
                "reference": refs,
            }
        )
    return out


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def report(rs: list[dict]) -> str:
    """A markdown table of :func:`rows`."""
    lines = [
        "| problem | tf ours [s] | tf TOPP-RA extrap. [s] | ratio | solve ours [s] | "
        "solve TOPP-RA [s] | solve ratio | stages | max viol. rel | residual |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rs:
        lines.append(
            f"| {r['problem']} | {_fmt(r['tf'], '.6f')} | {_fmt(r['tf_reference'], '.6f')} | "
            f"{_fmt(r['time_ratio'], '.5f')} | {_fmt(r['solve_time'], '.4f')} | "
            f"{_fmt(r['solve_time_reference'], '.4f')} | {_fmt(r['solve_ratio'], '.3f')} | "
            f"{r['grid_stages']} | {_fmt(r['max_violation_rel'], '.2e')} | "
            f"{_fmt(r['crossing_residual'], '.1e')} |"
        )
    for r in rs:
        per = ", ".join(
            f"{g['n']}: {_fmt(g['tf'], '.6f')} s in {g['solve_time']:.4f} s" for g in r["reference"]
        )
        lines.append(f"\n{r['problem']} reference grids: {per}")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(report(rows()), file=sys.stdout)
