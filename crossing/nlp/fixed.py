"""Level (a): optimal timing s(t) along the problem's fixed path, through the crossing.

Decision variables: the control points of the two-segment B-spline law
(:mod:`crossing.nlp.spline`), the segment durations (``ts`` and/or ``tf`` when free),
for ``"peak"`` the epigraph bound ``z``, and the path state ``(s, s_d, s_dd)`` at every
grid point (lifted: linear in the control points for fixed durations, bilinear
otherwise), so that every effort evaluation depends on three variables only and the
Hessian of the Lagrangian is block diagonal (measured on the five-bar, min effort: its
Hessian has 0.47 M instead of 1.2 M SX instructions, nlpsol is about 2x faster, the
iterations are about the same).

Constraints: rest at both ends (s, s_d, s_dd), ``s(ts) = s*``, C3 at the joint, the
crossing condition ``a s_dd + b s_d^2 + c = 0`` at ``ts`` (a, b, c from
:func:`crossing.analysis.analyse_crossing`), ``s_d(ts)`` = the problem's crossing speed
when given, nondecreasing control points (so ``s_d >= 0`` and ``0 <= s <= 1`` everywhere:
one single pass through the locus; also bounds of the lifted grid variables), effort
limits on the grid and the finite limit at ``ts``, velocity limits on the grid. Efforts
come from the exact path decomposition of :mod:`crossing.nlp.path_model`, so the NLP is
an SX graph with exact Hessians.

Everything numeric (the model's Chebyshev coefficients, s*, a, b, c, the fixed durations
and crossing speed, limits, scales) is an NLP parameter: one ``nlpsol`` per structure
(objective, free flags, intervals, model block sizes, number of actuators, which limits
exist) is built once and kept in :data:`SOLVER_CACHE` for the process, so only the first
plan of a structure pays for building it.

Scaling: effort rows are divided per actuator by a reference (the limit for limit rows,
the warm start's peak for the ``"peak"`` epigraph rows), the ``"effort"`` objective
``integral sum_i w_i tau_i^2`` (per-actuator weights ``w_i`` from ``nlp.effort_weights``,
``limits.effort`` or the warm law's peaks: :mod:`crossing.nlp.effort_weights`) by its
value at the warm start and ``"time"`` by the initial duration. The ``"peak"``
objective stays the plain ``max_i max_t |tau_i|`` over all actuators (scaling the rows
does not change it): with mixed units (PAMINSA: about 310 N on ``qv``, tens of N m on
the others) it is the peak of the largest actuator, and the others are only bounded by
``limits.effort`` when given.
"""

from __future__ import annotations

import time

import numpy as np

from crossing.nlp.effort_weights import effort_weights
from crossing.nlp.fixed_graph import _build, _Built
from crossing.nlp.fixed_setup import FixedPathSetup, structure_key
from crossing.nlp.result import NlpResult
from crossing.nlp.spline import TwoSegmentLaw, basis, gauss_nodes

__all__ = ["FixedPathSolver", "solve_fixed_path", "SOLVER_CACHE"]

SOLVER_CACHE: dict[tuple, _Built] = {}
"""Built NLPs by structure key (see :func:`structure_key`), for the process."""
CACHE_SIZE = 16
"""Most structures kept in :data:`SOLVER_CACHE` (the oldest is dropped)."""


def _parameters(setup: FixedPathSetup, bt: _Built, key: tuple) -> np.ndarray:
    model, na = setup.model, setup.model.na
    blocks = key.blocks
    pv = np.zeros(bt.n_p)
    lay = bt.p_layout
    for b in range(4):
        if blocks[b]:
            cb = model.coef[: blocks[b], b * na : (b + 1) * na]
            pv[lay[f"coef{b}"]] = cb.ravel(order="F")
    a, b_, c = setup.cond
    scale = abs(a) + abs(b_) + abs(c)
    pv[lay["s_star"]] = setup.s_star
    pv[lay["abc"]] = np.array([a, b_, c]) / scale
    v = model.numpy_eval(np.array([setup.s_star]))[0, : 3 * na]
    dv = model.numpy_eval(np.array([setup.s_star]), der=1)[0, : 3 * na]
    pv[lay["g_star"]] = np.concatenate([v, dv])
    ts0 = setup.ts if setup.ts is not None else setup.ts_guess
    pv[lay["t_fix"]] = [ts0, setup.tf - ts0] if setup.ts is not None else [ts0, setup.tf]
    pv[lay["crossing_speed"]] = setup.crossing_speed if setup.crossing_speed is not None else 0.0
    pv[lay["tau_ref"]] = 1.0
    pv[lay["tau_lim"]] = setup.effort_limit if setup.effort_limit is not None else 1.0
    pv[lay["vel_lim"]] = setup.velocity_limit if setup.velocity_limit is not None else 1.0
    pv[lay["tau_w"]] = 1.0
    pv[lay["f_scale"]] = 1.0
    return pv


