"""The free-path pipeline: :func:`plan_free`, top to bottom (``nlp.path = "free"``).

:func:`plan_free` runs five named steps, one module each:

1. warm start (:mod:`crossing.free_path.warm`): the fixed-path optimum of the same
   objective along the problem's line (or, ``path.kind = "free"``, a path through a
   locus point), as a task motion and joint states;
2. solve (:mod:`crossing.free_path.solve`): the transcription of
   :mod:`crossing.free_path.transcription`, inside a box around the warm path
   (deviation homotopy);
3. refine (same module, with the grid checks of
   :mod:`crossing.free_path.grid_checks`): effort bounds tightened where the core's
   samples exceed ``limits.*`` a little, intervals doubled where a limit or the locus is
   met between the nodes;
4. verify (:mod:`crossing.free_path.verify`): the Solution from the numeric core's
   samples, never from the NLP;
5. give way (same module): the line's own optimum is returned, with a warning, if it
   scores better (a safety net: the free NLP starts from it).
"""

from __future__ import annotations

import time
from collections import OrderedDict

import numpy as np

from crossing.errors import ProblemError
from crossing.free_path.nodes import EXPAND_MAX_NV, _fingerprint
from crossing.free_path.solve import BIG_TREE_INTERVALS, solve_and_refine
from crossing.free_path.statement import FreePathSetup
from crossing.free_path.verify import fail, no_worse_than, verified_solution
from crossing.free_path.warm import _checked_crossing_point, _checked_end, warm_start
from crossing.nlp.effort_weights import effort_weights
from crossing.nlp.symbolic import SymbolicMechanism
from crossing.path import ViaPath

__all__ = ["WALL_TIME", "plan_free"]

WALL_TIME = 600.0
"""IPOPT wall-time guard per solve [s]: past it the plan ends solver_failed and says so."""
_SYMBOLIC: OrderedDict = OrderedDict()


def _symbolic(mech, problem) -> tuple[SymbolicMechanism, str]:
    """The symbolic twin of ``mech`` and its digest, reused across plans of one robot.

    Keyed by the robot's description in the problem (name, parameters, the ``[robot]``
    table with a model file's path, the problem file) and checked against ``mech``
    (joints, actuation): every plan builds a new but equal mechanism, and the twin took
    0.01-0.04 s a plan to rebuild.
    """
    key = (
        problem.robot,
        repr(sorted(problem.robot_params.items())),
        repr(problem.data.get("robot")),
        problem.source,
    )
    hit = _SYMBOLIC.get(key)
    if hit is not None:
        old = hit[0].mech
        same = (
            old.name == mech.name
            and (old.nq, old.nv) == (mech.nq, mech.nv)
            and np.array_equal(old.actuated_indices, mech.actuated_indices)
            and np.array_equal(old.S, mech.S)
        )
        if same:
            _SYMBOLIC.move_to_end(key)
            return hit
    sm = SymbolicMechanism(mech)
    _SYMBOLIC[key] = (sm, _fingerprint(sm))
    while len(_SYMBOLIC) > 4:
        _SYMBOLIC.popitem(last=False)
    return _SYMBOLIC[key]


def _checked(problem, mech):
    """Refuse misuse in one line naming the key; the checked ``nlp.crossing_point``."""
    if not problem.nlp_enforce_crossing:
        raise ProblemError(
            "nlp.enforce_crossing = false is a fixed-path diagnostic (it shows the pole along "
            'the given line); use it with nlp.path = "fixed"',
            key="nlp.enforce_crossing",
        )
    point = None
    if problem.nlp_crossing_point is not None:
        point = _checked_crossing_point(mech, np.asarray(problem.nlp_crossing_point, float))
    ind_a = _checked_end(mech, problem.path_start, "path.start")
    ind_b = _checked_end(mech, problem.path_end, "path.end")
    if problem.path_kind == "free" and ind_a * ind_b > 0:
        raise ProblemError(
            f"path.kind = free: path.start = {np.asarray(problem.path_start).tolist()} and "
            f"path.end = {np.asarray(problem.path_end).tolist()} are in the same assembly "
            f"mode (Type 2 indicator {ind_a:.3g} and {ind_b:.3g}): a motion crossing the "
            "locus once ends in the other; move path.end across the locus",
            key="path.end",
            value=np.asarray(problem.path_end).tolist(),
        )
    return point


def _effort_weights(problem, warm) -> tuple[np.ndarray | None, str | None]:
    """The ``"effort"`` objective's (na,) weights and their source (else None, None).

    ``nlp.effort_weights`` or ``limits.effort`` when given; else those the fixed-path
    warm start decided from its own warm law's peaks (the same objective on the line and
    off it), or, when the warm start had none, the warm trajectory's peaks.
    """
    if problem.nlp_objective != "effort":
        return None, None
    given = problem.data["nlp"].get("effort_weights")
    ex = warm.solution.extra or {}
    peaks = warm.solution.trajectory.peak_effort
    if given is None and problem.effort_limit is None and ex.get("effort_weights") is not None:
        return np.asarray(ex["effort_weights"], float), str(ex["effort_weights_from"])
    return effort_weights(given, problem.effort_limit, peaks)


