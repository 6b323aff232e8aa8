"""What the polynomial crossing laws share: options, law checks, sampling, verification."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from crossing.analysis import analyse_crossing
from crossing.errors import ProblemError, UnreachablePoseError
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
    notes, bad = law_remarks(mech, path, law, 0.0, tf, s_star=ana.s_star)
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
