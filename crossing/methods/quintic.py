"""``quintic``: the naive rest-to-rest 5th-order law (thesis 5.39/5.63), for contrast.

It ignores the crossing condition, so the efforts are unbounded near the crossing
(status ``crossing_violated``); no sample is taken at the pole.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from crossing.analysis import analyse_crossing
from crossing.errors import CrossingError
from crossing.methods.base import Method
from crossing.roots import brentq
from crossing.sampling import locus_times, residual_of_law, sample_law, sample_times
from crossing.solution import CROSSING_VIOLATED, OK, Solution
from crossing.timing import rest_to_rest_quintic

__all__ = ["METHOD", "QuinticOptions", "plan"]


@dataclass(frozen=True)
class QuinticOptions:
    """duration: tf [s]; samples: number of uniform samples."""

    duration: float
    samples: int


def options(problem) -> QuinticOptions:
    """The quintic's options from ``problem`` (the timing.crossing_* keys are unused)."""
    return QuinticOptions(float(problem.duration), int(problem.samples))


def _crossing_instant(law, s_star: float, tf: float) -> float:
    return float(brentq(lambda t: float(law(t, 0)) - s_star, 0.0, tf, xtol=1e-14))


def plan(problem, mech, path) -> Solution:
    """The rest-to-rest quintic on ``path``; where it crosses, the violated residual."""
    o = options(problem)
    timings: dict[str, float] = {}
    tf = o.duration
    law = rest_to_rest_quintic(0.0, tf, 0.0, 1.0)
    t0 = time.perf_counter()
    try:
        ana = analyse_crossing(mech, path, None)
    except CrossingError:
        ana = None
    timings["analysis"] = time.perf_counter() - t0
    tc = None if ana is None else _crossing_instant(law, ana.s_star, tf)
    times, _ = sample_times(tf, o.samples, pole=tc)
    t1 = time.perf_counter()
    traj = sample_law(mech, path, law, times)
    timings["sampling"] = time.perf_counter() - t1
    if ana is None:
        return Solution(
            found=True,
            status=OK,
            method="quintic",
            trajectory=traj,
            law=law,
            message="quintic: rest-to-rest, the path does not meet the Type 2 locus",
            timings=timings,
        )
    k = int(np.argmin(np.abs(times - tc)))
    res = residual_of_law(mech, path, law, tc, traj.q_full[k])
    locus = locus_times(mech, path, law, traj)
    return Solution(
        found=True,
        status=CROSSING_VIOLATED,
        message=(
            f"quintic: crossing condition violated at t = {tc:.6g} s (t_s.W_p = {res:.4g}): "
            f"efforts are unbounded near the crossing (~1/|t - {tc:.4g}|; peak sampled "
            f"|tau| = {np.max(traj.peak_effort):.4g}); use plan.method = polynomial or "
            "piecewise"
        ),
        method="quintic",
        trajectory=traj,
        analysis=ana,
        crossing_time=tc,
        crossing_residual=res,
        locus_times=locus,
        law=law,
        timings=timings,
    )


METHOD = Method(
    name="quintic",
    summary="naive rest-to-rest quintic, ignores the crossing condition (thesis 5.39/5.63)",
    options=options,
    plan=plan,
)
