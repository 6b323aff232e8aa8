"""NLP planner benchmark: median solve times and iterations per objective, per robot.

``run(quick)`` plans each available thesis problem with ``--method polynomial`` and with
``--method nlp`` for the objectives effort, peak and time (time under the polynomial
law's peak effort), repeats each (1 in quick mode, 5 otherwise) and reports medians of
IPOPT's solve time, the NLP build time, the whole plan() time and the iterations, with
the re-verified results (peak, integral of tau^2, tf, max violation, residual).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

PROBLEMS = ("five_bar_thesis", "paminsa_thesis")


def _one(problem, method):
    from crossing.planning import plan

    t0 = time.perf_counter()
    sol = plan(problem, method)
    return sol, time.perf_counter() - t0


def run(quick: bool = True) -> dict:
    """Benchmark the NLP method against the polynomial method in the same run."""
    import problems as _problems
    from crossing.problem import load_problem

    reps = 1 if quick else 5
    out: dict = {"repeats": reps, "robots": {}}
    for name in PROBLEMS:
        if name not in _problems.REGISTRY:
            out["robots"][name] = {"skipped": "problem not registered"}
            continue
        base = load_problem(name)
        rob: dict = {}
        try:
            polys = [_one(base, "polynomial") for _ in range(reps)]
        except Exception as e:  # noqa: BLE001 - report, do not crash the suite
            out["robots"][name] = {"error": f"polynomial: {e}"}
            continue
        psol = polys[0][0]
        ppeak = float(np.max(psol.trajectory.peak_effort)) if psol.found else None
        rob["polynomial"] = {
            "plan_time_median": statistics.median(t for _, t in polys),
            "peak_effort": ppeak,
            "effort_integral": psol.trajectory.effort_integral if psol.found else None,
        }
        cases = {"effort": [], "peak": ["nlp.objective=peak"]}
        if ppeak is not None:
            cases["time"] = ["nlp.objective=time", f"limits.effort={ppeak!r}"]
        for obj, sets in cases.items():
            p = load_problem(name, sets)
            runs = []
            try:
                for _ in range(reps):
                    runs.append(_one(p, "nlp"))
            except Exception as e:  # noqa: BLE001
                rob[f"nlp_{obj}"] = {"error": str(e)}
                continue
            sol = runs[-1][0]
            ex = sol.extra
            rob[f"nlp_{obj}"] = {
                "found": sol.found,
                "status": sol.status,
                "ipopt_status": ex.get("ipopt_status"),
                "iterations_median": statistics.median(
                    r[0].extra.get("iterations", -1) for r in runs
                ),
                "solve_time_median": statistics.median(
                    r[0].timings.get("nlp_solve", np.nan) for r in runs
                ),
                "build_time_median": statistics.median(
                    r[0].timings.get("nlp_build", np.nan) for r in runs
                ),
                "plan_time_median": statistics.median(t for _, t in runs),
                "tf": ex.get("tf"),
                "peak_effort": ex.get("peak_effort"),
                "effort_integral": ex.get("effort_integral"),
                "max_violation": ex.get("max_violation"),
                "crossing_residual": ex.get("crossing_residual"),
                "refinements": ex.get("refinements"),
            }
        out["robots"][name] = rob
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run("--full" not in sys.argv), indent=1, default=float))
