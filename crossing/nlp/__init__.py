"""``--method nlp``: CasADi/IPOPT planner that enforces the crossing condition.

Importing this package registers ``crossing.planning.METHODS["nlp"] = plan_nlp``.

Level (a), ``nlp.path = "fixed"``: the timing ``s(t)`` along the problem's path is
optimised (:mod:`crossing.nlp.fixed`), with the path dynamics decomposed exactly as
``tau = A(s) s_dd + B(s) s_d^2 + C(s)`` and the crossing pole factored out
(:mod:`crossing.nlp.path_model`). Objectives (``nlp.objective``): ``"effort"``
(integral of sum tau^2), ``"peak"`` (min max |tau|, epigraph), ``"time"`` (min tf under
``limits.effort``; ``timing.duration`` / ``timing.crossing_time`` are the initial guess).
For ``"effort"`` and ``"peak"``, ``timing.crossing_time`` and ``timing.crossing_speed``
are kept when given and are decision variables when unset (``none``).

Every result is re-verified by the core on the problem's sample grid (numeric
Pinocchio, the finite limit at ts): ``extra["max_violation"]`` and
``crossing_residual`` never come from the NLP.
"""

from __future__ import annotations

import time

import numpy as np

from crossing import planning
from crossing.analysis import analyse_crossing
from crossing.dynamics import crossing_residual
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.kinematics import motion_state
from crossing.nlp.fixed import FixedPathSetup, solve_fixed_path
from crossing.nlp.path_model import PathDynamics, fit_path_dynamics
from crossing.nlp.spline import TwoSegmentLaw
from crossing.planning import Solution, sample_law
from crossing.timing import eighth_order_crossing_law, rest_to_rest_quintic

__all__ = ["plan_nlp", "PathDynamics", "fit_path_dynamics", "TwoSegmentLaw"]

_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = ("Infeasible_Problem_Detected",)
CHEB_DEGREE = 40
"""Fitted degree of the Chebyshev path-dynamics model, truncated by ``CHEB_RTOL``."""
CHEB_RTOL = 1e-8
"""Truncation tolerance of the model (relative to the largest coefficient)."""


def _warm_law(mech, path, ana, tf, ts, sd):
    """The 8th-order thesis law for (ts, sd) if it stays on [0, 1], else the quintic."""
    try:
        law = eighth_order_crossing_law(
            0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, ana.condition.required_acceleration(sd)
        )
        tt = np.linspace(0, tf, 401)
        s = law(tt, 0)
        if np.min(s) >= -1e-3 and np.max(s) <= 1 + 1e-3:
            return law, "polynomial (8th order)"
    except Exception:  # noqa: BLE001 - any refusal: fall back
        pass
    return rest_to_rest_quintic(0.0, tf, 0.0, 1.0), "quintic"


REFINE_MAX = 3
"""Re-solves with tightened bounds when the re-verified peak exceeds limits.effort."""
REFINE_RTOL = 1e-4
"""Accepted relative excess of the re-verified peak over limits.effort."""


def _dense_efforts(mech, path, law, tf, samples):
    """Efforts of the law on the problem's grid (core, crossing sample excluded)."""
    tt = np.linspace(0.0, tf, samples)
    tr = sample_law(mech, path, law, tt, crossing_time=None)
    return tr.tau


def _model_efforts(model: PathDynamics, s, sd, sdd):
    v = model.numpy_eval(s)
    na = model.na
    num = v[:, :na] * sdd[:, None] + v[:, na : 2 * na] * sd[:, None] ** 2 + v[:, 2 * na : 3 * na]
    return num / (s - model.s_star)[:, None]


