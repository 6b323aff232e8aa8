"""``crossing sweep``: the command behind the CLI verb (parse its flags, run, report).

Exit codes: 0 the sweep ran to its end and at least one case produced a trajectory
(failed cases are rows with their status); 1 no case produced a trajectory; 2 misuse
(bad grid, key, value, method, ``--out`` of another sweep, unreachable scheduler);
130 interrupted (the rows written so far are kept: rerun the same command to resume).
"""

from __future__ import annotations

import sys
import time

__all__ = ["run"]


def run(args) -> int:
    """Run ``crossing sweep`` from its parsed arguments; returns the exit code."""
    from crossing.errors import CrossingError
    from crossing.sweep import check_workers, prepare
    from crossing.sweep import run as run_sweep
    from crossing.sweep.plot import check_plottable, effort_units, plot_sweep
    from crossing.sweep.store import identity_path

    if not args.grid:
        raise CrossingError(
            "empty grid: give at least one --grid KEY=V1,V2,... or KEY=LO:HI:N "
            "(e.g. --grid timing.crossing_speed=0.5:1.5:5)"
        )
    check_workers(args.workers, "--workers")
    sw = prepare(args.problem, args.grid, args.method, args.overrides)
    if args.plot:
        check_plottable(list(sw.grid))
    store = sw.store(args.out)  # refuse another sweep's --out before starting workers
    store.close()
    resumed = sum(c.key in store for c in sw.cases)
    t0 = time.perf_counter()
    try:
        table = run_sweep(
            sw,
            out=args.out,
            workers=args.workers,
            scheduler=args.scheduler,
        )
    except KeyboardInterrupt:
        print(
            f"crossing: interrupted; the rows done are in {args.out}: run the same command "
            "again to resume",
            file=sys.stderr,
        )
        return 130
    n = len(table)
    found = int(table["found"].sum())
    again = f"; {resumed} of them were already there" if resumed else ""
    print(
        f"sweep: {n} cases ({found} with a trajectory, {n - found} without{again}) in "
        f"{time.perf_counter() - t0:.1f} s; results in {args.out} (sweep record "
        f"{identity_path(args.out)})"
    )
    if args.plot:
        units = effort_units(sw.problem)
        plot_sweep(table, list(sw.grid), args.plot, title=sw.problem.name, units=units)
        print(f"wrote {args.plot}")
    return 0 if found else 1
