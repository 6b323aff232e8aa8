"""The CasADi graph of the free-path NLP, assembled in named steps (see crossing.nlp.free).

:class:`_Draft` holds the NLP while :func:`crossing.nlp.free.build_free_path` runs its
steps: segments, variables, ends and junction, node rows (the closed-loop model from the
symbolic twin, :func:`node_functions`), workspace rows, objective, solver.
"""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from crossing.dynamics import efforts, efforts_limit
from crossing.nlp.limits import joint_position_bounds
from crossing.nlp.result import NlpResult
from crossing.nlp.spline import TwoSegmentMotion, basis, gauss_nodes
from crossing.nlp.symbolic import SymbolicMechanism, time_derivative
from crossing.singularity import uncontrollable_motion

if TYPE_CHECKING:
    from crossing.nlp.free import FreePathSetup

__all__ = [
    "node_functions",
    "FreePathSolver",
    "SMOOTHING",
    "CROSSING_POINT_TOL",
    "CROSSING_POINT_SINGULAR",
    "LIMIT_MARGIN",
    "EXPAND_MAX_NV",
]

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
EXPAND_MAX_NV = 10
"""Largest tree (nv) whose free-path NLP is expanded to SX by default (measured: the
five-bar, nv = 4, builds in 0.8 s expanded; the PAMINSA, nv = 31, does not finish in 8
min, so it keeps the MX graph of mapped node functions)."""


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


def _fit_segment(wm, n: int, p: int, ta: float, tb: float) -> np.ndarray:
    """(n + p, nt) control points of one segment fitted to the warm motion on [ta, tb].

    Least squares on positions, with the segment's ends held exactly (position and the
    first three derivatives, in normalised time): the warm start then meets the rest
    conditions and the C3 junction, whatever the warm law's own knots were.
    """
    T = tb - ta
    tt = np.linspace(0.0, 1.0, 8 * (n + p))
    B = basis(n, p, tt, 0)
    X = np.array([wm(ta + u * T, 0) for u in tt])
    E = np.vstack([basis(n, p, [u], k) for u in (0.0, 1.0) for k in range(4)])
    e = np.array([np.asarray(wm(ta + u * T, k)) * T**k for u in (0.0, 1.0) for k in range(4)])
    m = E.shape[0]
    K = np.block([[B.T @ B, E.T], [E, np.zeros((m, m))]])
    rhs = np.vstack([B.T @ X, e])
    return np.linalg.lstsq(K, rhs, rcond=None)[0][: n + p]


class FreePathSolver:
    """A built free-path NLP: :meth:`solve` from the warm start, :meth:`resolve` warm."""

    def __init__(self, run, x0: np.ndarray, effort_limit):
        self._run, self._x0, self._effort_limit = run, x0, effort_limit

    def solve(self) -> NlpResult:
        """Solve from the warm start with the setup's effort limit."""
        return self._run(self._x0, self._effort_limit)

    def resolve(self, previous: NlpResult, effort_limit=None, velocity_limit=None) -> NlpResult:
        """Re-solve warm (primal and multipliers of ``previous``) with another effort bound.

        ``velocity_limit`` is unused: the free path's velocity bounds stay the setup's.
        """
        return self._run(previous.x, effort_limit, previous.lam)


