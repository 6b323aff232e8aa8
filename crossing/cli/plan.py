"""``crossing plan``: plan a trajectory, print its message, write the CSV, record, plot.

Exit 0 a trajectory (warnings on stderr); 1 the method ran but found none (nothing
written). The CSV and its JSON record (with the CSV's sha256) and the plot are written
together or not at all.
"""

from __future__ import annotations

import sys

from crossing.cli.outputs import plot_format, write


def cmd_plan(args) -> int:
    """Run ``crossing plan`` from its parsed arguments; returns the exit code."""
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    if args.plot is None:
        return _plan_and_write(args, problem, None)
    from crossing.figure_worker import FigureWorker

    with FigureWorker() as worker:  # matplotlib imported there while the plan runs
        return _plan_and_write(args, problem, worker)


def _plan_and_write(args, problem, worker) -> int:
    from crossing.api import plan
    from crossing.planning import build_mechanism

    sol = plan(problem, args.method)
    if not sol.found:
        print(f"crossing: {sol.status}: {sol.message}; no file written", file=sys.stderr)
        return 1
    if sol.status != "ok":
        print(f"crossing: warning: {sol.message}", file=sys.stderr)
    for w in sol.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    print(sol.message)
    outputs = {}
    if args.out is not None:
        import hashlib

        from crossing.record import record_bytes, record_path, solution_record
        from crossing.trajectory import csv_bytes

        csv = csv_bytes(sol.trajectory)
        rec = solution_record(problem, sol, args.overrides)
        rec["csv_sha256"] = hashlib.sha256(csv).hexdigest()
        outputs[args.out] = csv
        outputs[record_path(args.out)] = record_bytes(rec)
    if args.plot is not None:
        from crossing.plotting import render_solution

        outputs[args.plot] = render_solution(
            sol,
            build_mechanism(problem),
            plot_format(args.plot),
            title=problem.name,
            worker=worker,
        )
    write(outputs)
    if args.out is not None:
        print(f"wrote {args.out} ({len(sol.trajectory.t)} samples) and its record")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
