"""Monte Carlo robustness of a planned crossing: how often a controller gets through.

``robust(problem, plan, controller, trials=N, spread={"robot.m*": 0.1})`` simulates the
plan N times (:func:`crossing.sim.simulate`), each time on a robot whose spread
parameters are scaled by independent factors drawn uniformly in ``[1 - p, 1 + p]`` (one
factor per key and trial; a glob such as ``robot.m*`` names every matching scalable
robot parameter), the controller keeping the nominal model, under one control loop
(:mod:`crossing.sim.loop`: rate, delay, encoder, noise) and saturation. The result
(:class:`RobustResult`) counts the trials that end ``ok`` (through the crossing, in the
planned assembly mode, within the tolerance), the distribution of the task errors and
the worst trial.

Reproducible: the factors and each trial's noise seed are drawn up front from
``numpy.random.default_rng(seed)`` in trial order, so the same seed gives the same
trials whatever runs them. Where: in this process (``workers = 1``, the default for
fewer than :data:`IN_PROCESS_TRIALS` trials), else on Dask through the sweep's
machinery (:func:`crossing.sweep.runner.dask_client`: a local cluster of ``workers``
processes, or an existing ``scheduler``), in chunks of trials; each worker builds the
controller's precomputation once per plan (:mod:`crossing.sim.control`).
"""

from __future__ import annotations

import fnmatch
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.sim.loop import ControlLoop, control_loop
from crossing.sim.result import STATUSES

__all__ = [
    "IN_PROCESS_TRIALS",
    "RobustResult",
    "Trial",
    "draw_factors",
    "parse_spread",
    "robust",
    "stderr_progress",
]

IN_PROCESS_TRIALS = 20
"""Below this many trials (and without ``workers`` or ``scheduler``) the trials run in
this process: a local Dask cluster takes seconds to start."""


@dataclass(frozen=True)
class Trial:
    """One simulated trial.

    Attributes:
        index: its number (0 ..); factors: ``{robot key: factor}`` of the simulated robot;
        seed: its noise seed; status: :data:`crossing.sim.result.STATUSES`;
        max_err_task [m], max_err_angle [rad]: largest task errors; crossings: Type 2
        crossings; final_mode: end sign of the indicator; saturated: effort clipped;
        max_effort: largest |applied effort| [N m or N]; wall_time [s].
    """

    index: int
    factors: dict[str, float]
    seed: int
    status: str
    max_err_task: float
    max_err_angle: float
    crossings: int
    final_mode: int
    saturated: bool
    max_effort: float
    wall_time: float

    @property
    def ok(self) -> bool:
        """The trial followed the plan through the crossing."""
        return self.status == "ok"


