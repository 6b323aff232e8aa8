"""Automatic timing of the crossing laws: a search of the (ts, s_d) plane.

``timing.crossing_time = "auto"`` and/or ``timing.crossing_speed = "auto"`` (the
``polynomial`` and ``piecewise`` methods): every law of a grid of crossing times ``ts``
(``TIME_POINTS`` in ``[0.02, 0.98] tf``) and crossing speeds ``s_d`` (``SPEED_POINTS``,
geometric in ``[0.05, 5] / tf``) is built by the method's own law builder
(:func:`crossing.timing.eighth_order_crossing_law` or
:func:`crossing.timing.piecewise_crossing_law`, ``s_dd(ts)`` from the crossing condition)
and checked:

- the law can be fitted;
- it never runs backwards and stays on ``[0, 1]`` (the tests of
  :func:`crossing.sampling.law_remarks`, on the same 2001 uniform times): a forward law
  on the segment meets the locus once, at ``ts`` (the path meets it once);
- its efforts stay within ``limits.effort`` and its actuated rates within
  ``limits.velocity``: the efforts along the path are ``A(s) s_dd + B(s) s_d^2 + C(s)``
  (:func:`crossing.time_optimal.cached_path_coefficients`, exact at each grid point of
  the path, the crossing's own point left out: its neighbours bound it), read at the
  instants the law passes the grid points.

Among the valid laws the one with the least peak effort (``max |tau_i| / limit_i``, or
``max |tau_i|`` without limits) is chosen, or with ``timing.auto_objective = "duration"``
the least ``timing.duration`` that has a valid law (bisection; the peak decides between
the laws at that duration). The chosen law is then planned as usual (sampled, verified
by the core); if the core refuses it, the next best is tried. No valid law: the message
gives the region searched and how many laws fail each check.

The laws are affine in ``(s_d, s_dd)`` for a fixed ``ts`` (the fit is linear in its
conditions), so each crossing time costs three fits; the speeds are vectorised.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from crossing.errors import CrossingError, ProblemError

__all__ = [
    "AUTO",
    "CODES",
    "TIME_POINTS",
    "SPEED_POINTS",
    "TimingSearch",
    "is_auto",
    "search_timing",
    "plan_auto",
]

AUTO = "auto"
"""The value of ``timing.crossing_time`` / ``timing.crossing_speed`` that asks for the search."""
CODES = ("valid", "no law", "runs backwards", "leaves [0, 1]", "effort limit", "velocity limit")
"""Outcome of a candidate law, by code."""
TIME_POINTS = 49
"""Crossing times searched in ``[0.02, 0.98] tf``."""
SPEED_POINTS = 40
"""Crossing speeds searched, geometric in ``[0.05, 5] / tf``."""
PATH_GRID = 200
"""Stages of the path grid of the effort coefficients."""
CHECK_TIMES = 2001
"""Uniform times of the forward and [0, 1] checks (as :func:`crossing.sampling.law_remarks`)."""
COARSE = (4, 3)
"""Strides of the crossing times and speeds of the coarse plane (the bisection's)."""
FULL_STEPS = 5
"""Bisection steps of the full plane after the coarse one (about 0.6 % of the duration)."""
TRIES = 3
"""Laws planned (best first) before giving up when the core refuses the chosen one."""
_TOL = 1e-9


def is_auto(problem) -> bool:
    """Whether ``problem`` asks for automatic timing."""
    return AUTO in (problem.crossing_time, problem.crossing_speed)


@dataclass
class TimingSearch:
    """The (ts, s_d) plane searched and what each law gave.

    Attributes:
        method: ``polynomial`` or ``piecewise``.
        duration: tf of the chosen law (and of the map) [s].
        times: (nt,) crossing times searched [s].
        speeds: (ns,) crossing speeds searched [1/s].
        code: (nt, ns) index into :data:`CODES`.
        peak: (nt, ns) ``max |tau_i| / w_i`` of the valid laws (NaN elsewhere).
        crossing_time, crossing_speed: the chosen values (None: no valid law).
        objective: ``peak`` or ``duration``.
        durations: the durations tried by the ``duration`` objective [s].
        timings: wall-clock seconds per stage.
    """

    method: str
    duration: float
    times: np.ndarray
    speeds: np.ndarray
    code: np.ndarray
    peak: np.ndarray
    crossing_time: float | None = None
    crossing_speed: float | None = None
    objective: str = "peak"
    durations: list[float] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        """Whether a valid law was found."""
        return self.crossing_time is not None

    def ranked(self) -> list[tuple[float, float]]:
        """Valid ``(ts, s_d)`` by increasing peak."""
        ok = np.argwhere(self.code == 0)
        order = np.argsort(self.peak[ok[:, 0], ok[:, 1]], kind="stable")
        return [(float(self.times[i]), float(self.speeds[j])) for i, j in ok[order]]

    def summary(self) -> str:
        """The region searched and how many laws each check refused."""
        n = self.code.size
        parts = [f"{int(np.sum(self.code == k))} {CODES[k]}" for k in range(len(CODES))]
        parts = [p for p in parts if not p.startswith("0 ")]
        ts, sd = self.times, self.speeds
        return (
            f"searched {len(ts)} crossing times in [{ts[0]:.4g}, {ts[-1]:.4g}] s x {len(sd)} "
            f"crossing speeds in [{sd[0]:.4g}, {sd[-1]:.4g}] 1/s (timing.duration = "
            f"{self.duration:.4g} s): of {n} laws, " + ", ".join(parts)
        )

    def record(self) -> dict:
        """JSON-ready: the chosen values and the search's outcome."""
        return {
            "crossing_time": self.crossing_time,
            "crossing_speed": self.crossing_speed,
            "duration": self.duration,
            "objective": self.objective,
            "searched": self.summary(),
            "durations_tried": list(self.durations),
            "timings": dict(self.timings),
        }


def _basis(make: Callable, ana, tf: float, ts: float):
    """The law's affine parts at ``ts``: ``law = L0 + s_d L1 + s_dd L2`` (or None)."""
    try:
        laws = [
            make(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd) for sd, sdd in ((0, 0), (1, 0), (0, 1))
        ]
    except CrossingError:
        return None
    return laws


def _evaluate(laws, t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v0, v1, v2 = (np.asarray(law(t, order), float) for law in laws)
    return v0, v1 - v0, v2 - v0


def _plane(
    make, ana, co, tf, times, speeds, weight, limited, vlim
) -> tuple[np.ndarray, np.ndarray]:
    """(code, peak) of every law of the plane at duration ``tf``."""
    nt, ns = len(times), len(speeds)
    code = np.zeros((nt, ns), int)
    peak = np.full((nt, ns), np.nan)
    tt = np.linspace(0.0, tf, CHECK_TIMES)
    sdd_of = np.array([ana.condition.required_acceleration(float(v)) for v in speeds])
    keep = np.ones(len(co.s), bool)
    if co.k_star is not None:
        keep[co.k_star] = False  # its finite-limit row assumes zero jerk: the neighbours bound it
    sg = co.s[keep]
    A, B, C, QP = co.A[keep], co.B[keep], co.C[keep], co.qp[keep]
    for i, ts in enumerate(times):
        laws = _basis(make, ana, tf, float(ts))
        if laws is None:
            code[i] = 1
            continue
        s0, s1, s2 = _evaluate(laws, tt, 0)
        d0, d1, d2 = _evaluate(laws, tt, 1)
        S = s0[None] + speeds[:, None] * s1[None] + sdd_of[:, None] * s2[None]
        V = d0[None] + speeds[:, None] * d1[None] + sdd_of[:, None] * d2[None]
        back = np.min(V, axis=1) < -_TOL * np.maximum(1.0, np.max(np.abs(V), axis=1))
        out = (np.min(S, axis=1) < -_TOL) | (np.max(S, axis=1) > 1 + _TOL)
        code[i, back] = 2
        code[i, ~back & out] = 3
        for j in np.flatnonzero(~back & ~out):
            sd, sdd = float(speeds[j]), float(sdd_of[j])
            tk = np.interp(sg, S[j], tt)
            for _ in range(2):  # Newton on s(t) = s_k from the interpolated instants
                a0, a1, a2 = _evaluate(laws, tk, 0)
                b0, b1, b2 = _evaluate(laws, tk, 1)
                v = b0 + sd * b1 + sdd * b2
                tk = np.clip(
                    tk - (a0 + sd * a1 + sdd * a2 - sg) / np.where(v > 0, v, np.inf), 0, tf
                )
            b0, b1, b2 = _evaluate(laws, tk, 1)
            c0, c1, c2 = _evaluate(laws, tk, 2)
            v = b0 + sd * b1 + sdd * b2
            acc = c0 + sd * c1 + sdd * c2
            tau = A * acc[:, None] + B * (v * v)[:, None] + C
            p = float(np.max(np.abs(tau) / weight))
            if vlim is not None and np.any(np.abs(QP * v[:, None]) > vlim):
                code[i, j] = 5
            elif limited and p > 1.0:
                code[i, j] = 4
            peak[i, j] = p
    peak[code != 0] = np.nan
    return code, peak


def search_timing(problem, mech, path, method: str, make: Callable, ana) -> TimingSearch:
    """Search the (ts, s_d) plane of ``problem`` (see the module docstring).

    Args:
        problem: the problem (``timing.crossing_time`` / ``crossing_speed``: a number
            fixes that coordinate of the plane, ``"auto"`` searches it).
        mech: the mechanism.
        path: the problem's line.
        method: ``polynomial`` or ``piecewise``.
        make: the method's law builder ``make(t0, ts, tf, s0, s*, s1, s_d, s_dd)``.
        ana: the crossing analysis of the path.

    Raises:
        ProblemError: ``timing.auto_objective = "duration"`` without ``limits.effort``.
    """
    from crossing.time_optimal import cached_path_coefficients

    t0 = time.perf_counter()
    objective = (problem.data.get("timing") or {}).get("auto_objective", "peak")
    co, _ = cached_path_coefficients(problem, mech, path, PATH_GRID, ana)
    t_coeff = time.perf_counter() - t0
    limited = problem.effort_limit is not None
    weight = np.asarray(problem.effort_limit, float) if limited else np.ones(mech.n_act)
    vlim = None if problem.velocity_limit is None else np.asarray(problem.velocity_limit, float)

    def plane(tf: float, coarse: bool = False):
        ts = problem.crossing_time
        sd = problem.crossing_speed
        times = np.linspace(0.02 * tf, 0.98 * tf, TIME_POINTS) if ts == AUTO else np.array([ts])
        speeds = np.geomspace(0.05 / tf, 5.0 / tf, SPEED_POINTS) if sd == AUTO else np.array([sd])
        if coarse:  # a subset of the full plane (the bisection's look)
            times, speeds = times[:: COARSE[0]], speeds[:: COARSE[1]]
        code, peak = _plane(make, ana, co, tf, times, speeds, weight, limited, vlim)
        return TimingSearch(method, tf, times, speeds, code, peak, objective=objective)

    tf = float(problem.duration)
    if objective == "duration":
        if problem.effort_limit is None:
            raise ProblemError(
                'timing.auto_objective = "duration" needs limits.effort (without a limit the '
                'least duration is 0); set limits.effort or timing.auto_objective = "peak"',
                key="timing.auto_objective",
            )
        res, tried = _least_duration(plane, tf)
    else:
        res, tried = plane(tf), [tf]
    res.durations = tried
    ranked = res.ranked()
    if ranked:
        res.crossing_time, res.crossing_speed = ranked[0]
    res.timings = {"coefficients": t_coeff, "search": time.perf_counter() - t0 - t_coeff}
    return res


def _least_duration(plane, tf: float) -> tuple[TimingSearch, list[float]]:
    """The plane at the least duration with a valid law (bisection to 0.1 %).

    The bisection looks at the coarse plane (a subset of the full one, :data:`COARSE`)
    to 0.1 %, then at the full plane on [0.8, 1] times that duration (:data:`FULL_STEPS`).
    """
    tried = [tf]
    hi = plane(tf)
    k = 0
    while not np.any(hi.code == 0) and k < 6:  # no valid law at tf: longer motions
        tf *= 2.0
        tried.append(tf)
        hi, k = plane(tf), k + 1
    if not np.any(hi.code == 0):
        return hi, tried
    lo_t, hi_t = 0.0, tf
    for _ in range(14):
        mid = 0.5 * (lo_t + hi_t)
        if mid < 1e-3:
            lo_t = mid
            continue
        tried.append(mid)
        res = plane(mid, coarse=True)
        if np.any(res.code == 0):
            hi_t = mid
        else:
            lo_t = mid
        if hi_t - lo_t <= 1e-3 * hi_t:
            break
    # the full plane may hold shorter laws: bisection on [0.8, 1] times the coarse result
    if hi_t != tf:
        hi = plane(hi_t)
    lo_t = 0.8 * hi_t
    for _ in range(FULL_STEPS):
        mid = 0.5 * (lo_t + hi_t)
        tried.append(mid)
        res = plane(mid)
        if np.any(res.code == 0):
            hi, hi_t = res, mid
        else:
            lo_t = mid
    return hi, tried


def plan_auto(problem, mech, path, name: str, make: Callable, plan_law: Callable):
    """Plan ``problem`` with its automatic timing (see the module docstring).

    ``plan_law(problem, mech, path, name, make)`` plans one explicit timing (the
    method's :func:`crossing.methods._crossing_law.plan_crossing_law`). Returns its
    :class:`~crossing.solution.Solution` with ``extra["auto_timing"]`` (the chosen values
    and the search) and the chosen values in the message; a refusal whose message gives
    the region searched and why each part fails when no law is valid.
    """
    from crossing.analysis import analyse_crossing
    from crossing.solution import INVALID_MOTION, refused

    ana = analyse_crossing(mech, path, None)
    res = search_timing(problem, mech, path, name, make, ana)
    extra = {"auto_timing": res.record(), "auto_search": res}
    if not res.found:
        return refused(
            name,
            INVALID_MOTION,
            f"{name}: no valid law for the automatic timing: {res.summary()}; widen "
            "timing.duration, relax limits.effort / limits.velocity, or fix "
            "timing.crossing_time / timing.crossing_speed",
            analysis=ana,
            extra=extra,
        )
    last = None
    for ts, sd in res.ranked()[:TRIES]:
        chosen = problem.with_overrides(
            {
                "timing.crossing_time": ts,
                "timing.crossing_speed": sd,
                "timing.duration": res.duration,
            }
        )
        sol = plan_law(chosen, mech, path, name, make)
        last = sol
        if sol.found and not any("backwards" in w or "leaves" in w for w in sol.warnings):
            res.crossing_time, res.crossing_speed = ts, sd
            extra["auto_timing"] = res.record()
            sol.extra.update(extra)
            sol.message = (
                f"{sol.message}; automatic timing: timing.crossing_time = {ts:.6g} s, "
                f"timing.crossing_speed = {sd:.6g} 1/s, timing.duration = {res.duration:.6g} s "
                f"(least {'duration' if res.objective == 'duration' else 'peak effort'} of "
                f"{int(np.sum(res.code == 0))} valid laws)"
            )
            return sol
    last.extra.update(extra)
    last.message = (
        f"{last.message} (automatic timing: the {TRIES} best laws of the search were "
        f"refused; {res.summary()})"
    )
    return last
