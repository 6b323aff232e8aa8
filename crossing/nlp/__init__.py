"""``--method nlp``: CasADi/IPOPT planner that enforces the crossing condition.

Importing this package registers ``crossing.planning.METHODS["nlp"] = plan_nlp``.

Level (a), ``nlp.path = "fixed"``: the timing ``s(t)`` along the problem's path is
optimised (:mod:`crossing.nlp.fixed`), with the path dynamics decomposed exactly as
``tau = A(s) s_dd + B(s) s_d^2 + C(s)`` and the crossing pole factored out
(:mod:`crossing.nlp.path_model`). Objectives (``nlp.objective``): ``"effort"``
(integral of sum tau^2), ``"peak"`` (min max |tau| over actuators and time, epigraph),
``"time"`` (min tf under ``limits.effort``; ``timing.duration`` /
``timing.crossing_time`` are the initial guess). For ``"effort"`` and ``"peak"``,
``timing.crossing_time`` and ``timing.crossing_speed`` are kept when given and are
decision variables when unset (``none``).

Joint positions along a fixed path do not depend on the timing: a path that leaves the
finite joint limits of the Pinocchio model (``model.lowerPositionLimit`` /
``upperPositionLimit``) is refused before any NLP is built.

Every result is re-verified by the core on the problem's sample grid (numeric
Pinocchio, the finite limit at ts): ``extra["max_violation"]`` and
``crossing_residual`` never come from the NLP. The path-dynamics model and the built
NLPs are cached for the process (:data:`MODEL_CACHE`, :data:`crossing.nlp.fixed.SOLVER_CACHE`).
"""

from __future__ import annotations

import time

import numpy as np

from crossing import planning
from crossing.analysis import analyse_crossing
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.nlp.fixed import FixedPathSetup, solve_fixed_path
from crossing.nlp.path_model import PathDynamics, fit_path_dynamics
from crossing.nlp.spline import TwoSegmentLaw
from crossing.planning import Solution, refused, residual_of_law, sample_law, sampled_solution
from crossing.timing import (
    eighth_order_crossing_law,
    piecewise_crossing_law,
    rest_to_rest_quintic,
)

__all__ = [
    "plan_nlp",
    "PathDynamics",
    "fit_path_dynamics",
    "TwoSegmentLaw",
    "limit_violations",
    "joint_position_bounds",
    "joint_limit_violation",
    "MODEL_CACHE",
]

_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = ("Infeasible_Problem_Detected",)
CHEB_DEGREE = 40
"""Fitted degree of the Chebyshev path-dynamics model, truncated by ``CHEB_RTOL``."""
CHEB_RTOL = 1e-8
"""Truncation tolerance of the model (relative to each block's largest coefficient)."""
REFINE_MAX = 3
"""Re-solves with tightened bounds when the re-verified peaks exceed the limits."""
REFINE_RTOL = 1e-4
"""Accepted relative excess of the re-verified peaks over limits.effort / velocity."""
MODEL_CACHE: dict[tuple, PathDynamics] = {}
"""Fitted path dynamics by (robot, parameters, path, s*, degree, rtol), for the process."""
_CACHE_SIZE = 16


def limit_violations(traj, problem) -> tuple[float, float]:
    """Largest excess of a sampled motion over the problem's actuator limits.

    Args:
        traj: a :class:`~crossing.trajectory.Trajectory` (``tau`` and ``qd``: (N, na)).
        problem: anything with ``effort_limit`` and ``velocity_limit``, each an (na,)
            array [N m or N; rad/s or m/s] or None (a :class:`~crossing.problem.Problem`).

    Returns:
        ``(absolute, relative)``: the largest ``|tau| - limit`` or ``|q_d| - limit`` over
        samples and actuators, in the units of the limit, and the largest such excess
        divided by its limit [-]; both clipped at 0 (0: every sample within its limits).
    """
    viol, rel = 0.0, 0.0
    for values, lim in ((traj.tau, problem.effort_limit), (traj.qd, problem.velocity_limit)):
        if lim is None:
            continue
        lim = np.asarray(lim, float)
        v = np.abs(np.asarray(values, float)) - lim
        viol = max(viol, float(np.max(v)))
        rel = max(rel, float(np.max(v / lim)))
    return max(viol, 0.0), max(rel, 0.0)


