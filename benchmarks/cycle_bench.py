"""Pick-and-place cycles (issue 25): the five-bar's time-optimal cycle, warm, and the
benefit of crossing (reachable area with and without crossing the Type 2 locus).

- ``five_bar_pick_place`` and ``paminsa_pick_place`` planned by
  :func:`crossing.cycle.plan_cycle` (time-optimal per segment: TOPP-RA under
  ``limits.effort`` and, on the five-bar, ``limits.acceleration``): cold, then the
  median of ``REPEATS`` warm calls (path coefficients and analyses cached), as wall
  seconds, as a ratio to the issue's target (50 ms warm for the five-bar) and as a
  multiple of one Pinocchio RNEA call; the TOPP solves alone (``solve_time`` of each
  segment) reported beside.
- the reachable area of the seed's working mode (:func:`crossing.map`, both assembly
  modes: what crossing opens) against the part of it connected to the seed without
  meeting the Type 2 locus (the seed's assembly mode: what a robot that never crosses
  reaches), on the thesis problems' planes.

The cycle that reaches B without crossing does not exist in the seed's working mode
(B lies in the other assembly mode's region); it needs a working-mode change through a
Type 1 singularity, which the toolkit does not plan: docs/tasks.md says so.
"""

from __future__ import annotations

import os
import time
from collections import deque

import numpy as np

from benchmarks.section import Section

CYCLES = ("five_bar_pick_place", "paminsa_pick_place")
WARM_TARGET = {"five_bar_pick_place": 0.050}
"""Issue 25: the five-bar two-crossing cycle, time-optimal with effort and acceleration
limits, <= 50 ms warm."""
REPEATS = 3
FINE_GRID = 4000
"""Stages of the finer TOPP grid of the cycle-time bound (the default is 2000): the time
converges at first order in the stage length, so ``2 T(4000) - T(2000)`` extrapolates."""
BOUND_RTOL = 1e-3
"""Issue 25: the cycle time within 0.1 % of a fine-grid bound."""
MAPS = {
    "five_bar_thesis": ("x=-0.3:0.3:{n}", "y=0.0:0.5:{n}"),
    "paminsa_thesis": ("x=-0.4:0.4:{n}", "y=-0.4:0.4:{n}"),
}