@dataclass
class RobustResult:
    """The trials of :func:`robust` and their statistics.

    Attributes:
        controller: its name; trials: the :class:`Trial` list in index order; spread:
        ``{robot key: p}`` (fraction); seed; loop: the :class:`ControlLoop`; saturate:
        the effort limit or None; crossings_planned; planned_mode; source: the plan;
        wall_time: of the whole run [s]; runner: ``in-process`` or ``dask``.
    """

    controller: str
    trials: list[Trial]
    spread: dict[str, float]
    seed: int
    loop: ControlLoop
    saturate: float | None
    crossings_planned: int
    planned_mode: int
    source: str = ""
    wall_time: float = 0.0
    runner: str = "in-process"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> int:
        """Number of trials ending ``ok``."""
        return sum(t.ok for t in self.trials)

    @property
    def success_fraction(self) -> float:
        """``ok / trials`` [-]."""
        return self.ok / len(self.trials) if self.trials else 0.0

    @property
    def statuses(self) -> dict[str, int]:
        """Trials per status (every status of :data:`STATUSES`, zeros included)."""
        return {s: sum(t.status == s for t in self.trials) for s in STATUSES}

    @property
    def worst(self) -> Trial:
        """The worst trial: worst status first, then largest task error."""
        rank = {s: i for i, s in enumerate(STATUSES)}
        return max(self.trials, key=lambda t: (rank[t.status], t.max_err_task))

    def error_quantiles(self) -> dict[str, float]:
        """Task error [m] over the trials: min, median, 90 %, max."""
        e = np.array([t.max_err_task for t in self.trials])
        return {
            "min": float(np.min(e)),
            "median": float(np.median(e)),
            "p90": float(np.quantile(e, 0.9)),
            "max": float(np.max(e)),
        }

    def record(self) -> dict[str, Any]:
        """The JSON content of ``--out R.json`` (``trials`` is the count; ``runs`` each)."""
        from crossing.record import jsonable, versions

        w = self.worst
        return jsonable(
            {
                "kind": "robust",
                "plan": self.source,
                "controller": self.controller,
                "trials": len(self.trials),
                "ok": self.ok,
                "success_fraction": self.success_fraction,
                "statuses": self.statuses,
                "rate": self.loop.rate,
                "loop": self.loop.record(),
                "saturate": self.saturate,
                "spread": self.spread,
                "spread_law": "independent uniform factor in [1 - p, 1 + p] per key and trial",
                "seed": self.seed,
                "task_error": self.error_quantiles(),
                "worst": {
                    "index": w.index,
                    "status": w.status,
                    "max_err_task": w.max_err_task,
                    "factors": w.factors,
                },
                "crossings_planned": self.crossings_planned,
                "runner": self.runner,
                "wall_time": self.wall_time,
                "runs": [
                    {
                        "index": t.index,
                        "status": t.status,
                        "max_err_task": t.max_err_task,
                        "max_err_angle": t.max_err_angle,
                        "crossings": t.crossings,
                        "final_mode": t.final_mode,
                        "saturated": t.saturated,
                        "max_effort": t.max_effort,
                        "seed": t.seed,
                        "factors": t.factors,
                    }
                    for t in self.trials
                ],
                "versions": versions(),
            }
        )

    def summary(self) -> list[str]:
        """Lines for humans: the fraction first."""
        lp = self.loop
        loop = "continuous" if lp.continuous else f"{lp.rate:g} Hz"
        if lp.delay:
            loop += f", delay {lp.delay:g} s"
        if lp.encoder:
            loop += f", encoder {lp.encoder:g}"
        if lp.velocity_filter:
            loop += f", velocity filter {lp.velocity_filter:g} Hz"
        q = self.error_quantiles()
        w = self.worst
        spread = ", ".join(f"{k} +-{100 * p:g} %" for k, p in self.spread.items()) or "none"
        return [
            f"robust: controller {self.controller}, {len(self.trials)} trials, loop {loop}, "
            + (f"saturation {self.saturate:g}" if self.saturate else "no saturation")
            + f", seed {self.seed}",
            f"ok              {self.ok} of {len(self.trials)} "
            f"({100 * self.success_fraction:.1f} %)",
            "statuses        " + ", ".join(f"{s} {n}" for s, n in self.statuses.items() if n),
            f"task error      median {q['median']:.3e} m, 90 % {q['p90']:.3e} m, "
            f"max {q['max']:.3e} m",
            f"worst trial     #{w.index}: {w.status}, {w.max_err_task:.3e} m",
            f"spread          {spread}",
            f"wall time       {self.wall_time:.1f} s ({self.runner}, "
            f"{len(self.trials) / max(self.wall_time, 1e-9):.2f} trials/s)",
        ]


def parse_spread(items: Sequence[str] | Mapping[str, float] | None, problem) -> dict[str, float]:
    """``["robot.m*=10%", "robot.I1=0.05"]`` -> ``{"m1": 0.1, ..., "I1": 0.05}``.

    A value ``P%`` is a percentage, a bare number a fraction; a key may be a glob over
    the robot's scalable parameters (``robot.m*``); a key matched twice keeps the last.

    Raises:
        ProblemError: malformed item, a key or glob matching no scalable parameter, a
            spread not in [0, 1).
    """
    if items is None:
        return {}
    params = problem.robot_params
    scalable = [k for k, v in params.items() if isinstance(v, float) and not isinstance(v, bool)]
    pairs = list(items.items()) if isinstance(items, Mapping) else []
    if not isinstance(items, Mapping):
        if isinstance(items, str):
            raise ProblemError(
                f"spread {items!r}: give a list of KEY=P% items, e.g. [{items!r}]",
                argument="spread",
            )
        for it in items:
            if not isinstance(it, str) or "=" not in it:
                raise ProblemError(
                    f"spread {it!r}: expected robot.KEY=P%, e.g. robot.m*=10%",
                    argument="spread",
                )
            k, v = it.split("=", 1)
            pairs.append((k.strip(), v.strip()))
    out: dict[str, float] = {}
    for k, v in pairs:
        k = str(k)
        pattern = k[len("robot.") :] if k.startswith("robot.") else k
        keys = [n for n in scalable if fnmatch.fnmatchcase(n, pattern)]
        if not keys:
            raise ProblemError(
                f"spread {k!r}: matches no scalable robot parameter of {problem.robot}; use "
                "one of: " + ", ".join(f"robot.{n}" for n in scalable),
                argument="spread",
                key=k,
            )
        try:
            text = str(v).strip()
            p = float(text[:-1]) / 100 if text.endswith("%") else float(text)
        except ValueError:
            raise ProblemError(
                f"spread {k}={v!r}: expected a percentage (10%) or a fraction (0.1)",
                argument="spread",
                key=k,
            ) from None
        if not (math.isfinite(p) and 0 <= p < 1):
            raise ProblemError(
                f"spread {k}={v!r}: must be >= 0 and below 100 %", argument="spread", key=k
            )
        for n in keys:
            out[n] = p
    return out


