"""Level (b), ``nlp.path = "free"``: the task-space motion itself is optimised.

Transcription (chosen for exactness at the crossing, see docs in the README):

* the task motion ``x(t)`` (nt,) is a two-segment clamped B-spline in time, segment 1
  on ``[0, ts]`` and segment 2 on ``[ts, tf]`` joined C3 at ``ts``, so the crossing is
  always at the joint, wherever and whenever it happens;
* at the Gauss points of every spline interval (the *nodes*) the joint motion and the
  efforts are decision variables held to the closed-loop model by equality
  constraints, all generated from the Pinocchio model (:mod:`crossing.nlp.symbolic`)::

      closure(q) = 0, task(q) = x,  [Jc; Jt] qd = [0; xd],  d/dt(...) = [0; xdd],
      RNEA(q, qd, qdd) = S^T tau + Jc^T lam

  so effort and velocity limits are simple bounds on ``tau`` and ``qd``, the Pinocchio
  model's finite joint limits bounds on ``q``, and the robot's linear workspace limits
  (:class:`crossing.mechanism.LinearLimit`: strokes, fold angles) linear constraints;
* at the crossing node (``t = ts``) the configuration is on the Type 2 locus (a unit
  ``n`` with ``S n = 0``, ``Jc n = 0``), the balance ``[S; Jc]^T y = RNEA`` has a
  solution (this *is* the crossing condition ``n . RNEA = 0``), and the L'Hopital row
  ``n^T (M' y - RNEA') = 0`` (jerk included) makes ``y = [tau; lam]`` the finite limit
  of the efforts, which is bounded like every other node.

The objective (effort, peak or time) gets a small regularisation, ``SMOOTHING`` (1 %)
times the integral of the squared task jerk relative to the warm start's: without it
the efforts ring between nodes (measured on the five-bar: the largest second
difference of tau halves, the integral of tau^2 rises by 0.3 %, and the peak and time
optima improve, 0.233 -> 0.220 N m and 1.545 -> 1.535 s, as IPOPT no longer stops in a
rough local optimum).

Where on the locus, when (unless ``timing.crossing_time``) and how fast (unless
``timing.crossing_speed``, read as the rate of the chord coordinate
``s = (x - start) . d / |d|^2``, the same 1/s as on the fixed path) are decision
variables. The warm start is the fixed-path NLP solution along the problem's line.
Everything is re-verified afterwards by the numeric core on the problem's sample grid.

Here: the problem statement (:class:`FreePathSetup`) and the entry points
(:func:`draft_free_path`, :func:`build_free_path`, :func:`solve_free_path`), which run
the steps of the CasADi graph, one concept per module: the node functions
(:mod:`crossing.nlp.free_nodes`), the draft and its unknowns
(:mod:`crossing.nlp.free_draft`), the rows and objective (:mod:`crossing.nlp.free_rows`),
the built IPOPT solver (:mod:`crossing.nlp.free_solver`). The orchestration (warm start,
trust boxes, refinement, verification) is in :mod:`crossing.methods._nlp_free`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from crossing.kinematics import motion_state
from crossing.nlp.free_draft import WHOLE_SX_MAX_NV, _Draft
from crossing.nlp.free_nodes import EXPAND_MAX_NV, _fingerprint, locus_function, node_functions
from crossing.nlp.free_rows import (
    CONTINUITY_TOL,
    CROSSING_POINT_SINGULAR,
    CROSSING_POINT_TOL,
    LIMIT_MARGIN,
    SMOOTHING,
    continuity_rows,
    ends_and_junction,
    node_rows,
    objective,
    workspace_rows,
)
from crossing.nlp.free_solver import FreePathSolver, build_solver, clear_cache, solver_key
from crossing.nlp.result import NlpResult
from crossing.nlp.spline import TwoSegmentMotion
from crossing.nlp.symbolic import SymbolicMechanism

__all__ = [
    "CONTINUITY_TOL",
    "CROSSING_POINT_SINGULAR",
    "CROSSING_POINT_TOL",
    "EXPAND_MAX_NV",
    "WHOLE_SX_MAX_NV",
    "LIMIT_MARGIN",
    "SMOOTHING",
    "TwoSegmentMotion",
    "FreePathSetup",
    "FreePathSolver",
    "build_free_path",
    "draft_free_path",
    "solve_free_path",
    "node_functions",
    "locus_function",
    "warm_states_from",
    "clear_cache",
]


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
    Jacobian and Hessian (:mod:`crossing.nlp.free_derivatives`) instead of CasADi's
    differentiation of the MX graph; None: when the graph is not expanded."""
    q_start: np.ndarray | None = None
    """(nq,) configuration at rest at t = 0 (the wanted assembly and working mode): the
    first node is chained to it (:func:`~crossing.nlp.free_rows.continuity_rows`); None:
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


def solve_free_path(setup: FreePathSetup) -> NlpResult:
    """Build and solve the free-path NLP from its warm start."""
    return build_free_path(setup).solve()


def build_free_path(setup: FreePathSetup) -> FreePathSolver:
    """Build the free-path NLP of ``setup``, or reuse the one built for its structure."""
    t_build = time.perf_counter()
    d, fp = draft_free_path(setup)
    return build_solver(d, t_build, solver_key(d, fp))


def draft_free_path(setup: FreePathSetup) -> tuple[_Draft, str]:
    """The assembled NLP of ``setup`` (no solver yet) and the model's fingerprint."""
    fp = _fingerprint(setup.sm)
    d = _Draft(setup)
    d.segments()
    d.variables()
    ends_and_junction(d)
    node_rows(d, fp)
    continuity_rows(d)
    workspace_rows(d)
    objective(d)
    return d, fp


def warm_states_from(mech, path, law, guide=None):
    """``state_at(t)`` of a law along a path (core motion states).

    Args:
        mech: the mechanism.
        path: ``x(s)`` (a line or a :class:`~crossing.path.TimedPath`).
        law: ``law(t, order)``: ``s(t)`` and its derivatives.
        guide: ``(t (N,), q (N, nq))`` a sampled motion in the wanted assembly and working
            mode (e.g. the verified warm start): each solve starts from its nearest
            sample. Without it, from the previous call's solution (continuation: fine for
            small steps only, a large one may land in another mode).
    """
    cache = {"q": None}
    gt, gq = (None, None) if guide is None else (np.asarray(guide[0]), np.asarray(guide[1]))

    def state_at(t: float):
        x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        q0 = cache["q"] if gt is None else gq[int(np.argmin(np.abs(gt - t)))]
        st = motion_state(mech, x, xd, xdd, q0, check_workspace=False)
        cache["q"] = st.q
        return st

    return state_at
