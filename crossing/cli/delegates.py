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
    """Print the registered problem names, one a line, sorted; exit 0."""
    from problems import REGISTRY

    for name in sorted(REGISTRY):
        print(name)
    return 0


def cmd_sweep(args) -> int:
    """Run ``crossing sweep`` (:mod:`crossing.sweep.command`); returns its exit code."""
    from crossing.sweep.command import run

    return run(args)
