"""Former home of the simulator, now the package :mod:`crossing.sim` (kept for importers).

``from crossing.simulate import simulate, SimulationResult, ...`` keeps working.
"""

from crossing.sim import (
    CONTROLLERS,
    DEFAULT_TOLERANCE,
    MAX_STEPS,
    STATUSES,
    ClosedLoopDynamics,
    Gains,
    Integration,
    PlannedMotion,
    SimulationResult,
    Tolerance,
    actuated_inertia,
    bandwidth_gains,
    integrate,
    parse_gains,
    parse_mismatch,
    read_plan,
    simulate,
)

__all__ = [
    "CONTROLLERS",
    "DEFAULT_TOLERANCE",
    "MAX_STEPS",
    "STATUSES",
    "ClosedLoopDynamics",
    "Gains",
    "Integration",
    "PlannedMotion",
    "SimulationResult",
    "Tolerance",
    "actuated_inertia",
    "bandwidth_gains",
    "integrate",
    "parse_gains",
    "parse_mismatch",
    "read_plan",
    "simulate",
]
