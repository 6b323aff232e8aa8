"""Design of the dynamic parameters for the crossing (thesis ch. 5 and 6.3).

The masses decide whether a crossing is possible at all: the required path acceleration
at the crossing, ``s_dd(ts) = -(b s_d^2 + c) / a``, has ``a, b, c`` linear in the inertial
parameters ``pi`` (:mod:`crossing.regressor`), while the validity of a timing law (it stays
in the workspace, meets the locus once) depends on ``s_dd(ts)`` only, the path being fixed.

* :func:`design`: the values of some robot parameters (``robot.m_cw``, ``robot.r1``, ...)
  within bounds that let the planned crossing exist (``found`` and status ``ok``, under
  ``limits.*`` when given) and minimise an objective (``peak``, ``effort``,
  ``added_mass``); the winner is re-planned and re-verified by :func:`crossing.plan`.
* :func:`value_for_acceleration`: the value of one key for which the crossing needs a
  given ``s_dd(ts)`` (a linear equation in the key: no search).
* :func:`static_balance`: the value of one key cancelling the gravity efforts of chosen
  actuators (a least-squares problem, linear in the key).
* :func:`plan_payload_robust`: a motion whose crossing condition holds for every payload
  in a range, or the least sensitive one with the reason why none exists.
* :func:`sensitivity_lines`: the ``crossing check`` report of which masses matter.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing import regressor as rg
from crossing.errors import ProblemError

__all__ = [
    "OBJECTIVES",
    "DesignResult",
    "design",
    "design_parameters",
    "value_for_acceleration",
    "static_balance",
    "crossing_rows_of",
    "sensitivity_lines",
    "plan_payload_robust",
    "parse_vary",
]

OBJECTIVES = ("peak", "effort", "added_mass")
_PENALTY = 1e12


def _path(problem):
    from crossing.path import LinePath

    return LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))


def _bare(key: str) -> str:
    return key.removeprefix("robot.")


# ------------------------------------------------------------------ parameters


def design_parameters(problem) -> list[str]:
    """The ``robot.*`` keys of ``problem`` that change the inertial parameters only.

    A key qualifies when a small change of it changes ``pi`` (the bodies' masses, first
    moments, inertias) but not the kinematics (closure and task values and Jacobians at a
    reference configuration): masses, inertias, centre of mass positions.
    """
    from crossing.planning import build_mechanism

    base = build_mechanism(problem)
    pi0 = rg.parameters(base)
    q0 = np.zeros(base.nq) + 0.1
    k0 = base.evaluate(q0)
    out = []
    for k, v in problem.robot_params.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            continue
        h = 1e-3 * max(1.0, abs(float(v)))
        try:
            mech = build_mechanism(problem.with_overrides({f"robot.{k}": float(v) + h}))
        except ProblemError:
            try:
                mech = build_mechanism(problem.with_overrides({f"robot.{k}": float(v) - h}))
            except ProblemError:
                continue
        if np.allclose(rg.parameters(mech), pi0, rtol=0, atol=1e-15):
            continue
        kk = mech.evaluate(q0)
        same = all(
            np.allclose(getattr(kk, f), getattr(k0, f), rtol=0, atol=1e-14)
            for f in ("closure", "closure_jacobian", "task", "task_jacobian")
        )
        if same:
            out.append(f"robot.{k}")
    return out


def parse_vary(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["robot.m_cw=0:10", ...]`` -> ``{"robot.m_cw": (0.0, 10.0)}``.

    Raises:
        ProblemError: malformed item (the expected form is named).
    """
    out: dict[str, tuple[float, float]] = {}
    for it in items:
        key, sep, rng = it.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            if not (sep and sep2):
                raise ValueError
            out[key.strip()] = (float(lo), float(hi))
        except ValueError:
            raise ProblemError(
                f"--vary {it!r}: expected KEY=LO:HI, e.g. robot.m_cw=0:10", item=it
            ) from None
    return out


def _check_vary(problem, vary: Mapping[str, tuple[float, float]]) -> None:
    from crossing.planning import build_mechanism

    if not vary:
        raise ProblemError("design: give at least one varied key (KEY=LO:HI)", vary=vary)
    allowed = design_parameters(problem)
    for key, (lo, hi) in vary.items():
        if key not in allowed:
            raise ProblemError(
                f"{key} is not a design parameter of robot {problem.robot!r} (one that changes "
                "masses or inertias only); vary one of: " + ", ".join(allowed),
                key=key,
            )
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise ProblemError(
                f"{key}: bounds {lo:g}:{hi:g} must be finite with LO <= HI; swap them",
                key=key,
                value=(lo, hi),
            )
        for b in (lo, hi):
            try:
                mech = build_mechanism(problem.with_overrides({key: b}))
            except ProblemError as e:
                raise ProblemError(
                    f"{key}: bound {b:g} is outside the physical limits ({e}); narrow the bounds",
                    key=key,
                    value=b,
                ) from None
            bad = _unphysical_body(mech)
            if bad:
                raise ProblemError(
                    f"{key}: bound {b:g} makes {bad}; narrow the bounds", key=key, value=b
                )


