"""The CasADi graph of the fixed-path NLP, assembled in named steps (see crossing.nlp.fixed).

:func:`_build` runs :func:`_symbolic_parameters`, :func:`_decision_variables`,
:func:`_boundary_rows`, :func:`_grid_efforts`, :func:`_crossing_limit` and
:func:`_limits_and_objective`, then builds the IPOPT solver; everything numeric is an
NLP parameter, so one build serves every problem of the same structure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import casadi as ca
import numpy as np

from crossing.interrupt import native_section
from crossing.nlp.fixed_setup import FixedPathSetup, StructureKey
from crossing.nlp.spline import basis, gauss_nodes
from crossing.nlp.threads import single_threaded_blas

__all__ = ["IPOPT_OPTIONS"]

IPOPT_OPTIONS: dict[str, object] = {
    "ipopt.tol": 1e-8,
    "ipopt.constr_viol_tol": 1e-10,
    # the warm start is close to the optimum: a small initial barrier keeps it there
    # (five-bar min effort: 11 iterations instead of 30, min peak 18 instead of 42)
    "ipopt.mu_init": 1e-4,
    # a guard, about 100 times the slowest solve measured (PAMINSA, 0.4 s): a badly posed
    # case (PAMINSA min peak with free ts and free s_d(ts)) can otherwise spend minutes in
    # IPOPT's inertia corrections and end at max_iter anyway
    "ipopt.max_wall_time": 30.0,
}
"""IPOPT options common to every fixed-path solve (besides printing and max_iter)."""


@dataclass
class _Built:
    """A built NLP and the layout of its variables, parameters and rows."""

    solver: ca.Function
    probe: ca.Function  # (x, p) -> (tau_all (na, N), per-actuator integrals of tau^2 (1, na))
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    n1: int
    n2: int
    nb1: int
    nb2: int
    n_dur: int  # number of duration variables (0, 1, 2)
    has_z: bool
    lift: list[tuple[int, int, int]]  # per segment: (offset in x, points, interval count)
    tau_s_index: np.ndarray  # per effort column: index of its s in x (-1: the crossing)
    p_layout: dict[str, slice]
    n_p: int
    build_time: float
    n_variables: int
    n_constraints: int
    uses: int = 0
    extra: dict = field(default_factory=dict)


def _chebyshev_rows(u, coef_sym: list, n_rows: int) -> list:
    """Series values for each block: (n_rows, cols) from T_k(u) (u an (n_rows, 1) column)."""
    kmax = max((c.shape[0] for c in coef_sym), default=0)
    T = [ca.SX.ones(n_rows, 1), u]
    for _k in range(2, kmax):
        T.append(2 * u * T[-1] - T[-2])
    out = []
    for c in coef_sym:
        k = c.shape[0]
        if k == 0:
            out.append(None)
            continue
        out.append(ca.mtimes(ca.horzcat(*T[:k]), c))
    return out


class _Rows:
    """Constraint rows with their bounds, as they are added."""

    def __init__(self):
        self.g: list = []
        self.lbg: list = []
        self.ubg: list = []

    def add(self, expr, lo, hi):
        """Rows ``lo <= expr <= hi``."""
        self.g.append(expr)
        self.lbg.extend(np.broadcast_to(lo, (expr.numel(),)).tolist())
        self.ubg.extend(np.broadcast_to(hi, (expr.numel(),)).tolist())


def _symbolic_parameters(na: int, blocks: tuple[int, ...]) -> SimpleNamespace:
    """Every numeric input of the NLP as a parameter symbol, and the parameter layout."""
    parts: list = []
    layout: dict[str, slice] = {}

    def par(name, n, m=1):
        sym = ca.SX.sym(name, n, m)
        k0 = sum(int(q.numel()) for q in parts)
        parts.append(sym)
        layout[name] = slice(k0, k0 + n * m)
        return sym

    return SimpleNamespace(
        coef=[par(f"coef{b}", blocks[b], na) for b in range(4)],
        s_star=par("s_star", 1),
        abc=par("abc", 3),
        g_star=par("g_star", 6 * na),  # G(s*) and G'(s*): (GA, GB, GC, GA', GB', GC')
        t_fix=par("t_fix", 2),  # (ts, tf - ts) when fixed; (., tf) with free ts
        crossing_speed=par("crossing_speed", 1),
        tau_ref=par("tau_ref", na),  # epigraph row scale
        tau_lim=par("tau_lim", na),  # effort limits (rows are tau / limit in [-1, 1])
        vel_lim=par("vel_lim", na),
        tau_w=par("tau_w", na),  # weights of the effort objective (crossing.nlp.effort_weights)
        f_scale=par("f_scale", 1),
        parts=parts,
        layout=layout,
    )


def _decision_variables(setup: FixedPathSetup, key: StructureKey, P) -> SimpleNamespace:
    """Control points, free durations and the epigraph bound, with their bounds."""
    n1, n2 = key.split
    nb1, nb2 = n1 + setup.degree, n2 + setup.degree
    c1, c2 = ca.SX.sym("c1", nb1), ca.SX.sym("c2", nb2)
    xs = [c1, c2]
    lbx = [-0.5] * (nb1 + nb2)
    ubx = [1.5] * (nb1 + nb2)
    tf_guess = setup.tf
    if key.free_tf:
        T1, T2 = ca.SX.sym("T1"), ca.SX.sym("T2")
        xs += [T1, T2]
        lbx += [1e-3 * tf_guess] * 2
        ubx += [100 * tf_guess] * 2
        n_dur = 2
    elif key.free_ts:
        T1 = ca.SX.sym("T1")
        T2 = P.t_fix[1] - T1
        xs += [T1]
        lbx += [0.02 * tf_guess]
        ubx += [0.98 * tf_guess]
        n_dur = 1
    else:
        T1, T2 = P.t_fix[0], P.t_fix[1]
        n_dur = 0
    z = None
    if setup.objective == "peak":
        z = ca.SX.sym("z")
        xs += [z]
        lbx += [0.0]
        ubx += [ca.inf]
    return SimpleNamespace(
        n1=n1, n2=n2, nb1=nb1, nb2=nb2, c1=c1, c2=c2, T1=T1, T2=T2, z=z, n_dur=n_dur,
        xs=xs, lbx=lbx, ubx=ubx,
    )  # fmt: skip


def _boundary_rows(setup: FixedPathSetup, P, V, rows: _Rows) -> tuple:
    """Rest at the ends, s(ts) = s*, C3 junction, crossing condition and speed, monotony.

    Returns the symbolic (s_d, s_dd, s_ddd) at ts.
    """
    p, add = setup.degree, rows.add
    n1, n2, c1, c2, T1, T2 = V.n1, V.n2, V.c1, V.c2, V.T1, V.T2

    def ends(n, cc, tau):
        return [ca.mtimes(ca.DM(basis(n, p, [tau], k)), cc) for k in range(4)]

    e1_0, e1_1 = ends(n1, c1, 0.0), ends(n1, c1, 1.0)
    e2_0, e2_1 = ends(n2, c2, 0.0), ends(n2, c2, 1.0)
    add(ca.vertcat(e1_0[0], e1_0[1], e1_0[2]), 0.0, 0.0)
    add(ca.vertcat(e2_1[0] - 1.0, e2_1[1], e2_1[2]), 0.0, 0.0)
    add(ca.vertcat(e1_1[0] - P.s_star, e2_0[0] - P.s_star), 0.0, 0.0)
    add(ca.vertcat(*[e1_1[k] / T1**k - e2_0[k] / T2**k for k in (1, 2, 3)]), 0.0, 0.0)
    sd_x, sdd_x, sddd_x = e1_1[1] / T1, e1_1[2] / T1**2, e1_1[3] / T1**3
    if setup.enforce_crossing:
        add(P.abc[0] * sdd_x + P.abc[1] * sd_x**2 + P.abc[2], 0.0, 0.0)
    if setup.crossing_speed is not None:
        add(sd_x - P.crossing_speed, 0.0, 0.0)
    else:
        add(sd_x, 1e-3 / setup.tf, ca.inf)
    # one single pass: nondecreasing control points give s_d >= 0 everywhere, not only on
    # the grid (the derivative of a B-spline is a B-spline on the control-point
    # differences), and 0 <= s <= 1 with the end conditions (convex hull)
    add(ca.vertcat(c1[1:] - c1[:-1], c2[1:] - c2[:-1]), 0.0, ca.inf)
    return sd_x, sdd_x, sddd_x


def _grid_efforts(setup: FixedPathSetup, P, V, rows: _Rows) -> SimpleNamespace:
    """Lifted path states at the Gauss points of every interval and the efforts there.

    Adds the lifted variables (and their bounds to ``V``) and the lifting rows; returns
    the efforts (na, k) per segment, the actuated joint rates, the effort objective's
    terms, the lifted layout and the index in x of each effort column's s.
    """
    p, model, na, add = setup.degree, setup.model, setup.model.na, rows.add
    out = SimpleNamespace(taus=[], qds=[], obj_terms=[], lift_vars=[], lift=[], tau_s_index=[])
    off = V.nb1 + V.nb2 + V.n_dur + (V.z is not None)
    for seg, (n, cc, T) in enumerate(((V.n1, V.c1, V.T1), (V.n2, V.c2, V.T2))):
        tt, ww, iv = gauss_nodes(n, setup.n_gauss)
        m = len(tt)
        B = [ca.sparsify(ca.DM(basis(n, p, tt, k))) for k in range(3)]
        sv, vv, wv = (ca.SX.sym(f"{nm}{seg}", m) for nm in ("s", "v", "w"))
        out.lift_vars += [sv, vv, wv]
        out.lift.append((off, m, n))
        off += 3 * m
        V.lbx += [0.0] * m + [0.0] * m + [-ca.inf] * m
        V.ubx += [1.0] * m + [ca.inf] * m + [ca.inf] * m
        add(sv - ca.mtimes(B[0], cc), 0.0, 0.0)
        add(vv * T - ca.mtimes(B[1], cc), 0.0, 0.0)
        add(wv * T**2 - ca.mtimes(B[2], cc), 0.0, 0.0)
        # diagnostic mode: the model is singular next to the crossing, drop that interval
        near = (iv == n - 1) if seg == 0 else (iv == 0)
        idx = np.where(np.ones(m, bool) if setup.enforce_crossing else ~near)[0].tolist()
        su, vu, wu = sv[idx], vv[idx], wv[idx]
        out.tau_s_index += [off - 3 * m + i for i in idx]
        k = len(idx)
        u = (2 * su - (model.s_lo + model.s_hi)) / (model.s_hi - model.s_lo)
        VA, VB, VC, VQ = _chebyshev_rows(u, P.coef, k)
        rep = ca.SX.ones(1, na)
        num = ca.SX.zeros(k, na)
        if VA is not None:
            num += VA * ca.mtimes(wu, rep)
        if VB is not None:
            num += VB * ca.mtimes(vu**2, rep)
        if VC is not None:
            num += VC
        tau = num / ca.mtimes(su - P.s_star, rep)  # (k, na)
        out.taus.append(tau.T)
        if VQ is not None:
            out.qds.append((VQ * ca.mtimes(vu, rep)).T)
        if setup.objective == "effort":
            # (1, na): each actuator's integral of tau^2 (weighted in the objective)
            out.obj_terms.append(T * ca.mtimes(ca.DM(ww[idx]).T, tau**2))
    return out


def _crossing_limit(na: int, P, sd_x, sdd_x, sddd_x):
    """(na,) the finite limit of the efforts at ts (L'Hopital in time) from G(s*), G'(s*)."""
    g = P.g_star
    GA, GB = g[0:na], g[na : 2 * na]
    dA, dB, dC = g[3 * na : 4 * na], g[4 * na : 5 * na], g[5 * na : 6 * na]
    dnum = (dA * sdd_x + dB * sd_x**2 + dC) * sd_x + GA * sddd_x + 2 * GB * sd_x * sdd_x
    return dnum / sd_x


def _limits_and_objective(setup: FixedPathSetup, P, V, G, rows: _Rows):
    """Effort / velocity limit rows, the epigraph rows.

    Returns ``(tau_all (na, N), raw objective, (1, na) integrals of tau_i^2)``; the
    ``"effort"`` objective is their sum weighted by the ``tau_w`` parameter.
    """
    tau_all = ca.horzcat(*G.taus)  # (na, N)
    n_tau = tau_all.shape[1]
    if setup.effort_limit is not None:
        rows.add(ca.vec(tau_all / ca.repmat(P.tau_lim, 1, n_tau)), -1.0, 1.0)
    if setup.velocity_limit is not None:
        qd_all = ca.horzcat(*G.qds)
        rows.add(ca.vec(qd_all / ca.repmat(P.vel_lim, 1, qd_all.shape[1])), -1.0, 1.0)
    if setup.objective == "peak":
        ref = ca.repmat(P.tau_ref, 1, n_tau)
        rows.add(ca.vec((tau_all - V.z) / ref), -ca.inf, 0.0)
        rows.add(ca.vec((tau_all + V.z) / ref), 0.0, ca.inf)
        f_raw = V.z
    f_act = ca.SX.zeros(1, tau_all.shape[0])
    if setup.objective == "effort":
        f_act = ca.sum1(ca.vertcat(*G.obj_terms))
        f_raw = ca.mtimes(f_act, P.tau_w)
    elif setup.objective != "peak":
        f_raw = V.T1 + V.T2
    return tau_all, f_raw, f_act


def _build(setup: FixedPathSetup, key: StructureKey) -> _Built:
    """Assemble and build the NLP of a structure (parameters, variables, rows, IPOPT)."""
    t_build = time.perf_counter()
    na = setup.model.na
    P = _symbolic_parameters(na, key.blocks)
    V = _decision_variables(setup, key, P)
    rows = _Rows()
    sd_x, sdd_x, sddd_x = _boundary_rows(setup, P, V, rows)
    G = _grid_efforts(setup, P, V, rows)
    if setup.enforce_crossing:
        G.taus.append(_crossing_limit(na, P, sd_x, sdd_x, sddd_x))
        G.tau_s_index.append(-1)
    tau_all, f_raw, f_act = _limits_and_objective(setup, P, V, G, rows)
    x = ca.vertcat(*V.xs, *G.lift_vars)
    pv = ca.vertcat(*[ca.vec(q) for q in P.parts])
    gg = ca.vertcat(*rows.g)
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": int(setup.max_iter),
        **IPOPT_OPTIONS,
        "ipopt.tol": float(setup.tol),
    }
    if setup.hessian != "exact":
        opts["ipopt.hessian_approximation"] = "limited-memory"
    nlp = {"x": x, "f": f_raw * P.f_scale, "g": gg, "p": pv}
    single_threaded_blas()  # IPOPT's MUMPS gains nothing from more (crossing.nlp.threads)
    with native_section():  # seconds of C++: Ctrl-C must not wait for it
        solver = ca.nlpsol("crossing_fixed", "ipopt", nlp, opts)
    probe = ca.Function("probe", [x, pv], [tau_all, f_act])
    return _Built(
        solver=solver,
        probe=probe,
        lbg=np.array(rows.lbg, float),
        ubg=np.array(rows.ubg, float),
        lbx=np.array(V.lbx, float),
        ubx=np.array(V.ubx, float),
        n1=V.n1,
        n2=V.n2,
        nb1=V.nb1,
        nb2=V.nb2,
        n_dur=V.n_dur,
        has_z=V.z is not None,
        lift=G.lift,
        tau_s_index=np.array(G.tau_s_index, int),
        p_layout=P.layout,
        n_p=int(pv.numel()),
        build_time=time.perf_counter() - t_build,
        n_variables=int(x.numel()),
        n_constraints=int(gg.numel()),
    )
