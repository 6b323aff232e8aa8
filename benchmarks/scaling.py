"""NLP solve time against the number of nodes (five-bar fixed-path NLP, thesis problem).

For each node count ``n`` the thesis five-bar problem is planned with
``plan(load_problem("five_bar_thesis", [f"nlp.nodes={n}"]), "nlp")`` ``repeats`` times;
the medians of IPOPT's solve time (``sol.extra["solve_time"]``), its iterations
(``sol.extra["iterations"]``), the NLP build time and the whole ``plan()`` call are
reported with the problem size and the re-verified result. The free-path mode is not
benchmarked here.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

PROBLEM = "five_bar_thesis"
QUICK_NODES = (10, 20, 40)
FULL_NODES = (10, 20, 40, 80, 160)


def nodes_for(quick: bool) -> tuple[int, ...]:
    """Node counts of the scaling run."""
    return QUICK_NODES if quick else FULL_NODES


def repeats_for(quick: bool) -> int:
    """Repeats per node count (medians are reported)."""
    return 3 if quick else 5


def _clear_nlp_caches() -> None:
    """Forget the cached fixed-path solvers and path models (cold builds)."""
    import crossing.nlp as nlp
    from crossing.nlp import fixed

    for cache in (getattr(fixed, "SOLVER_CACHE", None), getattr(nlp, "MODEL_CACHE", None)):
        if cache is not None:
            cache.clear()


def _one(n: int) -> dict:
    import crossing
    from crossing.errors import CrossingError

    prob = crossing.load_problem(PROBLEM, [f"nlp.nodes={n}"])
    _clear_nlp_caches()  # every repeat pays the build: the build time is a cold one
    t0 = time.perf_counter()
    try:
        sol = crossing.plan(prob, "nlp")
    except CrossingError as e:
        return {"status": "error", "message": str(e), "plan_s": time.perf_counter() - t0}
    out = {
        "status": sol.status,
        "found": bool(sol.found),
        "plan_s": time.perf_counter() - t0,
        "solve_s": sol.extra.get("solve_time"),
        "iterations": sol.extra.get("iterations"),
        "build_s": sol.timings.get("nlp_build"),
        "n_variables": sol.extra.get("n_variables"),
        "n_constraints": sol.extra.get("n_constraints"),
        "ipopt_status": sol.extra.get("ipopt_status"),
    }
    if not sol.found:
        out["message"] = sol.message
    if sol.found and sol.trajectory is not None:
        out["peak"] = sol.trajectory.peak_effort.tolist()
        out["crossing_residual"] = sol.crossing_residual
    return out


def _median(runs: list[dict], key: str):
    vals = [r[key] for r in runs if r.get(key) is not None]
    return float(statistics.median(vals)) if vals else None


def run(nodes, repeats: int, progress=None) -> dict:
    """Scaling table: one row per node count, medians over ``repeats`` runs."""
    rows = []
    for n in nodes:
        runs = [_one(int(n)) for _ in range(repeats)]
        last = runs[-1]
        rows.append(
            {
                "nodes": int(n),
                "repeats": repeats,
                "statuses": sorted({r["status"] for r in runs}),
                "found": all(r.get("found", False) for r in runs),
                "solve_s_median": _median(runs, "solve_s"),
                "iterations_median": _median(runs, "iterations"),
                "build_s_median": _median(runs, "build_s"),
                "plan_s_median": _median(runs, "plan_s"),
                "n_variables": last.get("n_variables"),
                "n_constraints": last.get("n_constraints"),
                "ipopt_status": last.get("ipopt_status"),
                "peak": last.get("peak"),
                "crossing_residual": last.get("crossing_residual"),
                "message": last.get("message"),
            }
        )
        if progress:
            progress.step(f"NLP scaling: {n} nodes")
    return {"problem": PROBLEM, "rows": rows, "exponent": exponent(rows)}


def exponent(rows: list[dict]) -> float | None:
    """Least-squares slope of log(solve time) against log(nodes) over the solved rows."""
    ok = [r for r in rows if r["found"] and r["solve_s_median"]]
    if len(ok) < 2:
        return None
    x = np.log([r["nodes"] for r in ok])
    y = np.log([r["solve_s_median"] for r in ok])
    return float(np.polyfit(x, y, 1)[0])


def plot(result: dict, path) -> None:
    """Log-log solve time (and build time) against nodes; iterations on a second axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    n = np.array([r["nodes"] for r in rows], dtype=float)
    solve = np.array([r["solve_s_median"] or np.nan for r in rows], dtype=float)
    build = np.array([r["build_s_median"] or np.nan for r in rows], dtype=float)
    it = np.array([r["iterations_median"] or np.nan for r in rows], dtype=float)
    ok = np.array([r["found"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.loglog(n, solve, "o-", color="#4a7ab5", label="IPOPT solve (median)")
    ax.loglog(n, build, "s--", color="#999999", label="NLP build (median)")
    if np.any(~ok):
        ax.loglog(n[~ok], solve[~ok], "x", color="#c0392b", ms=10, mew=2, label="not found")
    ax.set_xlabel("nlp.nodes")
    ax.set_ylabel("time [s]")
    ax2 = ax.twinx()
    ax2.plot(n, it, "^:", color="#2e8b57", label="iterations")
    ax2.set_ylabel("IPOPT iterations")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    k = result.get("exponent")
    title = f"{result['problem']}: fixed-path NLP vs nodes"
    if k is not None:
        title += f" (solve ~ N^{k:.2f})"
    ax.set_title(title)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def _save(fig, path) -> None:
    """Render ``fig`` as PNG in memory, then write it atomically (crossing.files)."""
    import io

    from crossing import files

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    files.write_bytes(path, buf.getvalue())
