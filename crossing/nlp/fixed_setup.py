"""The fixed-path NLP's statement: :class:`FixedPathSetup` and its :class:`StructureKey`.

The numbers one fixed-path solve needs (:class:`FixedPathSetup`) and what of them the
built graph depends on (:func:`structure_key`); read by the graph's assembly
(:mod:`crossing.nlp.fixed_graph`) and by the solver and its cache
(:mod:`crossing.nlp.fixed`, whose docstring describes the transcription).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from crossing.nlp.path_model import PathDynamics

__all__ = ["FixedPathSetup", "StructureKey", "structure_key"]


@dataclass
class FixedPathSetup:
    """Everything the fixed-path NLP needs (numbers only, no problem object).

    Attributes:
        model: the fitted path dynamics.
        s_star: crossing parameter; cond: (a, b, c) of the crossing condition.
        objective: "effort" | "peak" | "time".
        tf: duration (fixed, or the initial guess for "time") [s].
        ts: crossing instant (None: free) [s], ts_guess: its initial guess [s].
        crossing_speed: s_d(ts) (None: free) [1/s].
        effort_limit, velocity_limit: (na,) arrays or None [N m or N, rad/s or m/s].
        n_intervals: total B-spline intervals (split between the segments).
        degree: spline degree (>= 4 so that the jerk is continuous inside segments).
        enforce_crossing: impose the crossing condition (False: diagnostic).
        warm: law(t, order) used as the initial guess (on [0, tf]).
        n_gauss: quadrature / constraint points per interval.
        tol, max_iter: IPOPT tolerance and iteration limit.
        hessian: "exact" or "limited-memory".
        effort_weights: ``nlp.effort_weights`` (None, a number or (na,) numbers
            [1/(N m)^2 or 1/N^2]): the ``"effort"`` objective's weights; None: decided
            from the limits or the warm law (:func:`crossing.nlp.effort_weights.effort_weights`).
    """

    model: PathDynamics
    s_star: float
    cond: tuple[float, float, float]
    objective: str
    tf: float
    ts: float | None
    ts_guess: float
    crossing_speed: float | None
    effort_limit: np.ndarray | None
    velocity_limit: np.ndarray | None
    n_intervals: int
    degree: int = 5
    enforce_crossing: bool = True
    warm: object = None
    n_gauss: int = 4
    tol: float = 1e-8
    max_iter: int = 500
    hessian: str = "exact"
    effort_weights: object = None


def _split(setup: FixedPathSetup) -> tuple[int, int]:
    ts0 = setup.ts if setup.ts is not None else setup.ts_guess
    n1 = int(np.clip(round(setup.n_intervals * ts0 / setup.tf), 2, setup.n_intervals - 2))
    return n1, setup.n_intervals - n1


class StructureKey(NamedTuple):
    """What the NLP's graph depends on (everything else is a parameter or a bound)."""

    objective: str
    free_ts: bool
    free_tf: bool
    fixed_speed: bool
    split: tuple[int, int]
    degree: int
    n_gauss: int
    blocks: tuple[int, ...]
    na: int
    s_range: tuple[float, float]
    has_effort_limit: bool
    has_velocity_limit: bool
    enforce_crossing: bool
    hessian: str
    tol: float
    max_iter: int


def structure_key(setup: FixedPathSetup) -> StructureKey:
    """The :class:`StructureKey` of a setup (the :data:`SOLVER_CACHE` key)."""
    free_tf = setup.objective == "time"
    free_ts = setup.ts is None or free_tf
    blocks = setup.model.block_sizes
    if setup.velocity_limit is None:
        blocks = blocks[:3] + (0,)
    return StructureKey(
        setup.objective,
        free_ts,
        free_tf,
        setup.crossing_speed is not None,
        _split(setup),
        setup.degree,
        setup.n_gauss,
        blocks,
        setup.model.na,
        (setup.model.s_lo, setup.model.s_hi),
        setup.effort_limit is not None,
        setup.velocity_limit is not None,
        bool(setup.enforce_crossing),
        setup.hessian,
        float(setup.tol),
        int(setup.max_iter),
    )
