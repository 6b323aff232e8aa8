"""The built free-path NLP: IPOPT on a finished :class:`_Draft`, its runner and cache.

What is here:

* :func:`solver_key`: what a built solver depends on (the model's fingerprint and the
  draft's structure, not its numbers);
* :func:`build_solver`: IPOPT on the draft's graph (or the one already built for its
  key, from a per-process cache of :data:`~crossing.free_path.nodes.CACHE_SIZE`
  structures), with the options measured for these NLPs, and a runner that applies the
  effort bounds and trust box of each solve and turns IPOPT's output into an
  :class:`~crossing.nlp.result.NlpResult` (task motion, node states, crossing node);
* :class:`FreePathSolver`: that runner's face (:meth:`~FreePathSolver.solve`,
  :meth:`~FreePathSolver.resolve` warm);
* :func:`clear_cache`: forget every built solver and node function.

How the pieces connect: :func:`crossing.free_path.transcription.build_free_path` drafts the NLP
(:mod:`crossing.free_path.draft`, :mod:`crossing.free_path.rows`) and calls
:func:`build_solver` with :func:`solver_key`; the orchestration (warm start, trust boxes,
refinement, verification) in :mod:`crossing.free_path.pipeline` calls the solver.
"""

from __future__ import annotations

import sys
import time
from collections import OrderedDict
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from crossing.free_path.derivatives import derivative_functions
from crossing.free_path.nodes import CACHE_SIZE, EXPAND_MAX_NV, clear_node_cache
from crossing.interrupt import native_section
from crossing.nlp.result import NlpResult
from crossing.nlp.spline import TwoSegmentMotion
from crossing.nlp.threads import single_threaded_blas

if TYPE_CHECKING:
    from crossing.free_path.draft import _Draft

MUMPS_PIVOT_ORDER = 4
"""MUMPS ordering of the KKT systems (4: PORD; IPOPT's default, 7, lets MUMPS choose)."""
MX_GRAPH_MU_STRATEGY = "adaptive"
"""IPOPT's barrier update on graphs not expanded (measured on the PAMINSA, min effort at
40 intervals from the 8-interval solution: 22 iterations against 29 with "monotone")."""


class FreePathSolver:
    """A built free-path NLP: :meth:`solve` from the warm start, :meth:`resolve` warm.

    ``draft``: the :class:`_Draft` it was built from (e.g. ``n_side``, the nodes held on
    their side of the locus, which :mod:`crossing.free_path.solve` reads).
    """

    def __init__(self, run, x0: np.ndarray, effort_limit, draft=None):
        self._run, self._x0, self._effort_limit = run, x0, effort_limit
        self.draft = draft

    def solve(self, x_init=None, **bounds) -> NlpResult:
        """Solve from the warm start (or ``x_init``) with the setup's effort limit.

        ``bounds``: ``trust`` (float, the box half-width around the warm control points as
        a fraction of the chord: the deviation homotopy, None: the loose box).
        """
        x = self._x0 if x_init is None else x_init
        return self._run(x, self._effort_limit, None, **bounds)

    def resolve(
        self, previous: NlpResult, effort_limit=None, velocity_limit=None, **bounds
    ) -> NlpResult:
        """Re-solve warm (primal and multipliers of ``previous``) with another effort bound.

        ``velocity_limit`` is unused: the free path's velocity bounds stay the setup's.
        """
        lim = self._effort_limit if effort_limit is None else effort_limit
        return self._run(previous.x, lim, previous.lam, **bounds)


_SOLVERS: OrderedDict = OrderedDict()


def clear_cache() -> None:
    """Forget every built free-path solver (the next plan builds again)."""
    _SOLVERS.clear()
    clear_node_cache()


def solver_key(draft: _Draft, fp: str) -> tuple:
    """What a built solver depends on: the model and the structure, not the numbers.

    ``fp``: the model's fingerprint (:func:`crossing.free_path.nodes._fingerprint`).
    """
    setup = draft.setup
    return (
        fp, setup.objective, draft.n1, draft.n2, setup.degree, setup.n_gauss,
        draft.free_tf, draft.free_ts, setup.crossing_point is not None,
        getattr(draft, "n_linear", 0), setup.tol, setup.max_iter, setup.scaled,
        setup.expand, setup.node_derivatives, setup.max_wall_time, setup.verbose,
        setup.q_start is not None, setup.q_end is not None, getattr(draft, "n_side", 0),
    )  # fmt: skip


