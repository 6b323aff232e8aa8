"""Forward simulation of a planned cycle, segment by segment (:mod:`crossing.cycle`).

Each segment's plan is simulated on its own one-segment problem
(:func:`crossing.sim.simulate`), so the payload of each segment is the robot's mass
there: the payload steps of the cycle are simulated as steps between segments. Every
segment starts from its planned initial state, at rest at its waypoint (the segments are
rest to rest, so the planned state at a waypoint is the same from both sides); a dwell
is a rest under static efforts (an equilibrium of the plan's own model) and is not
integrated. The cycle's status is ``ok`` when every segment's is; otherwise the first
segment that is not names it.
"""

from __future__ import annotations

from dataclasses import dataclass

from crossing.cycle import CyclePlan
from crossing.sim import simulate
from crossing.sim.result import SimulationResult

__all__ = ["CycleSimulation", "simulate_cycle"]


@dataclass
class CycleSimulation:
    """Outcome of :func:`simulate_cycle`.

    Attributes:
        status: ``ok`` when every segment is ``ok``, else the first other segment status.
        results: one :class:`~crossing.sim.result.SimulationResult` per segment.
        message: one line naming each segment's status.
    """

    status: str
    results: list[SimulationResult]
    message: str


def simulate_cycle(plan: CyclePlan, **options) -> CycleSimulation:
    """Simulate every segment of ``plan`` (options: those of :func:`crossing.sim.simulate`).

    Raises:
        ProblemError: the cycle has a segment without a trajectory (not planned), or a bad
            option (as :func:`crossing.sim.simulate`).
    """
    from crossing.errors import ProblemError

    missing = [sp.segment.index for sp in plan.segments if sp.solution.trajectory is None]
    if missing:
        raise ProblemError(
            f"segment(s) {missing} of the cycle have no planned trajectory ({plan.status}): "
            "plan the cycle first (crossing cycle)",
            segments=missing,
        )
    results = [simulate(sp.problem, sp.solution.trajectory, **options) for sp in plan.segments]
    parts = [
        f"segment {sp.segment.index} ({sp.segment.start.name} -> {sp.segment.end.name}"
        + (f", payload {sp.segment.payload:g}" if sp.segment.payload is not None else "")
        + f"): {r.status}"
        for sp, r in zip(plan.segments, results, strict=True)
    ]
    bad = [r.status for r in results if r.status != "ok"]
    status = bad[0] if bad else "ok"
    return CycleSimulation(status=status, results=results, message="; ".join(parts))
