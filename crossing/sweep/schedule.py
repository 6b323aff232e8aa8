"""How a sweep's cases are cut into Dask tasks, and which worker each task goes to.

Each worker slot (``0 .. n_workers - 1``, one per worker of the cluster) gets a share of
the cases (:func:`shares`: the cases of one robot model on one worker, so each worker
builds only its share of the models, path analyses and NLP solvers). The parent hands
the share out in tasks of decreasing size as tasks finish (:class:`Feeder`, guided
self-scheduling): the first tasks are large (little Dask overhead per case), the last
ones small, and a worker whose share is done takes the tail of the slot with the most
cases left, so the sweep ends with both workers busy to its last few cases. Each worker
always has one task queued behind the one it runs (:data:`AHEAD`), so it never waits for
the parent.

Why the parent does it rather than Dask's work stealing: stealing estimates a task's
cost from the mean duration of its key prefix, which is meaningless for tasks of 40 and
of 2 cases, and it did not move the queued tasks of a worker whose share took longer
(docs/sweep.md, "Settings of the local cluster").
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence

from crossing.sweep.grid import Case

__all__ = [
    "AFFINITY_PREFIX",
    "AHEAD",
    "DIVISOR",
    "Feeder",
    "MAX_BATCH",
    "MIN_BATCH",
    "TASK_S",
    "chunks",
    "shares",
]

MAX_BATCH = 64
"""Most cases per Dask task."""
MIN_BATCH = 4
"""Fewest cases per Dask task, unless fewer are left or :data:`TASK_S` says fewer."""
DIVISOR = 2
"""A task takes 1/DIVISOR of the cases its share has left (within [:data:`MIN_BATCH`,
:data:`MAX_BATCH`], and none leaving fewer than :data:`MIN_BATCH` behind): 92 cases are
handed out as 46, 23, 12, 6, 5."""
TASK_S = 1.0
"""Seconds of work a task holds at most, from the measured time per case: rows reach the
results file at least this often per worker, and an interrupted sweep loses at most
this much work per worker (a free-path NLP case of 2 s is a task of its own)."""
AHEAD = 2
"""Tasks in flight per worker slot: the one it runs and one queued behind it. The first
two of each slot are :data:`MIN_BATCH` cases (probes) unless the time per case is known
from an earlier sweep of the same problem and methods in this process."""
AFFINITY_PREFIX = "robot."
"""Grid keys that change the robot model: cases that share their values go to the same
worker slot."""


def _affinity(case: Case) -> tuple[str, ...]:
    return tuple(repr(v) for k, v in case.values.items() if k.startswith(AFFINITY_PREFIX))


def shares(cases: Sequence[Case], n_workers: int) -> list[list[Case]]:
    """Cases split among ``n_workers`` worker slots, those of one robot on one slot.

    The cases sharing their ``robot.*`` grid values (one robot model) go together, whole
    groups to the slot with the fewest cases so far; with fewer robots than workers, the
    cases are dealt round-robin instead (so every slot gets a sample of the grid). Each
    share keeps grid order.
    """
    n = max(1, n_workers)
    groups: dict[tuple[str, ...], list[Case]] = {}
    for c in cases:
        groups.setdefault(_affinity(c), []).append(c)
    if len(groups) < n:
        return [list(cases[w::n]) for w in range(n)]
    out: list[list[Case]] = [[] for _ in range(n)]
    for group in sorted(groups.values(), key=len, reverse=True):
        min(out, key=len).extend(group)
    return [sorted(share, key=lambda c: c.index) for share in out]


def chunks(cases: Sequence[Case], size: int | None = None) -> list[list[Case]]:
    """Cases cut into tasks for any worker, all submitted at once.

    Tasks of ``size`` consecutive cases, or (default) the fewest equal tasks of at most
    :data:`MAX_BATCH` (one worker: nothing to balance, and each task costs the parent a
    few ms of event-loop CPU).
    """
    if size is not None:
        return [list(cases[i : i + size]) for i in range(0, len(cases), size)]
    k = max(1, math.ceil(len(cases) / MAX_BATCH))
    return [list(cases[j * len(cases) // k : (j + 1) * len(cases) // k]) for j in range(k)]


class Feeder:
    """The cases not yet handed out, per worker slot, and the next task of a slot.

    Args:
        cases: the cases to run.
        n_workers: worker slots (>= 1).
        case_s: the time of one case [s] if known (an earlier sweep of the same problem
            and methods): no probes then.

    Attributes:
        left: per slot, the cases not yet handed out (grid order).
        case_s: the estimated time of one case [s] (None until a task is recorded).
    """

    def __init__(self, cases: Sequence[Case], n_workers: int, case_s: float | None = None) -> None:
        self.left = [collections.deque(s) for s in shares(cases, n_workers)]
        self.case_s = case_s

    def __len__(self) -> int:
        return sum(len(q) for q in self.left)

    def record(self, n_cases: int, seconds: float) -> None:
        """A task of ``n_cases`` cases took ``seconds`` [s] on its worker."""
        x = max(0.0, seconds) / max(1, n_cases)
        self.case_s = x if self.case_s is None else 0.5 * (self.case_s + x)

    def size(self, left: int) -> int:
        """Cases in the next task of a share with ``left`` cases left (``left`` >= 1)."""
        guided = min(MAX_BATCH, max(MIN_BATCH, math.ceil(left / DIVISOR)))
        if left - guided < MIN_BATCH:  # no task of fewer than MIN_BATCH left behind
            guided = min(MAX_BATCH, left)
        if self.case_s is None:  # probe
            guided = MIN_BATCH
        elif self.case_s > 0:
            guided = min(guided, max(1, math.floor(TASK_S / self.case_s)))
        return min(guided, left)

    def next(self, slot: int) -> list[Case]:
        """The next task of worker slot ``slot`` (``[]``: no case left anywhere).

        From the slot's own share, from its front; once that is empty, from the end of
        the share with the most cases left (its next cases stay with their worker, whose
        caches hold their robot), at most half of what is left there. Sizes:
        :meth:`size`.
        """
        own = self.left[slot]
        if own:
            return [own.popleft() for _ in range(self.size(len(own)))]
        victim = max(self.left, key=len)
        if not victim:
            return []
        n = min(self.size(len(victim)), math.ceil(len(victim) / 2))
        taken = [victim.pop() for _ in range(n)]
        return taken[::-1]
