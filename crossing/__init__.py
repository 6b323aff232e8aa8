"""crossing: plan trajectories of parallel manipulators through Type 2 singularities.

Typical use::

    import crossing
    problem = crossing.load_problem("five_bar_thesis", ["timing.crossing_speed=0.8"])
    sol = crossing.plan(problem)            # Solution(found, status, message, trajectory, ...)
    if sol.found:
        crossing.write_csv(sol.trajectory, "t.csv")
"""

from crossing.errors import (
    BoundaryConditionError,
    CrossingError,
    InvalidMotionError,
    NotSingularError,
    ProblemError,
    TrajectoryFileError,
    UnreachablePoseError,
)
from crossing.planning import METHODS, Solution, build_mechanism, plan
from crossing.problem import Problem, load_problem
from crossing.trajectory import Trajectory, read_csv, write_csv

__all__ = [
    "BoundaryConditionError",
    "CrossingError",
    "InvalidMotionError",
    "METHODS",
    "NotSingularError",
    "Problem",
    "ProblemError",
    "Solution",
    "Trajectory",
    "TrajectoryFileError",
    "UnreachablePoseError",
    "build_mechanism",
    "load_problem",
    "plan",
    "read_csv",
    "write_csv",
]