def _median(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _rnea_seconds(problem) -> float:
    import crossing
    from crossing.kinematics import motion_state

    mech = crossing.build_mechanism(problem)
    z = np.zeros(mech.n_task)
    st = motion_state(mech, np.asarray(problem.path_start, float), z, z)
    return _median(lambda: [mech.rnea(st.q, st.qd, st.qdd) for _ in range(1000)], 3) / 1000


def connected_same_mode(status: np.ndarray, type2: np.ndarray, seed: tuple[int, int]) -> int:
    """Cells of one slice reached from ``seed`` through reached cells of the seed's sign."""
    ok = (status == 0) & np.isfinite(type2)
    sign = np.sign(type2[seed])
    good = ok & (np.sign(np.nan_to_num(type2)) == sign)
    seen = np.zeros_like(good)
    q = deque([seed])
    seen[seed] = True
    while q:
        i, j = q.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < good.shape[0] and 0 <= b < good.shape[1] and good[a, b] and not seen[a, b]:
                seen[a, b] = True
                q.append((a, b))
    return int(seen.sum())


def fine_bound(cp) -> dict:
    """The cycle time against its Richardson-extrapolated fine-grid value.

    Each segment's time-optimal timing again on :data:`FINE_GRID` stages
    (:func:`crossing.time_optimal.plan_time_optimal`), extrapolated with the default grid's
    (first order): the cycle's bound is the sum of the segments' plus the dwells.
    """
    import crossing
    from crossing.time_optimal import DEFAULT_GRID, plan_time_optimal

    coarse, fine = 0.0, 0.0
    for sp in cp.segments:
        mech = crossing.build_mechanism(sp.problem)
        coarse += float(sp.solution.extra["tf"])
        fine += float(plan_time_optimal(sp.problem, mech, sp.segment.path, FINE_GRID).extra["tf"])
    dwell = float(cp.cycle_time) - coarse
    bound = 2.0 * fine - coarse if FINE_GRID == 2 * DEFAULT_GRID else fine
    rel = (coarse - bound) / (bound + dwell)
    return {
        "grid": DEFAULT_GRID,
        "fine_grid": FINE_GRID,
        "cycle_time_s": coarse + dwell,
        "fine_cycle_time_s": fine + dwell,
        "bound_s": bound + dwell,
        "relative_gap": rel,
        "met": abs(rel) <= BOUND_RTOL,
    }


def run(quick: bool = False) -> dict:
    """Cycle wall times and the area benefit (``quick``: one warm repeat, coarse maps)."""
    import crossing
    from crossing.cycle import plan_cycle

    reps = 1 if quick else REPEATS
    cycles = []
    for name in CYCLES:
        p = crossing.load_problem(name)
        t0 = time.perf_counter()
        cp = plan_cycle(p)
        cold = time.perf_counter() - t0
        warm = _median(lambda p=p: plan_cycle(p), reps)
        rnea = _rnea_seconds(p)
        solve = sum(float(sp.solution.extra.get("solve_time", 0.0)) for sp in cp.segments)
        target = WARM_TARGET.get(name)
        bound = None if quick or cp.status != "ok" else fine_bound(cp)
        cycles.append(
            {
                "problem": name,
                "status": cp.status,
                "cycle_time_s": cp.cycle_time,
                "crossings": len(cp.solution.locus_times),
                "binding_limit": cp.solution.extra.get("binding_limit"),
                "cold_s": cold,
                "warm_s": warm,
                "topp_solve_s": solve,
                "warm_rnea_ratio": warm / rnea,
                "target_s": target,
                "target_ratio": None if target is None else warm / target,
                "bound": bound,
            }
        )
    n = 20 if quick else 30
    areas = []
    for name, axes in MAPS.items():
        p = crossing.load_problem(name)
        t0 = time.perf_counter()
        m = crossing.map(p, [a.format(n=n) for a in axes])
        wall = time.perf_counter() - t0
        cell = float(np.ptp(m.axes[0].values) * np.ptp(m.axes[1].values)) / (n - 1) ** 2
        both = int(np.sum(m.status[0] == 0))
        one = connected_same_mode(m.status[0], m.type2[0], tuple(m.seed_cells[0]))
        areas.append(
            {
                "problem": name,
                "grid": f"{n} x {n}",
                "cells_with_crossing": both,
                "cells_without_crossing": one,
                "area_with_m2": both * cell,
                "area_without_m2": one * cell,
                "ratio": both / max(one, 1),
                "map_s": wall,
            }
        )
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = None
    return {"cycles": cycles, "areas": areas, "load": load, "cores": os.cpu_count()}


def report(data: dict) -> list[str]:
    """Markdown tables of :func:`run`'s results."""
    lines = [
        f"Load average {data['load']:.1f} on {data['cores']} cores"
        if data.get("load") is not None
        else "load unknown",
        "",
        "| cycle | status | crossings | cycle time [s] | binding limit | cold [s] | warm [s] "
        "| TOPP solves [s] | warm / RNEA | warm / target |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["cycles"]:
        b = r["binding_limit"]
        bl = "-" if not b else f"{b['key']} {b['actuator']}"
        tr = "-" if r["target_ratio"] is None else f"{r['target_ratio']:.1f} (<= 1: met)"
        ct = "-" if r["cycle_time_s"] is None else f"{r['cycle_time_s']:.4f}"
        lines.append(
            f"| {r['problem']} | {r['status']} | {r['crossings']} | {ct} | {bl} "
            f"| {r['cold_s']:.2f} | {r['warm_s']:.3f} | {r['topp_solve_s']:.3f} "
            f"| {r['warm_rnea_ratio']:.3g} | {tr} |"
        )
    lines += [
        "",
        "| cycle | cycle time [s] | fine grid [s] | extrapolated bound [s] | gap | <= 0.1 % |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["cycles"]:
        b = r.get("bound")
        if b:
            lines.append(
                f"| {r['problem']} ({b['grid']} / {b['fine_grid']} stages) "
                f"| {b['cycle_time_s']:.6f} | {b['fine_cycle_time_s']:.6f} | {b['bound_s']:.6f} "
                f"| {100 * b['relative_gap']:.3f} % | {'yes' if b['met'] else 'no'} |"
            )
    lines += [
        "",
        "| reachable area | grid | with crossing [m^2] | without [m^2] | ratio |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in data["areas"]:
        lines.append(
            f"| {r['problem']} | {r['grid']} | {r['area_with_m2']:.4g} "
            f"| {r['area_without_m2']:.4g} | {r['ratio']:.2f} |"
        )
    return lines


def readme(data: dict) -> list[str]:
    """README bullet lines."""
    c = ", ".join(
        f"{r['problem']} {r['cycle_time_s']:.3f} s cycle, warm plan {r['warm_s'] * 1e3:.0f} ms"
        for r in data["cycles"]
        if r["cycle_time_s"] is not None
    )
    a = ", ".join(f"{r['problem']} x{r['ratio']:.2f}" for r in data["areas"])
    return [f"- pick-and-place cycles (two crossings): {c}; reachable area by crossing: {a}"]


def section() -> Section:
    """The bench report's section."""
    return Section("cycles", "Pick-and-place cycles (issue 25)", run, report, readme)


if __name__ == "__main__":  # pragma: no cover
    import sys

    res = run("--quick" in sys.argv)
    print("\n".join(report(res)))
