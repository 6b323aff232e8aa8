"""Typed IPOPT results, the one status mapping, failure hint and limit refinement.

Both transcriptions (fixed path, free path) return an :class:`NlpResult`; the planning
method then samples the result with the numeric core, and when the re-verified peaks
exceed ``limits.*`` between NLP grid points it re-solves with bounds tightened by the
measured ratio (:func:`refine_limits`, the one loop for both).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from crossing.solution import INFEASIBLE, OK, SOLVER_FAILED

__all__ = [
    "IPOPT_OK",
    "IPOPT_INFEASIBLE",
    "solution_status",
    "NlpResult",
    "failure_hint",
    "freed_timing_warning",
    "refine_limits",
    "REFINE_MAX",
    "REFINE_RTOL",
]

IPOPT_OK = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})
"""IPOPT return statuses taken as a solution."""
IPOPT_INFEASIBLE = frozenset({"Infeasible_Problem_Detected"})
"""IPOPT return statuses reported as ``infeasible`` (every other failure: solver_failed)."""
REFINE_MAX = 3
"""Re-solves with tightened bounds when the re-verified peaks exceed the limits."""
REFINE_RTOL = 1e-4
"""Accepted relative excess of the re-verified peaks over limits.effort / velocity."""


def solution_status(ipopt_status: str) -> str:
    """The :class:`~crossing.solution.Solution` status of an IPOPT return status."""
    if ipopt_status in IPOPT_OK:
        return OK
    return INFEASIBLE if ipopt_status in IPOPT_INFEASIBLE else SOLVER_FAILED


@dataclass
class NlpResult:
    """One IPOPT solve of a transcription.

    Attributes:
        law: the timing law ``s(t)`` (fixed path) or the task motion ``x(t)`` (free path).
        x: (n_variables,) primal solution; lam: (lam_x, lam_g) multipliers (warm re-solves).
        ts, tf: crossing and final instants of the solution [s].
        objective_value: unscaled objective value.
        ipopt_status: IPOPT's return status; iterations; solve_time [s] (summed over
            refinements by :func:`refine_limits`); build_time [s] (0 when cached).
        cached: the NLP structure was already built.
        n_variables, n_constraints; intervals: (n1, n2) spline intervals per segment.
        effort_limit, velocity_limit: the (na,) bounds this solve used (None: none).
        details: transcription-specific values (e.g. ``peak_scale``, ``q_crossing``).
    """

    law: Any
    x: np.ndarray
    ts: float
    tf: float
    objective_value: float
    ipopt_status: str
    iterations: int
    solve_time: float
    build_time: float
    cached: bool
    n_variables: int
    n_constraints: int
    intervals: tuple[int, int]
    lam: tuple[np.ndarray, np.ndarray] | None = None
    effort_limit: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """IPOPT returned a solution (:data:`IPOPT_OK`)."""
        return self.ipopt_status in IPOPT_OK

    @property
    def status(self) -> str:
        """The Solution status (:func:`solution_status`)."""
        return solution_status(self.ipopt_status)


def failure_hint(effort_limit, velocity_limit) -> str:
    """What to change when an NLP under ``limits.*`` fails ("" without limits)."""
    hint = ""
    if effort_limit is not None:
        hint = (
            f"; limits.effort = {np.array2string(np.asarray(effort_limit), precision=4)} may "
            "be too tight for this duration: raise it, lengthen timing.duration, or use "
            'nlp.objective = "peak" without limits to see the smallest reachable peak'
        )
    if velocity_limit is not None:
        hint += (
            f"; limits.velocity = {np.array2string(np.asarray(velocity_limit), precision=4)} "
            "may be too tight: raise it or lengthen timing.duration"
        )
    return hint


def refine_limits(
    first: NlpResult,
    resolve: Callable[[NlpResult, np.ndarray | None, np.ndarray | None], NlpResult],
    sample: Callable[[NlpResult], tuple[Any, str | None]],
    effort_limit: np.ndarray | None,
    velocity_limit: np.ndarray | None,
    *,
    max_refinements: int = REFINE_MAX,
    rtol: float = REFINE_RTOL,
    start_effort: np.ndarray | None = None,
    stop_above: float | None = None,
) -> tuple[NlpResult, Any, str | None, int, float]:
    """Solve, sample, and re-solve with tightened bounds while the samples exceed limits.

    The limits hold on the NLP grid; between grid points the re-verified peaks may exceed
    them slightly: the bounds are multiplied by ``limit / peak`` (a little less) and the
    NLP is re-solved warm from the previous solution.

    Args:
        first: the first solve.
        resolve: ``resolve(previous, effort_bound, velocity_bound) -> NlpResult`` (warm).
        sample: ``sample(result) -> (trajectory or None, refusal or None)`` by the core.
        effort_limit: (na,) the problem's effort limits [N m or N] (None: unlimited).
        velocity_limit: (na,) the problem's velocity limits [rad/s or m/s] (None: unlimited).
        max_refinements: most re-solves.
        rtol: accepted relative excess of the re-verified peaks.
        start_effort: (na,) the effort bounds ``first`` was solved with, when tighter
            than ``effort_limit`` (None: ``effort_limit``); the tightening multiplies them.
        stop_above: a relative excess above which no bound is tightened (the caller
            refines the grid instead: a bound tightened that much costs the optimum);
            the sampled trajectory is returned as is (None: always tighten).

    Returns:
        ``(result, trajectory, refusal, refinements, sampling seconds)``; the result's
        iterations and solve_time are summed over the solves.
    """
    import time

    res, traj, bad, n, t_samp = first, None, None, 0, 0.0
    eff = None if effort_limit is None else np.asarray(effort_limit, float)
    if eff is not None and start_effort is not None:
        eff = np.asarray(start_effort, float)
    vel = None if velocity_limit is None else np.asarray(velocity_limit, float)
    while res.ok:
        t1 = time.perf_counter()
        traj, bad = sample(res)
        t_samp += time.perf_counter() - t1
        if traj is None or (eff is None and vel is None) or n >= max_refinements:
            break
        shrink = []
        for values, lim in ((traj.tau, effort_limit), (traj.qd, velocity_limit)):
            if lim is None:
                shrink.append(None)
                continue
            peak = np.max(np.abs(values), axis=0)
            if stop_above is not None and np.any(peak > lim * (1 + stop_above)):
                return res, traj, bad, n, t_samp
            over = np.any(peak > lim * (1 + rtol))
            ratio = np.minimum(1.0, lim / np.maximum(peak, 1e-300)) if over else None
            shrink.append(None if ratio is None else ratio * (1 - 0.2 * rtol))
        if all(v is None for v in shrink):
            break
        n += 1
        eff = eff * shrink[0] if shrink[0] is not None else eff
        vel = vel * shrink[1] if shrink[1] is not None else vel
        nxt = resolve(res, eff, vel)
        res = replace(
            nxt,
            iterations=nxt.iterations + res.iterations,
            solve_time=nxt.solve_time + res.solve_time,
        )
    return res, traj, bad, n, t_samp


def freed_timing_warning(problem) -> list[str]:
    """The warning that ``nlp.objective = "time"`` frees the given timing.crossing_* keys."""
    given = [
        k
        for k, v in (
            ("timing.crossing_time", problem.crossing_time),
            ("timing.crossing_speed", problem.crossing_speed),
        )
        if v is not None
    ]
    if problem.nlp_objective != "time" or not given:
        return []
    return [
        f'nlp.objective = "time" frees {" and ".join(given)} (decision variables; the '
        "given values are only the initial guess of the crossing instant)"
    ]
