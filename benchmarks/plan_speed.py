"""Planning speed against the issue-13 targets, measured in one process.

``rows()`` gives one row per target: the measured value (median of 5 warm runs), the
target, and whether it is met. Sampling cost is a ratio to one RNEA call of the same
robot measured in the same run, both in process CPU time (so that the ratio survives a
loaded machine); plan times are wall-clock.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

REPEATS = 5


def _median(fn, repeats: int = REPEATS, clock=time.perf_counter) -> float:
    fn()  # warm
    ts = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        ts.append(clock() - t0)
    return float(statistics.median(ts))


def _rnea_seconds(mech, q) -> float:
    v = np.full(mech.nv, 0.1)
    n = 2000
    t0 = time.process_time()
    for _ in range(n):
        mech.rnea(q, v, v)
    return (time.process_time() - t0) / n


def _sampling_row(name: str, method: str) -> dict:
    import crossing
    from crossing.path import LinePath
    from crossing.sampling import sample_law, sample_times

    p = crossing.load_problem(name)
    mech = crossing.build_mechanism(p)
    sol = crossing.plan(p, method)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    times, ts = sample_times(p.duration, p.samples, sol.crossing_time)
    q = sol.trajectory.q_full[0]
    sample_law(mech, path, sol.law, times, crossing_time=ts)  # warm
    secs, rneas = [], []
    for _ in range(REPEATS):  # RNEA timed beside each run, under the same load
        rneas.append(_rnea_seconds(mech, q))
        t0 = time.process_time()
        sample_law(mech, path, sol.law, times, crossing_time=ts)
        secs.append(time.process_time() - t0)
        rneas.append(_rnea_seconds(mech, q))
    ratio = statistics.median(secs) / len(times) / statistics.median(rneas)
    return {
        "target": f"sampling {name} ({method}): RNEA calls per sample",
        "measured": round(ratio, 1),
        "limit": 30.0,
        "unit": "RNEA calls",
        "met": ratio <= 30.0,
    }


def _plan_row(name: str, method: str, overrides: list[str], limit_s: float) -> dict:
    import crossing

    p = crossing.load_problem(name, overrides)
    wall = _median(lambda: crossing.plan(p, method))
    cpu = _median(lambda: crossing.plan(p, method), clock=time.process_time)
    sol = crossing.plan(p, method)
    ok = sol.found and sol.status == "ok" and sol.crossing_residual is not None
    return {
        "target": f"warm plan {name} {method} {' '.join(overrides)}".rstrip(),
        "measured": round(cpu, 4),
        "measured_wall": round(wall, 4),
        "limit": limit_s,
        "unit": "s (process CPU time; wall time beside it includes waiting on a shared machine)",
        "met": bool(ok and cpu <= limit_s),
    }


def rows() -> list[dict]:
    """Each target of issue 13's planning-speed bullets with its measured value."""
    return [
        _sampling_row("five_bar_thesis", "polynomial"),
        _sampling_row("paminsa_thesis", "piecewise"),
        _plan_row("five_bar_thesis", "polynomial", [], 0.050),
        _plan_row("paminsa_thesis", "piecewise", [], 0.150),
        _plan_row("five_bar_thesis", "nlp", ["nlp.objective=effort"], 0.100),
    ]


if __name__ == "__main__":
    for r in rows():
        flag = "met" if r["met"] else "NOT met"
        wall = f", wall {r['measured_wall']} s" if "measured_wall" in r else ""
        print(f"{r['target']}: {r['measured']}{wall} [{r['unit']}] (target {r['limit']}) {flag}")
