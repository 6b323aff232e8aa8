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

__all__ = [
    "MAX_STEPS",
    "Integration",
    "check_step",
    "count_steps",
    "integrate",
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
) -> Integration:
    """RK4 from (q0 (nq,), v0 (nv,)) at ``times[0]``, sampled at ``times`` (N,) [s].

    The effort ``control(t, q, v)`` (na,) is evaluated at every stage and clipped to
    ``|tau| <= saturate`` when given. The run stops (``completed=False``) at the last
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
                    t = t0 + i * h
                    k1q, k1v = f(t, q, v)
                    k2q, k2v = f(t + h / 2, step_q(q, h / 2 * k1q), v + h / 2 * k1v)
                    k3q, k3v = f(t + h / 2, step_q(q, h / 2 * k2q), v + h / 2 * k2v)
                    k4q, k4v = f(t + h, step_q(q, h * k3q), v + h * k3v)
                    q = step_q(q, h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q))
                    v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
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