def _initial_guess(setup: FixedPathSetup, bt: _Built, key: tuple) -> np.ndarray:
    """Least squares of the warm law on each segment, durations, lifted states."""
    p = setup.degree
    ts0 = setup.ts if setup.ts is not None else setup.ts_guess
    law0 = setup.warm
    n1, n2, nb1, nb2 = bt.n1, bt.n2, bt.nb1, bt.nb2
    tt1 = np.linspace(0, 1, 8 * nb1)
    tt2 = np.linspace(0, 1, 8 * nb2)
    c10 = np.linalg.lstsq(basis(n1, p, tt1, 0), law0(tt1 * ts0, 0), rcond=None)[0]
    c20 = np.linalg.lstsq(basis(n2, p, tt2, 0), law0(ts0 + tt2 * (setup.tf - ts0), 0), rcond=None)[
        0
    ]
    x0 = np.zeros(bt.n_variables)
    x0[:nb1], x0[nb1 : nb1 + nb2] = c10, c20
    k = nb1 + nb2
    if bt.n_dur == 2:
        x0[k : k + 2] = [ts0, setup.tf - ts0]
    elif bt.n_dur == 1:
        x0[k] = ts0
    for (o, m, n), cc, T in zip(bt.lift, (c10, c20), (ts0, setup.tf - ts0), strict=True):
        tt, _, _ = gauss_nodes(n, setup.n_gauss)
        for j in range(3):
            x0[o + j * m : o + (j + 1) * m] = basis(n, p, tt, j) @ cc / T**j
    return x0


def _law_from(
    setup: FixedPathSetup, bt: _Built, xs: np.ndarray
) -> tuple[TwoSegmentLaw, float, float]:
    c1v, c2v = xs[: bt.nb1], xs[bt.nb1 : bt.nb1 + bt.nb2]
    k = bt.nb1 + bt.nb2
    if bt.n_dur == 2:
        T1v, T2v = xs[k], xs[k + 1]
    elif bt.n_dur == 1:
        T1v, T2v = xs[k], setup.tf - xs[k]
    else:
        T1v, T2v = setup.ts, setup.tf - setup.ts
    law = TwoSegmentLaw(c1v, c2v, bt.n1, bt.n2, setup.degree, T1v, T1v + T2v)
    return law, float(T1v), float(T1v + T2v)


