"""Fixed-step RK4 over a sample grid, with its guards (step bounds, cost bound, progress).

The configuration moves on the joints' Lie group: every stage is ``q (+) h k``
(:meth:`crossing.mechanism.ClosedLoopMechanism.integrate`, quaternions for ball joints),
the velocity stages are tangent (nv,); with revolute and prismatic joints only this is
the plain RK4 on ``q``.

Each interval of the sample grid is split into ``ceil(dt / step)`` equal RK4 steps, so
every sample (and the crossing instant, one of them for the crossing laws) is an
integration node. The cost is proportional to the number of RK4 steps; more than
:data:`MAX_STEPS` are refused up front (:func:`count_steps`), and a long run reports its
progress through a callback about once a second.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from crossing.errors import ProblemError
from crossing.sim.arguments import number
from crossing.sim.dynamics import ClosedLoopDynamics
from crossing.sim.loop import EVENT_TOLERANCE, ControlLoop, Sensor, tick_times

__all__ = [
    "MAX_STEPS",
    "Integration",
    "check_step",
    "count_steps",
    "integrate",
    "integrate_sampled",
    "stderr_progress",
]

MAX_STEPS = 1_000_000
"""Largest number of RK4 steps of one run (about 10 min of the PAMINSA's dynamics on one
core; 2.4 s at the 1 ms default step is 2,400 steps)."""

Progress = Callable[[float, float], None]
"""``progress(t, fraction)``: simulated time [s] and fraction of the grid done [-]."""


def stderr_progress(label: str = "simulate", stream=None) -> Progress:
    """A progress callback printing ``crossing: LABEL t = .. s, ..% (.. s)`` lines."""
    import sys

    start = time.monotonic()
    out = sys.stderr if stream is None else stream

    def progress(t: float, fraction: float) -> None:
        print(
            f"crossing: {label} t = {t:.4g} s, {100 * fraction:.0f} % "
            f"({time.monotonic() - start:.0f} s)",
            file=out,
            flush=True,
        )

    return progress


def check_step(step: object) -> float:
    """``step`` as a float [s]; ProblemError unless a real number, finite and > 0."""
    return number("step", step, unit="s", example="1e-3")


def count_steps(times: np.ndarray, step: float) -> int:
    """Number of RK4 steps :func:`integrate` takes over ``times`` at ``step``.

    Raises:
        ProblemError: more than :data:`MAX_STEPS` (the message gives the smallest step
            that fits, or says the grid itself is too long).
    """
    t = np.asarray(times, float)
    with np.errstate(all="ignore"):
        per = np.ceil(np.diff(t) / step - 1e-9)
        total = float(np.sum(np.maximum(per, 1.0)))
    if math.isfinite(total) and total <= MAX_STEPS:
        return int(total)
    span = float(t[-1] - t[0])
    fit = span / (MAX_STEPS - len(t)) if MAX_STEPS > len(t) else math.inf
    fix = (
        f"use step >= {fit:.3g} s"
        if math.isfinite(fit) and fit > 0
        else "the trajectory has too many samples; re-plan it with fewer"
    )
    raise ProblemError(
        f"step {step:g} s: {total:.3g} RK4 steps over {span:.6g} s of trajectory, at most "
        f"{MAX_STEPS:,} per run; {fix}",
        argument="step",
        value=step,
        steps=total,
        bound=MAX_STEPS,
    )


@dataclass
class Integration:
    """Samples of an integration.

    Attributes:
        t: (N,) sample times [s]; q: (N, nq); v, a: (N, nv); tau: (N, na) applied efforts;
        demand: (N, na) efforts before saturation; completed: False if the run stopped
        early (the arrays then stop at the last finite sample); failure: why ("" if
        completed); saturated_steps: effort evaluations clipped by the saturation.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    demand: np.ndarray
    completed: bool = True
    saturated_steps: int = 0
    failure: str = ""


