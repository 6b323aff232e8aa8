"""Tests of crossing.polynomial against independent references (numpy, finite differences).

The piecewise laws built on it are tested in tests/test_piecewise_polynomial.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from crossing.errors import BoundaryConditionError
from crossing.polynomial import Condition, Polynomial, fit_polynomial


def hermite_conditions(rng: np.random.Generator, times, max_order: int) -> list[Condition]:
    """Random Hermite data: orders 0..max_order at each time (always poised)."""
    return [
        Condition(float(t), r, float(rng.normal())) for t in times for r in range(max_order + 1)
    ]


def direct_monomial(conditions, degree):
    """Reference: solve the absolute-time monomial Vandermonde system directly."""
    A = np.zeros((len(conditions), degree + 1))
    b = np.zeros(len(conditions))
    for i, c in enumerate(conditions):
        for k in range(c.order, degree + 1):
            A[i, k] = math.perm(k, c.order) * c.time ** (k - c.order)
        b[i] = c.value
    return np.linalg.solve(A, b)


# --- conditions are met --------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(10))
def test_random_hermite_conditions_met(seed):
    rng = np.random.default_rng(seed)
    n_times = int(rng.integers(2, 4))
    max_order = int(rng.integers(0, 3))
    times = np.sort(rng.uniform(-3.0, 5.0, n_times))
    times[1:] = np.maximum(times[1:], times[:-1] + 0.3)
    conds = hermite_conditions(rng, times, max_order)
    p = fit_polynomial(conds)
    assert p.degree == len(conds) - 1
    assert p.interval == (times[0], times[-1])
    for c in conds:
        assert p(c.time, c.order) == pytest.approx(c.value, abs=1e-10, rel=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_random_birkhoff_with_interior_conditions(seed):
    # Lacunary (Birkhoff) but poised: value everywhere, derivatives in addition.
    rng = np.random.default_rng(100 + seed)
    conds = [
        Condition(0.0, 0, rng.normal()),
        Condition(0.0, 1, rng.normal()),
        Condition(0.7, 0, rng.normal()),
        Condition(0.7, 2, rng.normal()),
        Condition(1.6, 0, rng.normal()),
        Condition(1.6, 1, rng.normal()),
    ]
    p = fit_polynomial(conds, interval=(0.0, 2.0))
    for c in conds:
        assert p(c.time, c.order) == pytest.approx(c.value, abs=1e-10, rel=1e-10)


def test_accepts_triples_and_vectorised_evaluation():
    p = fit_polynomial([(0.0, 0, 1.0), (2.0, 0, 5.0)])
    t = np.linspace(0.0, 2.0, 12).reshape(3, 4)
    assert p(t).shape == (3, 4)
    np.testing.assert_allclose(p(t), 1.0 + 2.0 * t, atol=1e-14)
    np.testing.assert_allclose(p(t, 1), 2.0, atol=1e-14)
    np.testing.assert_allclose(p(t, 2), 0.0, atol=1e-14)
    assert isinstance(p(1.0), float)


# --- derivatives against finite differences ------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_derivatives_match_central_differences(seed):
    rng = np.random.default_rng(200 + seed)
    conds = hermite_conditions(rng, [1.0, 2.5, 4.0], 2)
    p = fit_polynomial(conds)
    t = np.linspace(1.1, 3.9, 7)
    eps = 1e-4
    for r in range(4):
        fd = (p(t + eps, r) - p(t - eps, r)) / (2 * eps)
        scale = np.max(np.abs(p(t, r + 1))) + 1.0
        np.testing.assert_allclose(p(t, r + 1), fd, atol=1e-6 * scale)
    # derivative() returns the same function as __call__(order=...)
    for r in range(3):
        scale = np.max(np.abs(p(t, r))) + 1.0
        np.testing.assert_allclose(p.derivative(r)(t), p(t, r), rtol=0, atol=1e-11 * scale)


# --- monomial coefficients by a second method ----------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_monomial_coefficients_match_direct_vandermonde(seed):
    rng = np.random.default_rng(300 + seed)
    conds = hermite_conditions(rng, [0.5, 1.0, 1.5], 1)
    p = fit_polynomial(conds)
    ref = direct_monomial(conds, p.degree)
    np.testing.assert_allclose(p.monomial_coefficients(), ref, rtol=1e-9, atol=1e-9)


def test_monomial_coefficients_match_polyfit_on_samples_and_origin_shift():
    rng = np.random.default_rng(7)
    conds = hermite_conditions(rng, [2.0, 3.0, 4.0], 1)
    p = fit_polynomial(conds)
    t = np.linspace(2.0, 4.0, 200)
    origin = 3.0
    ref = np.polynomial.polynomial.polyfit(t - origin, p(t), p.degree)
    np.testing.assert_allclose(p.monomial_coefficients(origin), ref, rtol=1e-8, atol=1e-8)
    Poly = np.polynomial.polynomial.Polynomial
    ref0 = Poly(ref)(Poly([-origin, 1.0]))  # substitute w = t - origin
    np.testing.assert_allclose(p.monomial_coefficients(0.0), ref0.coef, rtol=1e-7, atol=1e-7)


def test_polynomial_constructor_is_normalised_time():
    # p(t) = u^2 with u = (t - 1)/2  ->  p = (t^2 - 2t + 1)/4
    p = Polynomial([0.0, 0.0, 1.0], (1.0, 3.0))
    np.testing.assert_allclose(p.monomial_coefficients(), [0.25, -0.5, 0.25], atol=1e-15)
    assert p(3.0) == pytest.approx(1.0)
    assert p(2.0, 1) == pytest.approx(0.5)  # p' = (t - 1)/2


# --- conditioning --------------------------------------------------------------------------------


def test_eighth_order_on_long_interval_meets_conditions():
    T = 100.0
    conds = [
        Condition(0.0, 0, 0.0),
        Condition(50.0, 0, 0.5),
        Condition(T, 0, 1.0),
        Condition(0.0, 1, 0.0),
        Condition(T, 1, 0.0),
        Condition(50.0, 1, 0.02),
        Condition(0.0, 2, 0.0),
        Condition(T, 2, 0.0),
        Condition(50.0, 2, -2.5e-4),
    ]
    p = fit_polynomial(conds)
    assert p.degree == 8
    for c in conds:
        tol = 1e-10 * max(abs(c.value), 1.0 / T**c.order)
        assert abs(p(c.time, c.order) - c.value) <= tol
    # The absolute-time Vandermonde would be hopeless here; the normalised one is not.
    assert np.isfinite(p.monomial_coefficients()).all()


# --- error cases ---------------------------------------------------------------------------------


def test_no_conditions():
    with pytest.raises(BoundaryConditionError, match="no boundary conditions"):
        fit_polynomial([])


def test_too_few_conditions_for_degree():
    with pytest.raises(BoundaryConditionError, match=r"too few.*needs exactly 4"):
        fit_polynomial([(0, 0, 0.0), (1, 0, 1.0)], degree=3)


def test_too_many_conditions_for_degree():
    with pytest.raises(BoundaryConditionError, match=r"too many.*needs exactly 2"):
        fit_polynomial([(0, 0, 0.0), (1, 0, 1.0), (2, 0, 0.0)], degree=1)


def test_inconsistent_duplicate():
    with pytest.raises(BoundaryConditionError, match="inconsistent") as info:
        fit_polynomial([(0, 0, 0.0), (0, 0, 1.0), (1, 0, 1.0)])
    assert len(info.value.data["conditions"]) == 2


def test_exact_duplicate():
    with pytest.raises(BoundaryConditionError, match="duplicate"):
        fit_polynomial([(0, 1, 0.0), (0, 1, 0.0), (1, 0, 1.0)])


def test_only_derivative_conditions_singular():
    with pytest.raises(BoundaryConditionError, match="cannot be met together"):
        fit_polynomial([(0, 1, 0.0), (1, 1, 1.0)])


def test_non_poised_birkhoff_names_the_conditions():
    # p(-1), p'(0), p(1) for a quadratic is not poised: t^2 - 1 has zero value at +-1 and
    # zero slope at 0, so it can be added to any solution.
    conds = [Condition(-1.0, 0, 0.0), Condition(0.0, 1, 1.0), Condition(1.0, 0, 0.0)]
    with pytest.raises(BoundaryConditionError, match="not independent") as info:
        fit_polynomial(conds)
    assert len(info.value.data["conditions"]) == 3


def test_order_above_degree():
    with pytest.raises(BoundaryConditionError, match="identically 0"):
        fit_polynomial([(0, 0, 0.0), (1, 2, 1.0)])


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_values(bad):
    with pytest.raises(BoundaryConditionError, match="non-finite"):
        fit_polynomial([(0, 0, 0.0), (1, 0, bad)])
    with pytest.raises(BoundaryConditionError, match="non-finite"):
        fit_polynomial([(0, 0, 0.0), (bad, 0, 1.0)])


def test_zero_length_interval():
    with pytest.raises(BoundaryConditionError, match="zero length"):
        fit_polynomial([(1.0, 0, 0.0), (1.0, 1, 1.0)])
    with pytest.raises(BoundaryConditionError, match="zero or negative length"):
        fit_polynomial([(0.0, 0, 0.0), (1.0, 0, 1.0)], interval=(2.0, 2.0))
    # A single condition is fine once an interval is given.
    p = fit_polynomial([(1.0, 0, 3.0)], interval=(0.0, 2.0))
    assert p(0.5) == pytest.approx(3.0)


def test_negative_order():
    with pytest.raises(BoundaryConditionError, match="order"):
        fit_polynomial([(0, -1, 0.0), (1, 0, 1.0)])


def test_residual_check_reports_unmet_condition(monkeypatch):
    import crossing.polynomial as polynomial

    monkeypatch.setattr(polynomial, "RESIDUAL_RTOL", -1.0)  # force the post-solve check to fail
    with pytest.raises(BoundaryConditionError, match="not met after solving"):
        fit_polynomial([(0, 0, 0.0), (1, 0, 1.0)])


def test_falling_factorial_table_is_math_perm():
    """The cached table behind the fit and the derivatives: k!/(k-r)! at [r, k], 0 for
    r > k (math.perm), read-only so no caller can corrupt the cache."""
    import math

    from crossing.polynomial import _falling_table

    table = _falling_table(12)
    for r in range(12):
        for k in range(12):
            assert table[r, k] == (math.perm(k, r) if r <= k else 0)
    with pytest.raises(ValueError):
        table[0, 0] = 2.0
