"""``crossing cycle``: plan a task of several segments, print each segment, write one CSV.

Exit 0 the cycle is ok (and, with ``--simulate``, every segment simulates ok); 1 the
cycle or a segment's simulation is not (the CSV of a found cycle is still written); 2
misuse (no task, a rest on the Type 2 locus: the waypoint is named).
"""

from __future__ import annotations

import sys

from crossing.cli.outputs import write


def cmd_cycle(args) -> int:
    """Run ``crossing cycle`` from its parsed arguments; returns the exit code."""
    from crossing.cycle import plan_cycle
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    cp = plan_cycle(problem, args.method)
    sol = cp.solution
    for s in sol.extra["cycle"]:
        dur = "-" if s["duration"] is None else f"{s['duration']:.6g} s"
        ts = "" if s["crossing_time"] is None else f", crossing at {s['crossing_time']:.6g} s"
        pl = "" if s["payload"] is None else f", payload {s['payload']:g}"
        print(f"segment {s['segment']} {s['from']} -> {s['to']}: {s['status']}, {dur}{ts}{pl}")
    for w in sol.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    if not sol.found:
        print(f"crossing: {sol.status}: {sol.message}; no file written", file=sys.stderr)
        return 1
    print(sol.message)
    code = 0 if sol.status == "ok" else 1
    if args.out is not None:
        import hashlib

        from crossing.record import record_bytes, record_path, solution_record
        from crossing.trajectory import csv_bytes

        csv = csv_bytes(sol.trajectory)
        rec = solution_record(problem, sol, args.overrides, kind="cycle")
        rec["csv_sha256"] = hashlib.sha256(csv).hexdigest()
        write({args.out: csv, record_path(args.out): record_bytes(rec)})
        print(f"wrote {args.out} ({len(sol.trajectory.t)} samples) and its record")
    if args.plot is not None:
        from crossing.cli.outputs import plot_format
        from crossing.cycle_plot import render_cycle

        write({args.plot: render_cycle(cp, plot_format(args.plot), title=problem.name)})
        print(f"wrote {args.plot}")
    if args.simulate:
        from crossing.cycle_simulation import simulate_cycle

        sim = simulate_cycle(cp, controller=args.controller)
        print(f"simulate ({args.controller}): {sim.status}: {sim.message}")
        code = code or (0 if sim.status == "ok" else 1)
    return code