class FixedPathSolver:
    """The built (or cached) NLP of a setup, its parameters and initial guess.

    ``FixedPathSolver(setup).solve()`` solves from the warm start; :meth:`resolve`
    re-solves warm from a previous :class:`~crossing.nlp.result.NlpResult` with other
    limits (the refinement of :func:`crossing.nlp.result.refine_limits`).
    """

    def __init__(self, setup: FixedPathSetup):
        self.setup = setup
        key = structure_key(setup)
        t0 = time.perf_counter()
        bt = SOLVER_CACHE.get(key)
        self.cached = bt is not None
        if bt is None:
            bt = _build(setup, key)
            while len(SOLVER_CACHE) >= CACHE_SIZE:
                SOLVER_CACHE.pop(next(iter(SOLVER_CACHE)))  # the oldest structure
            SOLVER_CACHE[key] = bt
        self.build_time = 0.0 if self.cached else time.perf_counter() - t0
        bt.uses += 1
        self.built = bt
        self.p = _parameters(setup, bt, key)
        self.x0 = _initial_guess(setup, bt, key)
        self.peak_scale, self.effort_weights, self.effort_weights_from = _scale_objective(
            setup, bt, self.p, self.x0
        )

    def solve(self) -> NlpResult:
        """Solve from the warm start with the setup's limits."""
        return self._run(self.x0, self.setup.effort_limit, self.setup.velocity_limit)

    def resolve(self, previous: NlpResult, effort_limit=None, velocity_limit=None) -> NlpResult:
        """Re-solve warm from ``previous`` with other (na,) limits (None: the setup's)."""
        return self._run(previous.x, effort_limit, velocity_limit)

    def _run(self, x_init, effort_limit, velocity_limit) -> NlpResult:
        setup, bt, lay = self.setup, self.built, self.built.p_layout
        pr = self.p.copy()
        if effort_limit is not None:
            pr[lay["tau_lim"]] = effort_limit
        if velocity_limit is not None:
            pr[lay["vel_lim"]] = velocity_limit
        t1 = time.perf_counter()
        r = bt.solver(x0=x_init, p=pr, lbx=bt.lbx, ubx=bt.ubx, lbg=bt.lbg, ubg=bt.ubg)
        solve_s = time.perf_counter() - t1
        st = bt.solver.stats()
        xs = np.array(r["x"]).ravel()
        law, ts_v, tf_v = _law_from(setup, bt, xs)
        return NlpResult(
            law=law,
            x=xs,
            ts=ts_v,
            tf=tf_v,
            objective_value=float(r["f"]) / float(pr[lay["f_scale"]][0]),
            ipopt_status=st.get("return_status", "?"),
            iterations=int(st.get("iter_count", -1)),
            solve_time=solve_s,
            build_time=self.build_time,
            cached=self.cached,
            n_variables=bt.n_variables,
            n_constraints=bt.n_constraints,
            intervals=(bt.n1, bt.n2),
            effort_limit=effort_limit,
            velocity_limit=velocity_limit,
            details={
                "peak_scale": None if self.peak_scale is None else self.peak_scale.tolist(),
                "effort_weights": (
                    None if self.effort_weights is None else self.effort_weights.tolist()
                ),
                "effort_weights_from": self.effort_weights_from,
            },
        )


def _scale_objective(setup: FixedPathSetup, bt: _Built, pv: np.ndarray, x0: np.ndarray):
    """Set the objective and epigraph scales in ``pv`` (and ``z`` in ``x0``) in place.

    Returns the epigraph rows' (na,) scale for ``"peak"`` (else None), and for
    ``"effort"`` the objective's (na,) weights and their source
    (:func:`crossing.nlp.effort_weights.effort_weights`; else None, None).
    """
    lay = bt.p_layout
    tau0, f_act = (np.array(v) for v in bt.probe(x0, pv))
    peak0 = np.max(np.abs(tau0), axis=1)  # (na,) warm start's grid peaks
    peak_scale, weights, source = None, None, None
    # the warm law's peaks away from s* (a warm start that violates the crossing
    # condition has a pole there)
    ix = bt.tau_s_index
    s_grid = np.where(ix >= 0, x0[np.maximum(ix, 0)], setup.s_star)
    far = np.abs(s_grid - setup.s_star) > 0.02
    ref = np.max(np.abs(tau0[:, far]), axis=1) if np.any(far) else peak0
    if setup.objective == "peak":
        # row scales from those peaks, the bound z starts above every grid effort
        # (feasible epigraph)
        peak_scale = np.maximum(ref, 1e-9 * max(float(np.max(ref)), 1e-300))
        pv[lay["tau_ref"]] = peak_scale
        x0[bt.nb1 + bt.nb2 + bt.n_dur] = 1.05 * float(np.max(peak0))
        pv[lay["f_scale"]] = 1.0 / float(np.max(peak_scale))
    elif setup.objective == "effort":
        weights, source = effort_weights(setup.effort_weights, setup.effort_limit, ref)
        pv[lay["tau_w"]] = weights
        f0 = float(f_act.ravel() @ weights)  # the weighted objective at the warm start
        pv[lay["f_scale"]] = 1.0 / max(f0, 1e-300)
    else:
        pv[lay["f_scale"]] = 1.0 / setup.tf
    return peak_scale, weights, source


def solve_fixed_path(setup: FixedPathSetup) -> NlpResult:
    """Build (or reuse) and solve the NLP of ``setup`` from its warm start."""
    return FixedPathSolver(setup).solve()
