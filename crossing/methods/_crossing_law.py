"""What the polynomial crossing laws share: options, law checks, sampling, verification."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import CrossingError, ProblemError, UnreachablePoseError
from crossing.sampling import law_remarks, locus_times, residual_at, sample_law, sample_times
from crossing.solution import INVALID_MOTION, Solution, refused, sampled_solution

__all__ = ["CrossingLawOptions", "crossing_law_options", "plan_crossing_law"]


@dataclass(frozen=True)
class CrossingLawOptions:
    """Options of a law through the crossing at a given instant and speed.

    Attributes:
        duration: tf [s]; crossing_time: ts [s]; crossing_speed: s_d(ts) [1/s];
        samples: number of uniform samples of the law.
    """

    duration: float
    crossing_time: float
    crossing_speed: float
    samples: int


def crossing_law_options(problem, method: str) -> CrossingLawOptions:
    """The options of ``method`` from ``problem`` (both timing keys are required)."""
    ts, sd = problem.crossing_time, problem.crossing_speed
    if ts is None or sd is None:
        missing = "timing.crossing_time" if ts is None else "timing.crossing_speed"
        raise ProblemError(
            f"plan.method = {method} needs timing.crossing_time and timing.crossing_speed; "
            f"set them (e.g. timing.crossing_time = 1, timing.crossing_speed = 1) or use "
            "plan.method = quintic",
            key=missing,
        )
    return CrossingLawOptions(float(problem.duration), float(ts), float(sd), int(problem.samples))


COARSE_STRIDE = 4
"""Stride (in candidates of the 1 % grid) of the look for a forward crossing time beyond
the ones nearest to ``s* tf``: a forward interval narrower than it, between two
candidates that run backwards, may be missed."""


def _margin(make: Callable, ana, tf: float, tt: np.ndarray, ts: float, sd: float, sdd: float):
    """How far the law through ``(ts, sd, sdd)`` is from never running backwards.

    ``min s_d + 1e-9 max(1, max |s_d|)`` on the times ``tt`` [1/s]: >= 0 exactly when the
    law is forward (the test of :func:`crossing.sampling.law_remarks`); -inf when the law
    cannot be fitted.
    """
    try:
        law = make(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd)
    except CrossingError:
        return -np.inf
    v = law(tt, 1)
    return float(np.min(v) + 1e-9 * max(1.0, float(np.max(np.abs(v)))))


def _nearest_forward(margin: Callable[[int], float], order: np.ndarray) -> int | None:
    """The first index of ``order`` (indices by distance to a target) with margin >= 0.

    None when none is found. For a margin whose forward indices form intervals of at
    least :data:`COARSE_STRIDE` indices (the laws of this module: one interval per
    speed, or none), this is what a scan of ``order`` returns, in about 20-40 evaluations instead
    of ``len(order)``: the five nearest indices in the scan's order; then every
    :data:`COARSE_STRIDE`-th index on each side, outwards, up to the first forward one;
    failing that, the largest margins refined by ternary
    search around the two best of them (a forward interval narrower than the stride);
    then, on each side of the target with a forward index, bisection between the nearest
    index known to run backwards and the nearest forward one.
    """
    n = len(order)
    for k in order[:5].tolist():  # the scan's first five, in its order
        if margin(k) >= 0.0:
            return k
    near = order[:5]
    lo_in, hi_in = int(near.min()), int(near.max())  # known backwards: lo_in..hi_in
    coarse = sorted({*range(0, n, COARSE_STRIDE), n - 1} - set(range(lo_in, hi_in + 1)))
    good = []
    for side in ([k for k in coarse if k < lo_in][::-1], [k for k in coarse if k > hi_in]):
        for k in side:  # outwards from the target: the first forward one is the nearest
            if margin(k) >= 0.0:
                good.append(k)
                break
    if not good:  # every coarse index was evaluated
        vals = [margin(k) for k in coarse]
        for j in np.argsort(vals)[::-1][:2].tolist():  # the two largest margins
            lo = max(coarse[j] - COARSE_STRIDE, 0)
            hi = min(coarse[j] + COARSE_STRIDE, n - 1)
            while hi - lo > 2:  # ternary search of the largest margin
                m1, m2 = lo + (hi - lo) // 3, hi - (hi - lo) // 3
                if margin(m1) < margin(m2):
                    lo = m1 + 1
                else:
                    hi = m2 - 1
            good += [k for k in range(lo, hi + 1) if margin(k) >= 0.0]
        if not good:
            return None
    rank = np.empty(n, int)
    rank[order] = np.arange(n)
    found = []
    for side, a in (
        ([k for k in good if k < lo_in], lo_in),
        ([k for k in good if k > hi_in], hi_in),
    ):
        if not side:
            continue
        b = min(side, key=lambda k: abs(k - a))  # margin(a) < 0 <= margin(b)
        while abs(b - a) > 1:
            mid = (a + b) // 2
            if margin(mid) >= 0.0:
                b = mid
            else:
                a = mid
        found.append(b)
    return min(found, key=lambda k: rank[k])


def forward_timing(make: Callable, ana, o: CrossingLawOptions) -> tuple[float, float] | None:
    """A ``(timing.crossing_time, timing.crossing_speed)`` whose law never runs backwards.

    The crossing speed as given first, then the uniform pace's ``1/tf`` (and 0.75, 1.25,
    0.5, 1.5 times it); for each, the crossing instant of a 1 % grid of (0, tf) nearest
    to ``s* tf`` (the crossing at a uniform pace) at which the law is forward, found by
    :func:`_nearest_forward` (bisection, not a scan of the grid). Each law is checked on
    2001 uniform times (no poses: s(t) only). None when no candidate works.
    """
    tf = o.duration
    cand = np.linspace(0.02 * tf, 0.98 * tf, 97)
    order = np.argsort(np.abs(cand - ana.s_star * tf))  # the scan's order: nearest first
    tt = np.linspace(0.0, tf, 2001)
    speeds = [o.crossing_speed] + [k / tf for k in (1.0, 0.75, 1.25, 0.5, 1.5)]
    for sd in speeds:
        sdd = ana.condition.required_acceleration(sd)
        memo: dict[int, float] = {}

        def margin(k: int, sd=sd, sdd=sdd, memo=memo) -> float:
            if k not in memo:
                memo[k] = _margin(make, ana, tf, tt, float(cand[k]), sd, sdd)
            return memo[k]

        k = _nearest_forward(margin, order)
        if k is not None:
            return float(cand[k]), float(sd)
    return None


def _with_forward_time(note: str, make: Callable, ana, o: CrossingLawOptions) -> str:
    if not note.startswith("the law runs backwards"):
        return note
    pace = f"near s* tf = {ana.s_star * o.duration:.4g} s, the crossing at a uniform pace"
    found = forward_timing(make, ana, o)
    if found is None:
        return f"{note}; change timing.crossing_time ({pace}) or timing.crossing_speed"
    ts, sd = found
    if sd == o.crossing_speed:
        return f"{note}; timing.crossing_time = {ts:.4g} s avoids it ({pace})"
    return (
        f"{note}; timing.crossing_time = {ts:.4g} s with timing.crossing_speed = {sd:.4g} "
        f"1/s avoids it ({pace}; at timing.crossing_speed = {o.crossing_speed:g} 1/s no "
        "crossing time does)"
    )


def plan_crossing_law(problem, mech, path, name: str, make: Callable) -> Solution:
    """Plan the law ``make(t0, ts, tf, s0, s*, s1, s_d, s_dd)`` through the crossing."""
    o = crossing_law_options(problem, name)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    tf, ts, sd = o.duration, o.crossing_time, o.crossing_speed
    ana = analyse_crossing(mech, path, sd)
    timings["analysis"] = time.perf_counter() - t0
    law = make(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, ana.s_dd)
    kw = {"analysis": ana, "crossing_time": ts, "law": law, "timings": timings}
    notes, bad = law_remarks(mech, path, law, 0.0, tf)
    notes = [_with_forward_time(w, make, ana, o) for w in notes]
    if bad:
        return refused(
            name,
            INVALID_MOTION,
            f"{name} law refused: {bad}; the crossing condition needs s_dd(ts) = "
            f"{ana.s_dd:.6g} 1/s^2 for s_d(ts) = {sd:g} 1/s: change timing.crossing_speed, "
            "timing.crossing_time or timing.duration, or try another plan.method",
            **kw,
        )
    t1 = time.perf_counter()
    times, _ = sample_times(tf, o.samples, ts)
    try:
        traj = sample_law(mech, path, law, times, crossing_time=ts)
    except UnreachablePoseError as e:
        return refused(name, INVALID_MOTION, f"{name} law refused: {e}", **kw)
    timings["sampling"] = time.perf_counter() - t1
    locus = locus_times(mech, path, law, traj)
    residual = residual_at(mech, traj, traj.crossing_index)
    return sampled_solution(
        name,
        f"{name}: crosses the Type 2 locus at t = {ts:g} s (s* = {ana.s_star:.9g}), "
        f"peak |tau| = " + ", ".join(f"{v:.4g}" for v in traj.peak_effort),
        traj,
        crossing_residual=residual,
        locus=locus,
        warnings=notes,
        refusal=f"{name} law refused: ",
        **kw,
    )
