"""``crossing.plan``: a problem planned as a whole, problem-level options included.

:func:`crossing.planning.plan` plans one motion for one robot. A problem may ask for
more: ``plan.payload = [lo, hi]`` [kg] asks for one motion whose crossing condition holds
for every payload mass ``robot.m_pl`` in the range, which the payload design
(:func:`crossing.design.plan_payload_robust`) finds by planning several times. This
module sits above both, so that the planning layer never reaches up to the design
layer.
"""

from __future__ import annotations

import time

from crossing.errors import ProblemError
from crossing.solution import Solution

__all__ = ["PAYLOAD_KEY", "plan"]

PAYLOAD_KEY = "robot.m_pl"
"""The robot parameter ``plan.payload`` ranges over (the payload mass [kg])."""


def plan(problem, method: str | None = None) -> Solution:
    """Plan ``problem`` with ``method`` (default: the problem's ``plan.method``).

    With ``plan.payload = [lo, hi]`` [kg], the motion is planned so that its crossing
    condition holds for every payload mass ``robot.m_pl`` in the range when the robot
    allows it, otherwise for the middle of the range with a warning that says why
    (``extra["payload"]`` has the residual re-computed at both ends). Otherwise this is
    :func:`crossing.planning.plan`.

    Raises only on misuse (``CrossingError`` subclasses: unreachable start/end, a path
    that never meets the locus for a crossing method, ``plan.payload`` on a robot without
    ``robot.m_pl`` ...); numerical failure and refused laws come back as a
    :class:`~crossing.solution.Solution` with ``found=False``.
    """
    from crossing import planning

    payload = None
    if hasattr(problem, "robot_spec"):
        payload = (problem.data.get("plan") or {}).get("payload")
    if payload is None:
        return planning.plan(problem, method)
    return _payload_robust(problem, payload, method or problem.method)


def _payload_robust(problem, payload, method: str) -> Solution:
    """``plan.payload = [lo, hi]``: the payload-robust motion of the problem."""
    from crossing import methods
    from crossing.design import plan_payload_robust

    methods.get(method)  # ProblemError naming plan.method for an unknown one
    lo, hi = (float(v) for v in payload)
    name = PAYLOAD_KEY.split(".", 1)[1]
    if name not in problem.robot_params:
        raise ProblemError(
            f"plan.payload needs a robot with a payload mass {PAYLOAD_KEY}; robot "
            f"{problem.robot!r} has none: set plan.payload = none (or plan a robot that has "
            f"{PAYLOAD_KEY}, e.g. paminsa)",
            key="plan.payload",
            value=(lo, hi),
        )
    if not lo < hi:
        raise ProblemError(
            f"plan.payload = [{lo:g}, {hi:g}] must have lo < hi [kg]; swap them, or set "
            f"plan.payload = none and {PAYLOAD_KEY} = {lo:g} for one payload",
            key="plan.payload",
            value=(lo, hi),
        )
    t0 = time.perf_counter()
    sol = plan_payload_robust(problem, lo, hi, key=PAYLOAD_KEY, method=method)
    sol.timings["total"] = time.perf_counter() - t0
    return sol
