"""The contract between a robot module and the core: :class:`RobotSpec`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from crossing.mechanism import ClosedLoopMechanism


@dataclass(frozen=True)
class RobotSpec:
    """What the core needs to know about a robot.

    Attributes:
        name: registry name, e.g. ``"five_bar"``.
        description: one line for humans.
        defaults: parameter name -> default value (float, int or list of numbers), SI units.
            These names are the ``robot.<parameter>`` keys of problem files.
        units: parameter name -> unit string, for documentation and error messages.
        task_names: names of the task coordinates, in order (CSV columns, ``path.start``).
        actuator_names: names of the actuated joints, in order (CSV columns, efforts
            ``tau_<name>``).
        build: ``build(params) -> ClosedLoopMechanism``; ``params`` holds every key of
            ``defaults`` (already validated and merged with overrides).
    """

    name: str
    description: str
    task_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    defaults: Mapping[str, Any]
    units: Mapping[str, str]
    build: Callable[[Mapping[str, Any]], ClosedLoopMechanism]
    notes: Mapping[str, str] = field(default_factory=dict)

    def params(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Defaults merged with ``overrides`` (no validation beyond unknown names)."""
        from crossing.errors import ProblemError

        p = dict(self.defaults)
        for k, v in (overrides or {}).items():
            if k not in p:
                raise ProblemError(
                    f"unknown parameter robot.{k} for robot {self.name!r}; valid: "
                    + ", ".join(f"robot.{n}" for n in self.defaults),
                    key=k,
                )
            p[k] = v
        return p
