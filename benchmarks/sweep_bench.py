"""Sweep throughput: a 200-case five-bar polynomial sweep on 1 and 2 Dask workers
against the same cases planned serially in one process.

``rows()`` returns one row per run (cases/s and the ratio to the serial rate) and one
row for the machinery's per-case overhead (1 worker against serial, as a fraction of a
plan). Targets (issue 15): 2 workers >= 1.7x the serial rate; overhead <= 10 % of a
plan. The local clusters are started (and their workers warmed with a small sweep)
before the clock starts: the rates are the steady state of a sweep, not its start-up.
Ratios are measured in one run on one machine; on a machine shared with other work,
the 2-worker ratio is bounded by the cores actually free.
"""

from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

PROBLEM = "five_bar_thesis"
SETS = ["plan.samples=41"]
GRID = ["timing.crossing_speed=0.5:1.5:20", "robot.m2=1.0:2.0:10"]  # 200 cases
METHOD = "polynomial"


def _serial(cases) -> tuple[float, float]:
    """(wall, CPU) seconds of the cases planned in a plain loop in this process."""
    import crossing

    crossing.plan(crossing.load_problem(PROBLEM, SETS), METHOD)  # warm: imports, caches
    t0, c0 = time.perf_counter(), time.process_time()
    for c in cases:
        crossing.plan(crossing.load_problem(PROBLEM, [*SETS, *c]), METHOD)
    return time.perf_counter() - t0, time.process_time() - c0


def _cpu(client) -> float:
    """CPU seconds used so far by this process (client + in-process scheduler) and the
    worker processes."""
    return time.process_time() + sum(client.run(time.process_time).values())


IDLE_S = 3.0
"""Seconds the warmed cluster is left idle to measure its background CPU rate."""


def _on_cluster(n_workers: int, grid, folder: Path) -> tuple[float, float, float]:
    """(wall, CPU) seconds of the sweep on a warmed local cluster of ``n_workers``, and
    the cluster's idle CPU rate [CPU s per s] (event loops, heartbeats)."""
    import distributed

    from crossing.sweep import sweep

    with (
        distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster,
        distributed.Client(cluster, set_as_default=False) as client,
    ):
        speeds = [0.5 + 0.1 * k for k in range(4 * n_workers)]  # warm every worker
        sweep(
            PROBLEM,
            {"timing.crossing_speed": speeds},
            METHOD,
            client=client,
            overrides=SETS,
            progress=False,
        )
        c0, t0 = _cpu(client), time.perf_counter()
        time.sleep(IDLE_S)
        idle = (_cpu(client) - c0) / (time.perf_counter() - t0)
        c0, t0 = _cpu(client), time.perf_counter()
        table = sweep(
            PROBLEM,
            grid,
            METHOD,
            client=client,
            out=folder / f"sweep_{n_workers}.csv",
            overrides=SETS,
            progress=False,
        )
        wall = time.perf_counter() - t0
        cpu = _cpu(client) - c0
    if not table["found"].all():
        raise RuntimeError(
            f"benchmark sweep on {n_workers} workers: {len(table)} rows, "
            f"{int((~table['found']).sum())} without a trajectory"
        )
    return wall, cpu, idle


def rows(workers: tuple[int, ...] = (1, 2), grid=GRID) -> list[dict]:
    """Throughput rows: serial, then each worker count, then the per-case overhead.

    Args:
        workers: local cluster sizes to time.
        grid: the swept grid (default: :data:`GRID`, 200 cases; a smaller one for a
            quick run, e.g. ``["timing.crossing_speed=0.5:1.5:40"]``).

    Returns:
        Dicts with ``name``, ``cases``, ``wall_s`` [s], ``cases_per_s``, ``ratio`` (to the
        serial rate), ``cpu_s`` (CPU seconds of every process involved),
        ``idle_cpu_per_s`` (the warmed cluster's CPU rate at rest); the 2-worker row
        and the overhead row carry ``target`` and ``met`` (on the wall-clock numbers);
        the overhead row has ``overhead_s`` (per case [s]), ``plan_s`` (serial time per
        case [s]), ``overhead_fraction`` [-], the same in CPU time of every process
        (``cpu_overhead_s``, ``cpu_overhead_fraction``), the share of it the idle
        cluster burns anyway per case of wall time (``background_cpu_s``: event loops
        and heartbeats, which grow with the wall time on a loaded machine) and the rest
        (``net_cpu_overhead_fraction``). ``met``: the larger of the wall and CPU
        fractions is <= 10 %.
    """
    from crossing.sweep import prepare

    sw = prepare(PROBLEM, grid, METHOD, SETS)
    cases = [[f"{k}={v!r}" for k, v in c.values.items()] for c in sw.cases]
    n = len(cases)
    serial, serial_cpu = _serial(cases)
    out = [
        {
            "name": "serial, one process (load_problem + plan per case)",
            "cases": n,
            "wall_s": serial,
            "cases_per_s": n / serial,
            "ratio": 1.0,
            "cpu_s": serial_cpu,
        }
    ]
    walls, cpus, idles = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for w in workers:
            walls[w], cpu, idle = _on_cluster(w, grid, Path(tmp))
            row = {
                "name": f"crossing sweep, local cluster of {w} worker{'s' * (w > 1)}",
                "cases": n,
                "wall_s": walls[w],
                "cases_per_s": n / walls[w],
                "ratio": serial / walls[w],
                "cpu_s": cpu,
                "idle_cpu_per_s": idle,
            }
            cpus[w], idles[w] = cpu, idle
            if w == 2:
                row["target"] = ">= 1.7x serial"
                row["met"] = row["ratio"] >= 1.7
            out.append(row)
    if 1 in walls:
        plan_s = serial / n
        overhead = (walls[1] - serial) / n
        cpu_overhead = (cpus[1] - serial_cpu) / n
        background = idles[1] * walls[1] / n  # the part that grows with wall time
        out.append(
            {
                "name": "sweep machinery overhead per case (1 worker - serial)",
                "cases": n,
                "overhead_s": overhead,
                "plan_s": plan_s,
                "overhead_fraction": overhead / plan_s,
                "cpu_overhead_s": cpu_overhead,
                "cpu_overhead_fraction": cpu_overhead / (serial_cpu / n),
                "background_cpu_s": background,
                "net_cpu_overhead_fraction": (cpu_overhead - background) / (serial_cpu / n),
                "target": "<= 10 % of a plan",
                "met": max(overhead / plan_s, cpu_overhead / (serial_cpu / n)) <= 0.10,
            }
        )
    return out


if __name__ == "__main__":
    for r in rows():
        print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()})