def build_solver(draft: _Draft, t_build: float, key: tuple) -> FreePathSolver:
    """IPOPT on the assembled NLP (cached per structure), and its runner.

    Args:
        draft: the finished draft (every step of
            :func:`crossing.free_path.transcription.draft_free_path` run).
        t_build: :func:`time.perf_counter` when the build began (for ``build_time`` and
            ``draft_time``) [s].
        key: :func:`solver_key` of the draft: a solver built for the same key is reused
            with this draft's bounds, parameters and guess.
    """
    setup, sm = draft.setup, draft.setup.sm
    mech, nv, nt = sm.mech, sm.nv, sm.nt
    xv, g, N = draft.xv, draft.g, draft.N
    pp = ca.vertcat(*draft.psym)
    pv = np.concatenate(draft.pval)
    label = f"free-path NLP ({mech.name})"
    big = nv > EXPAND_MAX_NV
    cached = key in _SOLVERS
    if cached:
        solver, printer, build_s = _SOLVERS[key]
        _SOLVERS.move_to_end(key)
    else:
        from crossing.nlp.progress import IterationPrinter

        opts = {
            "ipopt.print_level": 5 if setup.verbose else 0,
            "print_time": False,
            "ipopt.tol": setup.tol,
            "ipopt.max_iter": setup.max_iter,
            "ipopt.sb": "yes",
            # start near the warm start and its multipliers (a default mu = 0.1 pushes a
            # good start far into the interior, and a re-solve then wanders off)
            "ipopt.mu_init": 1e-4,
            "ipopt.warm_start_init_point": "yes",
            # MUMPS' fill-reducing ordering: PORD (measured on the PAMINSA at 40
            # intervals, 25 iterations: 4.5 s against 49 s with the default choice)
            "ipopt.mumps_pivot_order": MUMPS_PIVOT_ORDER,
            "expand": draft.expand,
        }
        if draft.node_blocks:  # derivatives of the node rows from SX (derivatives.py)
            opts["jac_g"], opts["hess_lag"] = derivative_functions(draft, xv, pp, draft.f, g)
        if not draft.expand:
            opts["ipopt.mu_strategy"] = MX_GRAPH_MU_STRATEGY
        if setup.max_wall_time is not None:
            opts["ipopt.max_wall_time"] = float(setup.max_wall_time)
        if big:
            print(
                f"{label}: {xv.numel()} variables, {len(draft.lbg)} constraints; building "
                "(large tree: this takes a while)",
                file=sys.stderr,
                flush=True,
            )
        printer = IterationPrinter(
            xv.numel(), len(draft.lbg), label, every=10, after=0.0 if big else 2.0
        )
        opts["iteration_callback"] = printer
        single_threaded_blas()  # MUMPS gains nothing from more (crossing.nlp.threads)
        with native_section():  # seconds of C++: Ctrl-C must not wait for it
            solver = ca.nlpsol(
                "crossing_free",
                "ipopt",
                {"x": xv, "p": pp, "f": draft.f, "g": ca.vertcat(*g)},
                opts,
            )
        build_s = time.perf_counter() - t_build
        if big:
            print(f"{label}: built in {build_s:.1f} s", file=sys.stderr)
        _SOLVERS[key] = (solver, printer, build_s)
        while len(_SOLVERS) > CACHE_SIZE:
            _SOLVERS.popitem(last=False)
    if setup.verbose:
        # which constraint blocks the warm start violates (diagnostics of a bad start)
        gv = np.array(ca.Function("g0", [xv, pp], [ca.vertcat(*g)])(np.array(draft.x0), pv)).ravel()
        viol = np.maximum(gv - np.array(draft.ubg), np.array(draft.lbg) - gv)
        off = np.cumsum([0] + [e.numel() for e in g])
        for bi in range(len(g)):
            seg = viol[off[bi] : off[bi + 1]]
            if seg.size and seg.max() > 1e-6:
                print(f"warm start violates block {bi} by {seg.max():.3g}", file=sys.stderr)
    draft_s = time.perf_counter() - t_build
    lbx, ubx, x0 = np.array(draft.lbx), np.array(draft.ubx), np.array(draft.x0)
    lbg, ubg = np.array(draft.lbg), np.array(draft.ubg)
    blocks, scales, f0 = draft.blocks, draft.scales, draft.f0
    n1, n2, nb1, nb2, p = draft.n1, draft.n2, draft.nb1, draft.nb2, setup.degree
    free_tf, free_ts = draft.free_tf, draft.free_ts
    C0, span = draft.C0, draft.span
    g1, g2 = draft.g1, draft.g2

    def run(x_init, effort_limit, lam=None, trust=None) -> NlpResult:
        lo, hi = lbx.copy(), ubx.copy()
        if effort_limit is not None:
            for name, n_rep in (("tau", N), ("taux", 1)):
                k0, n = blocks[name]
                e = np.tile(effort_limit, n_rep) / scales[name]
                lo[k0 : k0 + n], hi[k0 : k0 + n] = -e, e
        if trust is not None:
            # the deviation homotopy: control points within trust * chord of the warm ones
            for name, C in (("c1", C0[0]), ("c2", C0[1])):
                k0, n = blocks[name]
                c = C.T.ravel()
                w = trust * np.repeat(span, C.shape[0])
                lo[k0 : k0 + n] = np.maximum(lo[k0 : k0 + n], c - w)
                hi[k0 : k0 + n] = np.minimum(hi[k0 : k0 + n], c + w)
        t0 = time.perf_counter()
        kw = {} if lam is None else {"lam_x0": lam[0], "lam_g0": lam[1]}
        printer.start(lbg, ubg)
        r = solver(x0=np.clip(x_init, lo, hi), p=pv, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg, **kw)
        solve_s = time.perf_counter() - t0
        st = solver.stats()
        u = np.array(r["x"]).ravel()

        def get(name):
            k0, n = blocks[name]
            return u[k0 : k0 + n] * scales[name]

        if free_tf:
            T1v, T2v = float(get("T1")[0]), float(get("T2")[0])
        elif free_ts:
            T1v = float(get("T1")[0])
            T2v = setup.tf - T1v
        else:
            T1v, T2v = setup.ts, setup.tf - setup.ts
        motion = TwoSegmentMotion(
            get("c1").reshape(nt, nb1).T,
            get("c2").reshape(nt, nb2).T,
            n1,
            n2,
            p,
            T1v,
            T1v + T2v,
        )
        scale = max(abs(f0), 1e-12) if setup.objective != "peak" else 1.0
        at_trust = False
        if trust is not None:
            cc = np.concatenate([get("c1"), get("c2")])
            ref = np.concatenate([C0[0].T.ravel(), C0[1].T.ravel()])
            w = trust * np.concatenate(
                [np.repeat(span, C0[0].shape[0]), np.repeat(span, C0[1].shape[0])]
            )
            at_trust = bool(np.any(np.abs(cc - ref) > 0.98 * w))
        return NlpResult(
            law=motion,
            x=u,
            lam=(np.array(r["lam_x"]).ravel(), np.array(r["lam_g"]).ravel()),
            ts=T1v,
            tf=T1v + T2v,
            objective_value=float(r["f"]) * scale,
            ipopt_status=st.get("return_status", "?"),
            iterations=int(st.get("iter_count", -1)),
            solve_time=solve_s,
            build_time=0.0 if cached else build_s,
            cached=cached,
            n_variables=int(xv.numel()),
            n_constraints=int(len(lbg)),
            intervals=(n1, n2),
            effort_limit=effort_limit,
            details={
                "q_nodes": get("q").reshape(N, nv),
                "t_nodes": np.concatenate([g1 * T1v, T1v + g2 * T2v]),
                "q_crossing": get("qx"),
                "tau_crossing": get("taux"),
                "nodes": N + 1,
                "trust": trust,
                "at_trust": at_trust,
                "draft_time": draft_s,
                "max_violation_nlp": printer.last_violation,
            },
        )

    return FreePathSolver(run, x0, setup.effort_limit, draft)
