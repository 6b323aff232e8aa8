"""The free path's warm start: a fixed-path optimum, along the line or a via path.

Step 1 of :func:`crossing.free_path.pipeline.plan_free` (:func:`warm_start`): the
fixed-path NLP's optimum of the same objective (its own B-spline law, which the free
transcription represents: the free NLP starts from a motion it can hold), as the task
motion ``x(t)`` and the joint states at any instant.

The line is used unless ``path.kind = "free"`` and the line does not serve (it leaves
the workspace, meets the locus more than once, or its fixed-path NLP fails); then the
warm path is a parabola from ``path.start`` through a locus point
(``nlp.crossing_point``, or the ones nearest the chord's midpoint) to ``path.end``
(:class:`crossing.path.ViaPath`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from crossing.errors import CrossingError, NotSingularError, ProblemError, UnreachablePoseError
from crossing.free_path.rows import CROSSING_POINT_SINGULAR
from crossing.kinematics import motion_state, solve_pose
from crossing.path import LinePath, ViaPath
from crossing.singularity import type2_indicator


def _checked_crossing_point(mech, point: np.ndarray) -> np.ndarray:
    """``nlp.crossing_point`` if it is a reachable pose on the Type 2 locus, else raise."""
    kin = solve_pose(mech, point)  # UnreachablePoseError names the pose and the fix
    ind = type2_indicator(mech, kin)
    if abs(ind) > CROSSING_POINT_SINGULAR:
        raise NotSingularError(
            f"nlp.crossing_point = {point.tolist()} is not on the Type 2 locus (indicator "
            f"{ind:.3g}, singular below {CROSSING_POINT_SINGULAR:g}); give a point of the "
            "locus (`crossing check` prints where a line meets it) or set it to none",
            point=point.tolist(),
            indicator=ind,
        )
    return point


END_SINGULAR = 1e-3
"""Smallest |Type 2 indicator| (inverse condition number) accepted at ``path.start`` and
``path.end``: at rest on the locus the efforts are unbounded."""


def _checked_end(mech, pose, key: str) -> float:
    """Refuse a rest pose that is unreachable, out of limits or on the Type 2 locus.

    Returns:
        The pose's Type 2 indicator (its sign: the assembly mode).
    """
    pose = np.asarray(pose, float)
    try:
        kin = solve_pose(mech, pose)
    except UnreachablePoseError as e:
        raise ProblemError(f"{key}: {e}", key=key, value=pose.tolist()) from None
    ind = type2_indicator(mech, kin)
    if abs(ind) < END_SINGULAR:
        raise ProblemError(
            f"{key} = {pose.tolist()} is on the Type 2 locus (indicator {ind:.3g}, below "
            f"{END_SINGULAR:g}): at rest there the efforts are unbounded; move {key} off "
            "the locus (`crossing check` prints where the line meets it)",
            key=key,
            value=pose.tolist(),
        )
    return ind


VIA_RAYS = 16
"""Directions (in each plane of the chord and another task axis) searched from the
chord's midpoint for a locus point when the line does not serve as the warm start."""
VIA_STEPS = 40
"""Samples along each ray, up to one chord length from the midpoint."""


def _crosses_once(mech, path) -> bool:
    """Whether ``path`` stays reachable and meets the Type 2 locus exactly once."""
    from crossing.analysis import scan_path

    try:
        return len(scan_path(mech, path, 101).crossings) == 1
    except (CrossingError, ValueError):
        return False


def _locus_points(mech, start: np.ndarray, end: np.ndarray) -> list[np.ndarray]:
    """Reachable points of the Type 2 locus near the chord's midpoint, nearest first.

    Along rays from the midpoint (:data:`VIA_RAYS` directions in each plane spanned by
    the chord and one other task axis, up to one chord length), the first sign change of
    the Type 2 indicator over reachable poses, refined by Brent's method.
    """
    from crossing.roots import brentq  # scipy.optimize.brentq, bit for bit, without its import

    mid, d = 0.5 * (start + end), end - start
    length = float(np.linalg.norm(d))
    u = d / length
    dirs = []
    for axis in np.eye(len(d)):
        w = axis - (axis @ u) * u
        if np.linalg.norm(w) < 1e-9:
            continue
        w /= np.linalg.norm(w)
        for a in np.linspace(0.0, 2 * np.pi, VIA_RAYS, endpoint=False):
            dirs.append(np.cos(a) * w + np.sin(a) * u)
    found: list[tuple[float, np.ndarray]] = []
    radii = np.linspace(0.0, length, VIA_STEPS + 1)[1:]
    for v in dirs:
        prev = None
        for r in radii:
            try:
                kin = solve_pose(mech, mid + r * v)
            except UnreachablePoseError:
                break
            ind = type2_indicator(mech, kin)
            if prev is not None and prev[1] * ind < 0:

                def f(rr, q0=kin.q, v=v):
                    return type2_indicator(mech, solve_pose(mech, mid + rr * v, q0))

                try:
                    root = brentq(f, prev[0], r, xtol=1e-12)
                except (CrossingError, ValueError):
                    break
                found.append((root, mid + root * v))
                break
            prev = (r, ind)
    found.sort(key=lambda rp: rp[0])
    return [p for _, p in found]


