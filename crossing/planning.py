"""plan(problem, method) -> Solution: the polynomial planners and the method registry.

Methods:
    polynomial: single 8th-order s(t) meeting the crossing condition (thesis 5.29-5.38).
    piecewise:  two 6th-order pieces joined at ts, C3 there (thesis 5.59-5.60).
    quintic:    naive rest-to-rest 5th-order law (thesis 5.39/5.63), for contrast: it
                ignores the condition, so the efforts are unbounded near the crossing.
Every law is checked after it is built (reachable everywhere, monotone, meets the
locus only at the planned instant) and an invalid one is refused with a status.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing.analysis import CrossingAnalysis, analyse_crossing
from crossing.dynamics import crossing_residual, efforts, efforts_limit
from crossing.errors import CrossingError, ProblemError, UnreachablePoseError
from crossing.kinematics import MotionState, motion_state, solve_pose
from crossing.mechanism import ClosedLoopMechanism
from crossing.path import LinePath
from crossing.singularity import find_sign_changes, type2_indicator
from crossing.timing import (
    eighth_order_crossing_law,
    piecewise_crossing_law,
    rest_to_rest_quintic,
)
from crossing.trajectory import Trajectory

__all__ = [
    "Solution",
    "plan",
    "METHODS",
    "sample_law",
    "build_mechanism",
    "law_remarks",
    "locus_times",
    "residual_of_law",
    "refused",
    "sampled_solution",
]


@dataclass
class Solution:
    """Outcome of a planning method.

    Attributes:
        found: a trajectory was produced (it may still violate the crossing condition:
            see ``status``).
        status: "ok", "crossing_violated" (efforts unbounded near the crossing: quintic),
            "invalid_motion" (the law was refused), "infeasible", "solver_failed".
        message: one line for humans.
        method: the method name.
        trajectory: the sampled motion (None when refused).
        analysis: the crossing analysis (None when no crossing is involved).
        crossing_time: planned crossing instant [s].
        crossing_residual: ``n . RNEA`` at the crossing, recomputed on the sampled
            motion [N or N m] (0 up to round-off for consistent laws).
        locus_times: instants at which the sampled motion meets the Type 2 locus [s].
        law: the timing law s(t).
        timings: wall-clock seconds per stage.
        warnings: non-fatal remarks.
        extra: method-specific results (e.g. NLP statistics).
    """

    found: bool
    status: str
    message: str
    method: str
    trajectory: Trajectory | None = None
    analysis: CrossingAnalysis | None = None
    crossing_time: float | None = None
    crossing_residual: float | None = None
    locus_times: list[float] = field(default_factory=list)
    law: Any = None
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def build_mechanism(problem) -> ClosedLoopMechanism:
    """The robot model of ``problem`` (robot registry + robot parameters)."""
    return problem.robot_spec().build(problem.robot_params)


def _check_end_poses(mech: ClosedLoopMechanism, path: LinePath) -> None:
    for label, x in (("path.start", path.start), ("path.end", path.end)):
        try:
            solve_pose(mech, x)
        except UnreachablePoseError as e:
            raise UnreachablePoseError(f"{label}: {e}", key=label, x=x) from None


def sample_law(
    mech: ClosedLoopMechanism,
    path: LinePath,
    law: Callable[..., Any],
    times: np.ndarray,
    crossing_time: float | None = None,
) -> Trajectory:
    """Sample ``x(s(t))`` on ``times``: joint motion, efforts and the Type 2 indicator.

    At ``crossing_time`` (which must be one of ``times``) the efforts are the finite
    limit of :func:`efforts_limit`; elsewhere the direct solve through the closure.

    Raises:
        UnreachablePoseError: a sample is outside the workspace (message names t and s).
    """
    n = len(times)
    s, sd, sdd = law(times, 0), law(times, 1), law(times, 2)
    states: list[MotionState] = []
    q = None
    for k in range(n):
        x, xd, xdd = path.motion(s[k], sd[k], sdd[k])
        try:
            st = motion_state(mech, x, xd, xdd, q)
        except UnreachablePoseError as e:
            raise UnreachablePoseError(
                f"at t = {times[k]:.6g} s (s = {s[k]:.6g}): {e}", t=times[k], s=s[k]
            ) from None
        q = st.q
        states.append(st)

    def state_at(t: float) -> MotionState:
        k = int(np.argmin(np.abs(times - t)))
        x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        return motion_state(mech, x, xd, xdd, states[k].q, check_workspace=False)

    tau = np.zeros((n, mech.n_act))
    cidx = None
    for k, st in enumerate(states):
        if crossing_time is not None and times[k] == crossing_time:
            eff, _ = efforts_limit(mech, state_at, crossing_time)
            cidx = k
        else:
            eff = efforts(mech, st)
        tau[k] = eff.tau
    ai = mech.actuated_indices
    qf = np.array([st.q for st in states])
    return Trajectory(
        robot=mech.name,
        task_names=tuple(mech.task_names),
        actuator_names=tuple(mech.actuator_names),
        effort_units=tuple(mech.effort_units),
        t=np.asarray(times, float),
        s=s,
        s_d=sd,
        s_dd=sdd,
        x=np.array([st.x for st in states]),
        xd=np.array([st.xd for st in states]),
        xdd=np.array([st.xdd for st in states]),
        q=qf[:, ai],
        qd=np.array([st.qd for st in states])[:, ai],
        qdd=np.array([st.qdd for st in states])[:, ai],
        tau=tau,
        type2=np.array([type2_indicator(mech, st.kin) for st in states]),
        q_full=qf,
        crossing_index=cidx,
    )


def law_remarks(
    mech: ClosedLoopMechanism,
    path: LinePath,
    law: Callable[..., Any],
    t0: float,
    tf: float,
    n: int = 2001,
) -> tuple[list[str], str | None]:
    """(warnings, refusal) for a timing law ``s(t)`` on ``[t0, tf]`` [s].

    ``law(t, order)`` gives ``d^order s / dt^order`` [1/s^order] at the (n,) times ``t``;
    it is checked on ``n`` uniform times. Leaving [0, 1] or going backwards is a warning
    (a string of the list) while the poses stay reachable (a line extends beyond its
    ends); an unreachable extreme pose is a refusal (the second item, else None).
    """
    tt = np.linspace(t0, tf, n)
    s, sd = law(tt, 0), law(tt, 1)
    notes: list[str] = []
    tol = 1e-9
    for k in (int(np.argmin(s)), int(np.argmax(s))):
        try:
            solve_pose(mech, path(s[k]))
        except UnreachablePoseError as e:
            return notes, f"the law reaches s = {s[k]:.4g} at t = {tt[k]:.4g} s: {e}"
    if np.min(s) < -tol or np.max(s) > 1 + tol:
        k = int(np.argmin(s)) if np.min(s) < -tol else int(np.argmax(s))
        notes.append(
            f"the law leaves the segment [0, 1] of the path: s = {s[k]:.4g} at t = {tt[k]:.4g} s"
            " (the poses stay reachable)"
        )
    if np.min(sd) < -tol * max(1.0, np.max(np.abs(sd))):
        k = int(np.argmin(sd))
        notes.append(f"the law runs backwards: s_d = {sd[k]:.4g} 1/s at t = {tt[k]:.4g} s")
    return notes, None


def locus_times(
    mech: ClosedLoopMechanism, path: LinePath, law: Callable[..., Any], traj: Trajectory
) -> list[float]:
    """Instants [s] at which the sampled motion ``traj`` of ``law`` meets the Type 2 locus.

    Sign changes of ``traj.type2`` (N,) between samples, refined by root-finding the
    indicator of the pose ``path(law(t))`` (to 1e-12 s); the planned crossing sample
    (``traj.crossing_index``) counts as a zero.
    """
    t = traj.t

    def f(tk: float) -> float:
        k = int(np.clip(np.searchsorted(t, tk), 1, len(t) - 1))
        kin = solve_pose(mech, path(float(law(tk, 0))), traj.q_full[k - 1], check_workspace=False)
        return type2_indicator(mech, kin)

    vals = traj.type2.copy()
    if traj.crossing_index is not None:
        vals[traj.crossing_index] = 0.0
    return find_sign_changes(f, t, vals, xtol=1e-12)


def refused(
    method: str,
    status: str,
    message: str,
    *,
    analysis: CrossingAnalysis | None = None,
    crossing_time: float | None = None,
    law: Any = None,
    timings: dict[str, float] | None = None,
    extra: dict[str, Any] | None = None,
) -> Solution:
    """A :class:`Solution` with ``found=False`` and no trajectory (refused law, failed solve).

    ``timings`` and ``extra`` are kept by reference (the caller may still add to them).
    """
    return Solution(
        found=False,
        status=status,
        message=message,
        method=method,
        analysis=analysis,
        crossing_time=crossing_time,
        law=law,
        timings={} if timings is None else timings,
        extra={} if extra is None else extra,
    )


def sampled_solution(
    method: str,
    message: str,
    traj: Trajectory,
    *,
    law: Any,
    analysis: CrossingAnalysis | None,
    crossing_time: float,
    crossing_residual: float | None,
    locus: list[float],
    timings: dict[str, float],
    warnings: list[str],
    refusal: str,
    status: str = "ok",
    extra: dict[str, Any] | None = None,
) -> Solution:
    """The found :class:`Solution` of a sampled law through the crossing at ``crossing_time``.

    Refused instead (``found=False``, ``"invalid_motion"``, no trajectory, the message
    ``refusal`` + the instants) when the motion meets the Type 2 locus at another instant
    of ``locus`` [s] (farther than 1e-6 max(1, tf) from ``crossing_time``).
    """
    sol = Solution(
        found=True,
        status=status,
        message=message,
        method=method,
        trajectory=traj,
        analysis=analysis,
        crossing_time=crossing_time,
        crossing_residual=crossing_residual,
        locus_times=locus,
        law=law,
        timings=timings,
        warnings=warnings,
        extra={} if extra is None else extra,
    )
    tol = 1e-6 * max(1.0, float(traj.t[-1]))
    others = [t for t in locus if abs(t - crossing_time) > tol]
    if others:
        sol.found, sol.status, sol.trajectory = False, "invalid_motion", None
        sol.message = (
            f"{refusal}the motion meets the Type 2 locus at t = "
            + ", ".join(f"{t:.6g}" for t in others)
            + f" s besides the planned ts = {crossing_time:.6g} s; change the timing"
        )
    return sol


def residual_of_law(
    mech: ClosedLoopMechanism,
    path: LinePath,
    law: Callable[..., Any],
    t: float,
    q_guess: np.ndarray | None = None,
) -> float:
    """``n . RNEA`` (``t_s . W_p``) of the motion ``path(law(t))`` at the instant ``t`` [s].

    ``q_guess``: (nq,) joint positions near the pose (closure solve start), e.g. the
    nearest sample's ``q_full``. Returns N or N m (0 when the crossing condition holds).
    """
    x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
    st = motion_state(mech, x, xd, xdd, q_guess, check_workspace=False)
    return float(crossing_residual(mech, st.kin, st.qd, st.qdd))


def _grid(tf: float, samples: int, include: float | None) -> np.ndarray:
    t = np.linspace(0.0, tf, samples)
    if include is not None:
        t = np.unique(np.concatenate([t, [include]]))
    return t


def _crossing_plan(problem, mech, path, kind: str) -> Solution:
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    tf, ts, sd = problem.duration, problem.crossing_time, problem.crossing_speed
    if ts is None or sd is None:
        raise ProblemError(
            f"--method {kind} needs timing.crossing_time and timing.crossing_speed; set them "
            "(e.g. --set timing.crossing_time=1 --set timing.crossing_speed=1) or use "
            "--method quintic",
        )
    ana = analyse_crossing(mech, path, sd)
    timings["analysis"] = time.perf_counter() - t0
    if kind == "polynomial":
        law = eighth_order_crossing_law(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, ana.s_dd)
    else:
        law = piecewise_crossing_law(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, ana.s_dd)
    kw = {"analysis": ana, "crossing_time": ts, "law": law, "timings": timings}
    notes, bad = law_remarks(mech, path, law, 0.0, tf)
    if bad:
        return refused(
            kind,
            "invalid_motion",
            f"{kind} law refused: {bad}; the crossing condition needs s_dd(ts) = "
            f"{ana.s_dd:.6g} 1/s^2 for s_d(ts) = {sd:g} 1/s: change timing.crossing_speed, "
            "timing.crossing_time or timing.duration, or try another --method",
            **kw,
        )
    t1 = time.perf_counter()
    times = _grid(tf, problem.samples, ts)
    try:
        traj = sample_law(mech, path, law, times, crossing_time=ts)
    except UnreachablePoseError as e:
        return refused(kind, "invalid_motion", f"{kind} law refused: {e}", **kw)
    timings["sampling"] = time.perf_counter() - t1
    locus = locus_times(mech, path, law, traj)
    residual = _residual_at(mech, traj, traj.crossing_index)
    return sampled_solution(
        kind,
        f"{kind}: crosses the Type 2 locus at t = {ts:g} s (s* = {ana.s_star:.9g}), "
        f"peak |tau| = " + ", ".join(f"{v:.4g}" for v in traj.peak_effort),
        traj,
        crossing_residual=residual,
        locus=locus,
        warnings=notes,
        refusal=f"{kind} law refused: ",
        **kw,
    )


def _residual_at(mech, traj: Trajectory, k: int | None) -> float | None:
    from crossing.kinematics import joint_acceleration, joint_velocity

    if k is None:
        return None
    kin = solve_pose(mech, traj.x[k], traj.q_full[k], check_workspace=False)
    qd = joint_velocity(kin, traj.xd[k])
    qdd = joint_acceleration(mech, kin, qd, traj.xdd[k])
    return crossing_residual(mech, kin, qd, qdd)


def _quintic_plan(problem, mech, path) -> Solution:
    timings: dict[str, float] = {}
    tf = problem.duration
    law = rest_to_rest_quintic(0.0, tf, 0.0, 1.0)
    t0 = time.perf_counter()
    ana = None
    try:
        ana = analyse_crossing(mech, path, None)
    except CrossingError:
        ana = None
    timings["analysis"] = time.perf_counter() - t0
    times = _grid(tf, problem.samples, None)
    tc = None
    if ana is not None:
        from scipy.optimize import brentq

        tc = float(brentq(lambda t: float(law(t, 0)) - ana.s_star, 0.0, tf, xtol=1e-14))
        # never sample exactly at the pole
        close = np.abs(times - tc) < 1e-9 * max(1.0, tf)
        if np.any(close):
            dt = times[1] - times[0]
            times[close] = tc - 0.5 * dt
    t1 = time.perf_counter()
    traj = sample_law(mech, path, law, times)
    timings["sampling"] = time.perf_counter() - t1
    if ana is None:
        return Solution(
            found=True,
            status="ok",
            method="quintic",
            trajectory=traj,
            law=law,
            message="quintic: rest-to-rest, the path does not meet the Type 2 locus",
            timings=timings,
        )
    # residual at the crossing instant of the quintic
    k = int(np.argmin(np.abs(times - tc)))
    res = residual_of_law(mech, path, law, tc, traj.q_full[k])
    locus = locus_times(mech, path, law, traj)
    return Solution(
        found=True,
        status="crossing_violated",
        message=(
            f"quintic: crossing condition violated at t = {tc:.6g} s (t_s.W_p = {res:.4g}): "
            f"efforts are unbounded near the crossing (~1/|t - {tc:.4g}|; peak sampled "
            f"|tau| = {np.max(traj.peak_effort):.4g}); use --method polynomial or piecewise"
        ),
        method="quintic",
        trajectory=traj,
        analysis=ana,
        crossing_time=tc,
        crossing_residual=res,
        locus_times=locus,
        law=law,
        timings=timings,
    )


def _method_polynomial(problem, mech, path):
    return _crossing_plan(problem, mech, path, "polynomial")


def _method_piecewise(problem, mech, path):
    return _crossing_plan(problem, mech, path, "piecewise")


def _method_quintic(problem, mech, path):
    return _quintic_plan(problem, mech, path)


METHODS: dict[str, Callable[..., Solution]] = {
    "polynomial": _method_polynomial,
    "piecewise": _method_piecewise,
    "quintic": _method_quintic,
}


def plan(problem, method: str | None = None) -> Solution:
    """Plan ``problem`` with ``method`` (default: the problem's ``plan.method``).

    Raises only on misuse (``CrossingError`` subclasses: unreachable start/end, a path
    that never meets the locus for a crossing method, bad settings); numerical failure
    and refused laws come back as a :class:`Solution` with ``found=False``.
    """
    method = method or problem.method
    if "nlp" not in METHODS:
        import crossing.nlp  # noqa: F401  (registers METHODS["nlp"])
    if method not in METHODS:
        raise ProblemError(
            f"unknown method {method!r}; choose one of: {', '.join(sorted(METHODS))}",
            method=method,
        )
    t0 = time.perf_counter()
    mech = build_mechanism(problem)
    path = LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))
    _check_end_poses(mech, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        sol = METHODS[method](problem, mech, path)
    sol.timings["total"] = time.perf_counter() - t0
    if method != "nlp" and sol.trajectory is not None:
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
                "--method nlp plans against the limits"
            )
    return out
