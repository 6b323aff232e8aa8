"""The free-path NLP's problem statement: :class:`FreePathSetup`, the numbers it needs.

Written by the pipeline (:mod:`crossing.free_path.pipeline`, from the problem and the
warm start) and by the refinement (:mod:`crossing.free_path.solve`, one per level of
intervals); read by every step of the transcription (:mod:`crossing.free_path.draft`,
:mod:`crossing.free_path.rows`, :mod:`crossing.free_path.solver`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing.nlp.symbolic import SymbolicMechanism

__all__ = ["FreePathSetup"]


@dataclass
class FreePathSetup:
    """Numbers the free-path NLP needs.

    Attributes:
        sm: symbolic twin of the mechanism (``sm.mech`` the numeric one).
        start, end: (nt,) rest poses [m or rad].
        objective: "effort" | "peak" | "time"; tf: duration (guess for "time").
        ts: crossing instant (None: free); crossing_speed: chord rate at ts [1/s] (None: free).
        effort_limit, velocity_limit: (na,) or None.
        n_intervals: spline intervals in total; n_gauss: nodes per interval.
        warm_motion: ``x(t, order)`` on [0, tf] with crossing at ``ts_guess``; ``t``
            scalar -> (nt,), or (M,) -> (M, nt).
        warm_states: ``state_at(t)`` of the warm start (core MotionState).
    """

    sm: SymbolicMechanism
    start: np.ndarray
    end: np.ndarray
    objective: str
    tf: float
    ts: float | None
    ts_guess: float
    crossing_speed: float | None
    effort_limit: np.ndarray | None
    velocity_limit: np.ndarray | None
    n_intervals: int
    warm_motion: object
    warm_states: object
    degree: int = 5
    n_gauss: int = 2
    tol: float = 1e-9
    max_iter: int = 1000
    smoothing: float | None = None
    """Weight of the task jerk integral (relative to the warm start's) in the objective;
    None: :data:`SMOOTHING`."""
    crossing_point: np.ndarray | None = None
    """(nt,) the locus point to cross (to CROSSING_POINT_TOL), or None (free)."""
    verbose: bool = False
    """IPOPT's own output and the warm start's violated blocks (diagnostics)."""
    expand: bool | None = None
    """Expand the NLP graph to SX (fast per iteration, slow to build for big trees);
    None: expand when nv <= WHOLE_SX_MAX_NV."""
    node_derivatives: bool | None = None
    """Derivatives of the node rows from SX functions of one node, placed in the NLP's
    Jacobian and Hessian (:mod:`crossing.free_path.derivatives`) instead of CasADi's
    differentiation of the MX graph; None: when the graph is not expanded."""
    q_start: np.ndarray | None = None
    """(nq,) configuration at rest at t = 0 (the wanted assembly and working mode): the
    first node is chained to it (:func:`~crossing.free_path.rows.continuity_rows`); None:
    not chained."""
    q_end: np.ndarray | None = None
    """(nq,) configuration at rest at t = tf, chained to the last node likewise."""
    split: tuple[int, int] | None = None
    """(n1, n2) intervals before and after ts (None: n_intervals split in ts : tf - ts)."""
    scaled: bool = True
    """Unknowns scaled to order one and balance rows to the warm start's RNEA."""
    max_wall_time: float | None = None
    """IPOPT wall-time guard [s] (None: none): past it the solve stops as solver_failed."""
    effort_weights: np.ndarray | None = None
    """(na,) weights w_i of the ``"effort"`` objective, the integral of sum w_i tau_i^2
    [1/(N m)^2 or 1/N^2] (:mod:`crossing.nlp.effort_weights`); None: all 1."""
