"""The free-path NLP's constraint rows and objective, added to a :class:`_Draft` in steps.

Each step is a function of the draft (as :func:`crossing.free_path.derivatives.node_rows_sx`
is) that reads the unknowns :meth:`_Draft.variables` made and adds rows through
:meth:`_Draft.eq` / :meth:`_Draft.ineq` and parameters through :meth:`_Draft.par`;
:func:`crossing.free_path.transcription.draft_free_path` runs them in this order (the
order of the rows and parameters is part of the built solver's structure):

* :func:`ends_and_junction`: rest at both ends, the C3 junction at ``ts``, the crossing
  point and the chord rate there;
* :func:`node_rows`: the closed-loop model at every node and at the crossing node, from
  the node functions of :mod:`crossing.free_path.nodes` (mapped MX, or SX derivatives
  placed by :mod:`crossing.free_path.derivatives`), then :func:`side_rows` (each node on
  its side of the Type 2 locus);
* :func:`continuity_rows`: consecutive node states on one assembly and working mode;
* :func:`workspace_rows`: the robot's linear workspace limits;
* :func:`objective`: effort (weighted per actuator), peak or time, scaled at the warm
  start, plus the jerk term.

The finished draft goes to :func:`crossing.free_path.solver.build_solver`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from crossing.free_path.derivatives import node_rows_sx
from crossing.free_path.nodes import _cached_node_calls, _cached_node_functions
from crossing.nlp.spline import basis

if TYPE_CHECKING:
    from crossing.free_path.draft import _Draft

SMOOTHING = 0.01
"""Default weight of the jerk regularisation (see
:class:`~crossing.free_path.statement.FreePathSetup`)."""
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
:func:`continuity_rows`): far above the rule's error on a smooth motion, far below
a jump to another assembly or working mode."""


def ends_and_junction(draft: _Draft) -> None:
    """Rest at both ends, C3 junction, crossing point and chord rate at ts."""
    setup, at = draft.setup, draft.at
    n1, n2, C1, C2, T1, T2 = draft.n1, draft.n2, draft.C1, draft.C2, draft.T1, draft.T2
    draft.eq(ca.vertcat(at(n1, C1, 0.0, 0)), setup.start)
    draft.eq(ca.vertcat(at(n1, C1, 0.0, 1), at(n1, C1, 0.0, 2)))
    draft.eq(ca.vertcat(at(n2, C2, 1.0, 0)), setup.end)
    draft.eq(ca.vertcat(at(n2, C2, 1.0, 1), at(n2, C2, 1.0, 2)))
    draft.eq(at(n1, C1, 1.0, 0) - at(n2, C2, 0.0, 0))
    for k in (1, 2, 3):
        draft.eq(at(n1, C1, 1.0, k) / T1**k - at(n2, C2, 0.0, k) / T2**k)
    draft.xs = [at(n1, C1, 1.0, k) / T1**k for k in range(4)]
    d = setup.end - setup.start
    chord_rate = ca.dot(draft.par("chord", d / max(d @ d, 1e-300)), draft.xs[1])
    if setup.crossing_point is not None:
        draft.ineq(
            draft.xs[0] - ca.DM(setup.crossing_point), -CROSSING_POINT_TOL, CROSSING_POINT_TOL
        )
    if setup.crossing_speed is not None:
        draft.eq(chord_rate, setup.crossing_speed)
    else:
        draft.ineq(chord_rate, 1e-3 / setup.tf, np.inf)


