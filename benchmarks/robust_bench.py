"""Robustness throughput: Monte Carlo trials per second of the five-bar (issue 26).

The case of the issue's goals: the thesis five-bar's time-optimal plan under
``limits.effort = 1.0`` N m, drives saturating at 1.0 N m, a 1 kHz loop with a
2^17 counts/turn encoder and a 1 ms delay, +-10 % uniform independent error on every mass
and inertia (``robot.m*``, ``robot.I*``), the ``crossing-aware`` controller, RK4 step
1 ms. :func:`rows` runs :data:`TRIALS` trials in this process (``crossing.robust``,
``workers = 1``) and reports trials/s of wall and of CPU, the projection to 1,000 trials on
2 workers (the CPU rate times 2: the best two cores can do, no Dask overhead counted) and
the target (1,000 trials in <= 60 s on 2 cores), with the fraction ``ok`` beside it
(informative: the nominal plan, not a robust one).
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
import time

__all__ = ["TRIALS", "TARGET_S", "rows"]

TRIALS = {True: 6, False: 30}
"""Trials per run: quick, full."""
TARGET_S = 60.0
"""Issue 26: 1,000 trials of the five-bar in at most this many seconds on 2 cores."""


def rows(quick: bool = True) -> list[dict]:
    """One row: trials, wall and CPU rates, the 1,000-trial projection and the target."""
    import crossing
    from crossing.record import solution_record

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "topt.csv")
        sets = ["plan.method=nlp", "nlp.objective=time", "limits.effort=1.0"]
        pb = crossing.load_problem("five_bar_thesis", sets)
        with contextlib.redirect_stderr(io.StringIO()):
            sol = crossing.plan(pb)
        if not sol.found:
            return [{"name": "five-bar time-optimal", "error": f"plan {sol.status}"}]
        crossing.write_csv(sol.trajectory, path, solution_record(pb, sol, sets))
        from crossing.sim import load_for_record, record_of

        pb = load_for_record("five_bar_thesis", sets, record_of(path))
        n = TRIALS[bool(quick)]
        w0, c0 = time.perf_counter(), time.process_time()
        res = crossing.robust(
            pb,
            path,
            "crossing-aware",
            n,
            {"robot.m*": 0.1, "robot.I*": 0.1},
            rate=1000.0,
            delay=1e-3,
            encoder=2.0**17,
            saturate=1.0,
            seed=0,
            workers=1,
        )
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    per_cpu = n / cpu
    projected = 1000.0 / (2 * per_cpu)
    return [
        {
            "name": "five-bar time-optimal, 1 kHz, 2^17, 1 ms, sat 1 N m, +-10 %",
            "trials": n,
            "wall_s": wall,
            "cpu_s": cpu,
            "trials_per_s": n / wall,
            "trials_per_cpu_s": per_cpu,
            "projected_1000_on_2_cores_s": projected,
            "target_s": TARGET_S,
            "met": projected <= TARGET_S,
            "ok": res.ok,
            "success_fraction": res.success_fraction,
        }
    ]
