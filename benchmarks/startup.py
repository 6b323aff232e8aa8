"""Start-up and plot cost: wall times of fresh processes as ratios to importing numpy and
pinocchio in the same run, and what ``--plot`` adds to a plan.

Targets: ``crossing problems`` <= 2x and ``crossing plan five_bar_thesis --method
polynomial --out x.csv`` <= 4x the wall time of ``python -c "import numpy, pinocchio"``;
what ``--plot`` adds to that plan, in fresh processes (matplotlib's import, the locus
and the figure), <= 1 s.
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


def _plot_added(repeats: int) -> dict:
    """Wall time ``--plot`` adds to ``crossing plan five_bar_thesis`` [s]: the two commands
    run in turn (with, without, with, ...), the median of the pairs' differences; the same
    for their CPU time (user + system of the child, steadier than wall on a loaded machine)."""
    import resource

    def cpu() -> float:
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    added, added_cpu = [], []
    with tempfile.TemporaryDirectory() as tmp:
        base = [sys.executable, "-m", "crossing", "plan", "five_bar_thesis", "--out"]
        cmds = [[*base, os.path.join(tmp, "a.csv"), "--plot", os.path.join(tmp, "a.png")]]
        cmds.append([*base, os.path.join(tmp, "b.csv")])
        for _ in range(repeats):
            pair, pair_cpu = [], []
            for cmd in cmds:
                t0, c0 = time.perf_counter(), cpu()
                subprocess.run(cmd, env=env, capture_output=True, check=True, cwd=ROOT)
                pair.append(time.perf_counter() - t0)
                pair_cpu.append(cpu() - c0)
            added.append(pair[0] - pair[1])
            added_cpu.append(pair_cpu[0] - pair_cpu[1])
    med = statistics.median(added)
    return {
        "added_s": med,
        "min_s": min(added),
        "max_s": max(added),
        "added_cpu_s": statistics.median(added_cpu),
        "met": med <= PLOT_TARGET_S,
    }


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
        "plot_added": _plot_added(reps),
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
    a = data["plot_added"]
    lines += [
        "",
        f"`--plot` adds {a['added_s']:.3g} s to `crossing plan five_bar_thesis` in fresh "
        f"processes (median of {data['repeats']} pairs, {a['min_s']:.3g}-{a['max_s']:.3g}; "
        f"CPU {a['added_cpu_s']:.3g} s; target <= {PLOT_TARGET_S:g} s: "
        f"{'met' if a['met'] else 'not met'}).",
    ]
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
    a = data["plot_added"]
    out.append(
        f"- --plot adds {a['added_s']:.3g} s (CPU {a['added_cpu_s']:.3g} s) to a five-bar "
        f"plan in fresh processes (target <= {PLOT_TARGET_S:g} s, "
        f"{'met' if a['met'] else 'not met'})"
    )
    return out


if __name__ == "__main__":  # pragma: no cover
    print("\n".join(report(run("--full" not in sys.argv))))
