"""``piecewise``: two 6th-order pieces joined C3 at ts (thesis 5.59-5.60)."""

from __future__ import annotations

from crossing.auto_timing import is_auto, plan_auto
from crossing.methods._crossing_law import crossing_law_options, plan_crossing_law
from crossing.methods.base import Method
from crossing.solution import Solution
from crossing.timing import piecewise_crossing_law

__all__ = ["METHOD", "plan"]


def plan(problem, mech, path) -> Solution:
    """The two-piece 6th-order crossing law of ``problem`` on ``path``, sampled, verified."""
    if is_auto(problem):  # timing.crossing_time / crossing_speed = "auto"
        return plan_auto(
            problem, mech, path, "piecewise", piecewise_crossing_law, plan_crossing_law
        )
    return plan_crossing_law(problem, mech, path, "piecewise", piecewise_crossing_law)


METHOD = Method(
    name="piecewise",
    summary="two 6th-order pieces joined C3 at the crossing (thesis 5.59-5.60)",
    options=lambda problem: crossing_law_options(problem, "piecewise"),
    plan=plan,
)
