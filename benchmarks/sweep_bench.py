"""Sweep throughput: a 200-case five-bar polynomial sweep on 1 and 2 Dask workers
against the same cases planned serially in one process.

``rows()`` returns one row per run kind (cases/s and the ratio to the serial rate), a
row for what the machine itself allows (the serial loop split over 2 plain processes,
no Dask) and one row for the machinery's per-case overhead (1 worker against serial, as
a fraction of a plan). Targets (issue 15): 2 workers >= 1.7x the serial rate; overhead
<= 10 % of a plan.

How it is measured, so that a ratio is not an artefact of a loaded machine:

- the serial baseline is a user's loop, ``crossing.plan(crossing.load_problem(PROBLEM,
  [*SETS, *case]))`` per case, in one fresh process (spawned, warmed by a pass over the
  cases first), as the plain processes and the Dask workers are;
- the local clusters are the ones ``crossing sweep`` starts
  (:func:`crossing.sweep.runner.local_cluster`), started and warmed with the same sweep
  before the clock starts, as the baseline's process is with the same loop: the rates
  are the steady state (models built, caches filled), not the start-up;
- each ratio is a pair, serial then parallel, back to back; the pairs of every run kind
  (2 plain processes, each cluster) are interleaved, one of each per round in an order
  rotated from round to round, so that every kind meets the same phases of a host whose
  speed drifts; :data:`REPEATS` rounds, the median is reported (every pair is in
  ``pairs``);
- beside each run: the 1-minute load average and the cores the rest of the machine
  left free (from ``/proc/stat``, measured while our processes rest just before), and
  the CPU the parent (client and scheduler) and the workers spent per case.

On a machine whose cores are not all free, or a virtual machine whose host slows both
cores when both are busy, no 2-process run reaches 2x: the row ``2 plain processes`` is
that bound, measured the same way. On the 2-vCPU development VM the host takes one vCPU
for ~90-100 ms about once a second whenever both are busy (``/proc/stat`` steal sampled
every 10 ms), never while one is idle (the serial run): a 0.65 s sweep that such a stall
lands in loses ~50 ms, 0.1-0.15 of its ratio. Each pair records the steal of both of its
runs, and each parallel row the ratio of the pairs the host left alone.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import statistics
import tempfile
import time
from pathlib import Path

PROBLEM = "five_bar_thesis"
SETS = ["plan.samples=41"]
GRID = ["timing.crossing_speed=0.5:1.5:20", "robot.m2=1.0:2.0:10"]  # 200 cases
METHOD = "polynomial"
REPEATS = 5
"""Back-to-back (serial, parallel) pairs per run kind."""
IDLE_S = 2.0
"""Seconds the warmed cluster is left idle to measure its background CPU rate."""
FREE_S = 1.0
"""Seconds of ``/proc/stat`` sampling for the free cores."""


def _plan_all(cases) -> float:
    """Wall seconds of ``cases`` planned in a plain loop, as a user would write it."""
    import crossing

    t0 = time.perf_counter()
    for c in cases:
        crossing.plan(crossing.load_problem(PROBLEM, [*SETS, *c]), METHOD)
    return time.perf_counter() - t0


def _timed_loop(cases) -> tuple[float, float]:
    """(wall, CPU) seconds of the cases planned in a plain loop, in the calling process."""
    c0 = time.process_time()
    wall = _plan_all(cases)
    return wall, time.process_time() - c0


_SERIAL: list = []
"""The serial baseline's process (a one-process pool, warmed): see :func:`_serial`."""


def _serial(cases) -> tuple[float, float]:
    """(wall, CPU) seconds of the cases planned in a plain loop in one fresh process.

    Not in this process: the baseline should not depend on what ran before it (after
    three of the bench's sections this process holds 104 k objects against 31 k fresh,
    and the loop ran 2 % slower; in one whole-bench run the 1-worker sweep came out
    1.21x this process's loop, against 1.01-1.05x in a fresh process). The baseline
    process, the plain processes and the Dask workers all start fresh and are warmed
    the same way.
    """
    return _SERIAL[0].submit(_timed_loop, cases).result()


def _plan_only_cpu(cases) -> float:
    """CPU seconds of ``crossing.plan`` alone on the cases' problems (built beforehand), in
    the serial baseline's process."""
    return _SERIAL[0].submit(_plan_only_cpu_here, cases).result()


def _plan_only_cpu_here(cases) -> float:
    import crossing

    problems = [crossing.load_problem(PROBLEM, [*SETS, *c]) for c in cases]
    c0 = time.process_time()
    for p in problems:
        crossing.plan(p, METHOD)
    return time.process_time() - c0


def _warm() -> None:
    import crossing

    crossing.plan(crossing.load_problem(PROBLEM, SETS), METHOD)


