"""CasADi/IPOPT transcriptions of the crossing problem (the ``nlp`` method's engine).

* :mod:`crossing.nlp.fixed`: the timing ``s(t)`` along a fixed path, with the path
  dynamics ``tau = A(s) s_dd + B(s) s_d^2 + C(s)`` and the crossing pole factored out
  (:mod:`crossing.nlp.path_model`; its statement :mod:`crossing.nlp.fixed_setup`, its
  graph :mod:`crossing.nlp.fixed_graph`);
* :mod:`crossing.nlp.symbolic`: the robot's CasADi twin, which the free path
  (:mod:`crossing.free_path`, the task motion itself) holds at its nodes;
* :mod:`crossing.nlp.effort_weights`: the per-actuator weights of the effort objective;
* :mod:`crossing.nlp.spline` (two-segment B-splines, Gauss nodes),
  :mod:`crossing.nlp.result` (typed IPOPT results, statuses, the limit refinement),
  :mod:`crossing.nlp.verification` (the re-verification by the core),
  :mod:`crossing.nlp.limits` (actuator and joint limits of sampled motions).

The planning method itself (options, warm start, messages) is
:mod:`crossing.methods.nlp`. Importing this package face does not import CasADi; the
transcription modules do.
"""

from __future__ import annotations

from crossing.nlp.limits import (
    joint_limit_violation,
    joint_position_bounds,
    limit_violations,
    path_joint_limits,
)
from crossing.nlp.path_model import MODEL_CACHE, PathDynamics, fit_path_dynamics, model_efforts
from crossing.nlp.spline import TwoSegmentLaw, TwoSegmentMotion, TwoSegmentSpline

__all__ = [
    "PathDynamics",
    "fit_path_dynamics",
    "model_efforts",
    "TwoSegmentSpline",
    "TwoSegmentLaw",
    "TwoSegmentMotion",
    "limit_violations",
    "joint_position_bounds",
    "joint_limit_violation",
    "path_joint_limits",
    "MODEL_CACHE",
]