def joint_position_bounds(mech) -> tuple[np.ndarray, np.ndarray]:
    """(nq,) lower and upper joint position limits of the Pinocchio model [rad, m].

    Pinocchio's default "no limit" (+-DBL_MAX, anything beyond 1e10) becomes +-inf.
    """
    lo = np.asarray(mech.model.lowerPositionLimit, float).copy()
    hi = np.asarray(mech.model.upperPositionLimit, float).copy()
    lo[~np.isfinite(lo) | (lo < -1e10)] = -np.inf
    hi[~np.isfinite(hi) | (hi > 1e10)] = np.inf
    return lo, hi


def _joint_name(mech, iq: int) -> str:
    m = mech.model
    for j in range(1, m.njoints):
        if m.idx_qs[j] <= iq < m.idx_qs[j] + m.nqs[j]:
            return str(m.names[j])
    return f"q[{iq}]"


def joint_limit_violation(mech, q, where=None, tol: float = 1e-9) -> str | None:
    """A message for the first sample of ``q`` outside the model's finite joint limits.

    Args:
        mech: the mechanism (its ``model`` carries the limits).
        q: (N, nq) joint positions of the tree [rad, m] (e.g. ``Trajectory.q_full``).
        where: (N,) labels of the samples for the message (e.g. ``"s = 0.3"``), optional.
        tol: accepted excess [rad, m].

    Returns:
        None when every sample is within the limits (or the model sets none).
    """
    lo, hi = joint_position_bounds(mech)
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return None
    q = np.atleast_2d(np.asarray(q, float))
    bad = (q < lo - tol) | (q > hi + tol)
    if not np.any(bad):
        return None
    k, iq = (int(v) for v in np.argwhere(bad)[0])
    at = f" at {where[k]}" if where is not None else f" at sample {k}"
    n_bad = int(np.sum(np.any(bad, axis=0)))
    return (
        f"joint {_joint_name(mech, iq)} reaches {q[k, iq]:.6g}{at}, outside its limits "
        f"[{lo[iq]:.6g}, {hi[iq]:.6g}] of the model ({n_bad} joint(s) out of limits)"
    )


def _path_joint_limits(mech, path, n: int = 201) -> str | None:
    """Joint limits along the fixed path (timing-independent), or None."""
    lo, hi = joint_position_bounds(mech)
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return None
    from crossing.kinematics import solve_pose

    ss = np.linspace(0.0, 1.0, n)
    qs, q = [], None
    for s in ss:
        q = solve_pose(mech, path(float(s)), q, check_workspace=False).q
        qs.append(q)
    return joint_limit_violation(mech, np.array(qs), [f"s = {s:.4g}" for s in ss])


def _warm_law(mech, path, ana, tf, ts, sd):
    """The warm start: a crossing law through (ts, s*) that stays on [0, 1], else the quintic.

    The 8th-order thesis law first, then the two-piece 6th-order law (both meet the
    crossing condition; PAMINSA: the 8th-order law swings out, the piecewise law does
    not), at the crossing speed ``sd`` when given, else at the first of a few candidate
    speeds (fractions of the mean speed s*/ts) for which one of them stays on [0, 1]. The
    quintic (which violates the condition: a pole at ts) is the last resort.
    """
    tt = np.linspace(0, tf, 401)
    mean = ana.s_star / ts
    speeds = [sd] if sd is not None else [1.875 / tf, mean, 0.5 * mean, 0.25 * mean, 0.1 * mean]
    for v in speeds:
        sdd = ana.condition.required_acceleration(v)
        for name, make in (
            ("polynomial (8th order)", eighth_order_crossing_law),
            ("piecewise (6th order)", piecewise_crossing_law),
        ):
            try:
                law = make(0.0, ts, tf, 0.0, ana.s_star, 1.0, v, sdd)
                s = law(tt, 0)
                if np.min(s) >= -1e-3 and np.max(s) <= 1 + 1e-3:
                    return law, name
            except Exception:  # noqa: BLE001 - any refusal: try the next one
                pass
    return rest_to_rest_quintic(0.0, tf, 0.0, 1.0), "quintic"