def _unphysical_body(mech) -> str | None:
    pi = rg.parameters(mech).reshape(-1, 10)
    names = list(mech.model.names)[1:]
    for name, p in zip(names, pi, strict=True):
        m = p[0]
        if m < 0:
            return f"the mass of body {name} negative ({m:g} kg)"
        c = p[1:4] / m if m > 0 else np.zeros(3)
        Io = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
        Ic = Io - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        if np.min(np.linalg.eigvalsh(Ic)) < -1e-12 * max(1.0, np.max(np.abs(Ic))):
            return f"the inertia of body {name} not positive semi-definite"
    return None


# ------------------------------------------------------------------ objectives


def _weights(problem, traj, actuators: Sequence[str] | None, objective: str):
    names = list(traj.actuator_names)
    idx = list(range(len(names)))
    if actuators:
        unknown = [a for a in actuators if a not in names]
        if unknown:
            raise ProblemError(
                f"design actuators {unknown} unknown; choose among {names}", actuators=actuators
            )
        idx = [names.index(a) for a in actuators]
    units = {traj.effort_units[i] for i in idx}
    if len(units) > 1:
        if problem.effort_limit is None:
            raise ProblemError(
                f"limits.effort is required by the {objective} objective: the efforts mix "
                f"units ({', '.join(sorted(units))}) and are weighed by their limits; set "
                "limits.effort (one value per actuator) or restrict the actuators",
                key="limits.effort",
            )
        w = np.asarray(problem.effort_limit, float)[idx]
    else:
        w = np.ones(len(idx))
    return idx, w


def _total_mass(problem) -> float:
    from crossing.planning import build_mechanism

    return float(np.sum(rg.parameters(build_mechanism(problem)).reshape(-1, 10)[:, 0]))


def _limits_violation(problem, traj) -> str | None:
    for key, lim, val in (
        ("limits.effort", problem.effort_limit, traj.tau),
        ("limits.velocity", problem.velocity_limit, traj.qd),
    ):
        if lim is None:
            continue
        peak = np.max(np.abs(val), axis=0)
        for n, p, v in zip(traj.actuator_names, peak, lim, strict=True):
            if p > v * (1 + 1e-9):
                return f"{key}: {n} reaches {p:.4g} > {v:.4g}"
    return None


@dataclass
class _Eval:
    values: dict[str, float]
    objective: float | None
    status: str
    message: str
    solution: Any = None

    @property
    def ok(self) -> bool:
        return self.objective is not None


