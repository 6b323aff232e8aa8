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
from crossing.verify import LIMIT_RTOL, limit_excesses

__all__ = ["plan", "METHODS", "build_mechanism"]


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
        _check_limits(problem, sol, m.plans_limits)
    return sol


def _check_limits(problem, sol: Solution, plans_limits: bool) -> None:
    """The limits on the re-sampled motion, against :data:`crossing.verify.LIMIT_RTOL`.

    A method that plans against the limits (``nlp``) and exceeds one beyond the
    tolerance is not ``ok``: status ``solver_failed``, the trajectory kept as evidence,
    the message naming the excess; within the tolerance its message names the largest
    excess and the tolerance. The polynomial laws are fixed by their boundary
    conditions: the limits are only checked on their samples and reported (a warning).
    """
    excess = limit_excesses(sol.trajectory, problem.effort_limit, problem.velocity_limit)
    beyond = [e for e in excess if e.relative > LIMIT_RTOL]
    if not plans_limits:
        for key in dict.fromkeys(e.key for e in beyond):
            over = ", ".join(e.describe().split(": ", 1)[1] for e in beyond if e.key == key)
            sol.warnings.append(
                f"{key} exceeded by the {sol.method} law ({over}; tolerance {LIMIT_RTOL:g}): "
                "only plan.method = nlp plans against the limits"
            )
        return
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
