"""Planning speed against the issue-13 targets, measured in one process.

``rows()`` gives one row per target: the measured value (median of 5 warm runs), the
target, and whether it is met. Sampling cost is a ratio to one RNEA call of the same
robot measured in the same run, both in process CPU time (so that the ratio survives a
loaded machine): poses, rates and efforts of every sample (``sample_law``); beside it,
the Type 2 indicator column that ``sample_law`` defers to the first read of
``traj.type2`` (its LUs and SVDs; sweeps and design loops never read it). Plan times are
process CPU time, wall time beside them.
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
    _ = sample_law(mech, path, sol.law, times, crossing_time=ts).type2  # warm
    secs, reads, rneas = [], [], []
    for _ in range(REPEATS):  # RNEA timed beside each run, under the same load
        rneas.append(_rnea_seconds(mech, q))
        t0 = time.process_time()
        traj = sample_law(mech, path, sol.law, times, crossing_time=ts)
        t1 = time.process_time()
        traj.type2  # noqa: B018  (the indicator column, computed on its first read)
        secs.append(t1 - t0)
        reads.append(time.process_time() - t1)
        rneas.append(_rnea_seconds(mech, q))
    per = len(times) * statistics.median(rneas)
    ratio = statistics.median(secs) / per
    return {
        "target": f"sampling {name} ({method}): RNEA calls per sample",
        "measured": round(ratio, 1),
        "type2_read": round(statistics.median(reads) / per, 1),
        "limit": 30.0,
        "unit": "RNEA calls",  # type2_read: the indicator column's LUs and SVDs
        "met": ratio <= 30.0,
    }


def _poses_row(name: str, n: int = 201) -> dict:
    """Poses along the problem's line: follow_path against the analytic guess + secant.

    The built-in robots keep their analytic inverse kinematics while this ratio is above
    1 (same poses to round-off); model-file robots have only follow_path.
    """
    import crossing
    from crossing._poses import path_poses
    from crossing.continuation import follow_path
    from crossing.path import LinePath

    p = crossing.load_problem(name)
    mech = crossing.build_mechanism(p)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    s = np.linspace(0.0, 1.0, n)
    X = np.array([path(v) for v in s])
    q0 = path_poses(mech, X[:1])[0].q
    clock = time.process_time
    t_an = _median(lambda: path_poses(mech, X), clock=clock)
    t_fp = _median(lambda: follow_path(mech, path, s, q0, allowed_type2=1), clock=clock)
    return {
        "target": f"poses {name} ({n} samples): follow_path / analytic guess",
        "measured": round(t_fp / t_an, 2),
        "measured_wall": round(t_fp, 4),
        "limit": 1.0,
        "unit": "ratio of process CPU times (follow_path's time beside it) -- informative: "
        "above 1 the built-in robots keep their analytic guesses",
        "informative": True,  # a choice between two ways, not a target
        "met": t_fp / t_an <= 1.0,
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
        _sampling_row("three_rrr_line", "polynomial"),
        _poses_row("five_bar_thesis"),
        _poses_row("paminsa_thesis"),
    ]


if __name__ == "__main__":
    for r in rows():
        flag = "met" if r["met"] else "NOT met"
        wall = f", wall {r['measured_wall']} s" if "measured_wall" in r else ""
        wall += f", type2 read {r['type2_read']}" if "type2_read" in r else ""
        print(f"{r['target']}: {r['measured']}{wall} [{r['unit']}] (target {r['limit']}) {flag}")
