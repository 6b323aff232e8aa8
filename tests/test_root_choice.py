"""Which root finder roots the Type 2 indicator: the PAMINSA line under another one.

An Illinois regula falsi in place of Brent's method once made the PAMINSA free-path test
(tests/test_nlp_free.py) fail, read at the time as "a bracket holds several roots and it
found another one". Measured (docs/roots.md): the bracket [0.83, 0.835] of the line's
201-point scan holds ONE simple root, s* = 5/6 (the indicator, slope 9.2e-3 per unit s,
changes sign once on a 1e-15 grid over +-4e-14); Brent returns 5/6 + 1.3e-14, Illinois
5/6 - 2e-15, both inside xtol = 1e-13. What flips is the fixed-path NLP the free path is
warm-started from: it has several local optima (integral tau^2 227676, 228045, 228619,
228675, ...) and IPOPT reaches one or another from perturbations as small as scaling
its initial law by 1 + 1e-15 with s* unchanged. These tests hold what does not depend on
the root finder: the locus count, s* to the root tolerance, and a valid fixed-path plan
of nearly the same effort.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest

import crossing.analysis as analysis
import crossing.singularity as singularity
from crossing.path import LinePath
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem
from crossing.singularity import find_sign_changes

XTOL = 1e-13  # find_sign_changes' default
RTOL = 4 * np.finfo(float).eps


def _bisect(f, a, b, xtol=2e-12, rtol=RTOL, maxiter=200):
    """Plain bisection (a correct root finder other than Brent's) to the same tolerance."""
    fa = float(f(a))
    m = 0.5 * (a + b)
    for _ in range(maxiter):
        m = 0.5 * (a + b)
        fm = float(f(m))
        if fm == 0 or abs(b - a) < xtol + rtol * abs(m):
            return m
        if fa * fm < 0:
            b = m
        else:
            a, fa = m, fm
    return m


@pytest.fixture
def bisection(monkeypatch):
    """find_sign_changes with bisection, and the crossing analyses not taken from a cache."""
    monkeypatch.setattr(singularity, "brentq", _bisect)
    monkeypatch.setattr(analysis, "_CACHE", OrderedDict())
    monkeypatch.setattr(analysis, "_KIN_CACHE", OrderedDict())


def _line(p):
    return LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))


def test_roots_in_one_grid_cell_whatever_the_finder():
    """Three roots 1e-3 apart inside one cell of a 0.1 grid (one sign change): Brent's
    method and bisection each return one of them (which one is theirs); a cell of one
    simple root: both return it to xtol."""
    grid = np.linspace(0.0, 1.0, 11)

    def three(x):
        return (x - 0.3504) * (x - 0.3514) * (x - 0.3524)

    for finder in (singularity.brentq, _bisect):
        r = _root_with(finder, three, grid)
        assert min(abs(r - z) for z in (0.3504, 0.3514, 0.3524)) < XTOL

    def one(x):
        return np.tanh(40 * (x - 0.6180339887)) + 1e-3 * np.sin(7 * x) * (x - 0.6180339887)

    (ref,) = find_sign_changes(one, grid)
    alt = _root_with(_bisect, one, grid)
    assert abs(ref - 0.6180339887) < XTOL and abs(alt - ref) < XTOL


def _root_with(finder, f, grid):
    real = singularity.brentq
    singularity.brentq = finder
    try:
        (r,) = find_sign_changes(f, grid)
    finally:
        singularity.brentq = real
    return r


