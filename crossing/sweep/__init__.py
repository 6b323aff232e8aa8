"""Parameter sweeps: the Cartesian product of a grid of problem keys, planned on Dask.

Typical use::

    import crossing.sweep
    table = crossing.sweep("five_bar_thesis", {"timing.crossing_speed": "0.5:1.5:11"},
                           methods=["polynomial"], out="sweep.csv")

(the module is callable: ``crossing.sweep(...)`` is ``crossing.sweep.sweep(...)``).

Each case is the base problem with the grid values applied (``--set`` semantics),
planned with each method by :func:`crossing.plan` (which re-verifies the solve with
numeric Pinocchio), on a local Dask cluster by default, on the workers of a
``dask.distributed.Client`` you pass, or on an existing scheduler.

Result columns (a contract: extend, never rename): each grid key verbatim (its value
as TOML text in the CSV), ``method``, ``status``, ``found``, ``peak_tau_<actuator>``
(max |tau| [N m or N]), ``effort_integral`` (integral of sum tau^2 [N^2 m^2 s]),
``duration`` (motion time [s]), ``crossing_time`` [s], ``crossing_residual`` (n . RNEA
at the crossing [N m or N]), ``max_limit_violation`` (largest excess over
``limits.effort`` / ``limits.velocity``, 0 if none), ``solve_time`` [s], ``message``.
A case without a trajectory has empty cells (NaN in the DataFrame), never a NaN in the
CSV. Statuses: those of :class:`crossing.Solution` plus the sweep's own
(:data:`crossing.sweep.worker.FAILED_STATUSES`).
"""

from __future__ import annotations

import os
import sys
import types
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from crossing.errors import ProblemError
from crossing.problem import Problem, load_problem, parse_override
from crossing.sweep.grid import (
    MAX_CASES,
    Case,
    expand,
    parse_grid,
    parse_grid_spec,
    result_columns,
    value_text,
)
from crossing.sweep.store import ResultStore, parse_cells, row_cells

if TYPE_CHECKING:
    import pandas

__all__ = [
    "sweep",
    "prepare",
    "run",
    "Sweep",
    "parse_grid",
    "parse_grid_spec",
    "check_workers",
    "max_workers",
    "MAX_CASES",
]


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return list(value)
    return value


class Sweep:
    """A validated sweep, before it runs: the problem, the grid, the cases, the columns.

    Built by :func:`prepare`; every case has been validated as
    :func:`crossing.load_problem` would (:meth:`~crossing.problem.Problem.with_values`).

    Attributes:
        problem: the base problem (``overrides`` applied).
        grid: key -> values (TOML-typed), in order.
        methods: method names.
        cases: every case (grid order, methods innermost).
        columns: the result columns.
        overrides: the ``--set`` overrides as given.
    """

    def __init__(self, problem, grid, methods, overrides) -> None:
        self.problem = problem
        self.grid = grid
        self.methods = list(methods)
        self.overrides = overrides
        self.cases: list[Case] = expand(problem, grid, self.methods)
        actuators = problem.robot_spec().actuator_names
        self.columns = result_columns(list(grid), actuators)
        self.base = _plain(problem.data)

    def store(self, out: str | os.PathLike[str]) -> ResultStore:
        """Open (create or resume) the results file ``out``."""
        sets = (
            [f"{k}={value_text(v)}" for k, v in self.overrides.items()]
            if isinstance(self.overrides, Mapping)
            else [str(o) for o in self.overrides]
        )
        return ResultStore(
            out,
            self.base,
            self.columns,
            len(self.grid),
            {k: [value_text(v) for v in vals] for k, vals in self.grid.items()},
            self.methods,
            sets,
        )


def _override_keys(overrides: Sequence[str] | Mapping[str, Any]) -> list[str]:
    if isinstance(overrides, Mapping):
        return [str(k).strip() for k in overrides]
    if isinstance(overrides, str):
        overrides = [overrides]
    return [parse_override(o)[0] for o in overrides]