def _model_efforts(model: PathDynamics, s, sd, sdd):
    v = model.numpy_eval(s)
    na = model.na
    num = v[:, :na] * sdd[:, None] + v[:, na : 2 * na] * sd[:, None] ** 2 + v[:, 2 * na : 3 * na]
    return num / (s - model.s_star)[:, None]


def _model(problem, mech, path, s_star: float) -> tuple[PathDynamics, bool]:
    key = (
        problem.robot,
        repr(sorted(problem.robot_params.items())),
        tuple(np.asarray(problem.path_start, float)),
        tuple(np.asarray(problem.path_end, float)),
        float(s_star),
        CHEB_DEGREE,
        CHEB_RTOL,
    )
    model = MODEL_CACHE.get(key)
    if model is not None:
        return model, True
    model = fit_path_dynamics(mech, path, s_star, degree=CHEB_DEGREE, rtol=CHEB_RTOL)
    while len(MODEL_CACHE) >= _CACHE_SIZE:
        MODEL_CACHE.pop(next(iter(MODEL_CACHE)))
    MODEL_CACHE[key] = model
    return model, False


def _grid_times(problem, ts: float, tf: float, enforce: bool) -> tuple[np.ndarray, float | None]:
    """The verification grid: problem.samples times on [0, tf], plus ts when enforced."""
    times = np.linspace(0.0, tf, problem.samples)
    if enforce:
        return np.unique(np.concatenate([times, [ts]])), ts
    # the efforts have a pole at ts: never sample exactly there (like the quintic)
    close = np.abs(times - ts) < 1e-9 * max(1.0, tf)
    times[close] = ts - 0.5 * (times[1] - times[0])
    return times, None


def _sample(problem, mech, path, law, ts, tf, enforce):
    """(trajectory, None) on the verification grid, or (None, refusal message)."""
    times, ctime = _grid_times(problem, ts, tf, enforce)
    try:
        return sample_law(mech, path, law, times, crossing_time=ctime), None
    except UnreachablePoseError as e:
        return None, str(e)


def _infeasible_hint(problem) -> str:
    hint = ""
    if problem.effort_limit is not None:
        hint = (
            f"; limits.effort = {np.array2string(problem.effort_limit, precision=4)} may be "
            "too tight for this duration: raise it, lengthen timing.duration, or use "
            'nlp.objective = "peak" without limits to see the smallest reachable peak'
        )
    if problem.velocity_limit is not None:
        hint += (
            f"; limits.velocity = {np.array2string(problem.velocity_limit, precision=4)} "
            "may be too tight: raise it or lengthen timing.duration"
        )
    return hint


