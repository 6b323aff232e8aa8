"""What runs on a Dask worker: plan a batch of cases, one result row per case.

The functions here are imported once per worker process (Dask pickles them by
reference), so the caches of the planning code (robot models, fitted path dynamics,
built NLP solvers) live as long as the worker and serve every later case.

Statuses of a row: the :class:`~crossing.solution.Solution` status (``ok``,
``crossing_violated``, ``invalid_motion``, ``infeasible``, ``solver_failed``, ...), or
``unreachable_pose`` / ``not_singular`` / ``refused`` (``plan`` raised a
``CrossingError`` for this case), ``nonfinite`` (a non-finite sample: never written),
``exception`` (an unexpected error in the worker) and ``worker_lost`` (the worker died
on this case every time it was tried).
"""

from __future__ import annotations

import math
import pickle
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from crossing.errors import CrossingError, NotSingularError, UnreachablePoseError

if TYPE_CHECKING:
    from crossing.problem import Problem

__all__ = ["run_batch", "run_packed", "run_case", "failure_row", "FAILED_STATUSES"]

FAILED_STATUSES = frozenset(
    {"unreachable_pose", "not_singular", "refused", "nonfinite", "exception", "worker_lost"}
)
"""Statuses the sweep machinery adds to the Solution statuses."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def failure_row(values: Mapping[str, Any], method: str, status: str, message: str) -> dict:
    """A row for a case that produced no solution."""
    return {
        "values": dict(values),
        "method": method,
        "status": status,
        "found": False,
        "peaks": {},
        "effort_integral": None,
        "duration": None,
        "crossing_time": None,
        "crossing_residual": None,
        "max_limit_violation": None,
        "solve_time": None,
        "message": _one_line(message),
    }


def _limit_violation(problem, traj) -> float:
    """Largest sampled peak minus its limit, clipped at 0.

    Over ``limits.effort``, ``.velocity``, ``.acceleration`` and ``.jerk``, each in its
    own unit.
    """
    from crossing.verify import limit_excesses

    lims = (problem.effort_limit, problem.velocity_limit)
    lims += (problem.acceleration_limit, problem.jerk_limit)
    return max((e.peak - e.limit for e in limit_excesses(traj, *lims)), default=0.0)


def run_case(
    base: Problem | Mapping[str, Any],
    values: Mapping[str, Any],
    method: str,
    plan_fn: Callable[..., Any] | None = None,
) -> dict:
    """Plan one case; never raises (a failure is a row with its status).

    Args:
        base: the base :class:`~crossing.problem.Problem` (pickled to the worker once
            per task), or its data (a source of :func:`crossing.load_problem`).
        values: grid key -> value of this case.
        method: planning method.
        plan_fn: ``plan_fn(problem, method) -> Solution``; default ``crossing.plan``.

    Returns:
        A row: ``values``, ``method``, ``status``, ``found``, ``peaks`` (actuator ->
        peak |tau| [N m or N]), ``effort_integral`` [N^2 m^2 s], ``duration`` [s],
        ``crossing_time`` [s], ``crossing_residual`` [N m or N],
        ``max_limit_violation`` [N m, N, rad/s or m/s], ``solve_time`` [s], ``message``.
    """
    from crossing.api import plan
    from crossing.problem import Problem, load_problem

    plan_fn = plan_fn or plan
    t0 = time.perf_counter()
    try:
        if isinstance(base, Problem):
            problem = base.with_values(values)  # load_problem(base.data, values), fast
        else:
            problem = load_problem(base, values)
        sol = plan_fn(problem, method)
    except UnreachablePoseError as e:
        return failure_row(values, method, "unreachable_pose", str(e))
    except NotSingularError as e:
        return failure_row(values, method, "not_singular", str(e))
    except CrossingError as e:
        return failure_row(values, method, "refused", str(e))
    except Exception as e:  # noqa: BLE001  (a sweep records every failure as a row)
        where = traceback.extract_tb(e.__traceback__)[-1]
        return failure_row(
            values,
            method,
            "exception",
            f"{type(e).__name__}: {e} (at {where.filename.rsplit('/', 1)[-1]}:{where.lineno})",
        )
    wall = time.perf_counter() - t0
    message = "; ".join([sol.message, *(f"warning: {w}" for w in sol.warnings)])
    row = failure_row(values, method, sol.status, message)
    row["found"] = bool(sol.found)
    row["solve_time"] = _num(sol.timings.get("total", wall))
    traj = sol.trajectory
    if sol.found and traj is not None:
        arrays = (traj.t, traj.tau, traj.qd)
        if not all(np.all(np.isfinite(a)) for a in arrays):
            return failure_row(
                values, method, "nonfinite", f"{sol.status}: non-finite samples in the motion"
            )
        row["peaks"] = dict(zip(traj.actuator_names, map(float, traj.peak_effort), strict=True))
        row["effort_integral"] = _num(traj.effort_integral)
        row["duration"] = _num(traj.t[-1] - traj.t[0])
        row["max_limit_violation"] = _num(_limit_violation(problem, traj))
    row["crossing_time"] = _num(sol.crossing_time)
    row["crossing_residual"] = _num(sol.crossing_residual)
    return row


def run_batch(
    base: Problem | Mapping[str, Any],
    cases: Sequence[tuple[int, Mapping[str, Any], str]],
    plan_fn: Callable[..., Any] | None = None,
) -> list[tuple[int, dict]]:
    """Plan each ``(index, values, method)`` of ``cases``; ``[(index, row), ...]``."""
    return [(i, run_case(base, values, method, plan_fn)) for i, values, method in cases]


def run_packed(
    base: Problem | Mapping[str, Any], packed: bytes, plan_fn: Callable[..., Any] | None = None
) -> bytes:
    """:func:`run_batch` on pickled cases, its rows pickled: what a Dask task runs.

    Opaque to Dask both ways: the scheduler does not walk the cases of a task looking for
    dependencies, nor the worker the rows measuring their size (what that saves:
    docs/sweep.md, "Settings of the local cluster").
    """
    return pickle.dumps(run_batch(base, pickle.loads(packed), plan_fn), pickle.HIGHEST_PROTOCOL)
