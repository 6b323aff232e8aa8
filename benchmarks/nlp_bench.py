"""NLP planner benchmark: median solve times and iterations per objective, per robot.

``run(quick)`` plans each available thesis problem with its default crossing method
(the baseline: ``polynomial`` for the five-bar, ``piecewise`` for the PAMINSA, whose
8th-order law is refused) and with ``--method nlp`` for the objectives effort, peak and
time (time under the baseline's peak efforts, per actuator), repeats each (1 in quick
mode, 5 otherwise) and reports medians of IPOPT's solve time, the whole plan() time and
the iterations, with the re-verified results (peak, integral of tau^2, tf, max violation,
residual).

The fixed-path NLP is built once per structure and cached for the process
(:data:`crossing.nlp.fixed.SOLVER_CACHE`): each case starts from an empty cache, so its
first run pays the build (``build_time_first``, ``plan_time_first``) and the repeats
reuse it (``plan_time_median`` over the repeats after the first when there are any).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

PROBLEMS = ("five_bar_thesis", "paminsa_thesis")
STAGES = ("analysis", "model", "warm_start", "symbolic", "nlp_build", "nlp_solve", "verify")


def _one(problem, method):
    from crossing.planning import plan

    t0 = time.perf_counter()
    sol = plan(problem, method)
    return sol, time.perf_counter() - t0


def _limit_text(peaks) -> str:
    return "[" + ",".join(repr(float(v)) for v in peaks) + "]"


def run(quick: bool = True) -> dict:
    """Benchmark the NLP method against the problem's own crossing method in the same run."""
    import problems as _problems
    from crossing.nlp import MODEL_CACHE, fixed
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
            polys = [_one(base, base.method) for _ in range(reps)]
        except Exception as e:  # noqa: BLE001 - report, do not crash the suite
            out["robots"][name] = {"error": f"{base.method}: {e}"}
            continue
        psol = polys[0][0]
        ppeaks = psol.trajectory.peak_effort if psol.found else None
        rob["baseline"] = {
            "method": base.method,
            "plan_time_median": statistics.median(t for _, t in polys),
            "peak_effort": None if ppeaks is None else ppeaks.tolist(),
            "effort_integral": psol.trajectory.effort_integral if psol.found else None,
        }
        cases = {"effort": [], "peak": ["nlp.objective=peak"]}
        if ppeaks is not None:
            cases["time"] = ["nlp.objective=time", f"limits.effort={_limit_text(ppeaks)}"]
        from crossing.free_path.nodes import EXPAND_MAX_NV
        from crossing.planning import build_mechanism

        if build_mechanism(base).nv <= EXPAND_MAX_NV:  # the PAMINSA's free path: see README
            cases["free_effort"] = ["nlp.path=free"]
            if ppeaks is not None:
                cases["free_time"] = ["nlp.path=free"] + cases["time"]
        for obj, sets in cases.items():
            p = load_problem(name, sets)
            fixed.SOLVER_CACHE.clear()
            MODEL_CACHE.clear()
            runs = []
            try:
                for _ in range(reps):
                    runs.append(_one(p, "nlp"))
            except Exception as e:  # noqa: BLE001
                rob[f"nlp_{obj}"] = {"error": str(e)}
                continue
            sol = runs[-1][0]
            ex = sol.extra
            again = runs[1:] or runs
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
                "build_time_first": runs[0][0].timings.get("nlp_build", np.nan),
                "plan_time_first": runs[0][1],
                "plan_time_median": statistics.median(t for _, t in again),
                "stages_median": {
                    k: statistics.median(r[0].timings.get(k, np.nan) for r in again)
                    for k in STAGES
                    if k in again[0][0].timings
                },
                "tf": ex.get("tf"),
                "peak_effort": ex.get("peak_effort"),
                "effort_integral": ex.get("effort_integral"),
                "max_violation": ex.get("max_violation"),
                "crossing_residual": ex.get("crossing_residual"),
                "refinements": ex.get("refinements"),
                "warm_start": ex.get("warm_start"),
            }
        out["robots"][name] = rob
    out["targets"] = targets(out)
    return out


TARGETS = (
    ("five_bar_thesis", "nlp_effort", "five-bar fixed path, min effort", 0.1),
    ("five_bar_thesis", "nlp_free_effort", "five-bar free path, min effort", 1.0),
    ("paminsa_thesis", "nlp_effort", "PAMINSA fixed path, min effort", 1.0),
)
"""(problem, case, label, target IPOPT solve time [s]) of issue 4, on this machine."""


def targets(out: dict) -> list[dict]:
    """The issue's solve-time targets beside the medians reached in this run."""
    rows = []
    for name, case, label, target in TARGETS:
        r = out["robots"].get(name, {}).get(case, {})
        got = r.get("solve_time_median")
        rows.append(
            {
                "target": label,
                "target_s": target,
                "solve_s": got,
                "build_first_s": r.get("build_time_first"),
                "plan_first_s": r.get("plan_time_first"),
                "met": bool(got is not None and r.get("found") and got <= target),
            }
        )
    return rows


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run("--full" not in sys.argv), indent=1, default=float))