def test_paminsa_line_has_one_simple_root_whatever_the_finder(monkeypatch):
    """The PAMINSA line's scan: one bracket, one sign change on a 1e-15 grid around the
    root, and bisection's root within the tolerance of Brent's."""
    p = load_problem("paminsa_thesis")
    mech = build_mechanism(p)
    line = _line(p)
    monkeypatch.setattr(analysis, "_CACHE", OrderedDict())
    monkeypatch.setattr(analysis, "_KIN_CACHE", OrderedDict())
    scan = analysis.scan_path(mech, line, 201)
    (s_brent,) = scan.crossings
    monkeypatch.setattr(singularity, "brentq", _bisect)
    (s_bis,) = analysis.scan_path(mech, line, 201).crossings
    assert s_bis != s_brent  # the swap took effect
    assert abs(s_bis - s_brent) < 2 * XTOL
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    i = int(np.searchsorted(scan.s, s_brent)) - 1
    xs = 0.5 * (s_bis + s_brent) + np.arange(-60, 61) * 1e-15
    v = [type2_indicator(mech, solve_pose(mech, line(x), scan.q[i])) for x in xs]
    k = np.flatnonzero(np.diff(np.sign(v)) != 0)
    # the only "several roots": round-off sign flips of |indicator| ~ 1e-16, all within
    # a span far below xtol, around the one simple root (slope ~ 9e-3 per unit s)
    assert len(k) % 2 == 1 and xs[k[-1] + 1] - xs[k[0]] < 0.2 * XTOL, xs[k] - s_brent
    assert np.all(np.sign(v[: k[0] + 1]) == np.sign(v[0]))
    assert np.all(np.sign(v[k[-1] + 1 :]) == -np.sign(v[0]))


@pytest.fixture(scope="module")
def fixed_brent():
    return plan(load_problem("paminsa_thesis", ["nlp.nodes=8"]), "nlp")


def test_paminsa_fixed_path_plan_under_another_root_finder(fixed_brent, bisection):
    """The fixed-path NLP (the free path's warm start) with s* from bisection: a valid
    plan crossing once at s* (to the root tolerance), of an effort within 1 % of Brent's
    (the local optima it may land in are 0.5 % apart; which one is not held)."""
    sol = plan(load_problem("paminsa_thesis", ["nlp.nodes=8"]), "nlp")
    ref = fixed_brent
    assert ref.found and ref.status == "ok" and sol.found and sol.status == "ok", sol.message
    assert sol.analysis.s_star != ref.analysis.s_star  # the swap took effect
    assert abs(sol.analysis.s_star - ref.analysis.s_star) < 2 * XTOL
    assert len(sol.locus_times) == len(ref.locus_times) == 1
    e, e_ref = sol.trajectory.effort_integral, ref.trajectory.effort_integral
    assert abs(e - e_ref) < 0.01 * e_ref


def test_paminsa_free_path_from_the_other_fixed_path_optimum(monkeypatch):
    """The PAMINSA free path at 8 intervals (tests/test_nlp_free.py's case) warm-started
    from the fixed-path optimum IPOPT reaches from the rest-to-rest quintic (integral
    tau^2 228045, not the 227676 the default initial law happens to reach: the one a
    perturbed s* or initial law gives). Its 0.25-chord optimum crosses the locus and
    back near t = 0.8 s; the planner still returns one crossing at ts, in the
    workspace, with less effort than that warm start (the narrower boxes of
    TRUST_BIG_TREE_LOCUS)."""
    import crossing.methods._nlp_fixed as nlp_fixed
    from crossing.timing import rest_to_rest_quintic

    monkeypatch.setattr(
        nlp_fixed, "_warm_law", lambda *a: (rest_to_rest_quintic(0.0, a[3], 0.0, 1.0), "quintic")
    )
    small = ["nlp.nodes=8"]
    fixed = plan(load_problem("paminsa_thesis", small), "nlp")
    assert fixed.found and fixed.status == "ok", fixed.message
    p = load_problem("paminsa_thesis", [*small, "nlp.path=free"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["ipopt_status"] == "Solve_Succeeded"
    assert sol.trajectory.effort_integral < fixed.trajectory.effort_integral
    assert len(sol.locus_times) == 1 and abs(sol.locus_times[0] - sol.extra["ts"]) < 1e-9
    mech = build_mechanism(p)
    tr = sol.trajectory
    assert all(mech.check_workspace(q, x) is None for q, x in zip(tr.q_full, tr.x, strict=True))
    assert np.all(np.isfinite(tr.tau)) and abs(sol.crossing_residual) < 1e-8
