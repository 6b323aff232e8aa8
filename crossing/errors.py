"""Exceptions raised on misuse. Each carries the offending data and says what to change.

Numerical failure (a solver that does not converge, an infeasible NLP) is *not* an
exception: it is reported through the ``status`` of a result object.
"""

from __future__ import annotations

from typing import Any


class CrossingError(Exception):
    """Base class of every error of the toolkit raised on misuse.

    The message is kept to one line (line breaks become spaces), and the error survives
    pickling with its data (e.g. from a Dask worker).

    Attributes:
        data: the offending values, for programs that want to react to them.
    """

    def __init__(self, message: str, **data: Any) -> None:
        super().__init__(" ".join(str(message).splitlines()))
        self.data = data

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), str(self), self.data))


def _rebuild(cls: type[CrossingError], message: str, data: dict[str, Any]) -> CrossingError:
    """Unpickle a :class:`CrossingError` with its data."""
    return cls(message, **data)


class ProblemError(CrossingError):
    """A problem file or a ``--set`` override is malformed, unknown or of the wrong type."""


class ModelError(ProblemError):
    """A robot model is malformed or does not fit the problem.

    A model file that cannot be read, an unknown joint, frame or body name, a closure
    count that breaks ``closure rows + actuated = nv = closure rows + task``, a seed that
    does not assemble or sits on a singularity. A :class:`ProblemError`, since it is the
    ``[robot]`` table that has to change.
    """


class UnreachablePoseError(CrossingError):
    """A task-space pose has no assembly of the closed-loop mechanism (outside the workspace)."""


class NotSingularError(CrossingError):
    """A crossing was requested where the motion does not meet the Type 2 locus."""


class BoundaryConditionError(CrossingError):
    """Boundary conditions of a polynomial law are too few, too many or inconsistent."""


class InvalidMotionError(CrossingError):
    """A planned law is not a valid motion (leaves the workspace, extra crossings, ...)."""


class TrajectoryFileError(CrossingError):
    """A trajectory CSV is malformed or does not match the robot."""


class AssemblyError(ModelError):
    """No assembly found from the start configuration, or only a singular one.

    The message gives the residual reached; the start (robot.reference, keyframe, q0)
    has to change.
    """