def plan_nlp(problem, mech, path) -> Solution:
    """The ``nlp`` method of :func:`crossing.planning.plan` (see the module docstring)."""
    timings: dict[str, float] = {}
    obj = problem.nlp_objective
    if problem.nlp_path != "fixed":
        raise ProblemError(
            f'nlp.path = {problem.nlp_path!r} is not implemented yet; use nlp.path = "fixed" '
            "(the timing along the problem's path is optimised)",
            key="nlp.path",
        )
    if obj == "time" and problem.effort_limit is None:
        raise ProblemError(
            'nlp.objective = "time" needs limits.effort (e.g. --set limits.effort=0.3435)',
            key="limits.effort",
        )
    tf = float(problem.duration)
    if obj == "time":
        ts_fixed, sd_fixed = None, None
    else:
        ts_fixed, sd_fixed = problem.crossing_time, problem.crossing_speed
    ts0 = problem.crossing_time if problem.crossing_time is not None else 0.5 * tf
    t0 = time.perf_counter()
    sd0 = problem.crossing_speed
    if sd0 is None:
        # the quintic's speed through s* as a neutral guess
        sd0 = 1.875 / tf
    ana = analyse_crossing(mech, path, sd0)
    timings["analysis"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm, warm_name = _warm_law(mech, path, ana, tf, ts0, sd0)
    model = fit_path_dynamics(mech, path, ana.s_star, degree=CHEB_DEGREE, rtol=CHEB_RTOL)
    timings["model"] = time.perf_counter() - t0
    cond = (ana.condition.a, ana.condition.b, ana.condition.c)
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
        enforce_crossing=bool(problem.nlp_enforce_crossing),
        warm=warm,
    )
    res = solve_fixed_path(setup)
    # the limits hold on the NLP grid; between grid points the re-verified peak may exceed
    # them slightly: tighten the NLP bounds by the measured ratio and re-solve (warm)
    refinements = 0
    lim = problem.effort_limit
    while lim is not None and res["return_status"] in _OK and refinements < REFINE_MAX:
        tr = _dense_efforts(mech, path, res["law"], res["tf"], problem.samples)
        peak = np.max(np.abs(tr), axis=0)
        if np.all(peak <= lim * (1 + REFINE_RTOL)):
            break
        refinements += 1
        shrink = np.minimum(1.0, lim / peak) * (1 - 0.2 * REFINE_RTOL)
        setup.effort_limit = setup.effort_limit * shrink
        t_prev, it_prev = res["solve_time"], res["iterations"]
        res = res["resolve"](res["x"], setup.effort_limit)
        res["iterations"] += it_prev
        res["solve_time"] += t_prev
    timings["nlp_build"] = res["build_time"]
    timings["nlp_solve"] = res["solve_time"]
    extra = {
        "objective": obj,
        "path": "fixed",
        "ipopt_status": res["return_status"],
        "iterations": res["iterations"],
        "solve_time": res["solve_time"],
        "objective_value": res["objective_value"],
        "n_variables": res["n_variables"],
        "n_constraints": res["n_constraints"],
        "intervals": res["intervals"],
        "warm_start": warm_name,
        "refinements": refinements,
        "model_fit_error": model.fit_error.tolist(),
        "model_degree": int(model.coef.shape[0] - 1),
        "enforce_crossing": setup.enforce_crossing,
        "ts": res["ts"],
        "tf": res["tf"],
    }
    law = res["law"]
    ts, tf_sol = res["ts"], res["tf"]
    status_ipopt = res["return_status"]
    head = (
        f"nlp ({obj}, fixed path): IPOPT {status_ipopt} after {res['iterations']} iterations "
        f"in {res['solve_time'] * 1e3:.1f} ms"
    )
    if status_ipopt not in _OK:
        status = "infeasible" if status_ipopt in _INFEASIBLE else "solver_failed"
        hint = ""
        if problem.effort_limit is not None:
            hint = (
                f"; limits.effort = {np.array2string(problem.effort_limit, precision=4)} may be "
                "too tight for this duration: raise it, lengthen timing.duration, or use "
                'nlp.objective = "peak" without limits to see the smallest reachable peak'
            )
        if problem.velocity_limit is not None:
            hint += "; limits.velocity may be too tight"
        return Solution(
            found=False,
            status=status,
            message=head + hint,
            method="nlp",
            analysis=ana,
            crossing_time=ts,
            law=law,
            timings=timings,
            extra=extra,
        )
    return _verify(problem, mech, path, ana, model, law, ts, tf_sol, head, timings, extra)