def integrate(
    dyn: ClosedLoopDynamics,
    q0: np.ndarray,
    v0: np.ndarray,
    times: np.ndarray,
    control: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    step: float = 1e-3,
    saturate: float | None = None,
    progress: Progress | None = None,
    progress_every: float = 1.0,
    loop: ControlLoop | None = None,
) -> Integration:
    """RK4 from (q0 (nq,), v0 (nv,)) at ``times[0]``, sampled at ``times`` (N,) [s].

    The effort ``control(t, q, v)`` (na,) is evaluated at every stage and clipped to
    ``|tau| <= saturate`` when given; with a sampled ``loop`` (:mod:`crossing.sim.loop`)
    it is evaluated at the ticks only, on the measured state, and held in between
    (:func:`integrate_sampled`). The run stops (``completed=False``) at the last
    sample before the state became non-finite or the KKT matrix singular (``Jc`` losing
    rank, e.g. a leg folding flat in a collapse). ``progress(t, fraction)`` is called at
    a sample once ``progress_every`` seconds of wall time have passed since the last call.

    Raises:
        ProblemError: ``dyn`` not a ClosedLoopDynamics, q0/v0 of the wrong shape or not
            finite, ``times`` not increasing or of fewer than 2 samples, a bad step or
            saturation, or more than :data:`MAX_STEPS` steps.
    """
    if not isinstance(dyn, ClosedLoopDynamics):
        raise ProblemError(
            f"dyn: expected a ClosedLoopDynamics, got {type(dyn).__name__}", argument="dyn"
        )
    model = dyn.mech.model
    for name, x, n in (("q0", q0, model.nq), ("v0", v0, model.nv)):
        try:
            arr = np.asarray(x, float)
        except (TypeError, ValueError):
            arr = np.full(0, np.nan)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise ProblemError(
                f"{name}: expected {n} finite numbers, got shape {arr.shape}",
                argument=name,
                shape=arr.shape,
            )
    if saturate is not None and (
        isinstance(saturate, bool)
        or not isinstance(saturate, int | float | np.floating)
        or not (math.isfinite(saturate) and saturate > 0)
    ):
        raise ProblemError(
            f"saturate {saturate!r}: must be a number > 0 [N m or N]", argument="saturate"
        )
    try:
        times = np.asarray(times, float)
    except (TypeError, ValueError):
        raise ProblemError("times: must be numbers [s]", argument="times") from None
    if times.ndim != 1 or len(times) < 2 or not np.all(np.isfinite(times)):
        raise ProblemError("times: need at least 2 finite sample times", argument="times")
    if np.any(np.diff(times) <= 0):
        raise ProblemError("times: sample times must be strictly increasing", argument="times")
    step = check_step(step)
    count_steps(times, step)
    if loop is not None and not loop.continuous:
        return integrate_sampled(
            dyn, q0, v0, times, control, step, saturate, progress, progress_every, loop
        )
    sat = {"n": 0}

    def effort(t, q, v):
        d = np.asarray(control(t, q, v), float)
        if saturate is None:
            return d, d
        u = np.clip(d, -saturate, saturate)
        if np.any(u != d):
            sat["n"] += 1
        return u, d

    def f(t, q, v):
        u, _ = effort(t, q, v)
        return v, dyn.acceleration(q, v, u)

    step_q = dyn.mech.integrate  # q (+) dq on the joints' Lie group (q + dq if nq == nv)
    q, v = dyn.mech.normalize(np.asarray(q0, float)), np.array(v0, float)
    Q, V, A, U, D = [], [], [], [], []
    failure = ""

    def record(t, q, v):
        u, d = effort(t, q, v)
        Q.append(q.copy())
        V.append(v.copy())
        A.append(dyn.acceleration(q, v, u))
        U.append(u)
        D.append(d)

    span = times[-1] - times[0]
    last = time.monotonic()
    with np.errstate(all="ignore"):
        record(times[0], q, v)
        for k in range(len(times) - 1):
            t0, t1 = times[k], times[k + 1]
            n = max(1, math.ceil((t1 - t0) / step - 1e-9))
            h = (t1 - t0) / n
            try:
                for i in range(n):
                    q, v = _rk4(f, step_q, t0 + i * h, q, v, h)
            except np.linalg.LinAlgError:
                failure = f"the KKT matrix became singular after t = {t0:.6g} s (Jc lost rank)"
                break
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                failure = f"the state became non-finite after t = {t0:.6g} s"
                break
            try:
                record(t1, q, v)
            except np.linalg.LinAlgError:
                failure = f"the KKT matrix became singular at t = {t1:.6g} s (Jc lost rank)"
                break
            if not (np.all(np.isfinite(A[-1])) and np.all(np.isfinite(U[-1]))):
                for lst in (Q, V, A, U, D):
                    lst.pop()
                failure = f"the accelerations or efforts became non-finite at t = {t1:.6g} s"
                break
            if progress is not None and time.monotonic() - last >= progress_every:
                last = time.monotonic()
                progress(float(t1), float((t1 - times[0]) / span))
    m = len(Q)
    return Integration(
        t=times[:m],
        q=np.array(Q),
        v=np.array(V),
        a=np.array(A),
        tau=np.array(U),
        demand=np.array(D),
        completed=not failure,
        saturated_steps=sat["n"],
        failure=failure,
    )


