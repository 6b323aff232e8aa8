"""The ``nlp`` method on the problem's fixed path (level (a)); its options and warnings.

See :mod:`crossing.methods.nlp` for the method as a whole.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.nlp.effort_weights import effort_weights_text
from crossing.nlp.fixed import FixedPathSolver
from crossing.nlp.fixed_setup import FixedPathSetup
from crossing.nlp.limits import joint_limit_violation, path_joint_limits
from crossing.nlp.path_model import cached_path_dynamics, model_efforts
from crossing.nlp.result import failure_hint, freed_timing_warning, refine_limits
from crossing.nlp.verification import verify_sampled
from crossing.sampling import law_remarks, sample_law, sample_times
from crossing.solution import (
    CROSSING_VIOLATED,
    INVALID_MOTION,
    OK,
    Solution,
    refused,
    sampled_solution,
)
from crossing.timing import eighth_order_crossing_law, piecewise_crossing_law, rest_to_rest_quintic

__all__ = ["NlpOptions", "options", "plan_fixed"]


@dataclass(frozen=True)
class NlpOptions:
    """The ``nlp.*`` keys of a problem.

    Attributes:
        objective: "effort" | "peak" | "time"; path: "fixed" | "free";
        nodes: B-spline intervals; enforce_crossing: impose the crossing condition;
        crossing_point: (nt,) locus point of the free path, or None.
    """

    objective: str
    path: str
    nodes: int
    enforce_crossing: bool
    crossing_point: tuple | None


def options(problem) -> NlpOptions:
    """The method's options; ``"time"`` without ``limits.effort`` is refused."""
    o = NlpOptions(
        objective=str(problem.nlp_objective),
        path=str(problem.nlp_path),
        nodes=int(problem.nlp_nodes),
        enforce_crossing=bool(problem.nlp_enforce_crossing),
        crossing_point=None
        if problem.nlp_crossing_point is None
        else tuple(float(v) for v in problem.nlp_crossing_point),
    )
    if o.objective == "time" and problem.effort_limit is None:
        raise ProblemError(
            'nlp.objective = "time" needs limits.effort (e.g. limits.effort = 0.3435)',
            key="limits.effort",
        )
    return o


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


def _sampler(problem, mech, path, enforce: bool):
    """``sample(result) -> (trajectory, None) or (None, refusal)`` on the problem's grid."""

    def sample(res):
        if enforce:
            times, ctime = sample_times(res.tf, problem.samples, res.ts)
        else:  # the efforts have a pole at ts: never sample there (like the quintic)
            times, ctime = sample_times(res.tf, problem.samples, pole=res.ts)
        try:
            return sample_law(mech, path, res.law, times, crossing_time=ctime), None
        except UnreachablePoseError as e:
            return None, str(e)

    return sample


def plan_fixed(problem, mech, path, *, time_optimal: bool = True) -> Solution:
    """The ``nlp`` method on the problem's fixed path.

    With ``nlp.objective = "time"`` and ``nlp.enforce_crossing`` true, the result is the
    true time optimum of the path (:func:`crossing.time_optimal.plan_time_optimal`:
    TOPP-RA with the crossing exact, law :class:`~crossing.time_optimal.ConstantAccelerationLaw`)
    unless ``time_optimal`` is false, which keeps the B-spline NLP's own minimum-time law
    (e.g. a warm start that needs a smooth spline law). ``nlp.enforce_crossing = false``
    always runs the NLP (a diagnostic: the pole at ts).

    Args:
        problem: the problem (its ``nlp.*``, ``limits.*``, ``timing.*`` keys).
        mech: its mechanism.
        path: the path x(s), s in [0, 1].
        time_optimal: route the ``"time"`` objective to the TOPP-RA planner.
    """
    o = options(problem)
    timings: dict[str, float] = {}
    obj = o.objective
    if o.crossing_point is not None:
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
    joints = path_joint_limits(mech, path)
    if joints is not None:
        return refused(
            "nlp",
            INVALID_MOTION,
            f"nlp ({obj}, fixed path): the path leaves the joint limits: {joints}; no timing "
            "can change the joint positions along a fixed path: change path.start/path.end",
            analysis=ana,
            timings=timings,
        )
    if obj == "time" and o.enforce_crossing and time_optimal:
        return _time_optimal(problem, mech, path, timings)
    t0 = time.perf_counter()
    warm, warm_name = _warm_law(mech, path, ana, tf, ts0, sd0)
    model, model_cached = cached_path_dynamics(mech, path, ana.s_star)
    timings["model"] = time.perf_counter() - t0
    cond = (ana.condition.a, ana.condition.b, ana.condition.c)
    enforce = o.enforce_crossing
    setup = FixedPathSetup(
        model=model,
        s_star=ana.s_star,
        cond=cond,
        objective=obj,
        tf=tf,
        ts=ts_fixed,
        ts_guess=ts0,
        crossing_speed=sd_fixed,
        effort_limit=problem.effort_limit,
        velocity_limit=problem.velocity_limit,
        n_intervals=o.nodes,
        enforce_crossing=enforce,
        warm=warm,
        effort_weights=problem.data["nlp"].get("effort_weights"),
    )
    solver = FixedPathSolver(setup)
    res, traj, bad, refinements, t_ver = refine_limits(
        solver.solve(),
        solver.resolve,
        _sampler(problem, mech, path, enforce),
        problem.effort_limit,
        problem.velocity_limit,
    )
    timings["nlp_build"] = res.build_time
    timings["nlp_solve"] = res.solve_time
    extra = {
        "objective": obj,
        "path": "fixed",
        "ipopt_status": res.ipopt_status,
        "iterations": res.iterations,
        "solve_time": res.solve_time,
        "build_time": res.build_time,
        "nlp_cached": res.cached,
        "model_cached": model_cached,
        "objective_value": res.objective_value,
        "n_variables": res.n_variables,
        "n_constraints": res.n_constraints,
        "intervals": res.intervals,
        "warm_start": warm_name,
        "refinements": refinements,
        "model_fit_error": model.fit_error.tolist(),
        "model_degree": int(model.coef.shape[0] - 1),
        "model_block_sizes": list(model.block_sizes),
        "peak_scale": res.details.get("peak_scale"),
        "effort_weights": res.details.get("effort_weights"),
        "effort_weights_from": res.details.get("effort_weights_from"),
        "enforce_crossing": enforce,
        "ts": res.ts,
        "tf": res.tf,
    }
    law, ts = res.law, res.ts
    head = (
        f"nlp ({obj}, fixed path): IPOPT {res.ipopt_status} after {res.iterations} iterations "
        f"in {res.solve_time * 1e3:.1f} ms"
    )
    kw = {"analysis": ana, "crossing_time": ts, "law": law, "timings": timings, "extra": extra}
    if not res.ok:
        return refused(
            "nlp",
            res.status,
            head + failure_hint(problem.effort_limit, problem.velocity_limit),
            **kw,
        )
    t1 = time.perf_counter()
    notes, refusal = law_remarks(mech, path, law, 0.0, res.tf, s_star=ana.s_star)
    if refusal is None and traj is None:
        refusal = bad
    if refusal is None:
        refusal = joint_limit_violation(mech, traj.q_full, [f"t = {t:.6g} s" for t in traj.t])
    if refusal is not None:
        return refused("nlp", INVALID_MOTION, f"{head}; law refused: {refusal}", **kw)
    timings["verify"] = t_ver + time.perf_counter() - t1
    return _verified(problem, mech, path, ana, model, traj, notes, head, kw)