def draw_factors(
    spread: Mapping[str, float], trials: int, seed: int
) -> tuple[list[dict[str, float]], list[int]]:
    """The trials' factors and noise seeds, drawn in trial order from ``seed``.

    Returns:
        (factors per trial ``{key: factor}`` in sorted key order, noise seed per trial).
    """
    rng = np.random.default_rng(seed)
    keys = sorted(spread)
    factors, seeds = [], []
    for _ in range(trials):
        u = rng.uniform(-1.0, 1.0, len(keys))
        factors.append({k: float(1.0 + spread[k] * u[i]) for i, k in enumerate(keys)})
        seeds.append(int(rng.integers(0, 2**31 - 1)))
    return factors, seeds


def _run_trials(job: dict[str, Any]) -> list[Trial]:
    """Run the trials of one chunk (in a worker or here); ``job`` is picklable."""
    from crossing.sim import simulate

    out = []
    for i, f, s in zip(job["indices"], job["factors"], job["seeds"], strict=True):
        kw = dict(job["kwargs"])
        if kw.get("noise"):
            kw["seed"] = s
        r = simulate(
            job["problem"],
            job["columns"],
            controller=job["controller"],
            mismatch={k: v for k, v in f.items() if v != 1.0},
            **kw,
        )
        out.append(
            Trial(
                index=i,
                factors=f,
                seed=s,
                status=r.status,
                max_err_task=r.max_err_task,
                max_err_angle=r.max_err_angle,
                crossings=r.crossings,
                final_mode=r.final_mode,
                saturated=r.saturated,
                max_effort=float(np.max(r.max_effort)),
                wall_time=r.wall_time,
            )
        )
    return out


