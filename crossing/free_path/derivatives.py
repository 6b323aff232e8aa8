"""Exact derivatives of the free-path NLP's node rows, from SX functions of one node.

On a big tree (the PAMINSA, nv = 31) the NLP keeps an MX graph of mapped node functions
(expanding it all to SX does not finish), and CasADi then differentiates the MX map:
measured at 8 intervals (17 nodes), 77 ms per constraint Jacobian and 49 ms per
Hessian of the Lagrangian, most of each IPOPT iteration. Here the derivatives of ONE
node are built in SX instead (its Jacobian and the Hessian of ``mu . rows``: 0.1 s to
build, 0.3 ms to evaluate on the PAMINSA) and mapped over the nodes; as every node's
inputs are a plain selection of IPOPT's unknowns (the scales, the spline basis values,
the row scales and the segment duration's affine map are parameters of the node
function), the NLP's Jacobian and Hessian are these node blocks put in place, summed
where nodes share unknowns (control points, durations). CasADi's own differentiation
keeps the rest of the NLP (ends, junction, continuity, workspace rows, objective),
which is cheap.

:class:`NodeCall` is the node function and its derivatives; :func:`place` puts mapped
blocks of nonzeros into an NLP-sized sparse matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["NodeCall", "node_call", "place", "local_support"]


@dataclass(frozen=True)
class NodeCall:
    """SX functions of one node kind, with inputs selected from IPOPT's unknowns.

    ``u`` = [state blocks (scaled unknowns)..., control points (nt (p + 1), per task
    coordinate), segment duration unknown (if free)]; ``P`` = [state scales...,
    basis values (orders, p + 1) row-major, dynamics row scales (n_dyn,), a, b] with the
    segment duration ``T = a + b u_T`` (``T = a`` without a duration unknown).

    Attributes:
        G: ``(u, P) -> rows``; J: ``(u, P) -> d rows / d u`` (sparse);
        H: ``(u, P, mu) -> triu d2 (mu . rows) / d u2`` (sparse).
        n_u, n_p, n_rows: sizes.
    """

    G: ca.Function
    J: ca.Function
    H: ca.Function
    n_u: int
    n_p: int
    n_rows: int


def node_call(
    F: ca.Function,
    n_states: int,
    nt: int,
    degree: int,
    orders: int,
    dyn_rows: tuple[int, int],
    has_T: bool,
) -> NodeCall:
    """The node function ``F(states..., x, x', ...)`` on selected unknowns, and derivatives.

    Args:
        F: SX node residual; its first ``n_states`` inputs are the node's states (each an
            unknown block times its scale), the next ``orders`` the task motion and its
            time derivatives (nt,) each.
        n_states: number of state inputs of ``F``.
        nt: task coordinates.
        degree: spline degree ``p`` (``p + 1`` control points act on a node).
        orders: number of task inputs of ``F`` (position and derivatives).
        dyn_rows: ``(lo, hi)`` rows multiplied by the dynamics row scales.
        has_T: the segment duration is an unknown (else a parameter ``a``).
    """
    sizes = [F.size1_in(i) for i in range(n_states)]
    k = degree + 1
    us = [ca.SX.sym(f"u{i}", n) for i, n in enumerate(sizes)]
    c = ca.SX.sym("c", nt * k)
    uT = ca.SX.sym("uT", 1 if has_T else 0)
    sc = [ca.SX.sym(f"s{i}", n) for i, n in enumerate(sizes)]
    B = ca.SX.sym("B", orders * k)
    lo, hi = dyn_rows
    rs = ca.SX.sym("rs", hi - lo)
    ab = ca.SX.sym("ab", 2)
    T = ab[0] + ab[1] * uT[0] if has_T else ab[0]
    Cm = ca.reshape(c, k, nt)
    X = [ca.mtimes(B[o * k : (o + 1) * k].T, Cm).T / T**o for o in range(orders)]
    r = F(*[u * s for u, s in zip(us, sc, strict=True)], *X)
    r = ca.vertcat(r[:lo], r[lo:hi] * rs, r[hi:])
    u = ca.vertcat(*us, c, uT)
    P = ca.vertcat(*sc, B, rs, ab)
    mu = ca.SX.sym("mu", r.numel())
    G = ca.Function(F.name() + "_rows", [u, P], [r])
    J = ca.Function(F.name() + "_jac", [u, P], [ca.jacobian(r, u)])
    H = ca.Function(F.name() + "_hess", [u, P, mu], [ca.triu(ca.hessian(ca.dot(mu, r), u)[0])])
    return NodeCall(G, J, H, u.numel(), P.numel(), r.numel())


def local_support(B: np.ndarray, degree: int) -> int:
    """First of the ``degree + 1`` consecutive control points a basis row acts on.

    Args:
        B: (orders, nb) basis values (and derivatives) at one instant.
        degree: spline degree.
    """
    nb = B.shape[1]
    nz = np.flatnonzero(np.any(np.abs(B) > 0, axis=0))
    j0 = min(int(nz[0]) if nz.size else 0, nb - degree - 1)
    if nz.size and nz[-1] > j0 + degree:
        raise AssertionError("basis row acts on more than degree + 1 control points")
    return j0


def place(values: ca.MX, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> ca.MX:
    """A (shape) sparse MX with ``values[e]`` at ``(rows[e], cols[e])``, duplicates summed.

    Args:
        values: (n,) MX nonzeros.
        rows: (n,) their rows.
        cols: (n,) their columns.
        shape: (rows, columns) of the result.
    """
    nr, nc = shape
    key = np.asarray(cols, np.int64) * nr + np.asarray(rows, np.int64)
    uniq, inv = np.unique(key, return_inverse=True)
    r_u, c_u = (uniq % nr).astype(int), (uniq // nr).astype(int)
    colind = np.concatenate([[0], np.cumsum(np.bincount(c_u, minlength=nc))]).astype(int)
    sp = ca.Sparsity(nr, nc, colind.tolist(), r_u.tolist())
    n = key.size
    if uniq.size == n:  # a permutation
        order = np.empty(n, int)
        order[inv] = np.arange(n)
        nz = values[order.tolist()]
    else:
        M = ca.DM(ca.Sparsity.triplet(uniq.size, n, inv.tolist(), list(range(n))), 1.0)
        nz = ca.mtimes(M, values)
    return ca.sparsity_cast(nz, sp)


def mapped_triplets(sp: ca.Sparsity, idx: np.ndarray, row0: int = 0, by_u: bool = False):
    """Places of the nonzeros of N mapped local blocks of sparsity ``sp``.

    Args:
        sp: (n_rows, n_u) local sparsity (Jacobian) or (n_u, n_u) (triu Hessian).
        idx: (n_u, N) column of the NLP unknown behind each local unknown, per node.
        row0: first NLP row of the block (Jacobian).
        by_u: Hessian: rows are unknowns too (placed in the upper triangle).

    Returns:
        (rows, cols) of every nonzero of the horizontally concatenated blocks.
    """
    r, c = (np.asarray(v, int) for v in sp.get_triplet())
    n_rows, N = sp.size1(), idx.shape[1]
    if by_u:
        a, b = idx[r, :], idx[c, :]  # (nnz, N)
        rows, cols = np.minimum(a, b), np.maximum(a, b)
    else:
        rows = row0 + r[:, None] + n_rows * np.arange(N)[None, :]
        cols = idx[c, :]
    return rows.T.ravel(), cols.T.ravel()


def nonzeros(M: ca.MX) -> ca.MX:
    """(nnz,) the nonzeros of a sparse MX in column-major order."""
    return ca.sparsity_cast(M, ca.Sparsity.dense(M.nnz(), 1))


def _block_index(draft, name: str, size: int, n: int) -> np.ndarray:
    """(size, n) NLP unknown of each component of block ``name``, per node."""
    k0, _ = draft.blocks[name]
    return k0 + np.arange(size * n).reshape(n, size).T


def _segment_inputs(draft, seg: int, taus, orders: int):
    """Control-point indices (nt (p + 1), M) and basis values (orders (p + 1), M).

    For the instants ``taus`` (normalised time) of segment ``seg`` (0 or 1).
    """
    from crossing.nlp.spline import basis

    p, nt = draft.setup.degree, draft.setup.sm.nt
    n, nb = (draft.n1, draft.nb1) if seg == 0 else (draft.n2, draft.nb2)
    k0, _ = draft.blocks["c1" if seg == 0 else "c2"]
    idx, vals = [], []
    for tau in taus:
        B = np.vstack([basis(n, p, [tau], o) for o in range(orders)])
        j0 = local_support(B, p)
        jj = j0 + np.arange(p + 1)
        idx.append((k0 + np.arange(nt)[:, None] * nb + jj[None, :]).ravel())
        vals.append(B[:, jj].ravel())
    return np.array(idx).T, np.array(vals).T


def _duration_rows(draft, seg: int, M: int):
    """(index row (1, M) or None, (2, M) MX of a and b) of segment ``seg``'s duration."""
    a, b, k = draft.T_affine[seg]
    ab = ca.repmat(ca.vertcat(a, b), 1, M)
    return (None if k is None else np.full((1, M), k)), ab