class _Draft:
    """The free-path NLP while it is assembled: variables, rows, bounds and guess.

    :func:`build_free_path` runs the steps in order: :meth:`segments`,
    :meth:`variables`, :meth:`ends_and_junction`, :meth:`node_rows`,
    :meth:`workspace_rows`, :meth:`objective`, then :meth:`solver`.
    """

    def __init__(self, setup: FreePathSetup):
        self.setup = setup
        self.sym: list = []
        self.blocks: dict[str, tuple[int, int]] = {}
        self.lbx: list = []
        self.ubx: list = []
        self.x0: list = []
        self.g: list = []
        self.lbg: list = []
        self.ubg: list = []

    # ---------------------------------------------------------------- helpers
    def var(self, name, n, lo, hi, guess):
        """A block of ``n`` variables with bounds and initial guess."""
        k0 = sum(v.numel() for v in self.sym)
        v = ca.MX.sym(name, n)
        self.sym.append(v)
        self.blocks[name] = (k0, n)
        self.lbx.extend(np.broadcast_to(lo, (n,)).tolist())
        self.ubx.extend(np.broadcast_to(hi, (n,)).tolist())
        self.x0.extend(np.broadcast_to(guess, (n,)).tolist())
        return v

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
        n = setup.n_intervals
        self.n1 = int(np.clip(round(n * self.ts0 / setup.tf), 2, n - 2))
        self.n2 = setup.n_intervals - self.n1
        self.nb1, self.nb2 = self.n1 + setup.degree, self.n2 + setup.degree
        self.free_tf = setup.objective == "time"
        self.free_ts = self.free_tf or setup.ts is None

    def variables(self):
        """Control points, durations, node states and efforts, crossing node, epigraph."""
        setup, sm, p = self.setup, self.setup.sm, self.setup.degree
        mech = sm.mech
        nv, nc, nt, na = sm.nv, sm.nc, sm.nt, sm.na
        n1, n2, nb1, nb2, ts0 = self.n1, self.n2, self.nb1, self.nb2, self.ts0
        span = np.abs(setup.end - setup.start).max()
        # a loose box on the control points (10 chord lengths): keeps IPOPT off absurd poses
        lo_c = np.minimum(setup.start, setup.end) - 10 * span
        hi_c = np.maximum(setup.start, setup.end) + 10 * span
        wm = setup.warm_motion
        C10 = _fit_segment(wm, n1, p, 0.0, ts0)
        C20 = _fit_segment(wm, n2, p, ts0, setup.tf)
        # control points stored column-major per task coordinate: (nb, nt) -> vec
        c1 = self.var("c1", nb1 * nt, np.repeat(lo_c, nb1), np.repeat(hi_c, nb1), C10.T.ravel())
        c2 = self.var("c2", nb2 * nt, np.repeat(lo_c, nb2), np.repeat(hi_c, nb2), C20.T.ravel())
        self.C1, self.C2 = ca.reshape(c1, nb1, nt), ca.reshape(c2, nb2, nt)
        if self.free_tf:
            self.T1 = self.var("T1", 1, 1e-3 * setup.tf, 100 * setup.tf, ts0)
            self.T2 = self.var("T2", 1, 1e-3 * setup.tf, 100 * setup.tf, setup.tf - ts0)
        elif self.free_ts:
            self.T1 = self.var("T1", 1, 0.02 * setup.tf, 0.98 * setup.tf, ts0)
            self.T2 = setup.tf - self.T1
        else:
            self.T1, self.T2 = setup.ts, setup.tf - setup.ts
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
        var = self.var
        self.Q = var(
            "q", nv * N, np.tile(qlo, N), np.tile(qhi, N), np.concatenate([w.q for w in W])
        )
        self.QD = var(
            "qd", nv * N, np.tile(vlo, N), np.tile(vhi, N), np.concatenate([w.qd for w in W])
        )
        self.QDD = var("qdd", nv * N, -np.inf, np.inf, np.concatenate([w.qdd for w in W]))
        self.TAU = var(
            "tau", na * N, np.tile(-elim, N), np.tile(elim, N), np.concatenate([e.tau for e in E])
        )
        self.LAM = var(
            "lam", nc * N, -np.inf, np.inf, np.concatenate([e.closure_forces for e in E])
        )
        # crossing node
        wx = setup.warm_states(ts0)
        h = 1e-5 * max(1.0, setup.tf)
        qddd0 = (setup.warm_states(ts0 + h).qdd - setup.warm_states(ts0 - h).qdd) / (2 * h)
        ex, _ = efforts_limit(mech, setup.warm_states, ts0)
        n0 = uncontrollable_motion(mech, wx.kin).n
        n0 = n0 / np.linalg.norm(n0)
        self.qx = var("qx", nv, qlo, qhi, wx.q)
        self.qdx = var("qdx", nv, vlo, vhi, wx.qd)
        self.qddx = var("qddx", nv, -np.inf, np.inf, wx.qdd)
        self.qdddx = var("qdddx", nv, -np.inf, np.inf, qddd0)
        self.nx = var("n", nv, -2.0, 2.0, n0)
        self.taux = var("taux", na, -elim, elim, ex.tau)
        self.lamx = var("lamx", nc, -np.inf, np.inf, ex.closure_forces)
        self.z = None
        if setup.objective == "peak":
            taus = np.array([e.tau for e in E] + [ex.tau])
            self.peak0 = np.maximum(np.max(np.abs(taus), axis=0), 1e-9)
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
        chord_rate = ca.dot(ca.DM(d / (d @ d)), self.xs[1])
        if setup.crossing_point is not None:
            tol = CROSSING_POINT_TOL
            self.ineq(self.xs[0] - ca.DM(setup.crossing_point), -tol, tol)
        if setup.crossing_speed is not None:
            self.eq(chord_rate, setup.crossing_speed)
        else:
            self.ineq(chord_rate, 1e-3 / setup.tf, np.inf)

    def node_rows(self):
        """The closed-loop model at every node and at the crossing node."""
        sm, p, N = self.setup.sm, self.setup.degree, self.N
        nv, nc, na = sm.nv, sm.nc, sm.na
        n1, n2, C1, C2, T1, T2 = self.n1, self.n2, self.C1, self.C2, self.T1, self.T2
        # task motion at the nodes: (nt, N) per derivative order
        Xk = []
        for k in range(3):
            B1 = ca.DM(basis(n1, p, self.g1, k))
            B2 = ca.DM(basis(n2, p, self.g2, k))
            Xk.append(ca.horzcat((ca.mtimes(B1, C1) / T1**k).T, (ca.mtimes(B2, C2) / T2**k).T))
        F, Fx = node_functions(sm)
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
        self.eq(ca.vec(R))
        xs = self.xs
        self.eq(
            Fx(self.qx, self.qdx, self.qddx, self.qdddx, self.nx, self.taux, self.lamx, *xs[:4])
        )

    def workspace_rows(self):
        """The robot's workspace limits linear in q (strokes, fold angles) at every node.

        On the angle branch of the warm start, at every node and at the crossing, with a
        margin for the motion between nodes (re-verified by the core afterwards).
        """
        mech, nv, N = self.setup.sm.mech, self.setup.sm.nv, self.N
        lin = list(mech.linear_limits(self.W[0].q)) if mech.linear_limits is not None else []
        if not lin:
            return
        A = ca.DM(np.array([lim.row for lim in lin]))
        lo_l = np.array([lim.lower for lim in lin])
        hi_l = np.array([lim.upper for lim in lin])
        margin = LIMIT_MARGIN * (hi_l - lo_l)
        lo_l, hi_l = lo_l + margin, hi_l - margin
        self.ineq(
            ca.vec(ca.mtimes(A, ca.reshape(self.Q, nv, N))), np.tile(lo_l, N), np.tile(hi_l, N)
        )
        self.ineq(ca.mtimes(A, self.qx), lo_l, hi_l)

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
            sc = ca.DM(np.tile(1.0 / self.peak0, N))
            allt = ca.vertcat(self.TAU * sc, self.taux * ca.DM(1.0 / self.peak0))
            self.ineq(allt - self.z, -np.inf, 0.0)
            self.ineq(allt + self.z, 0.0, np.inf)
            f = self.z
        else:
            f = T1 + T2
        # objective scaled to O(1) at the warm start (the PAMINSA's integral of tau^2 is ~2e5)
        x0 = np.array(self.x0)
        self.f0 = float(ca.Function("f0", [self.xv], [f])(x0))
        f = f / max(abs(self.f0), 1e-12) if setup.objective != "peak" else f
        w_jerk = SMOOTHING if setup.smoothing is None else setup.smoothing
        if w_jerk > 0:
            # integral of the squared task jerk (Gauss quadrature), relative to the warm start
            J1 = ca.mtimes(ca.DM(basis(n1, p, g1, 3)), C1) / T1**3
            J2 = ca.mtimes(ca.DM(basis(n2, p, g2, 3)), C2) / T2**3
            jerk = ca.mtimes(ca.DM(w1).T, ca.sum2(J1**2)) * T1
            jerk = jerk + ca.mtimes(ca.DM(w2).T, ca.sum2(J2**2)) * T2
            j0 = float(ca.Function("j0", [self.xv], [jerk])(x0))
            f = f + w_jerk * jerk / max(j0, 1e-12)
        self.f = f

    def solver(self, t_build: float) -> FreePathSolver:
        """IPOPT on the assembled NLP (progress on stderr for big trees), and its runner."""
        setup, sm = self.setup, self.setup.sm
        mech, nv, nt = sm.mech, sm.nv, sm.nt
        xv, g, N = self.xv, self.g, self.N
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.tol": setup.tol,
            "ipopt.max_iter": setup.max_iter,
            "ipopt.sb": "yes",
            # start near the warm start and its multipliers (a default mu = 0.1 pushes a
            # good start far into the interior, and a re-solve then wanders off)
            "ipopt.mu_init": 1e-4,
            "ipopt.warm_start_init_point": "yes",
            "expand": setup.expand if setup.expand is not None else nv <= EXPAND_MAX_NV,
        }
        if setup.verbose:
            # which constraint blocks the warm start violates (diagnostics of a bad start)
            gv = np.array(ca.Function("g0", [xv], [ca.vertcat(*g)])(np.array(self.x0))).ravel()
            viol = np.maximum(gv - np.array(self.ubg), np.array(self.lbg) - gv)
            off = np.cumsum([0] + [e.numel() for e in g])
            for bi in range(len(g)):
                seg = viol[off[bi] : off[bi + 1]]
                if seg.size and seg.max() > 1e-6:
                    print(f"warm start violates block {bi} by {seg.max():.3g}", file=sys.stderr)
            opts["ipopt.print_level"] = 5
        printer = None
        label = f"free-path NLP ({mech.name})"
        if nv > EXPAND_MAX_NV or setup.verbose:
            from crossing.nlp.progress import IterationPrinter

            print(
                f"{label}: {xv.numel()} variables, {len(self.lbg)} constraints; building "
                "(large tree: this takes a while)",
                file=sys.stderr,
                flush=True,
            )
            printer = IterationPrinter(xv.numel(), len(self.lbg), label)
            opts["iteration_callback"] = printer
        solver = ca.nlpsol(
            "crossing_free", "ipopt", {"x": xv, "f": self.f, "g": ca.vertcat(*g)}, opts
        )
        if printer is not None:
            print(f"{label}: built in {time.perf_counter() - t_build:.1f} s", file=sys.stderr)
        build_s = time.perf_counter() - t_build
        lbx, ubx, x0 = np.array(self.lbx), np.array(self.ubx), np.array(self.x0)
        lbg, ubg = np.array(self.lbg), np.array(self.ubg)
        blocks, f0 = self.blocks, self.f0
        n1, n2, nb1, nb2, p = self.n1, self.n2, self.nb1, self.nb2, setup.degree
        free_tf, free_ts = self.free_tf, self.free_ts

        def run(x_init, effort_limit, lam=None) -> NlpResult:
            lo, hi = lbx.copy(), ubx.copy()
            if effort_limit is not None:
                k0, n = blocks["tau"]
                lo[k0 : k0 + n] = -np.tile(effort_limit, N)
                hi[k0 : k0 + n] = np.tile(effort_limit, N)
                k0, n = blocks["taux"]
                lo[k0 : k0 + n], hi[k0 : k0 + n] = -effort_limit, effort_limit
            t0 = time.perf_counter()
            kw = {} if lam is None else {"lam_x0": lam[0], "lam_g0": lam[1]}
            r = solver(x0=x_init, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg, **kw)
            solve_s = time.perf_counter() - t0
            st = solver.stats()
            xs_ = np.array(r["x"]).ravel()

            def get(name):
                k0, n = blocks[name]
                return xs_[k0 : k0 + n]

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
            return NlpResult(
                law=motion,
                x=xs_,
                lam=(np.array(r["lam_x"]).ravel(), np.array(r["lam_g"]).ravel()),
                ts=T1v,
                tf=T1v + T2v,
                objective_value=float(r["f"]) * scale,
                ipopt_status=st.get("return_status", "?"),
                iterations=int(st.get("iter_count", -1)),
                solve_time=solve_s,
                build_time=build_s,
                cached=False,
                n_variables=int(xv.numel()),
                n_constraints=int(len(lbg)),
                intervals=(n1, n2),
                effort_limit=effort_limit,
                details={
                    "q_nodes": get("q").reshape(N, nv),
                    "q_crossing": get("qx"),
                    "tau_crossing": get("taux"),
                    "nodes": N + 1,
                    "progress": printer,  # CasADi keeps no reference to its callback
                },
            )

        return FreePathSolver(run, x0, setup.effort_limit)
