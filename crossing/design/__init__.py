"""Design of the dynamic parameters for the crossing (thesis ch. 5 and 6.3).

The masses decide whether a crossing is possible at all: the required path acceleration
at the crossing, ``s_dd(ts) = -(b s_d^2 + c) / a``, has ``a, b, c`` linear in the inertial
parameters ``pi`` (:mod:`crossing.regressor`), while the validity of a timing law (it stays
in the workspace, meets the locus once) depends on ``s_dd(ts)`` only, the path being fixed.

Modules, one concept each:

* :mod:`~crossing.design.parameters`: which keys a design may vary, and their bounds
  (built-in mass/inertia keys; ``robot.body.<b>.mass|com[i]|inertia[i]`` of model files);
* :mod:`~crossing.design.objectives`: ``margin``, ``peak``, ``effort``, ``added_mass``,
  the default;
* :mod:`~crossing.design.search`: :func:`design`, the search re-planning every candidate;
* :mod:`~crossing.design.linear`: designs linear in ``pi`` (:func:`value_for_acceleration`,
  :func:`static_balance`, :func:`motion_independence`);
* :mod:`~crossing.design.payload`: :func:`plan_payload_robust`;
* :mod:`~crossing.design.window`: :func:`law_acceleration_window`;
* :mod:`~crossing.design.sensitivity`: :func:`sensitivity_lines` (``crossing check``);
* :mod:`~crossing.design.plot`: :func:`render_design`.
"""

from __future__ import annotations

from crossing.design.linear import (
    MotionIndependence,
    crossing_rows_of,
    motion_independence,
    static_balance,
    value_for_acceleration,
)
from crossing.design.objectives import LAW_WARNINGS, OBJECTIVES, clean_law, default_objective
from crossing.design.parameters import check_vary, design_parameters
from crossing.design.payload import plan_payload_robust
from crossing.design.plot import render_design
from crossing.design.search import DesignResult, design
from crossing.design.sensitivity import sensitivity_lines
from crossing.design.window import law_acceleration_window

__all__ = [
    "LAW_WARNINGS",
    "OBJECTIVES",
    "DesignResult",
    "MotionIndependence",
    "check_vary",
    "clean_law",
    "crossing_rows_of",
    "default_objective",
    "design",
    "design_parameters",
    "law_acceleration_window",
    "motion_independence",
    "plan_payload_robust",
    "render_design",
    "sensitivity_lines",
    "static_balance",
    "value_for_acceleration",
]
