"""Start-up and plot cost: wall times of fresh processes as ratios to importing numpy and
pinocchio in the same run, and what ``--plot`` adds to a plan.

Targets: ``crossing problems`` <= 2x and ``crossing plan five_bar_thesis --method
polynomial --out x.csv`` <= 4x the wall time of ``python -c "import numpy, pinocchio"``;
the whole figure of a plan (locus included) <= 1 s.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PROBLEMS_TARGET = 2.0
PLAN_TARGET = 4.0
PLOT_TARGET_S = 1.0


def _wall(cmd: list[str], repeats: int) -> float:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, capture_output=True, check=True, cwd=ROOT)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _plot_cost(name: str, method: str, repeats: int) -> dict:
    import crossing
    from crossing.plotting import locus_curve, render_solution

    problem = crossing.load_problem(name)
    mech = crossing.build_mechanism(problem)
    t0 = time.perf_counter()
    sol = crossing.plan(problem, method)
    plan_s = time.perf_counter() - t0
    render_solution(sol, mech, "png", progress=False)  # matplotlib imported once
    fig = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        render_solution(sol, mech, "png", progress=False)
        fig.append(time.perf_counter() - t0)
    a = sol.analysis
    x, y = sol.trajectory.x[:, 0], sol.trajectory.x[:, 1]
    pad = 0.6 * max(float(x.max() - x.min()), float(y.max() - y.min()), 0.05)
    t0 = time.perf_counter()
    curve = locus_curve(
        mech, a.point, a.kin.q, (x.min() - pad, x.max() + pad), (y.min() - pad, y.max() + pad)
    )
    locus_s = time.perf_counter() - t0
    return {
        "problem": name,
        "method": method,
        "plan_s": plan_s,
        "figure_s_median": statistics.median(fig),
        "locus_s": locus_s,
        "locus_points": len(curve),
        "met": statistics.median(fig) <= PLOT_TARGET_S,
    }


def run(quick: bool = True) -> dict:
    """Measure the start-up ratios and the plot cost (see the module docstring)."""
    reps = 3 if quick else 7
    py = sys.executable
    base = _wall([py, "-c", "import numpy, pinocchio"], reps)
    heavy = subprocess.run(
        [
            py,
            "-c",
            "import sys, crossing, crossing.cli; print(sorted(m for m in ('numpy', "
            "'pinocchio', 'scipy', 'casadi', 'matplotlib') if m in sys.modules))",
        ],
        env=dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    problems = _wall([py, "-m", "crossing", "problems"], reps)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "x.csv")
        plan = _wall(
            [
                py,
                "-m",
                "crossing",
                "plan",
                "five_bar_thesis",
                "--method",
                "polynomial",
                "--out",
                out,
            ],
            reps,
        )
    rows = [
        {
            "command": "crossing problems",
            "wall_s": problems,
            "ratio": problems / base,
            "target": PROBLEMS_TARGET,
            "met": problems / base <= PROBLEMS_TARGET,
        },
        {
            "command": "crossing plan five_bar_thesis --method polynomial --out x.csv",
            "wall_s": plan,
            "ratio": plan / base,
            "target": PLAN_TARGET,
            "met": plan / base <= PLAN_TARGET,
        },
    ]
    plots = [_plot_cost("five_bar_thesis", "polynomial", reps)]
    from problems import REGISTRY

    if "paminsa_thesis" in REGISTRY:
        plots.append(_plot_cost("paminsa_thesis", "piecewise", reps))
    return {
        "repeats": reps,
        "baseline_s": base,
        "import_crossing_loads": heavy,
        "rows": rows,
        "plots": plots,
    }


def report(data: dict) -> list[str]:
    """Markdown lines of :func:`run`'s result."""
    lines = [
        f'Medians of {data["repeats"]} fresh processes; baseline `python -c "import numpy, '
        f'pinocchio"` = {data["baseline_s"]:.3g} s. `import crossing` loads '
        f"{data['import_crossing_loads']} of numpy, pinocchio, scipy, casadi, matplotlib.",
        "",
        "| command | wall [s] | ratio to baseline | target | met |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in data["rows"]:
        lines.append(
            f"| `{r['command']}` | {r['wall_s']:.3g} | {r['ratio']:.3g} | <= {r['target']:g} "
            f"| {'yes' if r['met'] else 'no'} |"
        )
    lines += [
        "",
        f"Plot cost (figure rendered in memory, matplotlib already imported; target <= "
        f"{PLOT_TARGET_S:g} s):",
        "",
        "| problem | method | plan() [s] | figure [s] | of which locus [s] | locus points | met |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["plots"]:
        lines.append(
            f"| {r['problem']} | {r['method']} | {r['plan_s']:.3g} | {r['figure_s_median']:.3g} "
            f"| {r['locus_s']:.3g} | {r['locus_points']} | {'yes' if r['met'] else 'no'} |"
        )
    return lines


def readme(data: dict) -> list[str]:
    """README bullet lines of :func:`run`'s result."""
    out = [
        f"- start-up, {r['command']}: {r['ratio']:.3g}x numpy+pinocchio import "
        f"(target <= {r['target']:g}x, {'met' if r['met'] else 'not met'})"
        for r in data["rows"]
    ]
    out += [
        f"- --plot on {r['problem']}: figure {r['figure_s_median']:.3g} s (locus "
        f"{r['locus_s']:.3g} s; target <= {PLOT_TARGET_S:g} s)"
        for r in data["plots"]
    ]
    return out


if __name__ == "__main__":  # pragma: no cover
    print("\n".join(report(run("--full" not in sys.argv))))
