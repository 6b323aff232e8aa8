"""Level (a): optimal timing s(t) along the problem's fixed path, through the crossing.

Decision variables: the control points of the two-segment B-spline law
(:mod:`crossing.nlp.spline`), the segment durations (``ts`` and/or ``tf`` when free) and,
for ``"peak"``, the epigraph bound ``z``. Constraints: rest at both ends (s, s_d, s_dd),
``s(ts) = s*``, C3 at the joint, the crossing condition ``a s_dd + b s_d^2 + c = 0`` at
``ts`` (a, b, c from :func:`crossing.analysis.analyse_crossing`), ``s_d(ts)`` = the
problem's crossing speed when given, ``0 <= s <= 1`` and ``s_d >= 0`` (one single pass
through the locus), effort limits on the grid and the finite limit at ``ts``, velocity
limits on the grid. Efforts come from the exact path decomposition of
:mod:`crossing.nlp.path_model`, so the NLP is a small SX graph with exact Hessians.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from crossing.nlp.path_model import PathDynamics
from crossing.nlp.spline import TwoSegmentLaw, basis

__all__ = ["FixedPathSetup", "solve_fixed_path"]


@dataclass
class FixedPathSetup:
    """Everything the fixed-path NLP needs (numbers only, no problem object).

    Attributes:
        model: the fitted path dynamics.
        s_star: crossing parameter; cond: (a, b, c) of the crossing condition.
        objective: "effort" | "peak" | "time".
        tf: duration (fixed, or the initial guess for "time").
        ts: crossing instant (None: free), ts_guess: its initial guess.
        sd_star: crossing speed s_d(ts) (None: free).
        effort_limit, velocity_limit: (na,) arrays or None.
        n_intervals: total B-spline intervals (split between the segments).
        degree: spline degree (>= 4 so that the jerk is continuous inside segments).
        enforce_crossing: impose the crossing condition (False: diagnostic).
        warm: law(t, order) used as the initial guess (on [0, tf]).
        n_gauss: quadrature / constraint points per interval.
    """

    model: PathDynamics
    s_star: float
    cond: tuple[float, float, float]
    objective: str
    tf: float
    ts: float | None
    ts_guess: float
    sd_star: float | None
    effort_limit: np.ndarray | None
    velocity_limit: np.ndarray | None
    n_intervals: int
    degree: int = 5
    enforce_crossing: bool = True
    warm: object = None
    n_gauss: int = 4
    tol: float = 1e-9
    max_iter: int = 500
    hessian: str = "exact"
    expand: bool = True


def _grid(n: int, m: int):
    """Gauss-Legendre points and weights in tau on n intervals of [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(m)
    x, w = 0.5 * (x + 1), 0.5 * w
    k = np.arange(n)[:, None]
    tau = ((k + x[None, :]) / n).ravel()
    wt = np.tile(w / n, n)
    iv = np.repeat(np.arange(n), m)
    return tau, wt, iv


def solve_fixed_path(S: FixedPathSetup) -> dict:
    """Build and solve the NLP; returns a dict with the law and IPOPT statistics."""
    t_build = time.perf_counter()
    p, model = S.degree, S.model
    na = model.na
    a, b, c = S.cond
    ts0 = S.ts if S.ts is not None else S.ts_guess
    frac = ts0 / S.tf
    n1 = int(np.clip(round(S.n_intervals * frac), 2, S.n_intervals - 2))
    n2 = S.n_intervals - n1
    nb1, nb2 = n1 + p, n2 + p
    c1 = ca.MX.sym("c1", nb1)
    c2 = ca.MX.sym("c2", nb2)
    free_ts = S.ts is None or S.objective == "time"
    free_tf = S.objective == "time"
    x_parts, x0_parts, lbx, ubx = [c1, c2], [], [], []
    lbx += [-0.5] * (nb1 + nb2)
    ubx += [1.5] * (nb1 + nb2)
    if free_tf:
        T1 = ca.MX.sym("T1")
        T2 = ca.MX.sym("T2")
        x_parts += [T1, T2]
        lbx += [1e-3 * S.tf, 1e-3 * S.tf]
        ubx += [100 * S.tf, 100 * S.tf]
    elif free_ts:
        T1 = ca.MX.sym("T1")
        T2 = S.tf - T1
        x_parts += [T1]
        lbx += [0.02 * S.tf]
        ubx += [0.98 * S.tf]
    else:
        T1, T2 = S.ts, S.tf - S.ts
    z = None
    if S.objective == "peak":
        z = ca.MX.sym("z")
        x_parts += [z]
        lbx += [0.0]
        ubx += [ca.inf]
    x = ca.vertcat(*x_parts)

    g, lbg, ubg = [], [], []

    def eq(expr, val=0.0):
        g.append(expr)
        lbg.extend([val] * expr.numel())
        ubg.extend([val] * expr.numel())

    tau_rows: list[tuple[int, int]] = []  # (first bound index, count) of effort limits

    def ineq(expr, lo, hi, is_tau=False):
        if is_tau:
            tau_rows.append((len(lbg), expr.numel()))
        g.append(expr)
        lbg.extend(np.broadcast_to(lo, (expr.numel(),)).tolist())
        ubg.extend(np.broadcast_to(hi, (expr.numel(),)).tolist())

    def ends(n, cc, tau):
        return [ca.mtimes(ca.DM(basis(n, p, [tau], k)), cc) for k in range(4)]

    e1_0, e1_1 = ends(n1, c1, 0.0), ends(n1, c1, 1.0)
    e2_0, e2_1 = ends(n2, c2, 0.0), ends(n2, c2, 1.0)
    eq(ca.vertcat(e1_0[0], e1_0[1], e1_0[2]))
    eq(ca.vertcat(e2_1[0] - 1.0, e2_1[1], e2_1[2]))
    eq(ca.vertcat(e1_1[0], e2_0[0]), S.s_star)
    eq(ca.vertcat(*[e1_1[k] / T1**k - e2_0[k] / T2**k for k in (1, 2, 3)]))
    sd_x, sdd_x, sddd_x = e1_1[1] / T1, e1_1[2] / T1**2, e1_1[3] / T1**3
    if S.enforce_crossing:
        scale = abs(a) + abs(b) + abs(c)
        eq((a * sdd_x + b * sd_x**2 + c) / scale)
    if S.sd_star is not None:
        eq(sd_x, S.sd_star)
    else:
        ineq(sd_x, 1e-3 / S.tf, ca.inf)

    # grid: Gauss points of every interval
    taus, wts, ivs = _grid(n1, S.n_gauss)
    tau2, wt2, iv2 = _grid(n2, S.n_gauss)
    obj_terms = []
    tau_lim = S.effort_limit
    peak_terms = []
    for seg, (n, cc, T, tt, ww, iv) in enumerate(
        ((n1, c1, T1, taus, wts, ivs), (n2, c2, T2, tau2, wt2, iv2))
    ):
        Bk = [ca.DM(basis(n, p, tt, k)) for k in range(3)]
        sv = ca.mtimes(Bk[0], cc)
        sdv = ca.mtimes(Bk[1], cc) / T
        sddv = ca.mtimes(Bk[2], cc) / T**2
        ineq(sv, 0.0, 1.0)
        ineq(sdv, 0.0, ca.inf)
        # diagnostic mode: the model is singular next to the crossing, drop that interval
        near = (iv == n - 1) if seg == 0 else (iv == 0)
        use = np.ones(len(tt), bool) if S.enforce_crossing else ~near
        idx = np.where(use)[0].tolist()
        pf = model.point_function().map(len(idx))
        tau_m, qd_m = pf(sv[idx].T, sdv[idx].T, sddv[idx].T)  # (na, N) each
        if S.objective == "effort":
            obj_terms.append(T * ca.mtimes(ca.sum1(tau_m**2), ca.DM(ww[idx])))
        if S.objective == "peak":
            peak_terms.append(ca.vec(tau_m))
        if tau_lim is not None:
            ineq(ca.vec(tau_m), np.tile(-tau_lim, len(idx)), np.tile(tau_lim, len(idx)), True)
        if S.velocity_limit is not None:
            vl = S.velocity_limit
            ineq(ca.vec(qd_m), np.tile(-vl, len(idx)), np.tile(vl, len(idx)))
    if S.enforce_crossing:
        tau_x = model.casadi_limit(sd_x, sdd_x, sddd_x)
        if tau_lim is not None:
            ineq(tau_x, -tau_lim, tau_lim, True)
        if S.objective == "peak":
            peak_terms.append(tau_x)
    if S.objective == "peak":
        tj = ca.vertcat(*peak_terms)
        ineq(tj - z, -ca.inf, 0.0)
        ineq(tj + z, 0.0, ca.inf)
        f = z
    elif S.objective == "effort":
        f = ca.sum1(ca.vertcat(*obj_terms))
    else:
        f = T1 + T2

    # warm start: least squares on the segments' control points
    law0 = S.warm
    tt1 = np.linspace(0, 1, 8 * nb1)
    tt2 = np.linspace(0, 1, 8 * nb2)
    c10 = np.linalg.lstsq(basis(n1, p, tt1, 0), law0(tt1 * ts0, 0), rcond=None)[0]
    c20 = np.linalg.lstsq(basis(n2, p, tt2, 0), law0(ts0 + tt2 * (S.tf - ts0), 0), rcond=None)[0]
    x0_parts = [c10, c20]
    if free_tf:
        x0_parts += [[ts0], [S.tf - ts0]]
    elif free_ts:
        x0_parts += [[ts0]]
    if z is not None:
        x0_parts += [[1.0]]
    x0 = np.concatenate([np.atleast_1d(np.asarray(v, float)) for v in x0_parts])
    gg = ca.vertcat(*g)
    nlp = {"x": x, "f": f, "g": gg}
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.tol": S.tol,
        "ipopt.constr_viol_tol": 1e-12,
        "ipopt.max_iter": S.max_iter,
        "ipopt.sb": "yes",
        "expand": S.expand,
    }
    if S.hessian != "exact":
        opts["ipopt.hessian_approximation"] = "limited-memory"
    t_ns = time.perf_counter()
    solver = ca.nlpsol("crossing_fixed", "ipopt", nlp, opts)
    if z is not None:
        # start the epigraph bound at the warm start's grid peak
        gfun = ca.Function("g", [x], [ca.vertcat(*peak_terms)])
        x0[-1] = float(np.max(np.abs(np.array(gfun(x0))))) * 1.05
    build_s = time.perf_counter() - t_build
    nlpsol_s = time.perf_counter() - t_ns
    lbg, ubg = np.array(lbg, float), np.array(ubg, float)

    def run(x_init, effort_limit):
        lo, hi = lbg.copy(), ubg.copy()
        if effort_limit is not None:
            for i0, cnt in tau_rows:
                lo[i0 : i0 + cnt] = -np.tile(effort_limit, cnt // na)
                hi[i0 : i0 + cnt] = np.tile(effort_limit, cnt // na)
        t0 = time.perf_counter()
        r = solver(x0=x_init, lbx=lbx, ubx=ubx, lbg=lo, ubg=hi)
        solve_s = time.perf_counter() - t0
        st = solver.stats()
        xs = np.array(r["x"]).ravel()
        c1v, c2v = xs[:nb1], xs[nb1 : nb1 + nb2]
        k = nb1 + nb2
        if free_tf:
            T1v, T2v = xs[k], xs[k + 1]
        elif free_ts:
            T1v, T2v = xs[k], S.tf - xs[k]
        else:
            T1v, T2v = S.ts, S.tf - S.ts
        law = TwoSegmentLaw(c1v, c2v, n1, n2, p, T1v, T1v + T2v)
        return {
            "law": law,
            "x": xs,
            "ts": float(T1v),
            "tf": float(T1v + T2v),
            "objective_value": float(r["f"]),
            "return_status": st.get("return_status", "?"),
            "success": bool(st.get("success", False)),
            "iterations": int(st.get("iter_count", -1)),
            "solve_time": solve_s,
            "build_time": build_s,
            "nlpsol_time": nlpsol_s,
            "n_variables": int(x.numel()),
            "n_constraints": int(gg.numel()),
            "intervals": (n1, n2),
            "resolve": run,
        }

    return run(x0, tau_lim)
