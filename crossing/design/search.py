"""The search for the design: values of the varied keys that let the crossing exist.

Every candidate is planned with :func:`crossing.plan` (re-verified on its sample grid);
one key is searched by its feasible interval then a bounded scalar minimisation, several
by a few starts then Powell's method. The winner is re-planned.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing import regressor as rg
from crossing.design.linear import crossing_rows_of, mech_of
from crossing.design.objectives import (
    OBJECTIVES,
    clean_law,
    limits_violation,
    objective_value,
    require_weights,
    total_mass,
)
from crossing.design.parameters import check_vary, vary_bounds
from crossing.errors import ProblemError
from crossing.problem.keys import short

__all__ = ["DesignResult", "design"]

_PENALTY = 1e12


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
        window: key -> (lo, hi), the interval of the one varied key where its laws are
            valid as the search found them (bisected edges, to 1e-4 of the bounds;
            ``margin``: clean laws) (None: several keys, or no valid value).
        problem: the :class:`crossing.problem.Problem` at the optimum (its record's).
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
    problem: Any = None
    window: dict[str, tuple[float, float]] | None = None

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
            "window": None
            if self.window is None
            else {k: [float(lo), float(hi)] for k, (lo, hi) in self.window.items()},
        }


class _Evaluator:
    def __init__(self, problem, vary, objective, method, actuators, progress):
        self.problem, self.vary, self.objective = problem, vary, objective
        self.method, self.actuators, self.progress = method, actuators, progress
        self.keys = list(vary)
        self.cache: dict[tuple, _Eval] = {}
        self.window: tuple[float, float] | None = None
        self.mass0 = total_mass(rg.with_key_values(problem, {k: lo for k, (lo, _) in vary.items()}))

    def value_of(self, prob, sol) -> float:
        return objective_value(prob, sol, self.objective, self.actuators, self.mass0)

    def __call__(self, x: Sequence[float]) -> _Eval:
        from crossing.planning import plan

        vals = {k: float(v) for k, v in zip(self.keys, x, strict=True)}
        key = tuple(round(v, 12) for v in vals.values())
        if key in self.cache:
            return self.cache[key]
        prob = rg.with_key_values(self.problem, vals)
        sol = plan(prob, self.method)
        if not sol.found or sol.status != "ok":
            ev = _Eval(vals, None, sol.status, sol.message, sol)
        else:
            bad = limits_violation(prob, sol.trajectory)
            if bad:
                ev = _Eval(vals, None, "limits", bad, sol)
            elif self.objective == "margin" and not clean_law(sol):
                ev = _Eval(vals, None, "not_clean", "; ".join(sol.warnings), sol)
            else:
                ev = _Eval(vals, self.value_of(prob, sol), "ok", sol.message, sol)
        self.cache[key] = ev
        if self.progress:
            shown = ", ".join(f"{k}={v:.6g}" for k, v in vals.items())
            res = f"{ev.objective:.6g}" if ev.ok else ev.status
            self.progress(f"plan {len(self.cache)}: {shown} -> {res}")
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
        pi = rg.parameters(mech_of(rg.with_key_values(problem, {key: float(v)})))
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
        if ev([lo]).ok:
            ev.window = (lo, lo)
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
    ev.window = (left, right)
    if objective == "margin":  # the centre of the window, farthest from both edges
        ev([0.5 * (left + right)])
        return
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
    cur = np.array([rg.key_value(ev.problem, k) for k in ev.keys])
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


MAX_GRID = 1000
"""Largest ``n_grid`` of :func:`design` (each point is one plan)."""
MAX_PLANS = 10_000
"""Largest ``max_plans`` of :func:`design`."""


def _check_options(actuators, n_grid, max_plans, progress) -> None:
    """Refuse :func:`design` options of the wrong type or beyond their bounds."""
    if actuators is not None and (
        isinstance(actuators, str)
        or not isinstance(actuators, Sequence)
        or not actuators
        or not all(isinstance(a, str) and a for a in actuators)
    ):
        raise ProblemError(
            f"actuators: give a non-empty list of actuator names (e.g. ['q1', 'q2']) or None "
            f"for all of them, not {short(actuators)}",
            argument="actuators",
        )
    for name, value, lo, hi in (
        ("n_grid", n_grid, 2, MAX_GRID),
        ("max_plans", max_plans, 1, MAX_PLANS),
    ):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | np.integer)
            or not lo <= value <= hi
        ):
            raise ProblemError(
                f"{name}: give an integer from {lo} to {hi:,} (one plan each), not {short(value)}",
                argument=name,
            )
    if progress not in (None, False) and not callable(progress):
        raise ProblemError(
            f"progress: give a function of one line of text (e.g. print) or None (quiet), not "
            f"{short(progress)}",
            argument="progress",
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
    progress: Callable[[str], None] | None = None,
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
        progress: called with one line per plan (e.g. a printer to stderr); None: quiet.

    Returns:
        :class:`DesignResult`; ``found=False`` (status ``infeasible``) when no value in the
        bounds gives a valid crossing, with the least infeasible values and their reason.

    Raises:
        ProblemError: not a Problem, ``vary`` not a mapping of (lo, hi) number pairs, an
            option of the wrong type or beyond its bound (:data:`MAX_GRID`,
            :data:`MAX_PLANS`), an unknown objective, a key that is not a design parameter,
            reversed or unphysical bounds, ``limits.effort`` missing with mixed effort units.
    """
    from crossing.planning import plan

    if not hasattr(problem, "robot_spec"):
        raise ProblemError(
            f"design() needs a Problem (crossing.load_problem), got {type(problem).__name__}",
            argument="problem",
        )
    if objective not in OBJECTIVES:
        raise ProblemError(
            f"objective: unknown design objective {objective!r}; choose one of: "
            + ", ".join(OBJECTIVES),
            argument="objective",
            objective=objective,
        )
    vary = vary_bounds(vary)
    _check_options(actuators, n_grid, max_plans, progress)
    check_vary(problem, vary)
    for key in ("crossing_time", "crossing_speed"):
        if getattr(problem, key, None) == "auto":  # the design predicts s_dd from a speed
            raise ProblemError(
                f'timing.{key} = "auto" is for crossing plan; a design plans with a given '
                f"timing: set timing.{key} to a number (crossing plan prints the chosen one)",
                key=f"timing.{key}",
                value="auto",
            )
    method = method or problem.method
    require_weights(problem, objective, actuators)
    if objective == "margin" and len(vary) != 1:
        raise ProblemError(
            "objective: margin needs one varied key (it is the distance to the edges of "
            "that key's window); vary one key, or choose peak, effort or added_mass",
            argument="objective",
        )
    ev = _Evaluator(problem, vary, objective, method, actuators, progress)
    # before: the problem's own values (clipped into the bounds only for the search)
    sol0 = plan(problem, method)
    before = None
    if (
        sol0.found
        and sol0.status == "ok"
        and not limits_violation(problem, sol0.trajectory)
        and (objective != "margin" or clean_law(sol0))
    ):
        before = (
            total_mass(problem) - ev.mass0
            if objective == "added_mass"
            else ev.value_of(problem, sol0)
        )
    if len(vary) == 1:
        (lo, hi) = next(iter(vary.values()))
        _search_1d(ev, lo, hi, objective, n_grid, max_plans)
    else:
        _search_nd(ev, list(vary.values()), max_plans)
    evs = list(ev.cache.values())
    if objective == "margin":
        key = ev.keys[0]
        left, right = ev.window if ev.window is not None else (np.nan, np.nan)
        for e in evs:  # the distance to the nearer edge, maximised (minus, minimised)
            if e.ok:
                e.objective = -min(e.values[key] - left, right - e.values[key])
        if before is not None:
            v0 = rg.key_value(problem, key)
            before = min(v0 - left, right - v0) if left <= v0 <= right else None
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
            problem=rg.with_key_values(problem, worst.values),
        )
    best = min(okays, key=lambda e: e.objective)
    # re-plan the winner (plan() re-verifies on its sample grid) and re-evaluate it
    prob = rg.with_key_values(problem, best.values)
    sol = plan(prob, method)
    ok = sol.found and sol.status == "ok" and not limits_violation(prob, sol.trajectory)
    window = None if ev.window is None else {ev.keys[0]: ev.window}
    if objective == "margin":
        ok = ok and clean_law(sol)
        after = -best.objective if ok else None
    else:
        after = ev.value_of(prob, sol) if ok else None
    shown = ", ".join(f"{k} = {v:.6g}" for k, v in best.values.items())
    done = f"{objective} minimised at {shown}"
    if objective == "margin" and window:
        (lo_w, hi_w) = ev.window
        done = (
            f"margin maximised at {shown}: {after:.4g} from the edges of the window "
            f"[{lo_w:.6g}, {hi_w:.6g}] of clean laws"
            if ok
            else done
        )
    return DesignResult(
        found=bool(ok),
        status="ok" if ok else sol.status,
        message=done if ok else sol.message,
        objective=objective,
        varied=vary,
        optimum=best.values,
        before=before,
        after=after,
        solution=sol,
        evaluations=len(evs) + 2,
        history=history,
        problem=prob,
        window=window,
    )


def _least_infeasible(evs: list[_Eval]) -> _Eval:
    """The tried design whose refusal is mildest: limits exceeded, else the first probe.

    A one-key search probes first the value whose predicted s_dd(ts) is gentlest.
    """
    order = {"limits": 0, "invalid_motion": 1}
    return min(evs, key=lambda e: order.get(e.status, 2))  # min keeps the first of ties
