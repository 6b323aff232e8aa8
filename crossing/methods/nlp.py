"""``nlp``: CasADi/IPOPT planning that enforces the crossing condition.

Level (a), ``nlp.path = "fixed"`` (:mod:`crossing.methods._nlp_fixed`): the timing
``s(t)`` along the problem's path is optimised (:mod:`crossing.nlp.fixed`). Objectives
(``nlp.objective``): ``"effort"`` (integral of sum tau^2), ``"peak"`` (min max |tau|
over actuators and time, epigraph), ``"time"`` (min tf under ``limits.effort``;
``timing.duration`` / ``timing.crossing_time`` are the initial guess and
``timing.crossing_time`` / ``timing.crossing_speed`` are freed, which the solution
says in a warning). For ``"effort"`` and ``"peak"``, ``timing.crossing_time`` and
``timing.crossing_speed`` are kept when given and are decision variables when unset.

Level (b), ``nlp.path = "free"``: the task motion itself is optimised by the free-path
pipeline (:mod:`crossing.free_path`: warm start, transcription, solve and refine,
verify), warm-started from level (a), which this adapter hands it.

Joint positions along a fixed path do not depend on the timing: a path that leaves the
finite joint limits of the Pinocchio model is refused before any NLP is built. Every
result is re-verified by the core on the problem's sample grid (numeric Pinocchio, the
finite limit at ts): ``extra["max_violation"]`` and ``crossing_residual`` never come
from the NLP.
"""

from __future__ import annotations

from crossing.methods._nlp_fixed import NlpOptions, options, plan_fixed
from crossing.methods.base import Method
from crossing.solution import Solution

__all__ = ["METHOD", "NlpOptions", "options", "plan"]


def plan(problem, mech, path) -> Solution:
    """The ``nlp`` method: the fixed path, or the free path when ``nlp.path = "free"``."""
    o = options(problem)
    if o.path == "free":
        from crossing.free_path.pipeline import plan_free  # CasADi's SX twin of the robot

        # the fixed-path planner is the free path's warm start and its give-way reference
        return plan_free(problem, mech, path, plan_fixed)
    return plan_fixed(problem, mech, path)


METHOD = Method(
    name="nlp",
    summary="CasADi/IPOPT optimum (effort, peak or time) through the crossing",
    options=options,
    plan=plan,
    plans_limits=True,
)
