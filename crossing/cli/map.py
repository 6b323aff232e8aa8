"""``crossing map``: a workspace map of a problem's robot (CSV, JSON record, figure).

Exit 0 with a map (also when the reachable region misses the Type 2 locus: the message
says so); 2 misuse (a bad ``--over``, an unreachable ``path.start``).
"""

from __future__ import annotations

import sys

from crossing.cli.outputs import plot_format, write


def _direction(text: str | None):
    if text is None:
        return None
    import numpy as np

    from crossing.errors import ProblemError

    try:
        return np.array([float(v) for v in text.strip("[] ").split(",")])
    except ValueError:
        raise ProblemError(
            f"--direction {text}: give the task direction as comma-separated numbers, one per "
            "task coordinate (e.g. --direction=-1,-1)",
            key="--direction",
        ) from None


def cmd_map(args) -> int:
    """Run ``crossing map`` from its parsed arguments; returns the exit code."""
    from crossing.problem import load_problem
    from crossing.workspace_map import stderr_progress, workspace_map

    problem = load_problem(args.problem, args.overrides)
    wm = workspace_map(
        problem,
        args.over,
        direction=_direction(args.direction),
        at=args.at,
        progress=stderr_progress,
    )
    print(wm.message)
    outputs = {}
    if args.out is not None:
        import hashlib

        from crossing.record import FORMAT, VERSION, jsonable, record_bytes, record_path, versions

        csv = wm.csv_bytes()
        rec = {
            "format": FORMAT,
            "version": VERSION,
            "kind": "map",
            "problem": jsonable(problem.data),
            "overrides": [str(o) for o in args.overrides],
            "over": list(args.over),
            "at": list(args.at),
            "robot": wm.robot,
            "columns": wm.columns(),
            "samples": int(wm.status.size),
            "message": wm.message,
            "map": wm.record(),
            "csv_sha256": hashlib.sha256(csv).hexdigest(),
            "versions": versions(),
        }
        outputs[args.out] = csv
        outputs[record_path(args.out)] = record_bytes(rec)
    if args.plot is not None:
        from crossing.map_plot import render_map

        outputs[args.plot] = render_map(
            wm,
            plot_format(args.plot),
            title=problem.name,
            path=(problem.path_start, problem.path_end),
        )
    write(outputs)
    if args.out is not None:
        print(f"wrote {args.out} ({wm.status.size} grid poses) and its record", file=sys.stdout)
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