def node_rows(draft: _Draft, key: str) -> None:
    """The closed-loop model at every node and at the crossing node (rows scaled).

    ``key``: the model's fingerprint (:func:`crossing.free_path.nodes._fingerprint`), under
    which its node functions are cached. Then :func:`side_rows`.
    """
    sm, p, N = draft.setup.sm, draft.setup.degree, draft.N
    nv, nc, na = sm.nv, sm.nc, sm.na
    n1, n2, C1, C2, T1, T2 = draft.n1, draft.n2, draft.C1, draft.C2, draft.T1, draft.T2
    # task motion at the nodes: (nt, N) per derivative order
    Xk = []
    for k in range(3):
        B1 = ca.DM(basis(n1, p, draft.g1, k))
        B2 = ca.DM(basis(n2, p, draft.g2, k))
        Xk.append(ca.horzcat((ca.mtimes(B1, C1) / T1**k).T, (ca.mtimes(B2, C2) / T2**k).T))
    F, Fx, D = _cached_node_functions(sm, key)
    # the balance rows in units of the warm start's RNEA (the rest is O(1) already)
    rs = draft.row_dyn = draft.par("row_dyn", 1.0 / draft.sdyn)
    if draft.sx_derivatives:
        n_kin = F.size1_out(0) - nv
        has_T = draft.T_affine[0][2] is not None
        node_rows_sx(draft, _cached_node_calls(key, F, Fx, sm.nt, p, (n_kin, n_kin + nv), has_T))
        side_rows(draft, D)
        return
    R = F.map(N)(
        ca.reshape(draft.Q, nv, N),
        ca.reshape(draft.QD, nv, N),
        ca.reshape(draft.QDD, nv, N),
        ca.reshape(draft.TAU, na, N),
        ca.reshape(draft.LAM, nc, N),
        Xk[0],
        Xk[1],
        Xk[2],
    )
    n_kin = R.size1() - nv
    R = ca.vertcat(R[:n_kin, :], R[n_kin:, :] * ca.repmat(rs, 1, N))
    draft.eq(ca.vec(R))
    xs = draft.xs
    rx = Fx(draft.qx, draft.qdx, draft.qddx, draft.qdddx, draft.nx, draft.taux, draft.lamx, *xs[:4])
    draft.eq(ca.vertcat(rx[:n_kin], rx[n_kin : n_kin + nv] * rs, rx[n_kin + nv :]))
    side_rows(draft, D)


def side_rows(draft: _Draft, D) -> None:
    """Each node on its side of the Type 2 locus: one crossing, at ts, and no other.

    ``sign_k det [Jc; S](q_k) >= 0`` with the sign of the warm start before ts and the
    opposite after (small trees only: the determinant of the PAMINSA's 31 x 31 stack
    is not expanded; the core counts the crossings afterwards in every case).
    """
    draft.n_side = 0
    if D is None:
        return
    nv, N, k1 = draft.setup.sm.nv, draft.N, len(draft.g1)
    dets = np.array([float(D(w.q)) for w in draft.W])
    s1 = np.sign(np.median(dets[:k1])) or 1.0
    signs = np.concatenate([np.full(k1, s1), np.full(N - k1, -s1)])
    scale = max(float(np.max(np.abs(dets))), 1e-300)
    sp = draft.par("locus_sign", signs / scale)
    vals = D.map(N)(ca.reshape(draft.Q, nv, N))
    # a margin the warm start keeps: a quarter of its own distance, at most 1 %
    draft.ineq(vals.T * sp, 0.25 * np.minimum(np.abs(dets) / scale, 0.04), np.inf)
    draft.n_side = N


def continuity_rows(draft: _Draft) -> None:
    """Consecutive node states joined by Hermite's rule, to within :data:`CONTINUITY_TOL`.

    The closure rows hold at each node separately, so nothing else ties the nodes to
    one assembly and working mode: without these rows a node may sit in another mode
    (measured on the 3-RRR: a joint limit then breaks between nodes, or the motion
    meets the locus three times). ``q_b - q_a - h (qd_a + qd_b) / 2 - h^2 (qdd_a -
    qdd_b) / 12`` is O(h^5) along a smooth motion and O(1) across a mode jump.
    """
    nv, N = draft.setup.sm.nv, draft.N
    k1 = len(draft.g1)
    T1, T2 = draft.T1, draft.T2

    def chain(V, vx):
        M = ca.reshape(V, nv, N)
        return ca.horzcat(M[:, :k1], vx, M[:, k1:])

    Qc, Vc, Ac = chain(draft.Q, draft.qx), chain(draft.QD, draft.qdx), chain(draft.QDD, draft.qddx)
    t = ca.vertcat(ca.DM(draft.g1) * T1, T1, T1 + ca.DM(draft.g2) * T2)
    zero = ca.DM.zeros(nv)
    if draft.setup.q_start is not None:  # at rest: qd = qdd = 0 at t = 0
        Qc = ca.horzcat(draft.par("q_start", draft.setup.q_start), Qc)
        Vc, Ac, t = ca.horzcat(zero, Vc), ca.horzcat(zero, Ac), ca.vertcat(0.0, t)
    if draft.setup.q_end is not None:
        Qc = ca.horzcat(Qc, draft.par("q_end", draft.setup.q_end))
        Vc, Ac, t = ca.horzcat(Vc, zero), ca.horzcat(Ac, zero), ca.vertcat(t, T1 + T2)
    h = ca.repmat((t[1:] - t[:-1]).T, nv, 1)
    r = (
        Qc[:, 1:]
        - Qc[:, :-1]
        - h * (Vc[:, 1:] + Vc[:, :-1]) / 2
        - h**2 * (Ac[:, :-1] - Ac[:, 1:]) / 12
    )
    draft.ineq(ca.vec(r), -CONTINUITY_TOL, CONTINUITY_TOL)