def robust(
    problem,
    trajectory,
    controller: str = "crossing-aware",
    trials: int = 100,
    spread: Sequence[str] | Mapping[str, float] | None = None,
    *,
    rate: float | None = None,
    delay: float | None = None,
    encoder: float | None = None,
    noise: float | None = None,
    velocity_filter: float | None = None,
    saturate: float | None = None,
    seed: int = 0,
    step: float = 1e-3,
    gains=None,
    pd_bandwidth: float | None = None,
    tolerance=None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, int], None] | None = None,
) -> RobustResult:
    """Simulate ``trajectory`` ``trials`` times on robots drawn from ``spread``.

    Args:
        problem: the :class:`crossing.problem.Problem` (the nominal robot: the record's).
        trajectory: the plan (a CSV path with its record, columns or a Trajectory).
        controller: one of :data:`crossing.sim.CONTROLLERS`.
        trials: number of trials, >= 1.
        spread: ``["robot.m*=10%", ...]`` or ``{"robot.m*": 0.1}`` (:func:`parse_spread`).
        rate: controller rate [Hz] or None (continuous).
        delay: measurement delay [s] (needs rate).
        encoder: encoder counts per turn or per metre (needs rate).
        noise: effort noise standard deviation [N m or N] (needs rate).
        velocity_filter: low-pass cutoff [Hz] of the encoder velocity (needs encoder).
        saturate: effort limit [N m or N] or None.
        seed: seed of the draws (same seed, same trials).
        step: largest RK4 step [s].
        gains: controller gains (:class:`crossing.sim.Gains`).
        pd_bandwidth: pd gains from a bandwidth [rad/s].
        tolerance: task tolerance of ``ok`` (as :func:`crossing.sim.simulate`).
        workers: Dask worker processes (1: in this process; default: in this process
            below :data:`IN_PROCESS_TRIALS` trials, else the number of cores).
        scheduler: ``tcp://HOST:PORT`` of an existing Dask scheduler.
        progress: ``progress(done, ok, total)`` after each chunk (None: quiet).

    Returns:
        The :class:`RobustResult`.

    Raises:
        ProblemError: bad trials, spread, seed or simulation argument (checked on the
            nominal run before any trial).
    """
    from crossing.sim.model import nominal_problem
    from crossing.sim.plan import read_columns, read_plan
    from crossing.sim.result import sign_changes

    t_wall = time.perf_counter()
    if isinstance(trials, bool) or not isinstance(trials, int | np.integer) or trials < 1:
        raise ProblemError(f"trials {trials!r}: must be an integer >= 1", argument="trials")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ProblemError(f"seed {seed!r}: must be an integer >= 0", argument="seed")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ProblemError(f"workers {workers!r}: must be an integer >= 1", argument="workers")
    loop = control_loop(rate, delay, encoder, noise, None, velocity_filter)
    nominal_pb, record, _ = nominal_problem(problem, trajectory, {})
    sp = parse_spread(spread, nominal_pb)
    columns, source = read_columns(trajectory)
    kwargs = {
        "saturate": saturate,
        "step": step,
        "gains": gains,
        "pd_bandwidth": pd_bandwidth,
        "tolerance": tolerance,
        "rate": rate,
        "delay": delay,
        "encoder": encoder,
        "noise": noise,
        "velocity_filter": velocity_filter,
    }
    # the other arguments are checked by the first trial, run here before any worker
    factors, seeds = draw_factors(sp, int(trials), int(seed))
    n = int(trials)
    in_process = scheduler is None and (workers == 1 or (workers is None and n < IN_PROCESS_TRIALS))
    base = {"problem": nominal_pb, "columns": columns, "controller": controller, "kwargs": kwargs}
    done: list[Trial] = []
    if in_process:
        for i in range(n):
            job = dict(base, indices=[i], factors=[factors[i]], seeds=[seeds[i]])
            done += _run_trials(job)
            if progress is not None:
                progress(len(done), sum(t.ok for t in done), n)
        runner = "in-process"
    else:
        first = _run_trials(dict(base, indices=[0], factors=[factors[0]], seeds=[seeds[0]]))
        done += first  # misuse raises here, before a cluster starts
        if progress is not None:
            progress(1, sum(t.ok for t in done), n)
        done += _on_dask(base, factors, seeds, workers, scheduler, progress, done, n)
        runner = "dask"
    done.sort(key=lambda t: t.index)
    nominal = nominal_pb.robot_spec().build(nominal_pb.robot_params)
    plan = read_plan(columns, nominal)
    return RobustResult(
        controller=controller,
        trials=done,
        spread=sp,
        seed=int(seed),
        loop=loop,
        saturate=saturate,
        crossings_planned=sign_changes(plan.type2),
        planned_mode=int(np.sign(plan.type2[-1])),
        source=source if isinstance(source, str) else "trajectory",
        wall_time=time.perf_counter() - t_wall,
        runner=runner,
        extra={"record": record},
    )


def _on_dask(base, factors, seeds, workers, scheduler, progress, done, n) -> list[Trial]:
    """Trials 1 .. n-1 in chunks on Dask (the sweep's client: local cluster or scheduler)."""
    from crossing.sweep.runner import dask_client

    nw = workers or os.cpu_count() or 1
    rest = list(range(1, n))
    size = max(1, math.ceil(len(rest) / (4 * nw)))
    chunks = [rest[i : i + size] for i in range(0, len(rest), size)]
    out: list[Trial] = []
    with dask_client(None, scheduler, nw) as client:
        import distributed

        futures = [
            client.submit(
                _chunk, base, c, [factors[i] for i in c], [seeds[i] for i in c], pure=False
            )
            for c in chunks
        ]
        pending = distributed.as_completed(futures, loop=client.loop, with_results=True)
        for _, result in pending:
            out += result
            if progress is not None:
                progress(len(done) + len(out), sum(t.ok for t in done + out), n)
    return out


def _chunk(base, indices, factors, seeds) -> list[Trial]:
    """A Dask task: the trials ``indices`` of the shared ``base`` job."""
    return _run_trials(dict(base, indices=indices, factors=factors, seeds=seeds))


def stderr_progress(stream=None) -> Callable[[int, int, int], None]:
    """``robust: 12/200 trials, 11 ok (4.1 trials/s, 46 s left)`` lines on stderr."""
    start = time.monotonic()
    out = sys.stderr if stream is None else stream
    last = [0.0]

    def progress(done: int, ok: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] < 1.0 and done < total:
            return
        last[0] = now
        rate = done / max(now - start, 1e-9)
        left = (total - done) / rate if rate > 0 else math.inf
        print(
            f"crossing: robust {done}/{total} trials, {ok} ok ({rate:.2f} trials/s, "
            f"{left:.0f} s left)",
            file=out,
            flush=True,
        )

    return progress
