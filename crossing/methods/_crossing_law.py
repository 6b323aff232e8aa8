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


def forward_timing(make: Callable, ana, o: CrossingLawOptions) -> tuple[float, float] | None:
    """A ``(timing.crossing_time, timing.crossing_speed)`` whose law never runs backwards.

    The crossing speed as given first, then the uniform pace's ``1/tf`` (and 0.75, 1.25,
    0.5, 1.5 times it); for each, the crossing instants of a 1 % grid of (0, tf) nearest
    to ``s* tf`` (the crossing at a uniform pace) first. Each law is checked on 2001
    uniform times (no poses: s(t) only). None when no candidate works.
    """
    tf = o.duration
    cand = np.linspace(0.02 * tf, 0.98 * tf, 97)
    cand = cand[np.argsort(np.abs(cand - ana.s_star * tf))]
    tt = np.linspace(0.0, tf, 2001)
    speeds = [o.crossing_speed] + [k / tf for k in (1.0, 0.75, 1.25, 0.5, 1.5)]
    for sd in speeds:
        sdd = ana.condition.required_acceleration(sd)
        for ts in cand:
            try:
                law = make(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd)
            except CrossingError:
                continue
            v = law(tt, 1)
            if np.min(v) >= -1e-9 * max(1.0, float(np.max(np.abs(v)))):
                return float(ts), float(sd)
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
