"""Node-row derivatives from SX (crossing.free_path.derivatives) against CasADi's own AD.

The free-path NLP of a big tree takes its constraint Jacobian and Hessian of the
Lagrangian from SX functions of one node, placed in the NLP's matrices. Here the same
NLP (the five-bar's, small) is built both ways and the values are compared at random
points, for the three ways the segment durations enter (fixed, free crossing instant,
free duration); and the placement helper against a dense reference.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

import crossing.free_path.draft as free_draft
from crossing.free_path.derivatives import derivative_functions, mapped_triplets, place
from crossing.free_path.transcription import draft_free_path
from crossing.planning import plan
from crossing.problem import load_problem


@pytest.fixture(scope="module")
def five_bar_setup():
    """The FreePathSetup of a five-bar free-path plan (captured at its build)."""
    seen = []
    init = free_draft._Draft.__init__

    def spy(self, setup):
        seen.append(setup)
        init(self, setup)

    mp = pytest.MonkeyPatch()
    mp.setattr(free_draft._Draft, "__init__", spy)
    try:
        sol = plan(load_problem("five_bar_thesis", ["nlp.path=free", "nlp.nodes=6"]), "nlp")
    finally:
        mp.undo()
    assert sol.found, sol.message
    return replace(seen[0], split=None, n_intervals=6)


def _functions(setup, sx: bool):
    d, _ = draft_free_path(replace(setup, expand=False, node_derivatives=sx))
    pp = ca.vertcat(*d.psym)
    pv = np.concatenate(d.pval)
    g = ca.vertcat(*d.g)
    if sx:
        jac, hess = derivative_functions(d, d.xv, pp, d.f, d.g)
    else:
        lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
        H = ca.triu(ca.hessian(lf * d.f + ca.dot(lg, g), d.xv)[0])
        jac = ca.Function("j", [d.xv, pp], [g, ca.jacobian(g, d.xv)])
        hess = ca.Function("h", [d.xv, pp, lf, lg], [H])
    return d, pv, jac, hess


@pytest.mark.parametrize("case", ["fixed_ts", "free_ts", "time"])
def test_sx_node_derivatives_match_casadi_ad(five_bar_setup, case):
    setup = five_bar_setup
    if case == "free_ts":
        setup = replace(setup, ts=None)
    elif case == "time":
        setup = replace(setup, objective="time", ts=None, crossing_speed=None)
    d_sx, pv, jac_sx, hess_sx = _functions(setup, True)
    d_ad, pv_ad, jac_ad, hess_ad = _functions(setup, False)
    assert d_sx.node_blocks and not d_ad.node_blocks
    np.testing.assert_array_equal(pv, pv_ad)
    assert d_sx.xv.numel() == d_ad.xv.numel()
    rng = np.random.default_rng(7)
    x0 = np.array(d_sx.x0)
    ng = int(sum(e.numel() for e in d_sx.g))
    for _ in range(3):
        x = x0 * (1 + 0.05 * rng.standard_normal(x0.size)) + 0.01 * rng.standard_normal(x0.size)
        lf, lg = rng.uniform(0.5, 2.0), rng.standard_normal(ng)
        g1, J1 = jac_sx(x, pv)
        g2, J2 = jac_ad(x, pv)
        g1, g2 = np.array(g1).ravel(), np.array(g2).ravel()
        assert np.allclose(g1, g2, rtol=1e-10, atol=1e-10 * np.max(np.abs(g2)))
        J1, J2 = np.array(ca.densify(J1)), np.array(ca.densify(J2))
        assert np.max(np.abs(J1 - J2)) <= 1e-9 * np.max(np.abs(J2))
        H1 = np.array(ca.densify(hess_sx(x, pv, lf, lg)))
        H2 = np.array(ca.densify(hess_ad(x, pv, lf, lg)))
        assert np.max(np.abs(H1 - H2)) <= 1e-9 * np.max(np.abs(H2))


def test_place_sums_duplicates_like_a_dense_reference():
    rng = np.random.default_rng(3)
    n, shape = 40, (6, 5)
    rows, cols = rng.integers(0, shape[0], n), rng.integers(0, shape[1], n)
    v = rng.standard_normal(n)
    ref = np.zeros(shape)
    np.add.at(ref, (rows, cols), v)
    s = ca.MX.sym("s", n)
    M = ca.Function("m", [s], [place(s, rows, cols, shape)])(v)
    np.testing.assert_allclose(np.array(ca.densify(M)), ref, rtol=0, atol=1e-14)
    # a permutation (no duplicates) too
    k = rng.permutation(shape[0] * shape[1])[:12]
    r, c = k % shape[0], k // shape[0]
    t = ca.MX.sym("t", 12)
    M = ca.Function("m", [t], [place(t, r, c, shape)])(v[:12])
    ref = np.zeros(shape)
    ref[r, c] = v[:12]
    np.testing.assert_array_equal(np.array(ca.densify(M)), ref)


def test_mapped_hessian_blocks_land_in_the_upper_triangle():
    """Local triu blocks on shuffled, shared unknowns sum to triu(sum_k P_k^T A_k P_k)."""
    rng = np.random.default_rng(5)
    m, N, nx = 4, 3, 7
    idx = np.array([rng.permutation(nx)[:m] for _ in range(N)]).T  # (m, N), shared
    A = [rng.standard_normal((m, m)) for _ in range(N)]
    A = [a + a.T for a in A]
    sp = ca.Sparsity.upper(m)
    vals = np.concatenate([np.array(ca.DM(ca.triu(ca.DM(a))).nonzeros()) for a in A])
    r, c = mapped_triplets(sp, idx, by_u=True)
    s = ca.MX.sym("s", vals.size)
    H = np.array(ca.densify(ca.Function("h", [s], [place(s, r, c, (nx, nx))])(vals)))
    ref = np.zeros((nx, nx))
    for k in range(N):
        P = np.zeros((m, nx))
        P[np.arange(m), idx[:, k]] = 1.0
        ref += P.T @ A[k] @ P
    np.testing.assert_allclose(H, np.triu(ref), rtol=0, atol=1e-12)
