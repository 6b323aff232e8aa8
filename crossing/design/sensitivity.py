"""The ``crossing check`` report of which masses matter at the crossing.

From the regressor (:mod:`crossing.regressor`), exact: the change of the required
``s_dd(ts)`` and of the crossing residual ``n . RNEA`` per unit of each mass key of the
robot (``robot.m_cw``; ``robot.body.<b>.mass`` of a model-file robot) and of the body
parameters with the largest effect of a 10 % change.
"""

from __future__ import annotations

import numpy as np

from crossing import regressor as rg
from crossing.design.linear import crossing_rows_of, mech_of
from crossing.design.parameters import design_parameters
from crossing.errors import CrossingError

__all__ = ["sensitivity_lines"]


def sensitivity_lines(problem, top: int = 6) -> list[str]:
    """Lines for ``crossing check``: which inertial parameters move the crossing.

    For each mass key of the robot, and for the ``top`` body parameters with the largest
    effect of a 10 % change: d s_dd(ts) / d parameter [1/s^2 per unit] and d (n . RNEA) /
    d parameter [N or N m per unit] at the planned crossing motion. Empty without
    ``timing.crossing_speed``.
    """
    if problem.crossing_speed is None:
        return []
    try:
        return _lines(problem, top)
    except CrossingError as e:  # a robot whose keys cannot be perturbed: say so, no crash
        return [f"sensitivity    not available: {' '.join(str(e).split())}"]


def _lines(problem, top: int) -> list[str]:
    _, rows, pi = crossing_rows_of(problem)
    sd = problem.crossing_speed
    mech = mech_of(problem)
    units = problem.robot_spec().units
    keys = [k for k in design_parameters(problem) if units.get(k.removeprefix("robot.")) == "kg"]
    pi0, J = rg.parameter_map(problem, keys)
    ks = rg.sensitivities(rows, pi0, sd, keys, ["kg"] * len(keys), J)
    ks.sort(key=lambda s: -abs(s.d_s_dd * rg.key_value(problem, s.name)))
    out = [
        "sensitivity    d s_dd(ts) [1/s^2] and d(n.RNEA) [N or N m along t_s] per unit "
        "parameter (regressor, exact):"
    ]
    big = max([abs(s.d_s_dd) for s in ks] + [0.0])
    shown = [s for s in ks[:top] if abs(s.d_s_dd) > 1e-9 * big]
    width = max([16] + [len(s.name) for s in shown])
    for s in shown:
        out.append(
            f"  {s.name:<{width}} {s.d_s_dd:+.4g} 1/s^2 per kg, n.RNEA {s.d_residual:+.4g} per kg"
        )
    out.append(
        "  body parameters about each joint origin, one at a time (a mass key above moves "
        "m, mc and I of its body together):"
    )
    labels = rg.joint_labels(mech)
    names = [f"{lab}.{p}" for lab in labels for p in rg.PARAMETERS]
    body = rg.sensitivities(rows, pi, sd, names, rg.parameter_units(mech))
    body = [s for s in body if s.value != 0 and np.isfinite(s.d_s_dd)]
    body.sort(key=lambda s: -abs(0.1 * s.d_s_dd * s.value))
    big = abs(0.1 * body[0].d_s_dd * body[0].value) if body else 0.0
    shown = [s for s in body[:top] if abs(0.1 * s.d_s_dd * s.value) > 1e-9 * big]
    width = max([20] + [len(s.name) for s in shown])
    for s in shown:
        out.append(
            f"  body {s.name:<{width}} {s.d_s_dd:+.4g} 1/s^2 per {s.unit} "
            f"(10 % of {s.value:.4g} {s.unit}: {0.1 * s.d_s_dd * s.value:+.3g} 1/s^2)"
        )
    return out