def plan_nlp(problem, mech, path) -> Solution:
    """The ``nlp`` method of :func:`crossing.planning.plan` (see the module docstring)."""
    timings: dict[str, float] = {}
    obj = problem.nlp_objective
    if obj == "time" and problem.effort_limit is None:
        raise ProblemError(
            'nlp.objective = "time" needs limits.effort (e.g. --set limits.effort=0.3435)',
            key="limits.effort",
        )
    if problem.nlp_path == "free":
        from crossing.nlp.free import plan_free

        return plan_free(problem, mech, path)
    if problem.nlp_crossing_point is not None:
        raise ProblemError(
            'nlp.crossing_point needs nlp.path = "free"; on the fixed path the crossing is '
            "where the line meets the locus (`crossing check` prints it): set it to none",
            key="nlp.crossing_point",
        )
    tf = float(problem.duration)
    if obj == "time":
        ts_fixed, sd_fixed = None, None
    else:
        ts_fixed, sd_fixed = problem.crossing_time, problem.crossing_speed
    ts0 = problem.crossing_time if problem.crossing_time is not None else 0.5 * tf
    t0 = time.perf_counter()
    sd0 = problem.crossing_speed
    # (a, b, c) do not depend on the speed; without one, the quintic's peak speed
    ana = analyse_crossing(mech, path, sd0 if sd0 is not None else 1.875 / tf)
    timings["analysis"] = time.perf_counter() - t0
    joints = _path_joint_limits(mech, path)
    if joints is not None:
        return refused(
            "nlp",
            "invalid_motion",
            f"nlp ({obj}, fixed path): the path leaves the joint limits: {joints}; no timing "
            "can change the joint positions along a fixed path: change path.start/path.end",
            analysis=ana,
            timings=timings,
        )
    t0 = time.perf_counter()
    warm, warm_name = _warm_law(mech, path, ana, tf, ts0, sd0)
    model, model_cached = _model(problem, mech, path, ana.s_star)
    timings["model"] = time.perf_counter() - t0
    cond = (ana.condition.a, ana.condition.b, ana.condition.c)
    enforce = bool(problem.nlp_enforce_crossing)
    setup = FixedPathSetup(
        model=model,
        s_star=ana.s_star,
        cond=cond,
        objective=obj,
        tf=tf,
        ts=ts_fixed,
        ts_guess=ts0,
        sd_star=sd_fixed,
        effort_limit=problem.effort_limit,
        velocity_limit=problem.velocity_limit,
        n_intervals=int(problem.nlp_nodes),
        enforce_crossing=enforce,
        warm=warm,
    )
    res = solve_fixed_path(setup)
    build_s = res["build_time"]
    # the limits hold on the NLP grid; between grid points the re-verified peaks may exceed
    # them slightly: tighten the NLP bounds by the measured ratio and re-solve (warm)
    refinements = 0
    traj, bad = None, None
    t_ver = 0.0
    lims = (problem.effort_limit, problem.velocity_limit)
    eff, vel = setup.effort_limit, setup.velocity_limit
    while res["return_status"] in _OK:
        t1 = time.perf_counter()
        traj, bad = _sample(problem, mech, path, res["law"], res["ts"], res["tf"], enforce)
        t_ver += time.perf_counter() - t1
        if traj is None or all(v is None for v in lims) or refinements >= REFINE_MAX:
            break
        shrink = []
        for values, lim in ((traj.tau, lims[0]), (traj.qd, lims[1])):
            peak = np.max(np.abs(values), axis=0)
            over = lim is not None and np.any(peak > lim * (1 + REFINE_RTOL))
            ratio = np.minimum(1.0, lim / np.maximum(peak, 1e-300)) if over else None
            shrink.append(None if ratio is None else ratio * (1 - 0.2 * REFINE_RTOL))
        if all(v is None for v in shrink):
            break
        refinements += 1
        eff = eff * shrink[0] if shrink[0] is not None else eff
        vel = vel * shrink[1] if shrink[1] is not None else vel
        t_prev, it_prev = res["solve_time"], res["iterations"]
        res = res["resolve"](res["x"], eff, vel)
        res["iterations"] += it_prev
        res["solve_time"] += t_prev
    timings["nlp_build"] = build_s
    timings["nlp_solve"] = res["solve_time"]
    extra = {
        "objective": obj,
        "path": "fixed",
        "ipopt_status": res["return_status"],
        "iterations": res["iterations"],
        "solve_time": res["solve_time"],
        "build_time": build_s,
        "nlp_cached": res["cached"],
        "model_cached": model_cached,
        "objective_value": res["objective_value"],
        "n_variables": res["n_variables"],
        "n_constraints": res["n_constraints"],
        "intervals": res["intervals"],
        "warm_start": warm_name,
        "refinements": refinements,
        "model_fit_error": model.fit_error.tolist(),
        "model_degree": int(model.coef.shape[0] - 1),
        "model_block_sizes": list(model.block_sizes),
        "peak_scale": res["peak_scale"],
        "enforce_crossing": enforce,
        "ts": res["ts"],
        "tf": res["tf"],
    }
    law, ts = res["law"], res["ts"]
    status_ipopt = res["return_status"]
    head = (
        f"nlp ({obj}, fixed path): IPOPT {status_ipopt} after {res['iterations']} iterations "
        f"in {res['solve_time'] * 1e3:.1f} ms"
    )
    kw = {"analysis": ana, "crossing_time": ts, "law": law, "timings": timings, "extra": extra}
    if status_ipopt not in _OK:
        status = "infeasible" if status_ipopt in _INFEASIBLE else "solver_failed"
        return refused("nlp", status, head + _infeasible_hint(problem), **kw)
    t1 = time.perf_counter()
    notes, refusal = planning.law_remarks(mech, path, law, 0.0, res["tf"])
    if refusal is None and traj is None:
        refusal = bad
    if refusal is None:
        refusal = joint_limit_violation(mech, traj.q_full, [f"t = {t:.6g} s" for t in traj.t])
    if refusal is not None:
        return refused("nlp", "invalid_motion", f"{head}; law refused: {refusal}", **kw)
    timings["verify"] = t_ver + time.perf_counter() - t1
    return _verify(problem, mech, path, ana, model, traj, notes, head, kw)


