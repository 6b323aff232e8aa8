"""``polynomial``: one 8th-order s(t) meeting the crossing condition (thesis 5.29-5.38)."""

from __future__ import annotations

from crossing.auto_timing import is_auto, plan_auto
from crossing.methods._crossing_law import crossing_law_options, plan_crossing_law
from crossing.methods.base import Method
from crossing.solution import Solution
from crossing.timing import eighth_order_crossing_law

__all__ = ["METHOD", "plan"]


def plan(problem, mech, path) -> Solution:
    """The 8th-order crossing law of ``problem`` on ``path``, sampled and verified."""
    if is_auto(problem):  # timing.crossing_time / crossing_speed = "auto"
        return plan_auto(
            problem, mech, path, "polynomial", eighth_order_crossing_law, plan_crossing_law
        )
    return plan_crossing_law(problem, mech, path, "polynomial", eighth_order_crossing_law)


METHOD = Method(
    name="polynomial",
    summary="single 8th-order law through the crossing (thesis 5.29-5.38)",
    options=lambda problem: crossing_law_options(problem, "polynomial"),
    plan=plan,
)