@dataclass
class DesignResult:
    """Outcome of :func:`design`.

    Attributes:
        found: a valid crossing exists at the optimum (re-planned and re-verified).
        status: "ok", "infeasible" (no value in the bounds gives a valid crossing) or the
            status of the re-planned optimum.
        message: one line for humans (the binding constraint when infeasible).
        objective: objective name; varied: key -> (lo, hi).
        optimum: key -> value (the best found; the least infeasible when not found).
        before, after: objective at the problem's values and at the optimum (None when the
            motion there is not valid). Units: ``peak`` N m or N (or a fraction of
            ``limits.effort`` with mixed units), ``effort`` (N m)^2 s, ``added_mass`` kg.
        solution: the re-planned :class:`crossing.Solution` at the optimum.
        evaluations: number of plans made.
        history: one dict per plan (values, objective, status).
    """

    found: bool
    status: str
    message: str
    objective: str
    varied: dict[str, tuple[float, float]]
    optimum: dict[str, float]
    before: float | None
    after: float | None
    solution: Any = None
    evaluations: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``design.json`` content (other tools read it)."""
        return {
            "varied": {k: [float(lo), float(hi)] for k, (lo, hi) in self.varied.items()},
            "optimum": {k: float(v) for k, v in self.optimum.items()},
            "objective": {"name": self.objective, "before": self.before, "after": self.after},
            "status": self.status,
            "found": self.found,
            "message": self.message,
            "evaluations": self.evaluations,
            "history": self.history,
        }


class _Evaluator:
    def __init__(self, problem, vary, objective, method, actuators, progress):
        self.problem, self.vary, self.objective = problem, vary, objective
        self.method, self.actuators, self.progress = method, actuators, progress
        self.keys = list(vary)
        self.cache: dict[tuple, _Eval] = {}
        self.mass0 = _total_mass(problem.with_overrides({k: lo for k, (lo, _) in vary.items()}))

    def value_of(self, prob, sol) -> float:
        if self.objective == "added_mass":
            return _total_mass(prob) - self.mass0
        traj = sol.trajectory
        idx, w = _weights(prob, traj, self.actuators, self.objective)
        tau = traj.tau[:, idx] / w
        if self.objective == "peak":
            return float(np.max(np.abs(tau)))
        return float(np.trapezoid(np.sum(tau**2, axis=1), traj.t))

    def __call__(self, x: Sequence[float]) -> _Eval:
        from crossing.planning import plan

        vals = {k: float(v) for k, v in zip(self.keys, x, strict=True)}
        key = tuple(round(v, 12) for v in vals.values())
        if key in self.cache:
            return self.cache[key]
        prob = self.problem.with_overrides(vals)
        sol = plan(prob, self.method)
        if not sol.found or sol.status != "ok":
            ev = _Eval(vals, None, sol.status, sol.message, sol)
        else:
            bad = _limits_violation(prob, sol.trajectory)
            if bad:
                ev = _Eval(vals, None, "limits", bad, sol)
            else:
                ev = _Eval(vals, self.value_of(prob, sol), "ok", sol.message, sol)
        self.cache[key] = ev
        if self.progress:
            shown = ", ".join(f"{k}={v:.6g}" for k, v in vals.items())
            res = f"{ev.objective:.6g}" if ev.ok else ev.status
            print(f"design: plan {len(self.cache)}: {shown} -> {res}", file=sys.stderr)
        return ev

    def scalar(self, x) -> float:
        ev = self(x)
        return ev.objective if ev.ok else _PENALTY


def _predicted_s_dd(problem, key: str, values: np.ndarray) -> np.ndarray | None:
    """Required s_dd(ts) [1/s^2] at each value of ``key``, from the regressor (no plan).

    The crossing pose does not depend on the inertial parameters: one analysis, then one
    model build per value. None when the problem has no crossing rate or no crossing.
    """
    from crossing.errors import CrossingError

    if problem.crossing_speed is None:
        return None
    try:
        _, rows, _ = crossing_rows_of(problem)
    except CrossingError:
        return None
    out = []
    for v in values:
        pi = rg.parameters(_mech(problem.with_overrides({key: float(v)})))
        out.append(rows.required_acceleration(pi, problem.crossing_speed))
    return np.array(out)


def _search_1d(
    ev: _Evaluator, lo: float, hi: float, objective: str, n_grid: int, max_plans: int
) -> None:
    """Feasible interval of one key, then the objective's minimum inside it.

    The validity of a law depends on s_dd(ts) only, and s_dd(ts) is a monotone function
    of a mass key (a ratio of affine functions, :mod:`crossing.regressor`): the feasible
    values form an interval. The first probes are the grid points whose predicted s_dd(ts)
    is smallest in magnitude (the gentlest laws), then the boundaries are bisected.
    """
    from scipy.optimize import minimize_scalar

    if hi == lo:
        ev([lo])
        return
    key = ev.keys[0]
    fine = np.linspace(lo, hi, 101)
    pred = _predicted_s_dd(ev.problem, key, fine)
    grid = list(np.linspace(lo, hi, n_grid))
    if pred is not None:
        order = np.argsort(np.abs(pred))
        grid = [float(fine[order[0]])] + sorted(grid, key=lambda g: abs(np.interp(g, fine, pred)))
    feas = None
    for g in grid:
        if ev([g]).ok:
            feas = g
            break
    if feas is None:
        return
    tol = 1e-4 * (hi - lo)

    def edge(inside: float, outside: float) -> float:
        a, b = inside, outside
        if ev([b]).ok:
            return b
        while abs(b - a) > tol:
            m = 0.5 * (a + b)
            if ev([m]).ok:
                a = m
            else:
                b = m
        return a

    left = edge(feas, lo)
    if objective == "added_mass":
        return  # the total mass grows with the key: the lowest feasible value wins
    right = edge(feas, hi)
    budget = max_plans - len(ev.cache)
    if right - left <= tol or budget < 1:
        return
    minimize_scalar(
        lambda v: ev.scalar([v]),
        bounds=(left, right),
        method="bounded",
        options={"xatol": tol, "maxiter": budget},
    )


def _search_nd(ev: _Evaluator, bounds, max_plans: int) -> None:
    from scipy.optimize import minimize

    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    d = len(bounds)
    starts = [0.5 * (lo + hi)]
    cur = np.array([float(ev.problem.robot_params[_bare(k)]) for k in ev.keys])
    if np.all((cur >= lo) & (cur <= hi)):
        starts.append(cur)
    for j in range(d):
        for f in (0.2, 0.8):
            x = 0.5 * (lo + hi)
            x[j] = lo[j] + f * (hi[j] - lo[j])
            starts.append(x)
    for x in starts:
        ev(x)
    okays = [e for e in ev.cache.values() if e.ok]
    if not okays:
        return
    if ev.objective == "added_mass":
        best = min(okays, key=lambda e: e.objective)
        x0 = np.array([best.values[k] for k in ev.keys])
    else:
        best = min(okays, key=lambda e: e.objective)
        x0 = np.array([best.values[k] for k in ev.keys])
    budget = max(0, max_plans - len(ev.cache))
    if budget:
        minimize(
            ev.scalar,
            x0,
            method="Powell",
            bounds=list(zip(lo, hi, strict=True)),
            options={"maxfev": budget, "xtol": 1e-3, "ftol": 1e-6},
        )


def design(
    problem,
    vary: Mapping[str, tuple[float, float]],
    objective: str = "peak",
    method: str | None = None,
    *,
    actuators: Sequence[str] | None = None,
    n_grid: int = 9,
    max_plans: int = 60,
    progress: bool = True,
) -> DesignResult:
    """Values of the varied keys that let the crossing exist and minimise ``objective``.

    Args:
        problem: a :class:`crossing.problem.Problem`.
        vary: key -> (lo, hi) bounds in the key's unit (``robot.m_cw``: kg).
        objective: ``peak`` (largest |tau| over the motion), ``effort`` (integral of the
            sum of tau^2), ``added_mass`` (total mass added above the lower bounds).
            Mixed effort units (N m and N) are weighed by ``limits.effort`` (required).
        method: planning method (default: the problem's).
        actuators: actuator names the peak/effort objective looks at (default: all).
        n_grid: grid points of the first pass of a one-key search.
        max_plans: budget of plans of the optimisation stage (a one-key search first
            finds its feasible interval, which may take a few more).
        progress: one line per plan on stderr.

    Returns:
        :class:`DesignResult`; ``found=False`` (status ``infeasible``) when no value in the
        bounds gives a valid crossing, with the least infeasible values and their reason.

    Raises:
        ProblemError: unknown objective, a key that is not a design parameter, reversed or
            unphysical bounds, ``limits.effort`` missing with mixed effort units.
    """
    from crossing.planning import plan

    if objective not in OBJECTIVES:
        raise ProblemError(
            f"unknown design objective {objective!r}; choose one of: {', '.join(OBJECTIVES)}",
            objective=objective,
        )
    vary = {k: (float(lo), float(hi)) for k, (lo, hi) in vary.items()}
    _check_vary(problem, vary)
    method = method or problem.method
    if objective != "added_mass" and actuators is None:
        # mixed units need limits.effort: say so before any plan
        from crossing.planning import build_mechanism

        units = set(build_mechanism(problem).effort_units)
        if len(units) > 1 and problem.effort_limit is None:
            raise ProblemError(
                f"limits.effort is required by the {objective} objective: the efforts mix "
                f"units ({', '.join(sorted(units))}) and are weighed by their limits; set "
                "limits.effort (one value per actuator) or pass actuators of one unit",
                key="limits.effort",
            )
    ev = _Evaluator(problem, vary, objective, method, actuators, progress)
    # before: the problem's own values (clipped into the bounds only for the search)
    sol0 = plan(problem, method)
    before = None
    if sol0.found and sol0.status == "ok" and not _limits_violation(problem, sol0.trajectory):
        before = (
            _total_mass(problem) - ev.mass0
            if objective == "added_mass"
            else ev.value_of(problem, sol0)
        )
    if len(vary) == 1:
        (lo, hi) = next(iter(vary.values()))
        _search_1d(ev, lo, hi, objective, n_grid, max_plans)
    else:
        _search_nd(ev, list(vary.values()), max_plans)
    evs = list(ev.cache.values())
    history = [{"values": e.values, "objective": e.objective, "status": e.status} for e in evs]
    okays = [e for e in evs if e.ok]
    if not okays:
        worst = _least_infeasible(evs)
        at_bound = [
            f"{k} = {v:.6g} (its {'lower' if v == vary[k][0] else 'upper'} bound)"
            for k, v in worst.values.items()
            if v in vary[k]
        ]
        return DesignResult(
            found=False,
            status="infeasible",
            message=(
                "no value in the bounds gives a valid crossing; best tried "
                + ", ".join(f"{k}={v:.6g}" for k, v in worst.values.items())
                + (f", bound by {', '.join(at_bound)}" if at_bound else "")
                + f": {worst.message}; widen the bounds or change timing.*"
            ),
            objective=objective,
            varied=vary,
            optimum=worst.values,
            before=before,
            after=None,
            solution=worst.solution,
            evaluations=len(evs),
            history=history,
        )
    best = min(okays, key=lambda e: e.objective)
    # re-plan the winner (plan() re-verifies on its sample grid) and re-evaluate it
    prob = problem.with_overrides(best.values)
    sol = plan(prob, method)
    ok = sol.found and sol.status == "ok" and not _limits_violation(prob, sol.trajectory)
    after = ev.value_of(prob, sol) if ok else None
    shown = ", ".join(f"{k} = {v:.6g}" for k, v in best.values.items())
    return DesignResult(
        found=bool(ok),
        status="ok" if ok else sol.status,
        message=f"{objective} minimised at {shown}" if ok else sol.message,
        objective=objective,
        varied=vary,
        optimum=best.values,
        before=before,
        after=after,
        solution=sol,
        evaluations=len(evs) + 2,
        history=history,
    )


def _least_infeasible(evs: list[_Eval]) -> _Eval:
    """The tried design whose refusal is mildest: limits exceeded, else the first probe.

    A one-key search probes first the value whose predicted s_dd(ts) is gentlest.
    """
    order = {"limits": 0, "invalid_motion": 1}
    return min(evs, key=lambda e: order.get(e.status, 2))  # min keeps the first of ties


# ------------------------------------------------------------------ linear designs


def crossing_rows_of(problem):
    """(analysis, ConditionRows, pi) at the crossing of ``problem``'s path.

    The crossing pose and its uncontrollable motion do not depend on the inertial
    parameters, so the rows serve every design of the same path.
    """
    from crossing.analysis import analyse_crossing
    from crossing.planning import build_mechanism

    mech = build_mechanism(problem)
    path = _path(problem)
    ana = analyse_crossing(mech, path, problem.crossing_speed)
    rows = rg.condition_rows(mech, ana.kin, path.tangent(ana.s_star), path.curvature(ana.s_star))
    return ana, rows, rg.parameters(mech)


def value_for_acceleration(problem, key: str, s_dd: float) -> float:
    """Value of ``key`` for which the crossing requires ``s_dd(ts) = s_dd`` [1/s^2].

    ``a s_dd + b s_d^2 + c`` is affine in ``pi`` and ``pi`` in a mass key, so the
    condition is one linear equation in the key (solved, then checked on a re-analysed
    problem: a key that enters ``pi`` non-linearly raises).

    Raises:
        ProblemError: ``timing.crossing_speed`` unset, no value gives this ``s_dd``, or the
            key is not affine.
    """
    if problem.crossing_speed is None:
        raise ProblemError("timing.crossing_speed is needed; set it", key="timing.crossing_speed")
    _, rows, _ = crossing_rows_of(problem)
    pi0, J = rg.parameter_map(problem, [key])
    r = rows.row(problem.crossing_speed, s_dd)
    v0 = float(problem.robot_params[_bare(key)])
    slope = float(r @ J[:, 0])
    if abs(slope) < 1e-14 * max(1.0, float(np.max(np.abs(r)))):
        raise ProblemError(f"{key} does not change the crossing condition", key=key)
    v = v0 - float(r @ pi0) / slope
    _, rows2, pi2 = crossing_rows_of(problem.with_overrides({key: v}))
    got = rows2.required_acceleration(pi2, problem.crossing_speed)
    if abs(got - s_dd) > 1e-8 * max(1.0, abs(s_dd)):
        raise ProblemError(f"{key} enters the crossing condition non-linearly", key=key)
    return v


def static_balance(problem, key: str, actuators: Sequence[str], n_poses: int = 7):
    """Value of ``key`` minimising the gravity efforts of ``actuators`` along the path.

    The gravity efforts at a pose are ``E(q) pi`` (:func:`crossing.regressor.effort_rows`
    at zero velocity and acceleration), affine in the key: a least-squares problem over
    ``n_poses`` regular poses of the path.

    Returns:
        (value, rms residual gravity effort at that value [N m or N]): a residual near 0
        means static balance for every pose sampled.
    """
    from crossing.kinematics import solve_pose
    from crossing.planning import build_mechanism
    from crossing.singularity import type2_indicator

    mech = build_mechanism(problem)
    idx = [mech.actuator_names.index(a) for a in actuators]
    pi0, J = rg.parameter_map(problem, [key])
    path = _path(problem)
    z = np.zeros(mech.nv)
    A, b = [], []
    for s in np.linspace(0.05, 0.95, n_poses):
        kin = solve_pose(mech, path(s))
        if abs(type2_indicator(mech, kin)) < 1e-3:
            continue
        E = rg.effort_rows(mech, kin, z, z)[idx]
        A.append(E @ J[:, 0])
        b.append(-(E @ pi0))
    A, b = np.concatenate(A), np.concatenate(b)
    dv = float(A @ b / (A @ A))
    res = float(np.sqrt(np.mean((A * dv - b) ** 2)))
    return float(problem.robot_params[_bare(key)]) + dv, res


# ------------------------------------------------------------------ check report


def sensitivity_lines(problem, top: int = 6) -> list[str]:
    """Lines for ``crossing check``: which inertial parameters move the crossing.

    For each mass (and inertia) key of the robot, and for the ``top`` body parameters with
    the largest effect of a 10 % change: d s_dd(ts) / d parameter and d (n . RNEA) / d
    parameter at the planned crossing motion, from the regressor (exact).
    """
    if problem.crossing_speed is None:
        return []
    from crossing.planning import build_mechanism

    _, rows, pi = crossing_rows_of(problem)
    sd = problem.crossing_speed
    mech = build_mechanism(problem)
    units = problem.robot_spec().units
    keys = [k for k in design_parameters(problem) if units.get(_bare(k)) == "kg"]
    pi0, J = rg.parameter_map(problem, keys)
    ks = rg.sensitivities(rows, pi0, sd, keys, ["kg"] * len(keys), J)
    ks.sort(key=lambda s: -abs(s.d_s_dd * float(problem.robot_params[_bare(s.name)])))
    out = [
        "sensitivity    d s_dd(ts) and d(n.RNEA) [N or N m, per unit t_s] per unit parameter "
        "(regressor, exact):"
    ]
    big = max([abs(s.d_s_dd) for s in ks] + [0.0])
    for s in ks[:top]:
        if abs(s.d_s_dd) <= 1e-9 * big:
            continue
        out.append(
            f"  {s.name:<16} {s.d_s_dd:+.4g} 1/s^2 per kg, n.RNEA {s.d_residual:+.4g} per kg"
        )
    body = rg.sensitivities(rows, pi, sd, rg.parameter_names(mech), rg.parameter_units(mech))
    body = [s for s in body if s.value != 0]
    body.sort(key=lambda s: -abs(0.1 * s.d_s_dd * s.value))
    big = abs(0.1 * body[0].d_s_dd * body[0].value) if body else 0.0
    for s in body[:top]:
        if abs(0.1 * s.d_s_dd * s.value) <= 1e-9 * big:
            continue
        out.append(
            f"  body {s.name:<20} {s.d_s_dd:+.4g} 1/s^2 per {s.unit} "
            f"(10 % of {s.value:.4g} {s.unit}: {0.1 * s.d_s_dd * s.value:+.3g} 1/s^2)"
        )
    return out


# ------------------------------------------------------------------ payload


def plan_payload_robust(problem, lo: float, hi: float, key: str = "robot.m_pl", method=None):
    """A motion whose crossing condition holds for every payload ``key`` in ``[lo, hi]``.

    The residual ``a s_dd + b s_d^2 + c`` is affine in the payload mass ``m``: it vanishes
    for every ``m`` iff it vanishes at both ends, two linear equations in
    ``(s_dd, s_d^2)`` at the crossing. Three cases:

    * the two conditions are one (the payload does not move the residual along ``t_s``,
      as on the PAMINSA's thesis line, or scales it): the problem's own law is robust;
    * they are independent with a solution ``s_d^2 > 0``: the law with that crossing rate
      (one more free condition than the fixed-rate law) is robust;
    * otherwise (``s_d^2 <= 0``, or ``c = 0`` as on the horizontal five-bar: only
      ``s_d = 0`` meets both) no exact law exists. The law is planned for the mid payload,
      which minimises the worst residual over the range (affine: equal and opposite at
      the ends; near ts the efforts grow like residual / |t - ts|), at the rate ``s_d``
      among a few candidates with the smallest worst-case sampled peak over the two
      ends, and a warning says why.

    Returns:
        :class:`crossing.Solution` (``extra["payload"]``: the range, the rate, the
        residual at both ends re-computed on the planned motion, ``exact``).

    Raises:
        ProblemError: ``lo > hi``, negative mass, a key that is not a design parameter.
    """
    from crossing.planning import plan

    if (problem.data.get("plan") or {}).get("payload") is not None:
        problem = problem.with_overrides({"plan.payload": None})  # plan() would recurse
    _check_vary(problem, {key: (lo, hi)})
    if problem.crossing_speed is None:
        raise ProblemError("timing.crossing_speed is needed; set it", key="timing.crossing_speed")
    mid = 0.5 * (lo + hi)
    pmid = problem.with_overrides({key: mid})
    _, rows, _ = crossing_rows_of(pmid)
    pi_lo = rg.parameters(_mech(pmid.with_overrides({key: lo})))
    pi_hi = rg.parameters(_mech(pmid.with_overrides({key: hi})))
    M = np.array([[*rows.coefficients(pi_lo)], [*rows.coefficients(pi_hi)]])
    sv = np.linalg.svd(M, compute_uv=False)
    exact, why, sd0 = False, "", problem.crossing_speed
    sd = sd0
    if hi == lo or sv[1] <= 1e-10 * sv[0]:
        # one condition (the payload does not move the residual, or scales it): the
        # problem's own law holds for every payload
        exact = True
    else:
        A, rhs = M[:, :2], -M[:, 2]
        if abs(np.linalg.det(A)) > 1e-10 * float(np.max(np.abs(A))) ** 2:
            s_dd, sd2 = np.linalg.solve(A, rhs)
            if sd2 > 0:
                exact, sd = True, float(np.sqrt(sd2))
            else:
                why = (
                    f"the two conditions need s_d(ts)^2 = {sd2:.4g} <= 0 (s_dd(ts) = "
                    f"{s_dd:.4g} 1/s^2): no forward crossing holds for every payload"
                )
        else:
            why = "the two conditions are inconsistent: no (s_dd, s_d) meets both"
        if abs(M[0, 2]) + abs(M[1, 2]) <= 1e-12 * sv[0] and not exact:
            why = (
                "the residual has no gravity/load term along t_s (c = 0), so both "
                "conditions hold only at s_d(ts) = s_dd(ts) = 0"
            )
    worst = None
    if exact:
        sol = plan(pmid.with_overrides({"timing.crossing_speed": sd}), method)
    else:
        sol, sd, worst = _least_worst_peak(pmid, key, lo, hi, sd0, method)
    ends = {}
    if sol.trajectory is not None:
        for m in (lo, hi):
            ends[m] = _residual_on(pmid.with_overrides({key: m}), sol.trajectory)
    sol.extra["payload"] = {
        "key": key,
        "range": [lo, hi],
        "crossing_speed": sd,
        "exact": exact,
        "residual_at_ends": [ends.get(lo), ends.get(hi)],
        "why": why,
        "worst_peak": worst,
    }
    if exact:
        sol.message += f"; payload-robust for {key} in [{lo:g}, {hi:g}]"
    else:
        sol.warnings.append(
            f"payload-robust: no law meets the crossing condition for every {key} in "
            f"[{lo:g}, {hi:g}]: {why}; planned for {mid:g} (worst residual "
            + ", ".join(f"{v:.3g}" for v in ends.values())
            + f" at the ends) at the s_d(ts) = {sd:.4g} 1/s of the smallest worst-case sampled "
            f"peak ({worst if worst is None else f'{worst:.4g}'}; 1/|t - ts| near ts)"
        )
    return sol


def _mech(problem):
    from crossing.planning import build_mechanism

    return build_mechanism(problem)


def _least_worst_peak(pmid, key, lo, hi, sd0, method, factors=(0.25, 0.5, 1.0, 2.0)):
    """(Solution, s_d, worst peak): the crossing rate with the smallest worst-case peak.

    Each candidate rate ``factor * sd0`` is planned for the mid payload and its law is
    sampled on the robots at both ends of the range (the sample grid without ts, where
    the efforts of a violated condition are unbounded); the worst peak |tau| over the
    two is the score (mixed units weighed by ``limits.effort`` when given).
    """
    from crossing.planning import plan, sample_law

    path = _path(pmid)
    best = None
    for f in factors:
        sd = f * sd0
        sol = plan(pmid.with_overrides({"timing.crossing_speed": sd}), method)
        if not (sol.found and sol.status == "ok"):
            best = best or (sol, sd, None)
            continue
        t = sol.trajectory.t
        t = t[np.abs(t - sol.crossing_time) > 1e-12]
        w = 1.0 if pmid.effort_limit is None else np.asarray(pmid.effort_limit, float)
        peaks = []
        for m in (lo, hi):
            traj = sample_law(_mech(pmid.with_overrides({key: m})), path, sol.law, t)
            peaks.append(float(np.max(np.abs(traj.tau) / w)))
        worst = max(peaks)
        if best is None or best[2] is None or worst < best[2]:
            best = (sol, sd, worst)
    return best


def _residual_on(problem, traj) -> float:
    """The residual n . RNEA of ``traj``'s crossing sample on ``problem``'s robot [N or N m]."""
    from crossing.dynamics import crossing_residual
    from crossing.kinematics import joint_acceleration, joint_velocity, solve_pose

    mech = _mech(problem)
    k = traj.crossing_index
    kin = solve_pose(mech, traj.x[k], traj.q_full[k], check_workspace=False)
    qd = joint_velocity(kin, traj.xd[k])
    qdd = joint_acceleration(mech, kin, qd, traj.xdd[k])
    return float(crossing_residual(mech, kin, qd, qdd))


# ------------------------------------------------------------------ law window


def _reachable_segment(mech, path, reach: float = 20.0, tol: float = 1e-6):
    """[s_lo, s_hi] of the path's reachable part around [0, 1] (bisection of each end)."""
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose

    def ok(s: float) -> bool:
        try:
            solve_pose(mech, path(s))
            return True
        except CrossingError:
            return False

    ends = []
    for inside, outside in ((0.0, -reach), (1.0, 1.0 + reach)):
        a, b = inside, outside
        if ok(b):
            ends.append(b)
            continue
        while abs(b - a) > tol:
            m = 0.5 * (a + b)
            a, b = (m, b) if ok(m) else (a, m)
        ends.append(a)
    return ends[0], ends[1]


def law_acceleration_window(problem, method: str | None = None, n: int = 4001):
    """The s_dd(ts) [1/s^2] for which the method's law stays on the reachable path.

    The polynomial and piecewise laws are linear in their boundary conditions, so
    ``s(t) = s_0(t) + s_dd g(t)``; keeping ``s_lo <= s(t) <= s_hi`` (the reachable part
    of the line) at every one of ``n`` instants is an interval of ``s_dd``: a necessary
    condition of validity that does not depend on the masses. With
    :func:`crossing_rows_of` it gives the masses that can possibly work.

    Returns:
        ((lo, hi) or None when empty, (s_lo, s_hi) the reachable segment).

    Raises:
        ProblemError: a method other than polynomial or piecewise, or no crossing rate.
    """
    from crossing.timing import eighth_order_crossing_law, piecewise_crossing_law

    method = method or problem.method
    laws = {"polynomial": eighth_order_crossing_law, "piecewise": piecewise_crossing_law}
    if method not in laws or problem.crossing_speed is None:
        raise ProblemError(
            "the acceleration window needs --method polynomial or piecewise and "
            "timing.crossing_speed",
            key="plan.method",
        )
    ana, _, _ = crossing_rows_of(problem)
    tf, ts, sd = problem.duration, problem.crossing_time, problem.crossing_speed
    t = np.linspace(0.0, tf, n)

    def s_of(sdd: float) -> np.ndarray:
        return laws[method](0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd)(t, 0)

    s0, g = s_of(0.0), s_of(1.0) - s_of(0.0)
    if not np.allclose(s_of(3.0), s0 + 3.0 * g, rtol=0, atol=1e-9):
        raise ProblemError(f"the {method} law is not affine in s_dd(ts)", key="plan.method")
    s_lo, s_hi = _reachable_segment(_mech(problem), _path(problem))
    lo, hi = -np.inf, np.inf
    for gi, si in zip(g, s0, strict=True):
        if abs(gi) < 1e-15:
            if not s_lo <= si <= s_hi:
                return None, (s_lo, s_hi)
            continue
        a, b = (s_lo - si) / gi, (s_hi - si) / gi
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return ((float(lo), float(hi)) if lo <= hi else None), (s_lo, s_hi)


# ------------------------------------------------------------------ CLI


def _plot(result: DesignResult, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(result.varied)
    fig, ax = plt.subplots(figsize=(6, 4))
    ok = [h for h in result.history if h["objective"] is not None]
    bad = [h for h in result.history if h["objective"] is None]
    if len(keys) == 1:
        k = keys[0]
        ok.sort(key=lambda h: h["values"][k])
        ax.plot([h["values"][k] for h in ok], [h["objective"] for h in ok], "o-", label="valid")
        for h in bad:
            ax.axvline(h["values"][k], color="0.85", lw=1)
        ax.set_xlabel(k)
        if result.found:
            ax.axvline(result.optimum[k], color="C3", label="optimum")
    else:
        ax.plot([h["objective"] for h in ok], "o", label="valid plans, in order")
        ax.set_xlabel("plan")
    ax.set_ylabel(result.objective)
    ax.set_yscale("log" if ok and min(h["objective"] for h in ok) > 0 else "linear")
    ax.set_title(f"design: {result.objective} (grey: no valid crossing)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def cli_run(args) -> int:
    """``crossing design``: parse, design, print, write (exit 0 ok, 1 infeasible, 2 misuse)."""
    import json
    import os

    from crossing.errors import CrossingError
    from crossing.problem import load_problem
    from crossing.record import jsonable
    from crossing.trajectory import write_csv

    if args.csv:
        folder = os.path.dirname(os.path.abspath(args.csv))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise CrossingError(f"--csv {args.csv}: folder {folder} is not writable or missing")
    problem = load_problem(args.problem, args.overrides)
    vary = parse_vary(args.vary)
    acts = [a.strip() for a in args.actuators.split(",")] if args.actuators else None
    res = design(problem, vary, args.objective, args.method, actuators=acts)
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(jsonable(res.to_json()), fh, indent=1)
    if args.plot:
        _plot(res, args.plot)

    def fmt(v):
        return "n/a (no valid crossing)" if v is None else f"{v:.6g}"

    if not res.found:
        print(f"crossing: {res.status}: {res.message}; no CSV written", file=sys.stderr)
        return 1
    for k, v in res.optimum.items():
        lo, hi = res.varied[k]
        print(f"optimum        {k} = {v:.6g} (bounds {lo:g}:{hi:g})")
    print(f"objective      {res.objective}: before {fmt(res.before)}, after {fmt(res.after)}")
    print(f"plans          {res.evaluations}; re-planned: {res.solution.message}")
    if args.out:
        print(f"wrote {args.out}")
    if args.plot:
        print(f"wrote {args.plot}")
    if args.csv:
        write_csv(res.solution.trajectory, args.csv)
        print(f"wrote {args.csv} ({len(res.solution.trajectory.t)} samples)")
    return 0


# ------------------------------------------------------------------ motion independence


@dataclass(frozen=True)
class MotionIndependence:
    """Which inertial parameters make the crossing residual vanish for every motion.

    At the crossing pose the residual is ``sum_k coef_k(xd, xdd) (R[k] @ pi)``
    (:func:`crossing.regressor.form_rows`). It vanishes for every task velocity and
    acceleration iff ``R pi = 0``.

    Attributes:
        active: names of the parameters that enter the residual (non-zero columns of R
            among those the robot's design keys can change).
        rank: rank of R restricted to ``active``.
        null: (k, len(active)) basis of the directions of ``active`` with ``R pi = 0``
            (rows scaled to a largest entry of 1).
        coefficients: the form's coefficients ``R @ pi`` at the problem's parameters.
    """

    active: list[str]
    rank: int
    null: np.ndarray
    coefficients: np.ndarray


def motion_independence(problem) -> MotionIndependence:
    """Null space of the crossing form's parameter rows at ``problem``'s crossing pose.

    Only parameter entries that some design key of the robot moves are considered (a
    planar robot's first moments normal to its links stay 0, for instance).
    """
    ana, _, pi = crossing_rows_of(problem)
    mech = _mech(problem)
    _, R = rg.form_rows(mech, ana.kin)
    keys = design_parameters(problem)
    _, J = rg.parameter_map(problem, keys)
    names = rg.parameter_names(mech)
    scale = float(np.max(np.abs(R)))
    movable = np.max(np.abs(J), axis=1) > 1e-12
    cols = [k for k in range(R.shape[1]) if movable[k] and np.max(np.abs(R[:, k])) > 1e-9 * scale]
    Ra = R[:, cols]
    _, sv, vt = np.linalg.svd(Ra)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0
    null = vt[rank:]
    null = np.array([v / v[np.argmax(np.abs(v))] for v in null]).reshape(-1, len(cols))
    return MotionIndependence(
        active=[names[k] for k in cols], rank=rank, null=null, coefficients=R @ pi
    )