def _event_grid(times: np.ndarray, loop: ControlLoop) -> list[tuple[float, list[tuple[int, int]]]]:
    """Integration nodes of a sampled run: ``[(t, [(kind, index), ...]), ...]`` sorted.

    Kinds in the order they act at one node: 0 measurement ``index`` (taken at
    ``t_k - delay``), 1 tick ``index``, 2 plan sample ``index``. Instants within
    :data:`EVENT_TOLERANCE` (relative to the span) of each other are one node, on the plan
    sample's time when one is among them. Measurements due before ``times[0]`` are at
    ``times[0]`` (the robot holds its initial state before the start).
    """
    t0, t1 = float(times[0]), float(times[-1])
    ticks = tick_times(loop, t0, t1)
    ev = [(float(t), 2, i) for i, t in enumerate(times)]
    ev += [(float(t), 1, k) for k, t in enumerate(ticks)]
    ev += [(max(float(t) - loop.delay, t0), 0, k) for k, t in enumerate(ticks)]
    ev.sort(key=lambda e: (e[0], e[1] != 2))  # a plan sample first among equal times
    tol = EVENT_TOLERANCE * max(t1 - t0, 1e-300)
    nodes: list[tuple[float, list[tuple[int, int]]]] = []
    for t, kind, i in ev:
        if nodes and t - nodes[-1][0] <= tol:
            nodes[-1][1].append((kind, i))
        else:
            nodes.append((t, [(kind, i)]))
    out = []
    for t, items in nodes:
        plan_t = [times[i] for kind, i in items if kind == 2]
        out.append((float(plan_t[0]) if plan_t else t, sorted(items)))
    return out