def _via_paths(mech, start, end, point):
    """Paths start -> locus point -> end meeting the locus once (a generator).

    Through ``point`` (``nlp.crossing_point``) first when given, then the locus points
    nearest the chord's midpoint (:func:`_locus_points`).
    """
    if point is not None:
        via = ViaPath(start, np.asarray(point, float), end)
        if _crosses_once(mech, via):
            yield via
    for p in _locus_points(mech, start, end):
        via = ViaPath(start, np.asarray(p, float), end)
        if _crosses_once(mech, via):
            yield via


VIA_TRIES = 3
"""Paths through locus points tried for the warm start (``path.kind = "free"``)."""


def _free_kind_warm(problem, mech, chord, point, plan_fixed):
    """``(path, warm, name)``: the warm start of ``path.kind = "free"``.

    The straight line when it stays reachable, meets the locus once and its fixed-path
    NLP succeeds; else the first of :data:`VIA_TRIES` paths through a locus point
    (:func:`_via_paths`) whose fixed-path NLP succeeds.

    Raises:
        ProblemError: no path through a reachable locus point exists (names
            ``nlp.crossing_point``, which picks one).
    """
    last = None
    if _crosses_once(mech, chord):
        last = (chord, *_warm_fixed(problem, mech, chord, plan_fixed))
        if last[2] is not None:
            return last
    start, end = chord.start, chord.end
    for k, via in enumerate(_via_paths(mech, start, end, point)):
        if k >= VIA_TRIES:
            break
        try:
            last = (via, *_warm_fixed(problem, mech, via, plan_fixed))
        except CrossingError:
            continue
        if last[2] is not None:
            return last
    if last is None:
        raise ProblemError(
            f"path.kind = free: no path from path.start = {start.tolist()} through a "
            f"reachable point of the Type 2 locus to path.end = {end.tolist()} was found "
            "for the warm start; give nlp.crossing_point (a locus point between them)",
            key="nlp.crossing_point",
        )
    return last


def _warm_fixed(problem, mech, path, plan_fixed):
    """Fixed-path NLP solution for the warm start (same objective, then plain effort).

    Its own B-spline law even for ``time`` (``time_optimal=False``): measured on the
    five-bar under 0.3435 N m, the free NLP started from the TOPP-RA law of the line
    (bang-bang, which the free path's C3 spline cannot hold) stops at 1.5865 s, from the
    B-spline law at 1.5341 s. ``plan_fixed``: see :func:`warm_start`.
    """
    fixed_pb = problem.with_overrides({"nlp.path": "fixed"})
    sol = plan_fixed(fixed_pb, mech, path, time_optimal=False)  # the NLP's own spline law
    if sol.found and sol.status == "ok":
        return sol, f"fixed-path nlp ({problem.nlp_objective})"
    relaxed = fixed_pb.with_overrides(
        {"nlp.objective": "effort", "limits.effort": None, "limits.velocity": None}
    )
    sol2 = plan_fixed(relaxed, mech, path)
    if sol2.found and sol2.status == "ok":
        return sol2, "fixed-path nlp (effort, no limits)"
    return sol, None


def line_motion(path, law, nt: int):
    """``x(t, k)`` (k = 0..3) of a timing law along a path (a line or a parabola).

    Both have a zero third derivative in ``s``, so the task jerk is
    ``x_s s_ddd + 3 x_ss s_d s_dd``. ``t`` scalar -> (nt,), (M,) -> (M, nt).
    """

    def motion(t, k):
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        s = np.atleast_1d(np.asarray(law(tt, 0), float))
        if k == 0:
            out = _along(path, s, nt)
        else:
            tan, cur = _along(path.tangent, s, nt), _along(path.curvature, s, nt)
            sd = [np.atleast_1d(np.asarray(law(tt, j), float))[:, None] for j in (1, 2, 3)[:k]]
            if k == 1:
                out = tan * sd[0]
            elif k == 2:
                out = tan * sd[1] + cur * sd[0] ** 2
            else:
                out = tan * sd[2] + 3.0 * cur * sd[0] * sd[1]
        return out[0] if scalar else out

    return motion


