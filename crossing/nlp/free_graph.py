"""The free-path NLP as a CasADi graph, built by :class:`_Draft` in named steps.

Node functions, scaling, caches, and the steps: segments, variables, ends and junction,
node rows, continuity, workspace, objective, solver.

The problem statement (:class:`crossing.nlp.free.FreePathSetup`) and the entry points
(:func:`crossing.nlp.free.build_free_path`, :func:`~crossing.nlp.free.solve_free_path`)
are in :mod:`crossing.nlp.free`; the orchestration (warm start, trust boxes, refinement,
verification) in :mod:`crossing.methods._nlp_free`.
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections import OrderedDict
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from crossing.dynamics import efforts, efforts_limit
from crossing.interrupt import native_section
from crossing.nlp.free_derivatives import derivative_functions, node_call, node_rows_sx
from crossing.nlp.limits import joint_position_bounds
from crossing.nlp.result import NlpResult
from crossing.nlp.spline import TwoSegmentMotion, basis, gauss_nodes
from crossing.nlp.symbolic import SymbolicMechanism, time_derivative
from crossing.nlp.threads import single_threaded_blas
from crossing.singularity import uncontrollable_motion

if TYPE_CHECKING:
    from crossing.nlp.free import FreePathSetup


def node_functions(sm: SymbolicMechanism) -> tuple[ca.Function, ca.Function]:
    """SX residual functions of a regular node and of the crossing node.

    Returns:
        ``F(q, qd, qdd, tau, lam, x, xd, xdd) -> (4 nv,)`` and
        ``Fx(q, qd, qdd, qddd, n, tau, lam, x, xd, xdd, xddd) -> (6 nv + 2,)``.
    """
    nv, nc, nt, na = sm.nv, sm.nc, sm.nt, sm.na
    q, qd, qdd, qddd, n = (ca.SX.sym(k, nv) for k in ("q", "qd", "qdd", "qddd", "n"))
    tau, lam = ca.SX.sym("tau", na), ca.SX.sym("lam", nc)
    x, xd, xdd, xddd = (ca.SX.sym(k, nt) for k in ("x", "xd", "xdd", "xddd"))
    cl, tk = sm.closure(q), sm.task(q)
    H = ca.jacobian(ca.vertcat(cl, tk), q)
    Jc = H[:nc, :]
    S = ca.DM(sm.S)
    z = ca.DM.zeros(nc)
    vel = ca.mtimes(H, qd)
    acc = time_derivative(vel, [(q, qd), (qd, qdd)])
    r = sm.rnea(q, qd, qdd)
    dyn = r - ca.mtimes(S.T, tau) - ca.mtimes(Jc.T, lam)
    common = [cl, tk - x, vel - ca.vertcat(z, xd), acc - ca.vertcat(z, xdd), dyn]
    F = ca.Function("node", [q, qd, qdd, tau, lam, x, xd, xdd], [ca.vertcat(*common)])
    jerk = time_derivative(acc, [(q, qd), (qd, qdd), (qdd, qddd)])
    sing = ca.vertcat(ca.mtimes(S, n), ca.mtimes(Jc, n), ca.dot(n, n) - 1.0)
    dr = time_derivative(r, [(q, qd), (qd, qdd), (qdd, qddd)])
    lim = ca.dot(n, ca.jtimes(ca.mtimes(Jc.T, lam), q, qd) - dr)
    Fx = ca.Function(
        "crossing_node",
        [q, qd, qdd, qddd, n, tau, lam, x, xd, xdd, xddd],
        [ca.vertcat(*common, jerk - ca.vertcat(z, xddd), sing, lim)],
    )
    return F, Fx


SMOOTHING = 0.01
"""Default weight of the jerk regularisation (see :class:`FreePathSetup`)."""
CROSSING_POINT_TOL = 1e-6
"""Box around ``nlp.crossing_point`` the crossing must hit [m or rad]: a point given to a
few digits is then reachable exactly on the locus."""
CROSSING_POINT_SINGULAR = 1e-5
"""Largest |Type 2 indicator| (inverse condition number) of an ``nlp.crossing_point``:
above, the point is refused as not singular."""
LIMIT_MARGIN = 0.02
"""Fraction of each linear workspace limit's range kept free at the nodes, for the motion
between them (the core re-verifies every sample afterwards)."""
CONTINUITY_TOL = 0.05
"""Largest Hermite defect between consecutive nodes [rad or m] (see
:meth:`_Draft.continuity_rows`): far above the rule's error on a smooth motion, far below
a jump to another assembly or working mode."""
MUMPS_PIVOT_ORDER = 4
"""MUMPS ordering of the KKT systems (4: PORD; IPOPT's default, 7, lets MUMPS choose)."""
MX_GRAPH_MU_STRATEGY = "adaptive"
"""IPOPT's barrier update on graphs not expanded (measured on the PAMINSA, min effort at
40 intervals from the 8-interval solution: 22 iterations against 29 with "monotone")."""
EXPAND_MAX_NV = 10
"""Largest tree (nv) planned as a small one: the locus-side rows (the determinant of an
nv x nv stack, in SX) and one stage at nlp.nodes; bigger trees (the PAMINSA, nv = 31)
start at 8 intervals (:mod:`crossing.methods._nlp_free`). Which graph is expanded to SX
is :data:`WHOLE_SX_MAX_NV`."""
WHOLE_SX_MAX_NV = 4
"""Largest tree (nv) whose whole free-path NLP is expanded to SX by default (the
five-bar, nv = 4: 0.8 s to build, the fastest per iteration). Above, the MX graph of
mapped node functions keeps, with the derivatives of the node rows from SX functions of
one node (:mod:`crossing.nlp.free_derivatives`). Measured: expanding the PAMINSA's NLP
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


class FreePathSolver:
    """A built free-path NLP: :meth:`solve` from the warm start, :meth:`resolve` warm."""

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


_NODE_FUNCTIONS: OrderedDict = OrderedDict()
_SOLVERS: OrderedDict = OrderedDict()
CACHE_SIZE = 8
"""Built free-path solvers (and node functions) kept per process, by structure."""


def _fingerprint(sm: SymbolicMechanism) -> str:
    """A digest of everything the symbolic twin is built from (tree, closures, tasks, S)."""
    h = hashlib.sha1()

    def feed(v):
        if isinstance(v, dict):
            for k in sorted(v):
                h.update(str(k).encode())
                feed(v[k])
        elif isinstance(v, list | tuple):
            for u in v:
                feed(u)
        elif isinstance(v, np.ndarray):
            h.update(np.ascontiguousarray(v, float).tobytes())
        else:
            h.update(repr(v).encode())

    feed(sm.desc)
    feed([(c.frame_a, c.frame_b, tuple(c.axes)) for c in sm.mech.closures])
    feed([(t.frame, t.kind) for t in sm.mech.tasks])
    feed(sm.S)
    return h.hexdigest()


def locus_function(sm: SymbolicMechanism) -> ca.Function:
    """``D(q) -> det [Jc; S]``: its sign tells the side of the Type 2 locus (SX).

    The stack is singular where a motion ``n`` with ``Jc n = 0`` and ``S n = 0`` exists
    (the crossing node's condition): locked actuators no longer hold the mechanism.
    """
    q = ca.SX.sym("q", sm.nv)
    H = ca.vertcat(ca.jacobian(sm.closure(q), q), ca.DM(sm.S))
    return ca.Function("locus_det", [q], [ca.det(H)])


def _cached_node_functions(sm: SymbolicMechanism, key: str):
    if key not in _NODE_FUNCTIONS:
        D = locus_function(sm) if sm.nv <= EXPAND_MAX_NV else None
        _NODE_FUNCTIONS[key] = (*node_functions(sm), D)
        while len(_NODE_FUNCTIONS) > CACHE_SIZE:
            _NODE_FUNCTIONS.popitem(last=False)
    return _NODE_FUNCTIONS[key]


def _cached_node_calls(key: str, F, Fx, nt: int, p: int, dyn: tuple, has_T: bool):
    """The regular and crossing :class:`NodeCall` s (SX derivatives), cached."""
    k = (key, "calls", p, dyn, has_T)
    if k not in _NODE_FUNCTIONS:
        _NODE_FUNCTIONS[k] = (
            node_call(F, 5, nt, p, 3, dyn, has_T),
            node_call(Fx, 7, nt, p, 4, dyn, has_T),
        )
        while len(_NODE_FUNCTIONS) > CACHE_SIZE:
            _NODE_FUNCTIONS.popitem(last=False)
    return _NODE_FUNCTIONS[k]


def clear_cache() -> None:
    """Forget every built free-path solver (the next plan builds again)."""
    _SOLVERS.clear()
    _NODE_FUNCTIONS.clear()


class _Draft:
    """The free-path NLP while it is assembled: variables, rows, bounds, parameters, guess.

    :func:`build_free_path` runs the steps in order: :meth:`segments`,
    :meth:`variables`, :meth:`ends_and_junction`, :meth:`node_rows`,
    :meth:`workspace_rows`, :meth:`objective`, then :meth:`solver`. Every number that
    differs between problems of one structure (poses, durations, limits, scales) is a
    bound or a parameter, so that one built IPOPT solver serves them all.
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

    def ends_and_junction(self):
        """Rest at both ends, C3 junction, crossing point and chord rate at ts."""
        setup, at = self.setup, self.at
        n1, n2, C1, C2, T1, T2 = self.n1, self.n2, self.C1, self.C2, self.T1, self.T2
        self.eq(ca.vertcat(at(n1, C1, 0.0, 0)), setup.start)
        self.eq(ca.vertcat(at(n1, C1, 0.0, 1), at(n1, C1, 0.0, 2)))
        self.eq(ca.vertcat(at(n2, C2, 1.0, 0)), setup.end)
        self.eq(ca.vertcat(at(n2, C2, 1.0, 1), at(n2, C2, 1.0, 2)))
        self.eq(at(n1, C1, 1.0, 0) - at(n2, C2, 0.0, 0))
        for k in (1, 2, 3):
            self.eq(at(n1, C1, 1.0, k) / T1**k - at(n2, C2, 0.0, k) / T2**k)
        self.xs = [at(n1, C1, 1.0, k) / T1**k for k in range(4)]
        d = setup.end - setup.start
        chord_rate = ca.dot(self.par("chord", d / max(d @ d, 1e-300)), self.xs[1])
        if setup.crossing_point is not None:
            self.ineq(
                self.xs[0] - ca.DM(setup.crossing_point), -CROSSING_POINT_TOL, CROSSING_POINT_TOL
            )
        if setup.crossing_speed is not None:
            self.eq(chord_rate, setup.crossing_speed)
        else:
            self.ineq(chord_rate, 1e-3 / setup.tf, np.inf)

    def node_rows(self, key):
        """The closed-loop model at every node and at the crossing node (rows scaled)."""
        sm, p, N = self.setup.sm, self.setup.degree, self.N
        nv, nc, na = sm.nv, sm.nc, sm.na
        n1, n2, C1, C2, T1, T2 = self.n1, self.n2, self.C1, self.C2, self.T1, self.T2
        # task motion at the nodes: (nt, N) per derivative order
        Xk = []
        for k in range(3):
            B1 = ca.DM(basis(n1, p, self.g1, k))
            B2 = ca.DM(basis(n2, p, self.g2, k))
            Xk.append(ca.horzcat((ca.mtimes(B1, C1) / T1**k).T, (ca.mtimes(B2, C2) / T2**k).T))
        F, Fx, D = _cached_node_functions(sm, key)
        # the balance rows in units of the warm start's RNEA (the rest is O(1) already)
        rs = self.row_dyn = self.par("row_dyn", 1.0 / self.sdyn)
        if self.sx_derivatives:
            n_kin = F.size1_out(0) - nv
            has_T = self.T_affine[0][2] is not None
            node_rows_sx(self, _cached_node_calls(key, F, Fx, sm.nt, p, (n_kin, n_kin + nv), has_T))
            self.side_rows(D)
            return
        R = F.map(N)(
            ca.reshape(self.Q, nv, N),
            ca.reshape(self.QD, nv, N),
            ca.reshape(self.QDD, nv, N),
            ca.reshape(self.TAU, na, N),
            ca.reshape(self.LAM, nc, N),
            Xk[0],
            Xk[1],
            Xk[2],
        )
        n_kin = R.size1() - nv
        R = ca.vertcat(R[:n_kin, :], R[n_kin:, :] * ca.repmat(rs, 1, N))
        self.eq(ca.vec(R))
        xs = self.xs
        rx = Fx(self.qx, self.qdx, self.qddx, self.qdddx, self.nx, self.taux, self.lamx, *xs[:4])
        self.eq(ca.vertcat(rx[:n_kin], rx[n_kin : n_kin + nv] * rs, rx[n_kin + nv :]))
        self.side_rows(D)

    def side_rows(self, D):
        """Each node on its side of the Type 2 locus: one crossing, at ts, and no other.

        ``sign_k det [Jc; S](q_k) >= 0`` with the sign of the warm start before ts and the
        opposite after (small trees only: the determinant of the PAMINSA's 31 x 31 stack
        is not expanded; the core counts the crossings afterwards in every case).
        """
        self.n_side = 0
        if D is None:
            return
        nv, N, k1 = self.setup.sm.nv, self.N, len(self.g1)
        dets = np.array([float(D(w.q)) for w in self.W])
        s1 = np.sign(np.median(dets[:k1])) or 1.0
        signs = np.concatenate([np.full(k1, s1), np.full(N - k1, -s1)])
        scale = max(float(np.max(np.abs(dets))), 1e-300)
        sp = self.par("locus_sign", signs / scale)
        vals = D.map(N)(ca.reshape(self.Q, nv, N))
        # a margin the warm start keeps: a quarter of its own distance, at most 1 %
        self.ineq(vals.T * sp, 0.25 * np.minimum(np.abs(dets) / scale, 0.04), np.inf)
        self.n_side = N

    def continuity_rows(self):
        """Consecutive node states joined by Hermite's rule, to within :data:`CONTINUITY_TOL`.

        The closure rows hold at each node separately, so nothing else ties the nodes to
        one assembly and working mode: without these rows a node may sit in another mode
        (measured on the 3-RRR: a joint limit then breaks between nodes, or the motion
        meets the locus three times). ``q_b - q_a - h (qd_a + qd_b) / 2 - h^2 (qdd_a -
        qdd_b) / 12`` is O(h^5) along a smooth motion and O(1) across a mode jump.
        """
        nv, N = self.setup.sm.nv, self.N
        k1 = len(self.g1)
        T1, T2 = self.T1, self.T2

        def chain(V, vx):
            M = ca.reshape(V, nv, N)
            return ca.horzcat(M[:, :k1], vx, M[:, k1:])

        Qc, Vc, Ac = chain(self.Q, self.qx), chain(self.QD, self.qdx), chain(self.QDD, self.qddx)
        t = ca.vertcat(ca.DM(self.g1) * T1, T1, T1 + ca.DM(self.g2) * T2)
        zero = ca.DM.zeros(nv)
        if self.setup.q_start is not None:  # at rest: qd = qdd = 0 at t = 0
            Qc = ca.horzcat(self.par("q_start", self.setup.q_start), Qc)
            Vc, Ac, t = ca.horzcat(zero, Vc), ca.horzcat(zero, Ac), ca.vertcat(0.0, t)
        if self.setup.q_end is not None:
            Qc = ca.horzcat(Qc, self.par("q_end", self.setup.q_end))
            Vc, Ac, t = ca.horzcat(Vc, zero), ca.horzcat(Ac, zero), ca.vertcat(t, T1 + T2)
        h = ca.repmat((t[1:] - t[:-1]).T, nv, 1)
        r = (
            Qc[:, 1:]
            - Qc[:, :-1]
            - h * (Vc[:, 1:] + Vc[:, :-1]) / 2
            - h**2 * (Ac[:, :-1] - Ac[:, 1:]) / 12
        )
        self.ineq(ca.vec(r), -CONTINUITY_TOL, CONTINUITY_TOL)

    def workspace_rows(self):
        """The robot's workspace limits linear in q (strokes, fold angles) at every node.

        On the angle branch of the warm start, at every node and at the crossing, with a
        margin for the motion between nodes (re-verified by the core afterwards).
        """
        mech, nv, N = self.setup.sm.mech, self.setup.sm.nv, self.N
        lin = list(mech.linear_limits(self.W[0].q)) if mech.linear_limits is not None else []
        self.n_linear = len(lin)
        if not lin:
            return
        A = np.array([lim.row for lim in lin])
        Ap = ca.reshape(self.par("linear_rows", A.ravel()), nv, len(lin)).T
        lo_l = np.array([lim.lower for lim in lin])
        hi_l = np.array([lim.upper for lim in lin])
        margin = LIMIT_MARGIN * (hi_l - lo_l)
        lo_l, hi_l = lo_l + margin, hi_l - margin
        self.ineq(
            ca.vec(ca.mtimes(Ap, ca.reshape(self.Q, nv, N))), np.tile(lo_l, N), np.tile(hi_l, N)
        )
        self.ineq(ca.mtimes(Ap, self.qx), lo_l, hi_l)

    def objective(self):
        """Effort, peak (epigraph) or time, scaled at the warm start, plus the jerk term."""
        setup, p, N, na = self.setup, self.setup.degree, self.N, self.setup.sm.na
        n1, n2, C1, C2, T1, T2 = self.n1, self.n2, self.C1, self.C2, self.T1, self.T2
        w1, w2, g1, g2 = self.w1, self.w2, self.g1, self.g2
        TAUm = ca.reshape(self.TAU, na, N)
        if setup.objective == "effort":
            k1 = len(w1)
            f1 = ca.mtimes(ca.sum1(TAUm[:, :k1] ** 2), ca.DM(w1)) * T1
            f2 = ca.mtimes(ca.sum1(TAUm[:, k1:] ** 2), ca.DM(w2)) * T2
            f = f1 + f2
        elif setup.objective == "peak":
            ip = self.par("inv_peak", 1.0 / self.peak0)
            allt = ca.vertcat(self.TAU * ca.repmat(ip, N, 1), self.taux * ip)
            self.ineq(allt - self.z, -np.inf, 0.0)
            self.ineq(allt + self.z, 0.0, np.inf)
            f = self.z
        else:
            f = T1 + T2
        # integral of the squared task jerk (Gauss quadrature)
        J1 = ca.mtimes(ca.DM(basis(n1, p, g1, 3)), C1) / T1**3
        J2 = ca.mtimes(ca.DM(basis(n2, p, g2, 3)), C2) / T2**3
        jerk = ca.mtimes(ca.DM(w1).T, ca.sum2(J1**2)) * T1
        jerk = jerk + ca.mtimes(ca.DM(w2).T, ca.sum2(J2**2)) * T2
        # objective scaled to O(1) at the warm start (the PAMINSA's integral of tau^2 is ~2e5)
        x0 = np.array(self.x0)
        pv = np.concatenate(self.pval) if self.pval else np.zeros(0)
        pp = ca.vertcat(*self.psym)
        f0, j0 = ca.Function("fj0", [self.xv, pp], [f, jerk])(x0, pv)
        self.f0 = float(f0) if setup.objective != "peak" else 1.0
        j0 = float(j0)
        f = f * self.par("inv_f0", 1.0 / max(abs(self.f0), 1e-12))
        w_jerk = SMOOTHING if setup.smoothing is None else setup.smoothing
        self.f = f + jerk * self.par("w_jerk", w_jerk / max(j0, 1e-12))

    def key(self, fp: str) -> tuple:
        """What a built solver depends on: the model and the structure, not the numbers."""
        setup = self.setup
        return (
            fp, setup.objective, self.n1, self.n2, setup.degree, setup.n_gauss,
            self.free_tf, self.free_ts, setup.crossing_point is not None,
            getattr(self, "n_linear", 0), setup.tol, setup.max_iter, setup.scaled,
            setup.expand, setup.node_derivatives, setup.max_wall_time, setup.verbose,
            setup.q_start is not None, setup.q_end is not None, getattr(self, "n_side", 0),
        )  # fmt: skip

    def solver(self, t_build: float, key: tuple) -> FreePathSolver:
        """IPOPT on the assembled NLP (cached per structure), and its runner."""
        setup, sm = self.setup, self.setup.sm
        mech, nv, nt = sm.mech, sm.nv, sm.nt
        xv, g, N = self.xv, self.g, self.N
        pp = ca.vertcat(*self.psym)
        pv = np.concatenate(self.pval)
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
                "expand": self.expand,
            }
            if self.node_blocks:  # derivatives of the node rows from SX (free_derivatives)
                opts["jac_g"], opts["hess_lag"] = derivative_functions(self, xv, pp, self.f, g)
            if not self.expand:
                opts["ipopt.mu_strategy"] = MX_GRAPH_MU_STRATEGY
            if setup.max_wall_time is not None:
                opts["ipopt.max_wall_time"] = float(setup.max_wall_time)
            if big:
                print(
                    f"{label}: {xv.numel()} variables, {len(self.lbg)} constraints; building "
                    "(large tree: this takes a while)",
                    file=sys.stderr,
                    flush=True,
                )
            printer = IterationPrinter(
                xv.numel(), len(self.lbg), label, every=10, after=0.0 if big else 2.0
            )
            opts["iteration_callback"] = printer
            single_threaded_blas()  # MUMPS gains nothing from more (crossing.nlp.threads)
            with native_section():  # seconds of C++: Ctrl-C must not wait for it
                solver = ca.nlpsol(
                    "crossing_free",
                    "ipopt",
                    {"x": xv, "p": pp, "f": self.f, "g": ca.vertcat(*g)},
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
            gv = np.array(
                ca.Function("g0", [xv, pp], [ca.vertcat(*g)])(np.array(self.x0), pv)
            ).ravel()
            viol = np.maximum(gv - np.array(self.ubg), np.array(self.lbg) - gv)
            off = np.cumsum([0] + [e.numel() for e in g])
            for bi in range(len(g)):
                seg = viol[off[bi] : off[bi + 1]]
                if seg.size and seg.max() > 1e-6:
                    print(f"warm start violates block {bi} by {seg.max():.3g}", file=sys.stderr)
        draft_s = time.perf_counter() - t_build
        lbx, ubx, x0 = np.array(self.lbx), np.array(self.ubx), np.array(self.x0)
        lbg, ubg = np.array(self.lbg), np.array(self.ubg)
        blocks, scales, f0 = self.blocks, self.scales, self.f0
        n1, n2, nb1, nb2, p = self.n1, self.n2, self.nb1, self.nb2, setup.degree
        free_tf, free_ts = self.free_tf, self.free_ts
        C0, span = self.C0, self.span
        g1, g2 = self.g1, self.g2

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

        return FreePathSolver(run, x0, setup.effort_limit, self)
