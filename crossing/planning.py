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
from crossing.solution import Solution
from crossing.trajectory import Trajectory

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
    """The robot model of ``problem`` (robot registry + robot parameters)."""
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
    t0 = time.perf_counter()
    mech = build_mechanism(problem)
    path = LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))
    _check_end_poses(mech, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        sol = m.plan(problem, mech, path)
    sol.timings["total"] = time.perf_counter() - t0
    if not m.plans_limits and sol.trajectory is not None:
        sol.warnings += _limit_warnings(problem, sol.trajectory, method)
    return sol


def _limit_warnings(problem, traj: Trajectory, method: str) -> list[str]:
    """Warnings for limits.effort / limits.velocity exceeded by a law that ignores them.

    Only the ``nlp`` method plans against the limits; the polynomial laws are fixed by
    their boundary conditions, so the limits are checked on their samples and reported.
    """
    out = []
    for key, lim, val, unit in (
        ("limits.effort", problem.effort_limit, traj.tau, "N m or N"),
        ("limits.velocity", problem.velocity_limit, traj.qd, "rad/s or m/s"),
    ):
        if lim is None:
            continue
        peak = np.max(np.abs(val), axis=0)
        over = [
            f"{n} {p:.4g} > {v:.4g}"
            for n, p, v in zip(traj.actuator_names, peak, lim, strict=True)
            if p > v * (1 + 1e-9)
        ]
        if over:
            out.append(
                f"{key} exceeded by the {method} law ({', '.join(over)} [{unit}]): only "
                "plan.method = nlp plans against the limits"
            )
    return out