def workspace_rows(draft: _Draft) -> None:
    """The robot's workspace limits linear in q (strokes, fold angles) at every node.

    On the angle branch of the warm start, at every node and at the crossing, with a
    margin for the motion between nodes (re-verified by the core afterwards).
    """
    mech, nv, N = draft.setup.sm.mech, draft.setup.sm.nv, draft.N
    lin = list(mech.linear_limits(draft.W[0].q)) if mech.linear_limits is not None else []
    draft.n_linear = len(lin)
    if not lin:
        return
    A = np.array([lim.row for lim in lin])
    Ap = ca.reshape(draft.par("linear_rows", A.ravel()), nv, len(lin)).T
    lo_l = np.array([lim.lower for lim in lin])
    hi_l = np.array([lim.upper for lim in lin])
    margin = LIMIT_MARGIN * (hi_l - lo_l)
    lo_l, hi_l = lo_l + margin, hi_l - margin
    draft.ineq(
        ca.vec(ca.mtimes(Ap, ca.reshape(draft.Q, nv, N))), np.tile(lo_l, N), np.tile(hi_l, N)
    )
    draft.ineq(ca.mtimes(Ap, draft.qx), lo_l, hi_l)


def objective(draft: _Draft) -> None:
    """Effort, peak (epigraph) or time, scaled at the warm start, plus the jerk term."""
    setup, p, N, na = draft.setup, draft.setup.degree, draft.N, draft.setup.sm.na
    n1, n2, C1, C2, T1, T2 = draft.n1, draft.n2, draft.C1, draft.C2, draft.T1, draft.T2
    w1, w2, g1, g2 = draft.w1, draft.w2, draft.g1, draft.g2
    TAUm = ca.reshape(draft.TAU, na, N)
    if setup.objective == "effort":
        k1 = len(w1)
        we = np.ones(na) if setup.effort_weights is None else setup.effort_weights
        W = ca.repmat(draft.par("effort_weights", we), 1, N)
        f1 = ca.mtimes(ca.sum1(W[:, :k1] * TAUm[:, :k1] ** 2), ca.DM(w1)) * T1
        f2 = ca.mtimes(ca.sum1(W[:, k1:] * TAUm[:, k1:] ** 2), ca.DM(w2)) * T2
        f = f1 + f2
    elif setup.objective == "peak":
        ip = draft.par("inv_peak", 1.0 / draft.peak0)
        allt = ca.vertcat(draft.TAU * ca.repmat(ip, N, 1), draft.taux * ip)
        draft.ineq(allt - draft.z, -np.inf, 0.0)
        draft.ineq(allt + draft.z, 0.0, np.inf)
        f = draft.z
    else:
        f = T1 + T2
    # integral of the squared task jerk (Gauss quadrature)
    J1 = ca.mtimes(ca.DM(basis(n1, p, g1, 3)), C1) / T1**3
    J2 = ca.mtimes(ca.DM(basis(n2, p, g2, 3)), C2) / T2**3
    jerk = ca.mtimes(ca.DM(w1).T, ca.sum2(J1**2)) * T1
    jerk = jerk + ca.mtimes(ca.DM(w2).T, ca.sum2(J2**2)) * T2
    # objective scaled to O(1) at the warm start (the PAMINSA's integral of tau^2 is ~2e5)
    x0 = np.array(draft.x0)
    pv = np.concatenate(draft.pval) if draft.pval else np.zeros(0)
    pp = ca.vertcat(*draft.psym)
    f0, j0 = ca.Function("fj0", [draft.xv, pp], [f, jerk])(x0, pv)
    draft.f0 = float(f0) if setup.objective != "peak" else 1.0
    j0 = float(j0)
    f = f * draft.par("inv_f0", 1.0 / max(abs(draft.f0), 1e-12))
    w_jerk = SMOOTHING if setup.smoothing is None else setup.smoothing
    draft.f = f + jerk * draft.par("w_jerk", w_jerk / max(j0, 1e-12))