def prepare(
    problem: Problem | str | os.PathLike[str] | Mapping[str, Any],
    grid: Sequence[str] | Mapping[str, Any],
    methods: str | Sequence[str] | None = None,
    overrides: Sequence[str] | Mapping[str, Any] = (),
) -> Sweep:
    """Validate a sweep without running it (what :func:`sweep` does first).

    Raises:
        ProblemError: an empty grid, an unknown grid key (the message lists the valid
            keys), a value of the wrong type, an unknown method, a key both in the grid
            and in ``overrides``.
    """
    if isinstance(problem, Problem):
        if overrides:
            problem = problem.with_overrides(overrides)
    else:
        problem = load_problem(problem, overrides)
    grid = parse_grid(grid)
    both = sorted(set(grid) & set(_override_keys(overrides)))
    if both:
        raise ProblemError(
            f"{both[0]} is both swept and set; drop it from the overrides or from the grid",
            key=both[0],
        )
    if methods is None:
        methods = [problem.method]
    elif isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",")]
    elif not isinstance(methods, Sequence) or not all(isinstance(m, str) for m in methods):
        raise ProblemError(
            "methods: give a method name, 'polynomial,nlp' or a list of names, not "
            f"{type(methods).__name__}",
            argument="methods",
        )
    methods = list(dict.fromkeys(methods))
    return Sweep(problem, grid, methods, overrides)


def max_workers() -> int:
    """The most worker processes a local cluster starts: 4 per core."""
    return 4 * (os.cpu_count() or 1)


def check_workers(workers: Any, flag: str = "workers") -> None:
    """Refuse a worker count that is not an integer from 1 to :func:`max_workers`.

    Raises:
        ProblemError: naming ``flag`` and the bounds.
    """
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise ProblemError(
            f"{flag} must be an integer number of processes, got {type(workers).__name__}",
            argument="workers",
        )
    if not 1 <= workers <= max_workers():
        raise ProblemError(
            f"{flag} must be from 1 to {max_workers()} (4 per core on this machine), got {workers}",
            argument="workers",
        )


def sweep(
    problem: Problem | str | os.PathLike[str] | Mapping[str, Any],
    grid: Sequence[str] | Mapping[str, Any],
    methods: str | Sequence[str] | None = None,
    client: Any = None,
    out: str | os.PathLike[str] | None = None,
    *,
    overrides: Sequence[str] | Mapping[str, Any] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    plan_fn: Callable[..., Any] | None = None,
    batch_size: int | None = None,
) -> pandas.DataFrame:
    """Plan every case of a grid with every method, in parallel; one row per case and method.

    Args:
        problem: a :class:`~crossing.problem.Problem`, or a source of
            :func:`crossing.load_problem` (registered name, TOML path, dict).
        grid: ``["KEY=V1,V2,...", "KEY=LO:HI:N", ...]`` as on the command line, or a
            mapping key -> values (a sequence, or a ``"LO:HI:N"`` / ``"V1,V2"`` string).
            Keys are problem dot keys (``timing.crossing_speed``, ``robot.m_cw``,
            ``path.end`` ...); the last key varies fastest.
        methods: method name(s), ``"polynomial,nlp"`` or a list; default: the problem's
            ``plan.method``.
        client: a ``dask.distributed.Client`` to run on (kept open); default: a local
            cluster of ``workers`` processes started and closed here, or ``scheduler``.
        out: results CSV, appended row by row as cases finish, with its sweep record
            (``.json``) beside it. If it exists for the same problem and columns, the
            cases it holds are skipped (resume); another sweep's file is refused.
        overrides: ``--set`` overrides applied to ``problem`` before the grid.
        workers: processes of the local cluster (default: the number of cores).
        scheduler: ``tcp://HOST:PORT`` of a running ``dask scheduler`` (if no client).
        progress: draw the progress bar on stderr.
        plan_fn: ``plan_fn(problem, method) -> Solution`` run on the workers (default
            :func:`crossing.plan`); must be importable there (a module-level function).
        batch_size: cases per Dask task (consecutive cases, on any worker, all
            submitted at once). Default: tasks handed out as others finish, of
            decreasing size per worker (a third of the cases its share has left, 2 to
            64), the cases of one robot (``robot.*`` grid values) on one worker, a
            worker done early taking the tail of another's share; one worker: equal
            tasks of at most 64 (see :mod:`crossing.sweep.schedule`).

    Returns:
        A DataFrame with the result columns (grid values TOML-typed, numbers float, NaN
        where a failed case has no value), one row per case and method in grid order:
        the whole file's rows for this grid when ``out`` is given.

    Raises:
        ProblemError: bad grid, key, value or method, refused before any case runs.
        CrossingError: an ``out`` of another sweep, an unreachable scheduler (within
            :data:`crossing.sweep.runner.CONNECT_TIMEOUT` s), workers without crossing.
    """
    check_workers(workers)
    sw = prepare(problem, grid, methods, overrides)
    return run(
        sw,
        client,
        out,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        plan_fn=plan_fn,
        batch_size=batch_size,
    )