def _setup(problem, sm, warm, point) -> FreePathSetup:
    """The first solve's FreePathSetup from the problem and the warm start."""
    obj = problem.nlp_objective
    fixed_ts = obj != "time" and problem.crossing_time is not None
    n_total = int(problem.nlp_nodes)
    big = sm.nv > EXPAND_MAX_NV
    weights, _ = _effort_weights(problem, warm)
    return FreePathSetup(
        sm=sm,
        start=np.asarray(problem.path_start, float),
        end=np.asarray(problem.path_end, float),
        objective=obj,
        tf=warm.tf if obj == "time" else float(problem.duration),
        ts=problem.crossing_time if fixed_ts else None,
        ts_guess=warm.ts,
        crossing_speed=problem.crossing_speed if obj != "time" else None,
        effort_limit=problem.effort_limit,
        velocity_limit=problem.velocity_limit,
        n_intervals=min(n_total, BIG_TREE_INTERVALS) if big else n_total,
        warm_motion=warm.motion,
        warm_states=warm.states,
        crossing_point=point,
        max_wall_time=WALL_TIME,
        q_start=warm.q_start,
        q_end=warm.q_end,
        effort_weights=weights,
    )


def _line_optimum(problem, mech, warm, plan_fixed, coarse=False):
    """The line's own optimum of the objective, for the give-way rule.

    For ``time`` the true minimum time of the line (TOPP-RA), not the warm start's
    B-spline law; else the warm start itself (unless ``coarse``: solved at fewer nodes).
    """
    if problem.nlp_objective != "time" and not coarse:
        return warm.solution
    best = plan_fixed(problem.with_overrides({"nlp.path": "fixed"}), mech, warm.path)
    return best if best.found and best.status == "ok" else warm.solution


def plan_free(problem, mech, path, plan_fixed):
    """The ``nlp`` method with ``nlp.path = "free"`` (see the module docstring).

    Args:
        problem: the problem (``nlp.*``, ``limits.*``, ``timing.*``, ``path.*``).
        mech: its mechanism.
        path: the problem's path x(s) (the line).
        plan_fixed: the fixed-path planner (``plan_fixed(problem, mech, path, *,
            time_optimal=True)`` -> Solution): the warm start and the give-way reference.
    """
    point = _checked(problem, mech)
    obj = problem.nlp_objective
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    # big trees start at BIG_TREE_INTERVALS intervals, from a warm law as coarse (measured
    # on the PAMINSA, min peak: from the 40-node law, whose start has a jerk of 1.7e3 m/s^3,
    # 892 iterations and refused; from the 8-node law 20 + 25 iterations, converged)
    coarse = mech.nv > EXPAND_MAX_NV and int(problem.nlp_nodes) > BIG_TREE_INTERVALS
    warm_pb = problem.with_overrides({"nlp.nodes": BIG_TREE_INTERVALS}) if coarse else problem
    warm = warm_start(warm_pb, mech, path, point, plan_fixed)  # step 1
    timings["warm_start"] = time.perf_counter() - t0
    extra: dict = {"objective": obj, "path": "free", "warm_start": warm.name}
    if isinstance(warm.path, ViaPath):
        extra["warm_path_via"] = np.asarray(warm.path.via).tolist()
    if warm.name is None:
        ws = warm.solution
        return fail(
            ws.status,
            f"nlp ({obj}, free path): no warm start: the fixed-path NLP failed ({ws.message})",
            ws.analysis,
            ws.crossing_time,
            timings,
            extra,
        )
    t0 = time.perf_counter()
    sm, fingerprint = _symbolic(mech, problem)
    timings["symbolic"] = time.perf_counter() - t0
    setup = _setup(problem, sm, warm, point)
    if setup.effort_weights is not None:
        extra["effort_weights"] = setup.effort_weights.tolist()
        extra["effort_weights_from"] = _effort_weights(problem, warm)[1]
    q_ref = warm.q_start
    out = solve_and_refine(problem, mech, setup, q_ref, fingerprint)  # steps 2 and 3
    sol = verified_solution(problem, mech, out, warm, extra, timings, WALL_TIME)  # step 4
    if not sol.found:
        return sol
    t0 = time.perf_counter()
    best = _line_optimum(problem, mech, warm, plan_fixed, coarse)
    timings["line_optimum"] = time.perf_counter() - t0
    return no_worse_than(sol, best, problem)  # step 5