def node_rows_sx(draft, calls) -> None:
    """The node and crossing rows of ``draft`` through :class:`NodeCall` s (see module).

    Adds the rows to the draft (as :meth:`_Draft.eq`) and records, per row block, what
    :func:`derivative_functions` needs to place its derivatives.
    """
    sm, N = draft.setup.sm, draft.N
    nv, nc, na = sm.nv, sm.nc, sm.na
    reg, cross = calls
    k1 = len(draft.g1)
    rs = draft.row_dyn
    # regular nodes: states, control points of their interval, duration
    names = (("q", nv), ("qd", nv), ("qdd", nv), ("tau", na), ("lam", nc))
    I_st = [_block_index(draft, nm, n, N) for nm, n in names]
    S_st = [ca.reshape(draft.scale_sym[nm], n, N) for nm, n in names]
    I1, B1 = _segment_inputs(draft, 0, draft.g1, 3)
    I2, B2 = _segment_inputs(draft, 1, draft.g2, 3)
    iT1, ab1 = _duration_rows(draft, 0, k1)
    iT2, ab2 = _duration_rows(draft, 1, N - k1)
    I_T = [] if iT1 is None else [np.hstack([iT1, iT2])]
    idx = np.vstack([*I_st, np.hstack([I1, I2]), *I_T])
    P = ca.vertcat(*S_st, ca.DM(np.hstack([B1, B2])), ca.repmat(rs, 1, N), ca.horzcat(ab1, ab2))
    _add_block(draft, reg, idx, P)
    # the crossing node: end of segment 1
    names_x = ("qx", "qdx", "qddx", "qdddx", "n", "taux", "lamx")
    I_st = [_block_index(draft, nm, draft.blocks[nm][1], 1) for nm in names_x]
    S_st = [draft.scale_sym[nm] for nm in names_x]
    Ic, Bc = _segment_inputs(draft, 0, [1.0], 4)
    iT, ab = _duration_rows(draft, 0, 1)
    idx = np.vstack([*I_st, Ic, *([] if iT is None else [iT])])
    _add_block(draft, cross, idx, ca.vertcat(*S_st, ca.DM(Bc), rs, ab))