def run(
    sw: Sweep,
    client: Any = None,
    out: str | os.PathLike[str] | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    plan_fn: Callable[..., Any] | None = None,
    batch_size: int | None = None,
) -> pandas.DataFrame:
    """Run a sweep validated by :func:`prepare`; arguments and result as :func:`sweep`."""
    import pandas

    from crossing.sweep.runner import Progress, dask_client, run_cases

    if not isinstance(sw, Sweep):
        raise ProblemError(
            f"run: give the Sweep that prepare() returns, not {type(sw).__name__}",
            argument="sw",
        )
    check_workers(workers)
    if batch_size is not None and (
        isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1
    ):
        raise ProblemError(
            f"batch_size must be an integer >= 1 (cases per task), got {batch_size!r}",
            argument="batch_size",
        )
    if scheduler is not None and not isinstance(scheduler, str):
        raise ProblemError(
            f"scheduler must be a 'tcp://HOST:PORT' string, got {type(scheduler).__name__}",
            argument="scheduler",
        )
    if plan_fn is not None and not callable(plan_fn):
        raise ProblemError("plan_fn must be a function (problem, method) -> Solution")
    if out is not None and not isinstance(out, str | os.PathLike):
        raise ProblemError(
            f"out must be a path to a .csv file, got {type(out).__name__}", argument="out"
        )
    store = sw.store(out) if out is not None else None
    todo = [c for c in sw.cases if store is None or c.key not in store]
    done: dict[int, list[str]] = {}
    bar = Progress(len(todo)) if progress else None
    keys = list(sw.grid)

    def on_rows(rows):
        cells = [row_cells(row, sw.columns, keys) for _, row in rows]
        if store is not None:
            store.append(cells)
        for (case, _), c in zip(rows, cells, strict=True):
            done[case.index] = c
        if bar is not None:
            bar.update(len(rows), sum(not row["found"] for _, row in rows))

    try:
        if todo:
            with dask_client(client, scheduler, workers) as cl:
                run_cases(
                    cl, sw.problem, todo, on_rows, plan_fn, batch_size, bar.start if bar else None
                )
    finally:
        if bar is not None:
            bar.close()
        if store is not None:
            store.close()
    records = []
    for c in sw.cases:
        cells = done.get(c.index)
        if cells is None and store is not None:
            cells = store.rows.get(c.key)
        if cells is not None:
            records.append(parse_cells(cells, sw.columns, len(keys)))
    return pandas.DataFrame.from_records(records, columns=sw.columns)


class _CallableModule(types.ModuleType):
    """``crossing.sweep(...)`` calls :func:`sweep` (the package stays a package)."""

    def __call__(self, *args: Any, **kwargs: Any) -> pandas.DataFrame:
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
