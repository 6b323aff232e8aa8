"""crossing: plan trajectories of parallel manipulators through Type 2 singularities.

Typical use::

    import crossing
    problem = crossing.load_problem("five_bar_thesis", ["timing.crossing_speed=0.8"])
    sol = crossing.plan(problem)            # Solution(found, status, message, trajectory, ...)
    if sol.found:
        crossing.write_csv(sol.trajectory, "t.csv")

The public names are imported on first use (``import crossing`` stays light: no
SciPy optimiser, no CasADi).
"""

from __future__ import annotations

from crossing.command_start import guard_the_command

guard_the_command()  # first: a Ctrl-C while the command starts up prints one line

import importlib  # noqa: E402 - after the guard
from typing import TYPE_CHECKING, Any  # noqa: E402

from crossing.errors import (  # noqa: E402
    BoundaryConditionError,
    CrossingError,
    InvalidMotionError,
    ModelError,
    NotSingularError,
    ProblemError,
    TrajectoryFileError,
    UnreachablePoseError,
)

if TYPE_CHECKING:  # pragma: no cover
    from crossing.api import plan
    from crossing.planning import METHODS, build_mechanism
    from crossing.problem import Problem, load_problem
    from crossing.solution import Solution
    from crossing.trajectory import Trajectory, read_csv, write_csv
    from crossing.workspace_map import workspace_map as map  # noqa: A004

__all__ = [
    "BoundaryConditionError",
    "CrossingError",
    "InvalidMotionError",
    "METHODS",
    "ModelError",
    "NotSingularError",
    "Problem",
    "ProblemError",
    "Solution",
    "Trajectory",
    "TrajectoryFileError",
    "UnreachablePoseError",
    "animate",
    "build_mechanism",
    "load_problem",
    "map",
    "plan",
    "read_csv",
    "write_csv",
]

_LAZY = {
    "METHODS": "crossing.planning",
    "animate": "crossing.animation",
    "build_mechanism": "crossing.planning",
    "plan": "crossing.api",
    "Problem": "crossing.problem",
    "load_problem": "crossing.problem",
    "Solution": "crossing.solution",
    "Trajectory": "crossing.trajectory",
    "read_csv": "crossing.trajectory",
    "write_csv": "crossing.trajectory",
    "map": "crossing.workspace_map:workspace_map",
}
"""Public name -> module (``module:attribute`` when the attribute is named otherwise)."""

_SUBMODULES = (
    "animation",
    "design",
    "errors",
    "files",
    "methods",
    "plotting",
    "record",
    "regressor",
    "sim",
    "sweep",
    "time_optimal",
    "trajectory",
)
"""Submodules reachable as attributes without an explicit import (``crossing.record``)."""


def __getattr__(name: str) -> Any:
    """Import the heavy parts on first use (``import crossing`` stays light)."""
    if name in _SUBMODULES:
        return importlib.import_module(f"crossing.{name}")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'crossing' has no attribute {name!r}")
    module, _, attr = module.partition(":")
    value = getattr(importlib.import_module(module), attr or name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | set(_SUBMODULES))