def _add_block(draft, call: NodeCall, idx: np.ndarray, P) -> None:
    M = idx.shape[1]
    U = ca.reshape(draft.xv[idx.ravel(order="F").tolist()], call.n_u, M)
    R = call.G.map(M)(U, P) if M > 1 else call.G(U, P)
    draft.node_blocks[len(draft.g)] = (call, idx, U, P)
    draft.eq(ca.vec(R))


def derivative_functions(draft, xv, pp, f, g: list) -> tuple[ca.Function, ca.Function]:
    """IPOPT's ``nlp_jac_g`` and ``nlp_hess_l``: node blocks placed, the rest by CasADi AD.

    Args:
        draft: the assembled draft (``node_blocks`` recorded by :func:`node_rows_sx`).
        xv: NLP unknowns.
        pp: NLP parameters.
        f: objective.
        g: the row blocks, in order.
    """
    nx, sizes = xv.numel(), [e.numel() for e in g]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    ng = int(off[-1])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    cheap = [i for i in range(len(g)) if i not in draft.node_blocks]
    Jc = ca.jacobian(ca.vertcat(*[g[i] for i in cheap]), xv)
    cuts = np.concatenate([[0], np.cumsum([sizes[i] for i in cheap])]).astype(int)
    Jc_rows = ca.vertsplit(Jc, cuts.tolist())
    L = lam_f * f
    for i in cheap:
        L = L + ca.dot(lam_g[off[i] : off[i + 1]], g[i])
    H = ca.triu(ca.hessian(L, xv)[0])
    pieces, jc = [], iter(Jc_rows)
    for i in range(len(g)):
        if i not in draft.node_blocks:
            pieces.append(next(jc))
            continue
        call, idx, U, P = draft.node_blocks[i]
        M = idx.shape[1]
        Jn = call.J.map(M)(U, P) if M > 1 else call.J(U, P)
        r, c = mapped_triplets(call.J.sparsity_out(0), idx)
        pieces.append(place(nonzeros(Jn), r, c, (sizes[i], nx)))
        mu = ca.reshape(lam_g[off[i] : off[i + 1]], call.n_rows, M)
        Hn = call.H.map(M)(U, P, mu) if M > 1 else call.H(U, P, mu)
        r, c = mapped_triplets(call.H.sparsity_out(0), idx, by_u=True)
        H = H + place(nonzeros(Hn), r, c, (nx, nx))
    jac = ca.Function(
        "nlp_jac_g", [xv, pp], [ca.vertcat(*g), ca.vertcat(*pieces)], ["x", "p"], ["g", "jac_g_x"]
    )
    hess = ca.Function(
        "nlp_hess_l",
        [xv, pp, lam_f, lam_g],
        [H],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return jac, hess