def _verify(problem, mech, path, ana, model, traj, notes, head, kw) -> Solution:
    """Recompute everything from the core's sampled trajectory (never from the NLP)."""
    t1 = time.perf_counter()
    law, ts, timings, extra = kw["law"], kw["crossing_time"], kw["timings"], kw["extra"]
    tf = float(traj.t[-1])
    enforce = bool(problem.nlp_enforce_crossing)
    k = int(np.argmin(np.abs(traj.t - ts)))
    residual = residual_of_law(mech, path, law, ts, traj.q_full[k])
    locus = planning.locus_times(mech, path, law, traj)
    viol, rel = limit_violations(traj, problem)
    # agreement of the NLP model with the core, away from the crossing sample
    mask = np.ones(len(traj.t), bool)
    if traj.crossing_index is not None:
        mask[traj.crossing_index] = False
    mask &= np.abs(traj.s - ana.s_star) > 1e-3
    tm = _model_efforts(model, traj.s[mask], traj.s_d[mask], traj.s_dd[mask])
    scale = max(float(np.max(np.abs(traj.tau))), 1e-12)
    extra.update(
        max_violation=viol,
        max_violation_rel=rel,
        crossing_residual=float(residual),
        peak_effort=traj.peak_effort.tolist(),
        peak_velocity=np.max(np.abs(traj.qd), axis=0).tolist(),
        effort_integral=traj.effort_integral,
        model_error_rel=float(np.max(np.abs(tm - traj.tau[mask]))) / scale,
        crossing_speed=float(law(ts, 1)),
        crossing_acceleration=float(law(ts, 2)),
    )
    timings["verify"] = timings.get("verify", 0.0) + time.perf_counter() - t1
    peak = ", ".join(f"{v:.4g}" for v in traj.peak_effort)
    if not enforce:
        msg = (
            f"{head}; diagnostic without the crossing condition: t_s.W_p = {residual:.4g} "
            f"at ts = {ts:.6g} s, efforts unbounded next to ts (sampled peak |tau| = {peak})"
        )
        status = "crossing_violated"
    else:
        msg = (
            f"{head}; crosses the Type 2 locus at t = {ts:.6g} s (s* = {ana.s_star:.9g}, "
            f"s_d = {extra['crossing_speed']:.6g} 1/s), tf = {tf:.6g} s, peak |tau| = {peak}, "
            f"integral tau^2 = {traj.effort_integral:.6g}, re-verified max violation = "
            f"{viol:.3g}, residual = {residual:.2e}"
        )
        status = "ok"
    if rel > 1e-3:
        notes.append(
            f"the re-verified limits are exceeded by {rel:.2%} between NLP grid points; "
            "raise nlp.nodes"
        )
    return sampled_solution(
        "nlp",
        msg,
        traj,
        crossing_residual=residual,
        locus=locus,
        warnings=notes,
        refusal=f"{head}; law refused: ",
        status=status,
        **kw,
    )


planning.METHODS["nlp"] = plan_nlp
