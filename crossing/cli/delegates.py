"""``crossing bench``, ``problems``, ``sweep``: the verbs whose work lives elsewhere.

:func:`benchmarks.suite.cli_run`, the ``problems`` registry,
:func:`crossing.sweep.command.run`: each is imported only when its verb runs.
"""

from __future__ import annotations


def cmd_bench(args) -> int:
    """Run the benchmark suite (``benchmarks/suite.py``); returns its exit code."""
    from benchmarks.suite import cli_run

    return cli_run(quick=args.quick, out=args.out, readme=args.readme)


def cmd_problems(args) -> int:
    """The registered problems, one a line, sorted: name, robot, description; exit 0.

    ``five_bar_thesis  five_bar  planar 5R: straight line ...`` (the robot is
    ``robot.name``, or the model file's name for a ``robot.model`` problem). Read with
    ``tomllib`` only: no planner import (start-up is a benchmarked target).
    """
    import tomllib

    from problems import REGISTRY

    rows = []
    for name in sorted(REGISTRY):
        try:
            data = tomllib.loads(REGISTRY[name].read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
            rows.append((name, "?", f"(unreadable: {type(e).__name__})"))
            continue
        robot = data.get("robot") if isinstance(data.get("robot"), dict) else {}
        what = robot.get("name") or robot.get("model") or robot.get("module") or "?"
        if isinstance(what, str) and "/" in what:
            what = what.rsplit("/", 1)[1]
        text = data.get("description")
        rows.append((name, str(what), " ".join(text.split()) if isinstance(text, str) else ""))
    wide = [max((len(r[i]) for r in rows), default=0) for i in (0, 1)]
    for name, robot, text in rows:
        print(f"{name:<{wide[0]}}  {robot:<{wide[1]}}  {text}".rstrip())
    return 0


def cmd_sweep(args) -> int:
    """Run ``crossing sweep`` (:mod:`crossing.sweep.command`); returns its exit code."""
    from crossing.sweep.command import run

    return run(args)
