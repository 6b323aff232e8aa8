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
(:mod:`crossing.free_path.nodes`), the draft and its unknowns
(:mod:`crossing.free_path.draft`), the rows and objective (:mod:`crossing.free_path.rows`),
the built IPOPT solver (:mod:`crossing.free_path.solver`). The orchestration (warm start,
trust boxes, refinement, verification) is in :mod:`crossing.free_path.pipeline`.
"""

from __future__ import annotations

import time

from crossing.free_path.draft import _Draft
from crossing.free_path.nodes import _fingerprint
from crossing.free_path.rows import (
    continuity_rows,
    ends_and_junction,
    node_rows,
    objective,
    workspace_rows,
)
from crossing.free_path.solver import FreePathSolver, build_solver, solver_key
from crossing.free_path.statement import FreePathSetup
from crossing.nlp.result import NlpResult

__all__ = ["build_free_path", "draft_free_path", "solve_free_path"]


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
