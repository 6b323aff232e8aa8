"""The outcome of a planning method: :class:`Solution` and its statuses (a leaf module)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # annotations only: this module imports nothing of the package
    from crossing.analysis import CrossingAnalysis
    from crossing.trajectory import Trajectory

__all__ = [
    "Solution",
    "STATUSES",
    "OK",
    "CROSSING_VIOLATED",
    "INVALID_MOTION",
    "INFEASIBLE",
    "SOLVER_FAILED",
    "refused",
    "sampled_solution",
]

OK = "ok"
"""A consistent motion through the crossing (or no crossing involved)."""
CROSSING_VIOLATED = "crossing_violated"
"""A motion was produced but the crossing condition does not hold (quintic, diagnostic)."""
INVALID_MOTION = "invalid_motion"
"""The law or motion was refused (unreachable pose, joint limits, extra crossings)."""
INFEASIBLE = "infeasible"
"""The solver proved the problem infeasible (limits too tight)."""
SOLVER_FAILED = "solver_failed"
"""The solver stopped without a solution."""
STATUSES: tuple[str, ...] = (OK, CROSSING_VIOLATED, INVALID_MOTION, INFEASIBLE, SOLVER_FAILED)
"""Every status a :class:`Solution` may carry."""


@dataclass
class Solution:
    """Outcome of a planning method.

    Attributes:
        found: a trajectory was produced (it may still violate the crossing condition:
            see ``status``).
        status: one of :data:`STATUSES`: "ok", "crossing_violated" (efforts unbounded
            near the crossing: quintic), "invalid_motion" (the law was refused),
            "infeasible", "solver_failed".
        message: one line for humans.
        method: the method name.
        trajectory: the sampled motion (None when refused).
        analysis: the crossing analysis (None when no crossing is involved).
        crossing_time: planned crossing instant [s].
        crossing_residual: ``n . RNEA`` at the crossing, recomputed on the sampled
            motion [N or N m] (0 up to round-off for consistent laws).
        locus_times: instants at which the sampled motion meets the Type 2 locus [s].
        law: the timing law s(t).
        timings: wall-clock seconds per stage.
        warnings: non-fatal remarks.
        extra: method-specific results (e.g. NLP statistics).
    """

    found: bool
    status: str
    message: str
    method: str
    trajectory: Trajectory | None = None
    analysis: CrossingAnalysis | None = None
    crossing_time: float | None = None
    crossing_residual: float | None = None
    locus_times: list[float] = field(default_factory=list)
    law: Any = None
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def refused(
    method: str,
    status: str,
    message: str,
    *,
    analysis: CrossingAnalysis | None = None,
    crossing_time: float | None = None,
    law: Any = None,
    timings: dict[str, float] | None = None,
    extra: dict[str, Any] | None = None,
    warnings: list[str] | None = None,
) -> Solution:
    """A :class:`Solution` with ``found=False`` and no trajectory (refused law, failed solve).

    ``timings`` and ``extra`` are kept by reference (the caller may still add to them).
    """
    return Solution(
        found=False,
        status=status,
        message=message,
        method=method,
        analysis=analysis,
        crossing_time=crossing_time,
        law=law,
        timings={} if timings is None else timings,
        extra={} if extra is None else extra,
        warnings=[] if warnings is None else list(warnings),
    )


def sampled_solution(
    method: str,
    message: str,
    traj: Trajectory,
    *,
    law: Any,
    analysis: CrossingAnalysis | None,
    crossing_time: float,
    crossing_residual: float | None,
    locus: list[float],
    timings: dict[str, float],
    warnings: list[str],
    refusal: str,
    status: str = OK,
    extra: dict[str, Any] | None = None,
) -> Solution:
    """The found :class:`Solution` of a sampled law through the crossing at ``crossing_time``.

    Refused instead (``found=False``, ``"invalid_motion"``, no trajectory, the message
    ``refusal`` + the instants) when the motion meets the Type 2 locus at another instant
    of ``locus`` [s] (farther than 1e-6 max(1, tf) from ``crossing_time``).
    """
    sol = Solution(
        found=True,
        status=status,
        message=message,
        method=method,
        trajectory=traj,
        analysis=analysis,
        crossing_time=crossing_time,
        crossing_residual=crossing_residual,
        locus_times=locus,
        law=law,
        timings=timings,
        warnings=warnings,
        extra={} if extra is None else extra,
    )
    tol = 1e-6 * max(1.0, float(traj.t[-1]))
    others = [t for t in locus if abs(t - crossing_time) > tol]
    if others:
        sol.found, sol.status, sol.trajectory = False, INVALID_MOTION, None
        sol.message = (
            f"{refusal}the motion meets the Type 2 locus at t = "
            + ", ".join(f"{t:.6g}" for t in others)
            + f" s besides the planned ts = {crossing_time:.6g} s; change the timing"
        )
    return sol