def _verify(problem, mech, path, ana, model, law, ts, tf, head, timings, extra) -> Solution:
    """Sample the law with the core and recompute everything (never from the NLP)."""
    t1 = time.perf_counter()
    enforce = bool(problem.nlp_enforce_crossing)
    times = np.linspace(0.0, tf, problem.samples)
    if enforce:
        times = np.unique(np.concatenate([times, [ts]]))
        ctime = ts
    else:
        # the efforts have a pole at ts: never sample exactly there (like the quintic)
        close = np.abs(times - ts) < 1e-9 * max(1.0, tf)
        dt = times[1] - times[0]
        times[close] = ts - 0.5 * dt
        ctime = None
    notes, bad = planning._law_remarks(mech, path, law, 0.0, tf)
    if bad:
        return Solution(
            found=False,
            status="invalid_motion",
            message=f"{head}; law refused: {bad}",
            method="nlp",
            analysis=ana,
            crossing_time=ts,
            law=law,
            timings=timings,
            extra=extra,
        )
    try:
        traj = sample_law(mech, path, law, times, crossing_time=ctime)
    except UnreachablePoseError as e:
        return Solution(
            found=False,
            status="invalid_motion",
            message=f"{head}; law refused: {e}",
            method="nlp",
            analysis=ana,
            crossing_time=ts,
            law=law,
            timings=timings,
            extra=extra,
        )
    # residual at ts from the core
    x, xd, xdd = path.motion(float(law(ts, 0)), float(law(ts, 1)), float(law(ts, 2)))
    k = int(np.argmin(np.abs(times - ts)))
    st = motion_state(mech, x, xd, xdd, traj.q_full[k], check_workspace=False)
    residual = crossing_residual(mech, st.kin, st.qd, st.qdd)
    locus = planning._locus_times(mech, path, law, traj)
    timings["verify"] = time.perf_counter() - t1
    # violations (recomputed, absolute, in the units of the limits)
    viol = 0.0
    rel = 0.0
    if problem.effort_limit is not None:
        v = np.abs(traj.tau) - problem.effort_limit
        viol = max(viol, float(np.max(v)))
        rel = max(rel, float(np.max(v / problem.effort_limit)))
    if problem.velocity_limit is not None:
        v = np.abs(traj.qd) - problem.velocity_limit
        viol = max(viol, float(np.max(v)))
        rel = max(rel, float(np.max(v / problem.velocity_limit)))
    viol = max(viol, 0.0)
    rel = max(rel, 0.0)
    # agreement of the NLP model with the core, away from the crossing sample
    mask = np.ones(len(times), bool)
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
        effort_integral=traj.effort_integral,
        model_error_rel=float(np.max(np.abs(tm - traj.tau[mask]))) / scale,
        crossing_speed=float(law(ts, 1)),
        crossing_acceleration=float(law(ts, 2)),
    )
    peak = ", ".join(f"{v:.4g}" for v in traj.peak_effort)
    extra_t = [t for t in locus if abs(t - ts) > 1e-6 * max(1.0, tf)]
    if not enforce:
        return Solution(
            found=True,
            status="crossing_violated",
            message=(
                f"{head}; diagnostic without the crossing condition: t_s.W_p = {residual:.4g} "
                f"at ts = {ts:.6g} s, efforts unbounded next to ts (sampled peak |tau| = "
                f"{peak})"
            ),
            method="nlp",
            trajectory=traj,
            analysis=ana,
            crossing_time=ts,
            crossing_residual=residual,
            locus_times=locus,
            law=law,
            timings=timings,
            warnings=notes,
            extra=extra,
        )
    msg = (
        f"{head}; crosses the Type 2 locus at t = {ts:.6g} s (s* = {ana.s_star:.9g}, s_d = "
        f"{extra['crossing_speed']:.6g} 1/s), tf = {tf:.6g} s, peak |tau| = {peak}, "
        f"integral tau^2 = {traj.effort_integral:.6g}, re-verified max violation = {viol:.3g}, "
        f"residual = {residual:.2e}"
    )
    sol = Solution(
        found=True,
        status="ok",
        message=msg,
        method="nlp",
        trajectory=traj,
        analysis=ana,
        crossing_time=ts,
        crossing_residual=residual,
        locus_times=locus,
        law=law,
        timings=timings,
        warnings=notes,
        extra=extra,
    )
    if rel > 1e-3:
        sol.warnings.append(
            f"the re-verified limits are exceeded by {rel:.2%} between NLP grid points; "
            "raise nlp.nodes"
        )
    if extra_t:
        sol.found, sol.status = False, "invalid_motion"
        sol.message = f"{head}; the motion meets the Type 2 locus again at t = " + ", ".join(
            f"{t:.6g}" for t in extra_t
        )
        sol.trajectory = None
    return sol


planning.METHODS["nlp"] = plan_nlp
