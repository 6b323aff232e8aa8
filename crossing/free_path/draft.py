"""The free-path NLP while it is assembled (:class:`_Draft`): its unknowns and their books.

What is here:

* :class:`_Draft`: the bookkeeping every step writes into (unknowns with bounds, guess
  and scales; rows with bounds; parameters with their values) and the two steps that
  fix the NLP's shape: :meth:`_Draft.segments` (intervals before and after the crossing,
  which durations are free, which graph is expanded to SX) and
  :meth:`_Draft.variables` (control points, durations, node states and efforts, the
  crossing node, the peak epigraph);
* the warm start's share: :func:`_fit_segment` (a segment's control points fitted to
  the warm motion) and :func:`_block_scale` (the typical magnitudes that make every
  block of unknowns order one).

How the pieces connect: :mod:`crossing.free_path.transcription` makes a draft of a
:class:`~crossing.free_path.statement.FreePathSetup`, runs the two steps here, then the row steps
of :mod:`crossing.free_path.rows` (which add rows and the objective through
:meth:`_Draft.eq`, :meth:`_Draft.ineq` and :meth:`_Draft.par`, and the node rows from
:mod:`crossing.free_path.nodes`), and hands the finished draft to
:func:`crossing.free_path.solver.build_solver`. The orchestration (warm start, trust
boxes, refinement, verification) is in :mod:`crossing.free_path.pipeline`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from crossing.dynamics import efforts, efforts_limit
from crossing.nlp.limits import joint_position_bounds
from crossing.nlp.spline import basis, gauss_nodes
from crossing.singularity import uncontrollable_motion

if TYPE_CHECKING:
    from crossing.free_path.statement import FreePathSetup

WHOLE_SX_MAX_NV = 4
"""Largest tree (nv) whose whole free-path NLP is expanded to SX by default (the
five-bar, nv = 4: 0.8 s to build, the fastest per iteration). Above, the MX graph of
mapped node functions keeps, with the derivatives of the node rows from SX functions of
one node (:mod:`crossing.free_path.derivatives`). Measured: expanding the PAMINSA's NLP
does not finish in 8 min; the 3-RRR (nv = 9) builds in 0.4 s instead of 4.5 s and its
warm plans take 1.0 / 2.4 / 4.4 s instead of 1.5 / 2.7 / 5.6 s (effort / peak / time)."""


def _fit_segment(wm, n: int, p: int, ta: float, tb: float, rest: float) -> np.ndarray:
    """(n + p, nt) control points of one segment fitted to the warm motion on [ta, tb].

    Least squares on positions, with the segment's ends held exactly in normalised time:
    position and the first three derivatives at the junction (``ts``), position and the
    first two at the rest end (``rest``: 0.0 or 1.0): the warm start then meets the rest
    conditions and the C3 junction, whatever the warm law's own knots were. The jerk at
    a rest end is left to the fit (the NLP does not hold it): measured on the PAMINSA's
    min-peak warm law, 1.7e3 m/s^3 at t = 0 would put a control point 6 m away.
    """
    T = tb - ta
    tt = np.linspace(0.0, 1.0, 8 * (n + p))
    B = basis(n, p, tt, 0)
    X = np.asarray(wm(ta + tt * T, 0), float)  # the warm motion takes (M,) times
    ends = [(u, k) for u in (0.0, 1.0) for k in range(3 if u == rest else 4)]
    E = np.vstack([basis(n, p, [u], k) for u, k in ends])
    e = np.array([np.asarray(wm(ta + u * T, k)) * T**k for u, k in ends])
    m = E.shape[0]
    K = np.block([[B.T @ B, E.T], [E, np.zeros((m, m))]])
    rhs = np.vstack([B.T @ X, e])
    return np.linalg.lstsq(K, rhs, rcond=None)[0][: n + p]


def _block_scale(values: np.ndarray, floor: float = 1e-3) -> np.ndarray:
    """(n,) typical magnitude per component of (N, n) warm values, floored per block.

    A component the warm start leaves at zero gets ``floor`` times the block's largest
    magnitude (or 1 when the whole block is zero): no scale below what the block holds.
    """
    a = np.max(np.abs(np.atleast_2d(values)), axis=0)
    top = float(np.max(a)) if a.size else 0.0
    lo = floor * top if top > 0 else 1.0
    return np.maximum(a, lo)


class _Draft:
    """The free-path NLP while it is assembled: variables, rows, bounds, parameters, guess.

    :func:`~crossing.free_path.transcription.draft_free_path` runs the steps in order:
    :meth:`segments`, :meth:`variables`, then (:mod:`crossing.free_path.rows`)
    :func:`~crossing.free_path.rows.ends_and_junction`,
    :func:`~crossing.free_path.rows.node_rows`,
    :func:`~crossing.free_path.rows.continuity_rows`,
    :func:`~crossing.free_path.rows.workspace_rows`,
    :func:`~crossing.free_path.rows.objective`;
    :func:`~crossing.free_path.transcription.build_free_path` then builds the solver
    (:func:`crossing.free_path.solver.build_solver`). Every number that differs between
    problems of one structure (poses, durations, limits, scales) is a bound or a
    parameter, so that one built IPOPT solver serves them all.

    Attributes (filled by the steps, read by the later ones and by
    :mod:`crossing.free_path.derivatives`): ``sym`` the MX unknown blocks, ``blocks``
    name -> (first index, size) in IPOPT's unknowns, ``scales`` / ``scale_sym`` their
    (n,) scales (numeric / as parameters), ``lbx``, ``ubx``, ``x0`` bounds and guess of
    the scaled unknowns, ``g``, ``lbg``, ``ubg`` the row blocks and their bounds,
    ``psym`` / ``pval`` the parameters and their values, ``node_blocks`` the row blocks
    with SX derivatives.
    """

    def __init__(self, setup: FreePathSetup):
        self.setup = setup
        self.sym: list = []
        self.blocks: dict[str, tuple[int, int]] = {}
        self.scales: dict[str, np.ndarray] = {}
        self.lbx: list = []
        self.ubx: list = []
        self.x0: list = []
        self.g: list = []
        self.lbg: list = []
        self.ubg: list = []
        self.psym: list = []
        self.scale_sym: dict = {}
        self.node_blocks: dict[int, tuple] = {}
        self.pval: list = []

    # ---------------------------------------------------------------- helpers
    def par(self, name, value):
        """A parameter (numeric ``value`` now; another value on a cached re-use)."""
        value = np.atleast_1d(np.asarray(value, float)).ravel()
        v = ca.MX.sym("p_" + name, value.size)
        self.psym.append(v)
        self.pval.append(value)
        return v

    def var(self, name, n, lo, hi, guess, scale=None):
        """A block of ``n`` variables with bounds and initial guess.

        ``scale`` (n,): the variable is ``scale * u`` with ``u`` IPOPT's unknown (order
        one at the warm start); bounds and guess are divided by it.
        """
        k0 = sum(v.numel() for v in self.sym)
        u = ca.MX.sym(name, n)
        self.sym.append(u)
        self.blocks[name] = (k0, n)
        sc = np.ones(n) if scale is None else np.broadcast_to(scale, (n,)).astype(float)
        self.scales[name] = sc
        self.scale_sym[name] = ca.DM.ones(n) if scale is None else self.par("sc_" + name, sc)
        self.lbx.extend((np.broadcast_to(lo, (n,)) / sc).tolist())
        self.ubx.extend((np.broadcast_to(hi, (n,)) / sc).tolist())
        self.x0.extend((np.broadcast_to(guess, (n,)) / sc).tolist())
        return u if scale is None else u * self.scale_sym[name]

    def ineq(self, expr, lo, hi):
        """Rows ``lo <= expr <= hi``."""
        self.g.append(expr)
        self.lbg.extend(np.broadcast_to(lo, (expr.numel(),)).tolist())
        self.ubg.extend(np.broadcast_to(hi, (expr.numel(),)).tolist())

    def eq(self, expr, val=0.0):
        """Rows ``expr = val``."""
        self.ineq(expr, val, val)

    def at(self, n, C, tau, k):
        """(nt, 1) k-th derivative in normalised time of a segment at ``tau``."""
        return ca.mtimes(ca.DM(basis(n, self.setup.degree, [tau], k)), C).T

    # ---------------------------------------------------------------- steps
    def segments(self):
        """Split of the intervals between the segments, which durations are free."""
        setup = self.setup
        self.ts0 = setup.ts if setup.ts is not None else setup.ts_guess
        if setup.split is not None:
            self.n1, self.n2 = (int(v) for v in setup.split)
        else:
            self.n1 = int(
                np.clip(round(setup.n_intervals * self.ts0 / setup.tf), 2, setup.n_intervals - 2)
            )
            self.n2 = setup.n_intervals - self.n1
        self.nb1, self.nb2 = self.n1 + setup.degree, self.n2 + setup.degree
        self.free_tf = setup.objective == "time"
        self.free_ts = self.free_tf or setup.ts is None
        whole = setup.sm.nv <= WHOLE_SX_MAX_NV
        self.expand = setup.expand if setup.expand is not None else whole
        nd = setup.node_derivatives
        self.sx_derivatives = nd if nd is not None else not self.expand

    def variables(self):
        """Control points, durations, node states and efforts, crossing node, epigraph."""
        setup, sm, p = self.setup, self.setup.sm, self.setup.degree
        mech = sm.mech
        nv, nc, nt, na = sm.nv, sm.nc, sm.nt, sm.na
        n1, n2, nb1, nb2, ts0 = self.n1, self.n2, self.nb1, self.nb2, self.ts0
        d = np.abs(setup.end - setup.start)
        span = max(float(d.max()), 1e-9)
        # per coordinate, for the trust boxes (a floor for coordinates the line keeps fixed)
        self.span = np.maximum(d, 0.1 * span)
        # a loose box on the control points (10 chord lengths): keeps IPOPT off absurd poses
        self.lo_c = np.minimum(setup.start, setup.end) - 10 * span
        self.hi_c = np.maximum(setup.start, setup.end) + 10 * span
        wm = setup.warm_motion
        C10 = _fit_segment(wm, n1, p, 0.0, ts0, rest=0.0)
        C20 = _fit_segment(wm, n2, p, ts0, setup.tf, rest=1.0)
        self.C0 = (C10, C20)
        # control points stored column-major per task coordinate: (nb, nt) -> vec
        lo_c, hi_c = self.lo_c, self.hi_c
        c1 = self.var("c1", nb1 * nt, np.repeat(lo_c, nb1), np.repeat(hi_c, nb1), C10.T.ravel())
        c2 = self.var("c2", nb2 * nt, np.repeat(lo_c, nb2), np.repeat(hi_c, nb2), C20.T.ravel())
        self.C1, self.C2 = ca.reshape(c1, nb1, nt), ca.reshape(c2, nb2, nt)
        if self.free_tf:
            self.T1 = self.var("T1", 1, 1e-3 * setup.tf, 100 * setup.tf, ts0)
            self.T2 = self.var("T2", 1, 1e-3 * setup.tf, 100 * setup.tf, setup.tf - ts0)
            # per segment: T = a + b * x[index] (index None: T = a, a parameter)
            self.T_affine = ((0.0, 1.0, self.blocks["T1"][0]), (0.0, 1.0, self.blocks["T2"][0]))
        elif self.free_ts:
            self.T1 = self.var("T1", 1, 0.02 * setup.tf, 0.98 * setup.tf, ts0)
            tf_p = self.par("tf", setup.tf)
            self.T2 = tf_p - self.T1
            k_T1 = self.blocks["T1"][0]
            self.T_affine = ((0.0, 1.0, k_T1), (tf_p, -1.0, k_T1))
        else:
            self.T1, self.T2 = self.par("T1", setup.ts), self.par("T2", setup.tf - setup.ts)
            self.T_affine = ((self.T1, 0.0, None), (self.T2, 0.0, None))
        # node times and warm states
        self.g1, self.w1, _ = gauss_nodes(n1, setup.n_gauss)
        self.g2, self.w2, _ = gauss_nodes(n2, setup.n_gauss)
        t_nodes = np.concatenate([self.g1 * ts0, ts0 + self.g2 * (setup.tf - ts0)])
        N = self.N = len(t_nodes)
        qlo, qhi = joint_position_bounds(mech)
        ai = mech.actuated_indices
        vlo, vhi = np.full(nv, -np.inf), np.full(nv, np.inf)
        if setup.velocity_limit is not None:
            vlo[ai], vhi[ai] = -setup.velocity_limit, setup.velocity_limit
        elim = np.full(na, np.inf) if setup.effort_limit is None else setup.effort_limit
        W = self.W = [setup.warm_states(t) for t in t_nodes]
        E = [efforts(mech, st) for st in W]
        # crossing node
        wx = setup.warm_states(ts0)
        h = 1e-5 * max(1.0, setup.tf)
        qddd0 = (setup.warm_states(ts0 + h).qdd - setup.warm_states(ts0 - h).qdd) / (2 * h)
        ex, _ = efforts_limit(mech, setup.warm_states, ts0)
        n0 = uncontrollable_motion(mech, wx.kin).n
        n0 = n0 / np.linalg.norm(n0)
        # scales: every block of unknowns order one at the warm start
        Qw = np.array([w.q for w in W] + [wx.q])
        QDw = np.array([w.qd for w in W] + [wx.qd])
        QDDw = np.array([w.qdd for w in W] + [wx.qdd])
        TAUw = np.array([e.tau for e in E] + [ex.tau])
        LAMw = np.array([e.closure_forces for e in E] + [ex.closure_forces])
        sq = np.maximum(_block_scale(Qw), 1e-2) if setup.scaled else None
        sqd = _block_scale(QDw) if setup.scaled else None
        sqdd = _block_scale(QDDw) if setup.scaled else None
        stau = _block_scale(TAUw) if setup.scaled else None
        slam = _block_scale(LAMw) if setup.scaled else None
        self.sdyn = (
            _block_scale(np.array([mech.rnea(w.q, w.qd, w.qdd) for w in W]))
            if (setup.scaled)
            else np.ones(nv)
        )

        def tile(s):
            return None if s is None else np.tile(s, N)

        var = self.var
        self.Q = var("q", nv * N, np.tile(qlo, N), np.tile(qhi, N), Qw[:N].ravel(), tile(sq))
        self.QD = var("qd", nv * N, np.tile(vlo, N), np.tile(vhi, N), QDw[:N].ravel(), tile(sqd))
        self.QDD = var("qdd", nv * N, -np.inf, np.inf, QDDw[:N].ravel(), tile(sqdd))
        self.TAU = var(
            "tau", na * N, np.tile(-elim, N), np.tile(elim, N), TAUw[:N].ravel(), tile(stau)
        )
        self.LAM = var("lam", nc * N, -np.inf, np.inf, LAMw[:N].ravel(), tile(slam))
        self.qx = var("qx", nv, qlo, qhi, wx.q, sq)
        self.qdx = var("qdx", nv, vlo, vhi, wx.qd, sqd)
        self.qddx = var("qddx", nv, -np.inf, np.inf, wx.qdd, sqdd)
        self.qdddx = var("qdddx", nv, -np.inf, np.inf, qddd0, None if sqdd is None else
                         _block_scale(qddd0[None, :]))  # fmt: skip
        self.nx = var("n", nv, -2.0, 2.0, n0)
        self.taux = var("taux", na, -elim, elim, ex.tau, stau)
        self.lamx = var("lamx", nc, -np.inf, np.inf, ex.closure_forces, slam)
        self.z = None
        if setup.objective == "peak":
            self.peak0 = np.maximum(np.max(np.abs(TAUw), axis=0), 1e-9)
            self.z = var("z", 1, 0.0, np.inf, 1.0)
        self.xv = ca.vertcat(*self.sym)
