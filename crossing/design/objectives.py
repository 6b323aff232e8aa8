"""What a design minimises: peak effort, effort integral, or added mass.

* ``peak``: the largest |tau| over the planned motion [N m or N]; ``effort``: the
  integral of the sum of tau^2 [(N m)^2 s]. Where the efforts mix units (the PAMINSA's
  N m and N) each actuator is weighed by its ``limits.effort`` entry, which is then
  required (the values become fractions of the limits).
* ``added_mass``: the total mass of the bodies above its value at the lower bounds [kg],
  subject to a valid crossing under ``limits.*``.
* ``margin`` (one varied key): the value farthest from both edges of the key's window of
  clean laws (a plan ``ok``, within ``limits.*``, that neither runs backwards nor leaves
  the path's segment beyond :data:`crossing.sampling.SEGMENT_TOL`): its value is that
  distance [the key's unit], maximised. The other objectives' optima tend to sit on an
  edge of the window (the PAMINSA's smallest m_cw, 2.7207 kg, is a law running
  backwards with peaks 6x those at 2.8 kg), where the smallest change of the robot breaks
  the crossing.

:func:`default_objective` picks ``margin`` when one key is varied; otherwise ``peak`` when
it is defined without further input, and ``added_mass`` if not.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crossing import regressor as rg
from crossing.errors import ProblemError

__all__ = [
    "OBJECTIVES",
    "weights",
    "total_mass",
    "limits_violation",
    "objective_value",
    "default_objective",
    "require_weights",
    "clean_law",
    "LAW_WARNINGS",
]

OBJECTIVES = ("peak", "effort", "added_mass", "margin")

LAW_WARNINGS = ("the law runs backwards", "the law leaves the segment")
"""Starts of the plan warnings that make a law not clean for ``margin``."""


def clean_law(solution) -> bool:
    """The plan neither runs backwards nor leaves its segment (beyond the tolerance)."""
    return not any(str(w).startswith(LAW_WARNINGS) for w in solution.warnings)


def _seen(names: Sequence[str], actuators: Sequence[str] | None) -> list[int]:
    """Indices of the actuators an objective sees (``actuators``, default all)."""
    names = list(names)
    if not actuators:
        return list(range(len(names)))
    unknown = [a for a in actuators if a not in names]
    if unknown:
        raise ProblemError(
            f"actuators: {', '.join(unknown)} unknown; choose among {', '.join(names)}",
            argument="actuators",
            actuators=list(actuators),
        )
    return [names.index(a) for a in actuators]


def _units(problem, actuators: Sequence[str] | None) -> list[str]:
    from crossing.planning import build_mechanism

    mech = build_mechanism(problem)
    return sorted({mech.effort_units[i] for i in _seen(mech.actuator_names, actuators)})


def default_objective(
    problem, actuators: Sequence[str] | None = None, n_keys: int | None = None
) -> tuple[str, str]:
    """(objective, why) when none is asked for.

    ``margin`` when ``n_keys`` = 1 (one varied key: ``why`` says so). Otherwise ``peak``
    when the efforts seen (``actuators``, default all) share one unit or ``limits.effort``
    weighs them; else ``added_mass`` (peak and effort would need ``limits.effort``), and
    ``why`` says so in one phrase.
    """
    units = _units(problem, actuators)  # unknown actuators refused whatever the objective
    if n_keys == 1:
        return "margin", (
            "one varied key: the value farthest from the edges of its window of clean "
            "laws (the other objectives' optima sit on an edge)"
        )
    if len(units) <= 1 or problem.effort_limit is not None:
        return "peak", ""
    return "added_mass", (
        f"the efforts mix units ({', '.join(units)}) and limits.effort is not set, so peak "
        "and effort have no weights"
    )


def require_weights(problem, objective: str, actuators: Sequence[str] | None) -> None:
    """Refuse ``peak``/``effort`` on mixed effort units without ``limits.effort``, early.

    Raises:
        ProblemError: key ``limits.effort``.
    """
    if objective in ("added_mass", "margin"):
        return
    units = _units(problem, actuators)
    if len(units) > 1 and problem.effort_limit is None:
        raise ProblemError(
            f"limits.effort is required by the {objective} objective: the efforts mix "
            f"units ({', '.join(units)}) and are weighed by their limits; set "
            "limits.effort (one value per actuator) or choose actuators of one unit",
            key="limits.effort",
        )


def weights(problem, traj, actuators: Sequence[str] | None, objective: str):
    """(indices of the actuators seen, (k,) weights): ``limits.effort`` for mixed units."""
    idx = _seen(traj.actuator_names, actuators)
    units = {traj.effort_units[i] for i in idx}
    if len(units) > 1:
        if problem.effort_limit is None:
            raise ProblemError(
                f"limits.effort is required by the {objective} objective: the efforts mix "
                f"units ({', '.join(sorted(units))}) and are weighed by their limits; set "
                "limits.effort (one value per actuator) or restrict the actuators",
                key="limits.effort",
            )
        w = np.asarray(problem.effort_limit, float)[idx]
    else:
        w = np.ones(len(idx))
    return idx, w


def total_mass(problem) -> float:
    """Total mass of the robot's moving bodies [kg] (from ``pi``)."""
    from crossing.planning import build_mechanism

    return float(np.sum(rg.parameters(build_mechanism(problem)).reshape(-1, 10)[:, 0]))


def limits_violation(problem, traj) -> str | None:
    """The largest excess over a limit the trajectory has (beyond 1e-9 of it), or None.

    Every one of ``limits.effort``, ``.velocity``, ``.acceleration`` and ``.jerk`` set.
    """
    from crossing.verify import limit_excesses

    lims = (problem.effort_limit, problem.velocity_limit)
    lims += (problem.acceleration_limit, problem.jerk_limit)
    for e in limit_excesses(traj, *lims):  # largest first
        if e.relative > 1e-9:
            return f"{e.key}: {e.actuator} reaches {e.peak:.4g} > {e.limit:.4g}"
    return None


def objective_value(
    problem, solution, objective: str, actuators: Sequence[str] | None, mass0: float
) -> float:
    """The objective of a valid planned ``solution`` of ``problem`` (see the module).

    Args:
        problem: the problem with the candidate values.
        solution: its planned :class:`crossing.Solution` (valid).
        objective: one of :data:`OBJECTIVES`.
        actuators: actuator names seen by ``peak``/``effort`` (None: all).
        mass0: the total mass at the lower bounds [kg] (``added_mass`` is measured from it).
    """
    if objective == "added_mass":
        return total_mass(problem) - mass0
    if objective == "margin":  # its value needs the window: set by the search
        return 0.0
    traj = solution.trajectory
    idx, w = weights(problem, traj, actuators, objective)
    tau = traj.tau[:, idx] / w
    if objective == "peak":
        return float(np.max(np.abs(tau)))
    return float(np.trapezoid(np.sum(tau**2, axis=1), traj.t))
