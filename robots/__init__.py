"""Robot models: one module per robot, each exposing ``SPEC`` (a :class:`RobotSpec`).

``REGISTRY`` maps robot names (as used in problem files, ``robot.name``) to specs.
"""

from __future__ import annotations

from robots.base import RobotSpec
from robots.five_bar import SPEC as FIVE_BAR

REGISTRY: dict[str, RobotSpec] = {FIVE_BAR.name: FIVE_BAR}
REGISTRY["paminsa"] = __import__("robots.paminsa", fromlist=["SPEC"]).SPEC

__all__ = ["REGISTRY", "RobotSpec", "get_robot"]


def get_robot(name: str) -> RobotSpec:
    """Return the spec of a registered robot.

    Raises:
        ProblemError: if ``name`` is not registered (the message lists the known robots).
    """
    from crossing.errors import ProblemError

    try:
        return REGISTRY[name]
    except KeyError:
        raise ProblemError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(REGISTRY))}",
            robot=name,
        ) from None