def _free_cores(seconds: float = FREE_S) -> float | None:
    """Cores idle over ``seconds`` (``/proc/stat``), or None where there is none."""

    def sample():
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return v[3] + v[4], sum(v[:8])  # idle + iowait, total

    try:
        i0, t0 = sample()
        time.sleep(seconds)
        i1, t1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    return (os.cpu_count() or 1) * (i1 - i0) / max(1, t1 - t0)


def _steal() -> float | None:
    """Seconds the hypervisor has so far taken from this machine's cores (``/proc/stat``
    steal, summed over the cores), or None where there is no such count."""
    try:
        with open("/proc/stat") as f:
            return int(f.readline().split()[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _delta(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else b - a


def _load() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return None


def _cpu(client) -> tuple[float, float]:
    """CPU seconds so far of this process (client and in-process scheduler) and of the
    worker processes."""
    return time.process_time(), sum(client.run(time.process_time).values())


def _warm_cluster(client, grid) -> float:
    """Warm every worker with the sweep itself (each builds its robots' models once, as
    the serial loop's process did: the timed runs are the steady state); the cluster's
    idle CPU rate [CPU s per s] (event loops, heartbeats)."""
    from crossing.sweep import sweep

    sweep(PROBLEM, grid, METHOD, client=client, overrides=SETS, progress=False)
    (p0, w0), t0 = _cpu(client), time.perf_counter()
    time.sleep(IDLE_S)
    (p1, w1) = _cpu(client)
    return (p1 - p0 + w1 - w0) / (time.perf_counter() - t0)


def _serial_half(cases) -> dict:
    """The serial half of a pair, with the machine's state just before it."""
    free, load = _free_cores(), _load()
    s0 = _steal()
    serial, serial_cpu = _serial(cases)
    return {
        "serial_s": serial,
        "serial_cpu_s": serial_cpu,
        "serial_steal_s": _delta(s0, _steal()),
        "load_1min": load,
        "free_cores": free,
    }


def _cluster_pair(client, n_workers: int, grid, cases, out: Path) -> dict:
    """A pair (serial, sweep on the warmed local cluster ``client`` of ``n_workers``)."""
    from crossing.sweep import sweep

    pair = _serial_half(cases)
    pair["plan_only_cpu_s"] = _plan_only_cpu(cases) if n_workers == 1 else None
    (p0, w0), s0, t0 = _cpu(client), _steal(), time.perf_counter()
    table = sweep(PROBLEM, grid, METHOD, client=client, out=out, overrides=SETS, progress=False)
    wall = time.perf_counter() - t0
    steal = _delta(s0, _steal())
    p1, w1 = _cpu(client)
    if not table["found"].all():
        raise RuntimeError(
            f"benchmark sweep on {n_workers} workers: {len(table)} rows, "
            f"{int((~table['found']).sum())} without a trajectory"
        )
    pair.update(
        wall_s=wall,
        ratio=pair["serial_s"] / wall,
        parent_cpu_s=p1 - p0,
        worker_cpu_s=w1 - w0,
        steal_s=steal,
    )
    return pair


def _plain_pair(pool, cases) -> dict:
    """A pair (serial, the same cases split over the 2 warmed plain processes ``pool``)."""
    pair = _serial_half(cases)
    s0, t0 = _steal(), time.perf_counter()
    list(pool.map(_plan_all, [cases[0::2], cases[1::2]]))
    wall = time.perf_counter() - t0
    pair.update(wall_s=wall, ratio=pair["serial_s"] / wall, steal_s=_delta(s0, _steal()))
    return pair


def _rounds(workers, grid, cases, folder: Path, repeats: int):
    """Pairs of every run kind, interleaved: round k times one pair of each kind (in an
    order rotated from round to round), so that the kinds meet the same phases of a host
    whose speed drifts. Returns (plain pairs, {n_workers: pairs}, {n_workers: idle rate}).
    """
    import contextlib

    from crossing.sweep.runner import local_cluster

    ctx = multiprocessing.get_context("spawn")
    with contextlib.ExitStack() as stack:
        pool = stack.enter_context(
            concurrent.futures.ProcessPoolExecutor(2, mp_context=ctx, initializer=_warm)
        )
        list(pool.map(_plan_all, [cases[:2], cases[2:4]]))  # both started and warm
        clients = {w: stack.enter_context(local_cluster(w)) for w in workers}
        idle = {w: _warm_cluster(c, grid) for w, c in clients.items()}
        kinds = ["plain", *workers]
        plain: list[dict] = []
        runs: dict[int, list[dict]] = {w: [] for w in workers}
        for k in range(repeats):
            for kind in kinds[k % len(kinds) :] + kinds[: k % len(kinds)]:
                if kind == "plain":
                    plain.append(_plain_pair(pool, cases))
                else:
                    out = folder / f"sweep_{kind}_{k}.csv"
                    runs[kind].append(_cluster_pair(clients[kind], kind, grid, cases, out))
    return plain, runs, idle


def _steal_fields(pairs) -> dict:
    """What the hypervisor took during a row's parallel runs, and the ratio without it.

    ``steal_s``: median seconds stolen from the cores during the parallel run [s];
    ``stalled_pairs``: pairs with any steal during the serial or the parallel run;
    ``unstalled_ratio``: the median ratio of the other pairs (None if there is none).
    """
    known = [p for p in pairs if p.get("steal_s") is not None]
    if not known:
        return {"steal_s": None, "stalled_pairs": None, "unstalled_ratio": None}
    clean = [p for p in known if p["steal_s"] <= 0 and not p.get("serial_steal_s")]
    return {
        "steal_s": _median(known, "steal_s"),
        "stalled_pairs": len(known) - len(clean),
        "unstalled_ratio": _median(clean, "ratio"),
    }


def _stall_text(row: dict) -> str:
    """``; the host took ... `` for a row with :func:`_steal_fields` ('' if unknown)."""
    if row.get("stalled_pairs") is None:
        return ""
    n = len(row.get("pairs", []))
    clean = row.get("unstalled_ratio")
    return (
        f"; the host took {1e3 * row['steal_s']:.0f} ms of the cores (median) during the "
        f"parallel run, in {row['stalled_pairs']} of {n} pairs"
        + (f"; pairs it did not touch: {clean:.2f}x" if clean is not None else "")
    )


def _median(pairs, key):
    values = [p[key] for p in pairs if p.get(key) is not None]
    return statistics.median(values) if values else None


def rows(workers: tuple[int, ...] = (1, 2), grid=GRID, repeats: int = REPEATS) -> list[dict]:
    """Throughput rows: serial, 2 plain processes, each worker count, then the overhead.

    Args:
        workers: local cluster sizes to time.
        grid: the swept grid (default: :data:`GRID`, 200 cases; a smaller one for a
            quick run, e.g. ``["timing.crossing_speed=0.5:1.5:40"]``).
        repeats: back-to-back (serial, parallel) pairs per run kind.

    Returns:
        Dicts with ``name``, ``cases``, ``wall_s`` [s], ``cases_per_s``, ``ratio`` (to the
        serial rate of the same pair; medians over the pairs), ``load_1min`` and
        ``free_cores`` (the cores the rest of the machine left idle just before; medians)
        and ``pairs`` (every pair); the sweep rows also ``cpu_s`` (CPU seconds of every
        process involved), ``parent_cpu_per_case_s`` and ``worker_cpu_per_case_s``,
        ``idle_cpu_per_s`` (the warmed cluster's CPU rate at rest); the 2-worker row and
        the overhead row carry ``target`` and ``met`` (on the wall-clock numbers); the
        overhead row has ``overhead_s`` (per case [s]), ``plan_s`` (serial time per case
        [s]), ``overhead_fraction`` [-], the same in CPU time of every process
        (``cpu_overhead_s``, ``cpu_overhead_fraction``), the share of it the idle
        cluster burns anyway per case of wall time (``background_cpu_s``) and the rest
        (``net_cpu_overhead_fraction``); and, stricter, the sweep's CPU against
        ``crossing.plan`` alone on problems built beforehand (``plan_only_cpu_s`` per
        case, ``cpu_overhead_vs_plan_only_fraction``: the serial loop's
        ``load_problem`` counted as overhead too, as the sweep's own problem building
        is). ``met``: the larger of the wall and CPU fractions is <= 10 %. The
        2-worker row's ``why`` says, when the target is not met, what the machine
        allowed. The parallel rows also carry what the hypervisor took
        (:func:`_steal_fields`: ``steal_s``, ``stalled_pairs``, ``unstalled_ratio``) and
        the sweep rows ``cpu_bound_ratio``: the ratio on cores nothing else takes, with
        perfect balance (``workers`` x serial CPU / CPU of every process), the ceiling
        of the wall-clock ratio.
    """
    from crossing.sweep import prepare

    sw = prepare(PROBLEM, grid, METHOD, SETS)
    cases = [[f"{k}={v!r}" for k, v in c.values.items()] for c in sw.cases]
    n = len(cases)
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=ctx, initializer=_warm) as one:
        _SERIAL[:] = [one]
        # its caches hold every robot of the grid, as a worker's will
        one.submit(_plan_all, cases).result()
        try:
            with tempfile.TemporaryDirectory() as tmp:
                procs, pairs_of, idle_of = _rounds(workers, grid, cases, Path(tmp), repeats)
        finally:
            _SERIAL.clear()
    runs = {w: {"pairs": pairs_of[w], "idle": idle_of[w]} for w in workers}
    every = procs + [p for r in runs.values() for p in r["pairs"]]
    serial = _median(every, "serial_s")
    serial_cpu = _median([p for r in runs.values() for p in r["pairs"]], "serial_cpu_s")
    out = [
        {
            "name": "serial, one process (load_problem + plan per case)",
            "cases": n,
            "wall_s": serial,
            "cases_per_s": n / serial,
            "ratio": 1.0,
            "cpu_s": serial_cpu,
            "load_1min": _median(every, "load_1min"),
            "free_cores": _median(every, "free_cores"),
        },
        {
            "name": "2 plain processes, half the cases each (no Dask: what the machine allows)",
            "cases": n,
            "wall_s": _median(procs, "wall_s"),
            "cases_per_s": n / _median(procs, "wall_s"),
            "ratio": _median(procs, "ratio"),
            "load_1min": _median(procs, "load_1min"),
            "free_cores": _median(procs, "free_cores"),
            **_steal_fields(procs),
            "pairs": procs,
        },
    ]
    for w, r in runs.items():
        pairs = r["pairs"]
        wall = _median(pairs, "wall_s")
        row = {
            "name": f"crossing sweep, local cluster of {w} worker{'s' * (w > 1)}",
            "cases": n,
            "wall_s": wall,
            "cases_per_s": n / wall,
            "ratio": _median(pairs, "ratio"),
            "cpu_s": _median([{"c": p["parent_cpu_s"] + p["worker_cpu_s"]} for p in pairs], "c"),
            "parent_cpu_per_case_s": _median(pairs, "parent_cpu_s") / n,
            "worker_cpu_per_case_s": _median(pairs, "worker_cpu_s") / n,
            "idle_cpu_per_s": r["idle"],
            "load_1min": _median(pairs, "load_1min"),
            "free_cores": _median(pairs, "free_cores"),
            **_steal_fields(pairs),
            "cpu_bound_ratio": statistics.median(
                w * p["serial_cpu_s"] / (p["parent_cpu_s"] + p["worker_cpu_s"]) for p in pairs
            ),
            "pairs": pairs,
        }
        if w == 2:
            row["target"] = ">= 1.7x serial"
            row["met"] = row["ratio"] >= 1.7
            if not row["met"]:
                free = row["free_cores"]
                load = row["load_1min"]
                row["why"] = (
                    f"{'?' if free is None else f'{free:.2f}'} cores free at rest (load "
                    f"average {'?' if load is None else f'{load:.2f}'} on {os.cpu_count()} "
                    f"cores); 2 plain processes reached {out[1]['ratio']:.2f}x, the sweep "
                    f"{row['ratio']:.2f}x ({row['ratio'] / out[1]['ratio']:.0%} of it); "
                    f"parent CPU {1e3 * row['parent_cpu_per_case_s']:.2f} ms per case of a "
                    f"{1e3 * serial / n:.2f} ms plan" + _stall_text(row)
                )
        out.append(row)
    if 1 in runs:
        pairs = runs[1]["pairs"]
        plan_s = serial / n
        overhead = statistics.median(p["wall_s"] - p["serial_s"] for p in pairs) / n
        cpu_overhead = (
            statistics.median(
                p["parent_cpu_s"] + p["worker_cpu_s"] - p["serial_cpu_s"] for p in pairs
            )
            / n
        )
        plan_cpu = serial_cpu / n
        background = runs[1]["idle"] * _median(pairs, "wall_s") / n  # grows with wall time
        out.append(
            {
                "name": "sweep machinery overhead per case (1 worker - serial)",
                "cases": n,
                "overhead_s": overhead,
                "plan_s": plan_s,
                "overhead_fraction": overhead / plan_s,
                "cpu_overhead_s": cpu_overhead,
                "cpu_overhead_fraction": cpu_overhead / plan_cpu,
                "background_cpu_s": background,
                "net_cpu_overhead_fraction": (cpu_overhead - background) / plan_cpu,
                "plan_only_cpu_s": _median(pairs, "plan_only_cpu_s") / n,
                "cpu_overhead_vs_plan_only_fraction": statistics.median(
                    (p["parent_cpu_s"] + p["worker_cpu_s"]) / p["plan_only_cpu_s"] - 1
                    for p in pairs
                ),
                "target": "<= 10 % of a plan",
                "met": max(overhead / plan_s, cpu_overhead / plan_cpu) <= 0.10,
            }
        )
    return out


if __name__ == "__main__":
    for r in rows():
        print(
            {k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items() if k != "pairs"}
        )
