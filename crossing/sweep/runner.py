"""Running sweep cases on Dask: a local cluster by default, or an existing scheduler.

Cases go to the workers in batches (Dask tasks), each carrying the base problem and its
cases' grid values, handed out as tasks finish (:class:`crossing.sweep.schedule.Feeder`:
the cases of one robot on one worker, tasks of decreasing size, a worker done early
takes the tail of another's share). Each worker is a long-lived process, so the planning
caches (robot models, path analyses, built NLP solvers) serve every case it runs. A
batch whose worker dies is re-run by Dask on another worker; a batch that kills its
worker every time (``distributed.KilledWorker``) is split into single cases run one at a
time, and a case that kills its worker again (:data:`LOST_RETRIES`) is recorded as
``worker_lost``.
"""

from __future__ import annotations

import math
import os
import pickle
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TextIO

from crossing.errors import CrossingError
from crossing.sweep.grid import Case
from crossing.sweep.schedule import AHEAD, Feeder, chunks
from crossing.sweep.worker import failure_row, run_packed

__all__ = [
    "CONNECT_TIMEOUT",
    "LOST_RETRIES",
    "Progress",
    "QUIET",
    "dask_client",
    "local_cluster",
    "run_cases",
]

CONNECT_TIMEOUT = 8.0
"""Seconds to wait for a scheduler (``--scheduler``) or for its first worker."""
CASE_TIMES: dict[tuple, float] = {}
"""Time of one case [s] measured by the last sweep of a problem and methods in this
process: a sweep run again (a loop over sweeps, the benchmark's repeats) starts with
tasks of the right size instead of probes."""
CASE_TIMES_SIZE = 32
"""Most entries kept in :data:`CASE_TIMES` (the oldest is dropped)."""
RELEASE_EVERY = 64
"""Finished tasks whose results the workers keep until they are released together (each
release is a message from the client to the scheduler and on to a worker: a cost in the
parent's CPU per task when released one by one; docs/sweep.md)."""
PROTOCOL = pickle.HIGHEST_PROTOCOL
"""Pickle protocol of the cases a task carries (the workers run the same Python)."""
LOST_RETRIES = 1
"""Extra runs, alone on a worker, of a case whose worker died (then: ``worker_lost``)."""


class Progress:
    """``sweep: 12/200 cases, 1 failed, 8.3 cases/s, 22 s left`` on stderr.

    Redrawn in place on a terminal; elsewhere a line every 10 % (and at the end).
    """

    def __init__(self, total: int, skipped: int = 0, stream: TextIO | None = None) -> None:
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._next = 0.1
        self._drawn = 0.0

    def start(self) -> None:
        """Restart the clock (when the workers are ready: the rate excludes start-up)."""
        self.t0 = time.perf_counter()

    def text(self) -> str:
        """The current progress line."""
        dt = time.perf_counter() - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 24
        fill = int(width * self.done / self.total) if self.total else width
        eta = f", {left:.0f} s left" if math.isfinite(left) and self.done < self.total else ""
        return (
            f"sweep [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} cases, "
            f"{self.failed} failed, {rate:.3g} cases/s{eta}"
        )

    def update(self, done: int, failed: int) -> None:
        """Count ``done`` more cases, ``failed`` of them without a trajectory."""
        self.done += done
        self.failed += failed
        now = time.perf_counter()
        frac = self.done / self.total if self.total else 1.0
        if self.tty:
            if now - self._drawn > 0.1 or self.done == self.total:
                self.stream.write("\r" + self.text())
                self._drawn = now
        elif frac >= self._next or self.done == self.total:
            self.stream.write(self.text() + "\n")
            while self._next <= frac:
                self._next += 0.1
        self.stream.flush()

    def close(self) -> None:
        """End the in-place line."""
        if self.tty:
            self.stream.write("\r" + self.text() + "\n")
            self.stream.flush()


@contextmanager
def dask_client(
    client: Any = None, scheduler: str | None = None, workers: int | None = None
) -> Iterator[Any]:
    """The Dask client to run on, closed on exit if it was opened here.

    ``client`` as given; else one connected to ``scheduler``; else one on a new local
    cluster of ``workers`` processes (default: the number of cores).

    Raises:
        CrossingError: the scheduler does not answer within :data:`CONNECT_TIMEOUT`, has
            no worker, or its workers cannot import ``crossing``.
    """
    import distributed

    if client is not None:
        _check_workers(client, "the given client")
        yield client
        return
    if scheduler:
        try:
            own = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except Exception as e:  # noqa: BLE001  (OSError, TimeoutError, ValueError ...)
            raise CrossingError(
                f"scheduler {scheduler}: no Dask scheduler answered within "
                f"{CONNECT_TIMEOUT:g} s ({type(e).__name__}: {' '.join(str(e).split())}); "
                "start one with 'dask scheduler' and give the tcp://HOST:PORT it prints",
                scheduler=scheduler,
            ) from None
        try:
            _check_workers(own, f"scheduler {scheduler}")
            yield own
        finally:
            own.close()
        return
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise CrossingError(f"workers must be >= 1, got {n}", workers=n)
    with local_cluster(n) as own:
        yield own


QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.admin.tick.interval": "200ms",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the local clusters a sweep starts: no statistical profiler in the
workers (a thread sampling the planning thread every 10 ms), and the system and memory
monitors and the event-loop health check at a slower pace (what that saves: docs/sweep.md,
"Settings of the local cluster")."""


@contextmanager
def local_cluster(n_workers: int) -> Iterator[Any]:
    """A client on a new local cluster of ``n_workers`` worker processes, closed on exit.

    One thread per worker, the settings :data:`QUIET`. The scheduler's HTTP server
    (Dask's dashboard where bokeh is installed, not a dependency of crossing) takes a
    free port, not 8787: a second cluster on the machine (two sweeps at once) would
    otherwise warn that the port is taken. The client fetches
    results straight from the workers (``direct_to_workers``): through the scheduler,
    which runs in this process, each result would cross this process twice.
    """
    import logging

    import dask
    import distributed

    with _main_not_rerun(), dask.config.set(QUIET):  # read by the scheduler, nannies, client
        cluster = distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.CRITICAL,
        )
        try:
            own = distributed.Client(cluster, set_as_default=False, direct_to_workers=True)
        except BaseException:
            cluster.close()
            raise
        try:
            try:
                yield own
            finally:
                own.close()
        finally:
            cluster.close()


@contextmanager
def _main_not_rerun() -> Iterator[None]:
    """While the local cluster lives, its worker processes do not run the user's script.

    Dask starts (and restarts) each worker with multiprocessing's ``spawn``, which runs
    the parent's main module again in the child (as ``__mp_main__``) when the parent's
    ``__main__`` has a ``__file__`` or a ``__spec__``: a plain script calling
    ``crossing.sweep(...)`` without an ``if __name__ == "__main__":`` guard would then print
    everything again in each worker and start a cluster of its own there ("Nanny failed
    to start"). The workers need nothing from the script (a ``plan_fn`` defined there
    travels by value, pickled by cloudpickle), so the two attributes are hidden from
    multiprocessing while the cluster lives (its nannies restart dead workers) and put
    back on exit.
    """
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if main and k in main.__dict__}
    for k in saved:
        if k == "__file__":
            del main.__dict__[k]
        else:
            main.__dict__[k] = None
    try:
        yield
    finally:
        if main is not None:
            main.__dict__.update(saved)


def _check_workers(client: Any, what: str) -> None:
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except Exception:  # noqa: BLE001  (TimeoutError, and OSError if it went away)
        raise CrossingError(
            f"{what}: no Dask worker within {CONNECT_TIMEOUT:g} s; start one with "
            "'dask worker tcp://HOST:PORT' (with crossing importable there)"
        ) from None
    try:  # a builtin by reference: it unpickles on a worker without crossing
        client.run(eval, "__import__('crossing.sweep.worker') and None")
    except ImportError as e:
        raise CrossingError(
            f"{what}: a worker cannot import crossing ({e}); start the workers with the "
            "crossing folder on PYTHONPATH or crossing installed"
        ) from None


def run_cases(
    client: Any,
    base: Any,
    cases: Sequence[Case],
    on_rows: Callable[[list[tuple[Case, dict]]], None],
    plan_fn: Callable[..., Any] | None = None,
    batch_size: int | None = None,
    on_start: Callable[[], None] | None = None,
) -> None:
    """Run ``cases`` on ``client``'s workers; ``on_rows`` gets each finished batch.

    ``base`` is the base :class:`~crossing.problem.Problem` (or its data); a task carries
    it and its cases' grid values, and the worker applies them
    (:func:`crossing.sweep.worker.run_packed`: the cases and rows cross as bytes).

    With several workers and no ``batch_size``, tasks are handed out as others finish
    (:class:`~crossing.sweep.schedule.Feeder`, :data:`~crossing.sweep.schedule.AHEAD`
    in flight per worker); otherwise every task is submitted at once
    (:func:`~crossing.sweep.schedule.chunks`). ``on_start`` is called once the first
    tasks are submitted.

    Never raises for a failing case (its row says why). Raises ``CrossingError`` if the
    scheduler is lost (the rows already passed to ``on_rows`` are kept).
    """
    import collections

    import distributed

    addresses = sorted(client.scheduler_info(n_workers=-1).get("workers", {}))
    n_workers = max(1, len(addresses))
    by_future: dict[Any, list[Case]] = {}
    slot_of: dict[Any, int] = {}
    sent: dict[Any, float] = {}  # future -> when it was submitted [s, perf_counter]
    last_done: dict[int, float] = {}  # slot -> when its last task finished
    isolate: collections.deque[Case] = collections.deque()
    attempts: dict[int, int] = {}
    alone: list[Any] = []  # the isolated case in flight (at most one)

    def submit(group: list[list[Case]], slot: int | None = None) -> list[Any]:
        """One message to the scheduler for ``group``'s tasks, preferably on ``slot``."""
        where = {}
        if slot is not None and slot < len(addresses):  # preferred, not required
            where = {"workers": [addresses[slot]], "allow_other_workers": True}
        payloads = [
            pickle.dumps([(c.index, dict(c.values), c.method) for c in batch], PROTOCOL)
            for batch in group
        ]
        n = len(group)
        futs = client.map(run_packed, [base] * n, payloads, [plan_fn] * n, pure=False, **where)
        by_future.update(zip(futs, group, strict=True))
        if slot is not None:
            slot_of.update(dict.fromkeys(futs, slot))
            sent.update(dict.fromkeys(futs, time.perf_counter()))
        return futs

    feeder = None
    if batch_size is None and n_workers > 1:
        known = _case_key(base, cases, plan_fn)
        feeder = Feeder(cases, n_workers, CASE_TIMES.get(known))
        for slot in range(n_workers):
            group = [b for b in (feeder.next(slot) for _ in range(AHEAD)) if b]
            if group:
                submit(group, slot)
    else:
        submit(chunks(cases, batch_size), 0 if n_workers == 1 else None)
    if on_start is not None:
        on_start()
    # results fetched on the event loop as tasks finish (no round trip per .result())
    pending = distributed.as_completed(
        list(by_future), loop=client.loop, with_results=True, raise_errors=False
    )
    done: list[Any] = []  # futures released RELEASE_EVERY at a time, not one message each
    for fut, result in pending:
        done.append(fut)
        if len(done) >= RELEASE_EVERY:
            done.clear()
        batch = by_future.pop(fut)
        slot = slot_of.pop(fut, None)
        if feeder is not None and slot is not None:  # keep the slot's queue full
            now = time.perf_counter()  # it ran from when it was sent or the one before ended
            began = max(sent.pop(fut), last_done.get(slot, 0.0))
            if fut.status == "finished":
                feeder.record(len(batch), now - began)
            last_done[slot] = now
            nxt = feeder.next(slot)
            if nxt:
                pending.update(submit([nxt], slot))
        if alone and fut is alone[0]:
            alone.clear()
        if fut.status == "finished":
            rows = dict(pickle.loads(result))
            on_rows([(c, rows[c.index]) for c in batch])
        elif fut.status == "cancelled":
            raise CrossingError(
                "lost the Dask scheduler before the sweep ended; the rows written so far "
                "are kept: run the same sweep again to resume"
            )
        else:
            exc = result if isinstance(result, BaseException) else fut.exception()
            if isinstance(exc, distributed.KilledWorker) and len(batch) > 1:
                isolate.extend(batch)  # find the case that kills its worker
            elif isinstance(exc, distributed.KilledWorker):
                c = batch[0]
                attempts[c.index] = attempts.get(c.index, 0) + 1
                if attempts[c.index] <= LOST_RETRIES:
                    isolate.append(c)
                else:
                    msg = f"the worker died on this case each of the {attempts[c.index]} times"
                    on_rows([(c, failure_row(c.values, c.method, "worker_lost", msg))])
            else:
                msg = f"{type(exc).__name__}: {exc}"
                on_rows([(c, failure_row(c.values, c.method, "exception", msg)) for c in batch])
        if isolate and not alone:  # one case at a time, so a killer takes no one with it
            alone.extend(submit([[isolate.popleft()]]))
            pending.add(alone[0])
    if feeder is not None and feeder.case_s is not None:
        CASE_TIMES[known] = feeder.case_s
        while len(CASE_TIMES) > CASE_TIMES_SIZE:
            CASE_TIMES.pop(next(iter(CASE_TIMES)))


def _case_key(base: Any, cases: Sequence[Case], plan_fn: Any) -> tuple:
    """What sets the time of a case: the base problem's data, the methods, the planner."""
    data = getattr(base, "data", base)
    methods = tuple(sorted({c.method for c in cases}))
    return (repr(data), methods, getattr(plan_fn, "__qualname__", None))