def _time_optimal(problem, mech, path, timings) -> Solution:
    """The true minimum time on the fixed path (TOPP-RA through the crossing, re-verified)."""
    from crossing.time_optimal import plan_time_optimal  # imported on first use

    sol = plan_time_optimal(problem, mech, path)
    sol.timings = {**timings, **dict(sol.timings or {})}
    if sol.found:
        sol.warnings = list(sol.warnings) + freed_timing_warning(problem)
    return sol


def _verified(problem, mech, path, ana, model, traj, notes, head, kw) -> Solution:
    """Recompute everything from the core's sampled trajectory (never from the NLP)."""
    t1 = time.perf_counter()
    law, ts, timings, extra = kw["law"], kw["crossing_time"], kw["timings"], kw["extra"]
    tf = float(traj.t[-1])
    enforce = bool(problem.nlp_enforce_crossing)
    v = verify_sampled(mech, path, law, traj, ts, problem, "grid points")
    # agreement of the NLP model with the core, away from the crossing sample
    mask = np.ones(len(traj.t), bool)
    if traj.crossing_index is not None:
        mask[traj.crossing_index] = False
    mask &= np.abs(traj.s - ana.s_star) > 1e-3
    tm = model_efforts(model, traj.s[mask], traj.s_d[mask], traj.s_dd[mask])
    scale = max(float(np.max(np.abs(traj.tau))), 1e-12)
    extra.update(
        max_violation=v.violation,
        max_violation_rel=v.violation_rel,
        crossing_residual=v.residual,
        peak_effort=traj.peak_effort.tolist(),
        peak_velocity=np.max(np.abs(traj.qd), axis=0).tolist(),
        effort_integral=traj.effort_integral,
        model_error_rel=float(np.max(np.abs(tm - traj.tau[mask]))) / scale,
        crossing_speed=float(law(ts, 1)),
        crossing_acceleration=float(law(ts, 2)),
    )
    weights_text = effort_weights_text(extra, traj)
    timings["verify"] = timings.get("verify", 0.0) + time.perf_counter() - t1
    peak = ", ".join(f"{p:.4g}" for p in traj.peak_effort)
    if not enforce:
        msg = (
            f"{head}; diagnostic without the crossing condition: t_s.W_p = {v.residual:.4g} "
            f"at ts = {ts:.6g} s, efforts unbounded next to ts (sampled peak |tau| = {peak})"
        )
        status = CROSSING_VIOLATED
    else:
        msg = (
            f"{head}; crosses the Type 2 locus at t = {ts:.6g} s (s* = {ana.s_star:.9g}, "
            f"s_d = {extra['crossing_speed']:.6g} 1/s), tf = {tf:.6g} s, peak |tau| = {peak}, "
            f"integral tau^2 = {traj.effort_integral:.6g}{weights_text}, re-verified max "
            "violation = "
            f"{v.violation:.3g}, residual = {v.residual:.2e}"
        )
        status = OK
    return sampled_solution(
        "nlp",
        msg,
        traj,
        crossing_residual=v.residual,
        locus=v.locus,
        warnings=notes + v.warnings + freed_timing_warning(problem),
        refusal=f"{head}; law refused: ",
        status=status,
        **kw,
    )