def integrate_sampled(
    dyn: ClosedLoopDynamics,
    q0: np.ndarray,
    v0: np.ndarray,
    times: np.ndarray,
    control: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    step: float,
    saturate: float | None,
    progress: Progress | None,
    progress_every: float,
    loop: ControlLoop,
) -> Integration:
    """RK4 under a sampled control loop (arguments checked by :func:`integrate`).

    The nodes are the plan's samples, the ticks ``k / rate`` and the measurement
    instants ``k / rate - delay`` (:func:`_event_grid`); each interval between nodes is
    split into ``ceil(dt / step)`` RK4 steps under the effort held since the last tick,
    so the hold is exact (no stage straddles a tick). At a tick the controller reads the
    :class:`~crossing.sim.loop.Sensor`'s measurement taken at its instant, its effort
    plus the noise draw is clipped to ``saturate`` and held. A sample records the effort
    in force at its time (a tick at the same time acts first). ``saturated_steps``
    counts the clipped ticks.
    """
    span = times[-1] - times[0]
    if span * loop.rate > MAX_STEPS:
        raise ProblemError(
            f"rate {loop.rate:g} Hz: {span * loop.rate:.3g} ticks over {span:.6g} s, at most "
            f"{MAX_STEPS:,} per run; lower the rate",
            argument="rate",
            value=loop.rate,
        )
    mech = dyn.mech
    prismatic = [u == "N" for u in mech.effort_units]
    sensor = Sensor(loop, mech.actuated_q_indices, mech.actuated_indices, prismatic, v0)
    rng = np.random.default_rng(loop.seed or 0) if loop.noise else None
    step_q = mech.integrate
    q, v = mech.normalize(np.asarray(q0, float)), np.array(v0, float)
    na = mech.n_act
    u, d = np.zeros(na), np.zeros(na)
    measured: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    Q, V, A, U, D = [], [], [], [], []
    failure = ""
    n_sat = 0
    last = time.monotonic()

    def f(t, q, v):
        return v, dyn.acceleration(q, v, u)

    grid = _event_grid(np.asarray(times, float), loop)
    t_prev = grid[0][0]
    with np.errstate(all="ignore"):
        for j, (t_node, items) in enumerate(grid):
            if j:
                n = max(1, math.ceil((t_node - t_prev) / step - 1e-9))
                h = (t_node - t_prev) / n
                try:
                    for i in range(n):
                        q, v = _rk4(f, step_q, t_prev + i * h, q, v, h)
                except np.linalg.LinAlgError:
                    failure = (
                        f"the KKT matrix became singular after t = {t_prev:.6g} s (Jc lost rank)"
                    )
                    break
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    failure = f"the state became non-finite after t = {t_prev:.6g} s"
                    break
            t_prev = t_node
            try:
                for kind, i in items:
                    if kind == 0:
                        measured[i] = sensor.measure(q, v)
                    elif kind == 1:
                        qm, vm = measured.pop(i)
                        d = np.asarray(control(i * loop.period, qm, vm), float)
                        if rng is not None:
                            d = d + rng.normal(0.0, loop.noise, na)
                        u = d if saturate is None else np.clip(d, -saturate, saturate)
                        if saturate is not None and np.any(u != d):
                            n_sat += 1
                    else:
                        Q.append(q.copy())
                        V.append(v.copy())
                        A.append(dyn.acceleration(q, v, u))
                        U.append(u.copy())
                        D.append(d.copy())
                        if not (np.all(np.isfinite(A[-1])) and np.all(np.isfinite(U[-1]))):
                            for lst in (Q, V, A, U, D):
                                lst.pop()
                            failure = (
                                "the accelerations or efforts became non-finite at "
                                f"t = {t_node:.6g} s"
                            )
                            break
            except np.linalg.LinAlgError:
                failure = f"the KKT matrix became singular at t = {t_node:.6g} s (Jc lost rank)"
            if failure:
                break
            if progress is not None and time.monotonic() - last >= progress_every:
                last = time.monotonic()
                progress(float(t_node), float((t_node - times[0]) / span))
    m = len(Q)
    return Integration(
        t=np.asarray(times, float)[:m],
        q=np.array(Q),
        v=np.array(V),
        a=np.array(A),
        tau=np.array(U),
        demand=np.array(D),
        completed=not failure,
        saturated_steps=n_sat,
        failure=failure,
    )


def _rk4(f, step_q, t: float, q: np.ndarray, v: np.ndarray, h: float):
    """One classical Runge-Kutta step of ``(q_d, v_d) = f(t, q, v)`` over ``h`` [s].

    ``q``: (nq,) configuration, moved by ``step_q(q, dq)`` (the Lie-group integration:
    dq a tangent (nv,) increment); ``v``: (nv,) joint velocities. Returns ``(q, v)``.
    """
    k1q, k1v = f(t, q, v)
    k2q, k2v = f(t + h / 2, step_q(q, h / 2 * k1q), v + h / 2 * k1v)
    k3q, k3v = f(t + h / 2, step_q(q, h / 2 * k2q), v + h / 2 * k2v)
    k4q, k4v = f(t + h, step_q(q, h * k3q), v + h * k3v)
    q = step_q(q, h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q))
    return q, v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
