"""Workspace maps and automatic timing: wall times against the issue's targets.

- a 100 x 100 map (:func:`crossing.map`) of the five-bar over its workspace (target
  <= 2 s warm) and of the PAMINSA in the x-y plane at the thesis pose (<= 10 s);
- automatic timing (``timing.crossing_time = crossing_speed = "auto"``, least peak) of
  each shipped crossing problem, as a multiple of one warm plan of its explicit timing
  (target <= 20).

Warm: the problem, mechanism and caches built by a first call; the median of
``REPEATS`` calls is reported, with the machine's load (``python -m benchmarks.map_bench``
runs it alone).
"""

from __future__ import annotations

import os
import time

import numpy as np

from benchmarks.section import Section

MAPS = {
    "five_bar_thesis": ("x=-0.3:0.3:{n}", "y=0.0:0.5:{n}"),
    "paminsa_thesis": ("x=-0.4:0.4:{n}", "y=-0.4:0.4:{n}"),
}
MAP_TARGETS = {"five_bar_thesis": 2.0, "paminsa_thesis": 10.0}
AUTO_TARGET = 20.0
AUTO = {"timing.crossing_time": "auto", "timing.crossing_speed": "auto"}
REPEATS = 3


def _median(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def run(quick: bool = False) -> dict:
    """Map and automatic-timing wall times (``quick``: 30 x 30 maps, one repeat)."""
    import crossing

    n, reps = (30, 1) if quick else (100, REPEATS)
    maps = []
    for name, axes in MAPS.items():
        p = crossing.load_problem(name)
        over = [a.format(n=n) for a in axes]
        crossing.map(p, [a.format(n=10) for a in axes])  # warm: imports, mechanism, caches
        wall = _median(lambda p=p, over=over: crossing.map(p, over), reps)
        wm = crossing.map(p, over) if reps > 1 else None
        maps.append(
            {
                "problem": name,
                "grid": f"{n} x {n}",
                "wall_s": wall,
                "target_s": MAP_TARGETS[name] if n == 100 else None,
                "reached": None if wm is None else wm.counts["ok"],
                "locus_cells": None if wm is None else int(wm.locus.sum()),
            }
        )
    autos = []
    for name in ("five_bar_thesis", "paminsa_thesis", "three_rrr_line", "five_bar_mjcf"):
        p = crossing.load_problem(name)
        pa = p.with_overrides(AUTO)
        crossing.plan(p), crossing.plan(pa)  # warm (the path coefficients are cached)
        plan = _median(lambda p=p: crossing.plan(p), max(reps, 3))
        auto = _median(lambda pa=pa: crossing.plan(pa), reps)
        autos.append({"problem": name, "plan_s": plan, "auto_s": auto, "ratio": auto / plan})
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = None
    return {"maps": maps, "auto": autos, "load": load, "cores": os.cpu_count(), "quick": quick}


def report(data: dict) -> list[str]:
    """Markdown tables of :func:`run`'s results."""
    lines = [
        f"Load average {data['load']:.1f} on {data['cores']} cores"
        if data.get("load") is not None
        else "load unknown",
        "",
        "| map | grid | wall [s] | target [s] | met |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in data["maps"]:
        t = r["target_s"]
        met = "-" if t is None else ("yes" if r["wall_s"] <= t else "no")
        lines.append(f"| {r['problem']} | {r['grid']} | {r['wall_s']:.2f} | {t or '-'} | {met} |")
    lines += ["", "| automatic timing | warm plan [s] | auto [s] | ratio | <= 20 |"]
    lines.append("| --- | --- | --- | --- | --- |")
    for r in data["auto"]:
        ok = "yes" if r["ratio"] <= AUTO_TARGET else "no"
        lines.append(
            f"| {r['problem']} | {r['plan_s']:.3f} | {r['auto_s']:.3f} | {r['ratio']:.1f} | {ok} |"
        )
    return lines


def readme(data: dict) -> list[str]:
    """README bullet lines."""
    m = ", ".join(f"{r['problem']} {r['grid']} {r['wall_s']:.2f} s" for r in data["maps"])
    a = ", ".join(f"{r['problem']} {r['ratio']:.1f}" for r in data["auto"])
    return [f"- workspace maps: {m}; automatic timing in warm plans: {a}"]


def section() -> Section:
    """The bench report's section."""
    return Section("map", "Workspace maps and automatic timing", run, report, readme)


if __name__ == "__main__":  # pragma: no cover
    import sys

    res = run("--quick" in sys.argv)
    print("\n".join(report(res)))
