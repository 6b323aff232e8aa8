"""plan(problem, method) -> Solution: pick the method from the registry, check, verify.

The methods live in :mod:`crossing.methods` (one module each); the sampling of a law in
:mod:`crossing.sampling`; the result type in :mod:`crossing.solution`. This module only
builds the robot and the path of a problem, checks the end poses, runs the method and
adds the checks every method gets (limits exceeded by a method that ignores them).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping

import numpy as np

from crossing import methods
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.mechanism import ClosedLoopMechanism
from crossing.path import LinePath
from crossing.solution import OK, SOLVER_FAILED, Solution
from crossing.verify import LIMIT_RTOL, binding_limit, limit_excesses

__all__ = ["plan", "METHODS", "build_mechanism", "planned_limits"]

BINDS_RTOL = 1e-3
"""A limit binds when its sampled peak is within this fraction of it (the message says so)."""


class _Registry(Mapping):
    """``METHODS[name](problem, mech, path)``: the registry as the former dict of callables."""

    def __getitem__(self, name):
        if name not in methods.NAMES:
            raise KeyError(name)
        return methods.get(name).plan

    def __iter__(self):
        return iter(methods.NAMES)

    def __len__(self) -> int:
        return len(methods.NAMES)


METHODS: Mapping = _Registry()
"""Read-only view of :mod:`crossing.methods` (name -> plan function), imported lazily."""


def build_mechanism(problem) -> ClosedLoopMechanism:
    """The robot model of ``problem`` (robot registry + robot parameters).

    Raises:
        ProblemError: ``problem`` is not a :class:`~crossing.problem.Problem`.
    """
    if not hasattr(problem, "robot_spec"):
        raise ProblemError(
            f"build_mechanism() needs a Problem (crossing.load_problem), got "
            f"{type(problem).__name__}",
            argument="problem",
        )
    return problem.robot_spec().build(problem.robot_params)


def _check_end_poses(mech: ClosedLoopMechanism, path: LinePath) -> None:
    for label, x in (("path.start", path.start), ("path.end", path.end)):
        try:
            solve_pose(mech, x)
        except UnreachablePoseError as e:
            raise UnreachablePoseError(f"{label}: {e}", key=label, x=x) from None


def plan(problem, method: str | None = None) -> Solution:
    """Plan ``problem`` with ``method`` (default: the problem's ``plan.method``).

    One plan for one robot. ``plan.payload`` (a plan over a payload range, which needs
    several) is handled one layer up, by :func:`crossing.api.plan` (``crossing.plan``).

    Raises only on misuse (``CrossingError`` subclasses: unreachable start/end, a path
    that never meets the locus for a crossing method, bad settings such as
    ``plan.payload`` given here); numerical failure and refused
    laws come back as a :class:`Solution` with ``found=False``.
    """
    if not hasattr(problem, "robot_spec"):
        raise ProblemError(
            f"plan() needs a Problem (crossing.load_problem), got {type(problem).__name__}",
            value=repr(problem)[:80],
        )
    method = method or problem.method
    m = methods.get(method)  # ProblemError naming plan.method for an unknown one
    if (problem.data.get("plan") or {}).get("payload") is not None:
        raise ProblemError(
            "plan.payload is planned by crossing.plan (crossing.api.plan), which plans over "
            "the payload range; call it, or set plan.payload = none for one plan",
            key="plan.payload",
        )
    if problem.path_kind == "free" and not (method == "nlp" and problem.nlp_path == "free"):
        raise ProblemError(
            f'path.kind = "free" needs plan.method = nlp with nlp.path = "free" (got '
            f"plan.method = {method}, nlp.path = {problem.nlp_path}); set both, or path.kind "
            '= "line" to plan along the straight line',
            key="path.kind",
            value="free",
        )
    if "auto" in (problem.crossing_time, problem.crossing_speed) and method not in (
        "polynomial",
        "piecewise",
    ):
        key = "timing.crossing_time" if problem.crossing_time == "auto" else "timing.crossing_speed"
        raise ProblemError(
            f'{key} = "auto" is searched by plan.method = polynomial or piecewise (got '
            f"{method}); give a number, or none for the nlp method's free timing",
            key=key,
            value="auto",
        )
    t0 = time.perf_counter()
    mech = build_mechanism(problem)
    path = LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))
    _check_end_poses(mech, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        sol = m.plan(problem, mech, path)
    sol.timings["total"] = time.perf_counter() - t0
    if sol.trajectory is not None:
        _check_limits(problem, sol, planned_limits(problem, m.plans_limits))
    return sol


def planned_limits(problem, plans_limits: bool) -> frozenset[str]:
    """The ``limits.*`` keys the problem's method plans against (the others are checked).

    ``limits.effort`` and ``limits.velocity``: every method that plans the limits
    (``nlp``); ``limits.acceleration``: the time-optimal timing (``nlp.objective =
    "time"`` on a fixed path); ``limits.jerk``: none (checked and reported only).
    """
    if not plans_limits:
        return frozenset()
    keys = {"limits.effort", "limits.velocity"}
    if getattr(problem, "nlp_objective", None) == "time" and problem.nlp_path == "fixed":
        keys.add("limits.acceleration")
    return frozenset(keys)


def _limits(problem) -> tuple:
    """(effort, velocity, acceleration, jerk) limits of ``problem`` ((na,) or None)."""
    return (
        problem.effort_limit,
        problem.velocity_limit,
        getattr(problem, "acceleration_limit", None),
        getattr(problem, "jerk_limit", None),
    )


def _check_limits(problem, sol: Solution, planned: frozenset[str] | bool) -> None:
    """The limits on the re-sampled motion, against :data:`crossing.verify.LIMIT_RTOL`.

    Every ``limits.*`` key set (effort, velocity, acceleration, jerk) is checked on the
    method's sample grid (the verification grid). A key the method plans against
    (``planned``, :func:`planned_limits`) exceeded beyond the tolerance makes the plan
    not ``ok``: status ``solver_failed``, the trajectory kept as evidence, the message
    naming the excess; within the tolerance its message names the largest excess and the
    tolerance. A key it does not plan against (the polynomial laws are fixed by their
    boundary conditions; jerk for every method) is only checked and reported (a
    warning). The binding limit (largest peak / limit) is ``extra["binding_limit"]``;
    the message of a method that plans the limits names it when it binds (peak within
    :data:`BINDS_RTOL` of the limit).
    """
    if isinstance(planned, bool):  # the former signature: plans_limits
        planned = planned_limits(problem, planned)
    lims = _limits(problem)
    bind = binding_limit(sol.trajectory, *lims)
    if bind is not None:
        sol.extra["binding_limit"] = {
            "key": bind.key,
            "actuator": bind.actuator,
            "peak": bind.peak,
            "limit": bind.limit,
            "ratio": bind.ratio,
        }
    excess = limit_excesses(sol.trajectory, *lims)
    checked = [e for e in excess if e.key not in planned]
    excess = [e for e in excess if e.key in planned]
    beyond = [e for e in excess if e.relative > LIMIT_RTOL]
    for key in dict.fromkeys(e.key for e in checked if e.relative > LIMIT_RTOL):
        over = ", ".join(
            e.describe().split(": ", 1)[1]
            for e in checked
            if e.key == key and e.relative > LIMIT_RTOL
        )
        who = (
            "only the time-optimal timing (nlp.objective = time) plans against it"
            if key == "limits.acceleration"
            else "no method plans against it yet"
            if key == "limits.jerk"
            else "only plan.method = nlp plans against the limits"
        )
        sol.warnings.append(
            f"{key} exceeded by the {sol.method} law ({over}; tolerance {LIMIT_RTOL:g}): {who}"
        )
    if bind is not None and planned and bind.ratio >= 1 - BINDS_RTOL:
        sol.message += f"; binding limit {bind.describe()}"
    if beyond and sol.status == OK:
        sol.status = SOLVER_FAILED
        sol.message += (
            f"; NOT ok: beyond the tolerance {LIMIT_RTOL:g} on limits ("
            + "; ".join(e.describe() for e in beyond)
            + "): raise the limit"
        )
    elif excess:
        sol.message += (
            f"; limits met within the tolerance {LIMIT_RTOL:g} (largest excess "
            f"{excess[0].describe()})"
        )