def _along(fn, s: np.ndarray, nt: int) -> np.ndarray:
    """(M, nt) values of ``fn(s)`` at (M,) ``s``: a path, its tangent or its curvature.

    The paths here (:class:`LinePath`, :class:`ViaPath`) take arrays of ``s``; a line's
    tangent and curvature do not depend on ``s`` ((nt,), broadcast).
    """
    if isinstance(fn, LinePath):
        return fn.start[None, :] + s[:, None] * (fn.end - fn.start)[None, :]
    v = np.asarray(fn(s), float)
    return np.broadcast_to(v, (s.size, nt)) if v.ndim == 1 else v.reshape(s.size, nt)


@dataclass
class WarmStart:
    """What the free NLP starts from (step 1 of the free-path plan).

    Attributes:
        path: the warm path (the problem's line or a :class:`ViaPath`).
        solution: the fixed-path Solution it came from (its analysis is reported when
            the free NLP fails; it is the line's optimum the result is compared with).
        name: how it was obtained (None: no warm start: ``solution`` says why).
        law: its timing law ``s(t)``; tf, ts: its duration and crossing instant [s].
        motion: ``x(t, k)`` of the warm law along the path (:func:`line_motion`).
        states: ``state_at(t)`` core motion states, each solved from the nearest sample
            of the verified warm trajectory (its assembly and working mode).
        q_start, q_end: (nq,) rest configurations at t = 0 and tf (None: unknown).
    """

    path: Any
    solution: Any
    name: str | None
    law: Any = None
    tf: float = float("nan")
    ts: float = float("nan")
    motion: Any = None
    states: Any = None
    q_start: np.ndarray | None = None
    q_end: np.ndarray | None = None


def warm_start(problem, mech, line, point, plan_fixed) -> WarmStart:
    """The free NLP's warm start (see the module docstring).

    Args:
        problem: the problem (its ``nlp.crossing_point`` is ignored here: the warm path
            need not cross there).
        mech: its mechanism.
        line: the problem's path (used unless ``path.kind = "free"`` finds another).
        point: (nt,) the checked ``nlp.crossing_point`` or None (picks the via path).
        plan_fixed: the fixed-path planner, ``plan_fixed(problem, mech, path, *,
            time_optimal)`` -> Solution (:func:`crossing.methods._nlp_fixed.plan_fixed`,
            handed down by the ``nlp`` method: this package sits below the methods).
    """
    warm_pb = problem.with_overrides({"nlp.crossing_point": None})
    if problem.path_kind == "free":
        start, end = np.asarray(problem.path_start, float), np.asarray(problem.path_end, float)
        line, sol, name = _free_kind_warm(warm_pb, mech, LinePath(start, end), point, plan_fixed)
    else:
        sol, name = _warm_fixed(warm_pb, mech, line, plan_fixed)
    if name is None:
        return WarmStart(line, sol, None)
    tr = sol.trajectory
    nt = len(problem.path_start)
    guide = None if tr is None else (tr.t, tr.q_full)
    return WarmStart(
        path=line,
        solution=sol,
        name=name,
        law=sol.law,
        tf=float(sol.extra["tf"]),
        ts=float(sol.extra["ts"]),
        motion=line_motion(line, sol.law, nt),
        states=warm_states_from(mech, line, sol.law, guide),
        q_start=None if tr is None else tr.q_full[0],
        q_end=None if tr is None else tr.q_full[-1],
    )


def warm_states_from(mech, path, law, guide=None):
    """``state_at(t)`` of a law along a path (core motion states).

    Args:
        mech: the mechanism.
        path: ``x(s)`` (a line or a :class:`~crossing.path.TimedPath`).
        law: ``law(t, order)``: ``s(t)`` and its derivatives.
        guide: ``(t (N,), q (N, nq))`` a sampled motion in the wanted assembly and working
            mode (e.g. the verified warm start): each solve starts from its nearest
            sample. Without it, from the previous call's solution (continuation: fine for
            small steps only, a large one may land in another mode).
    """
    cache = {"q": None}
    gt, gq = (None, None) if guide is None else (np.asarray(guide[0]), np.asarray(guide[1]))

    def state_at(t: float):
        x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        q0 = cache["q"] if gt is None else gq[int(np.argmin(np.abs(gt - t)))]
        st = motion_state(mech, x, xd, xdd, q0, check_workspace=False)
        cache["q"] = st.q
        return st

    return state_at
