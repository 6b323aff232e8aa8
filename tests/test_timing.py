"""Timing laws against the numbers printed in Briot (2007), chapter 5 (eqs 5.38-5.63).

The printed coefficients are rounded; "to printed rounding" below means within half a unit
of the last printed digit. Every discrepancy between the thesis text and the mathematics is
measured and documented in the test that finds it.
"""

from __future__ import annotations

import numpy as np
import pytest

from crossing.errors import BoundaryConditionError
from crossing.timing import (
    eighth_order_crossing_law,
    piecewise_crossing_law,
    rest_to_rest_quintic,
)


def half_unit(printed_digits):
    """Half a unit of the last printed decimal place, per coefficient."""
    return 0.5 * 10.0 ** -np.asarray(printed_digits, dtype=float)


# --- generic properties --------------------------------------------------------------------------


def test_quintic_meets_rest_conditions():
    q = rest_to_rest_quintic(1.0, 4.0, -0.2, 0.7)
    assert q.degree == 5
    assert q(1.0) == pytest.approx(-0.2)
    assert q(4.0) == pytest.approx(0.7)
    for t in (1.0, 4.0):
        for r in (1, 2):
            assert q(t, r) == pytest.approx(0.0, abs=1e-12)


def test_eighth_order_meets_its_nine_conditions():
    law = eighth_order_crossing_law(0.5, 1.7, 3.0, 0.1, 0.6, 0.9, 0.8, -0.4)
    assert law.degree == 8
    expected = {
        (0.5, 0): 0.1,
        (1.7, 0): 0.6,
        (3.0, 0): 0.9,
        (0.5, 1): 0.0,
        (1.7, 1): 0.8,
        (3.0, 1): 0.0,
        (0.5, 2): 0.0,
        (1.7, 2): -0.4,
        (3.0, 2): 0.0,
    }
    for (t, r), v in expected.items():
        assert law(t, r) == pytest.approx(v, abs=1e-11)


def test_piecewise_law_is_c3_at_crossing_and_rest_at_ends():
    law = piecewise_crossing_law(0.0, 2.0, 2.3, 0.0, 0.25, 0.3, 0.05, -1.32583, jerk_s=0.7)
    np.testing.assert_array_equal(law.breakpoints, [0.0, 2.0, 2.3])
    assert law.continuity_at(2.0, 6) == 3
    assert [seg.degree for seg in law.segments] == [6, 6]
    assert law(2.0, 3) == pytest.approx(0.7)
    for t, v in ((0.0, 0.0), (2.3, 0.3)):
        assert law(t) == pytest.approx(v, abs=1e-12)
        assert law(t, 1) == pytest.approx(0.0, abs=1e-10)
        assert law(t, 2) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("times", "word"),
    [((1.0, 1.0, 2.0), "ts"), ((0.0, 2.5, 2.0), "tf"), ((0.0, -1.0, 2.0), "ts")],
)
def test_time_order_is_validated(times, word):
    t0, ts, tf = times
    with pytest.raises(BoundaryConditionError, match=f"increase {word}"):
        eighth_order_crossing_law(t0, ts, tf, 0.0, 0.5, 1.0, 1.0, 0.0)
    with pytest.raises(BoundaryConditionError, match="t0 < ts < tf"):
        piecewise_crossing_law(t0, ts, tf, 0.0, 0.5, 1.0, 1.0, 0.0)


def test_quintic_rejects_reversed_times():
    with pytest.raises(BoundaryConditionError, match="increase tf"):
        rest_to_rest_quintic(2.0, 1.0)


# --- planar 5R, section 5.3.1.2 ------------------------------------------------------------------


def test_eq_5_39_quintic_exact():
    q = rest_to_rest_quintic(0.0, 2.0, 0.0, 1.0)
    np.testing.assert_allclose(
        q.monomial_coefficients(), [0, 0, 0, 1.25, -0.9375, 0.1875], rtol=0, atol=1e-13
    )


EQ_5_38 = np.array([-0.25851, 3.84228, -5.72792, 3.58909, -1.07101, 0.12606])  # t^3 .. t^8


def five_bar_law(sdd_s):
    """Eqs 5.29-5.37: t0 = 0, ts = 1, tf = 2 s; s = 0, 0.5, 1; s_d(ts) = 1 /s."""
    return eighth_order_crossing_law(0.0, 1.0, 2.0, 0.0, 0.5, 1.0, 1.0, sdd_s)


def test_eq_5_38_which_sdd_s_the_thesis_used():
    """Recover s_dd(ts) of eq. 5.38 and compare with -0.2521 and -0.25557.

    The law is affine in sdd_s, so c(sdd_s) = c(0) + sdd_s (c(1) - c(0)) exactly.
    Measured: relative least squares over the six printed coefficients gives
    sdd_s = -0.2521271; every printed coefficient is reproduced to half a unit of its 5th
    decimal for sdd_s in [-0.2521275, -0.2521271]. The 4-digit value -0.2521 is outside
    that interval but reproduces 5.38 to 4.3e-4 relative (t^3) and <= 1.1e-4 on the rest.
    """
    c0 = five_bar_law(0.0).monomial_coefficients()
    dc = five_bar_law(1.0).monomial_coefficients() - c0

    # Rest at t0: no t^0..t^2 terms whatever sdd_s (as printed in 5.38).
    np.testing.assert_allclose(c0[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(dc[:3], 0.0, atol=1e-12)

    a = dc[3:] / EQ_5_38
    r = (EQ_5_38 - c0[3:]) / EQ_5_38
    sdd_fit = float(a @ r / (a @ a))
    assert sdd_fit == pytest.approx(-0.2521271, abs=2e-7)
    assert sdd_fit == pytest.approx(-0.2521, abs=5e-5)  # the project's belief, to 4 digits

    # Interval of sdd_s that reproduces every coefficient to printed rounding.
    tol = half_unit([5] * 6)
    bounds = np.sort(
        np.stack([(EQ_5_38 - tol - c0[3:]) / dc[3:], (EQ_5_38 + tol - c0[3:]) / dc[3:]]), axis=0
    )
    lo, hi = bounds[0].max(), bounds[1].min()
    assert lo < hi
    assert lo == pytest.approx(-0.2521275, abs=1e-7)
    assert hi == pytest.approx(-0.2521271, abs=1e-7)
    law = five_bar_law(0.5 * (lo + hi))
    assert np.all(np.abs(law.monomial_coefficients()[3:] - EQ_5_38) <= tol)

    # sdd_s = -0.2521: reproduces 5.38 to ~4e-4 relative (not to the printed 5 decimals).
    rel = five_bar_law(-0.2521).monomial_coefficients()[3:] / EQ_5_38 - 1.0
    assert np.max(np.abs(rel)) < 5e-4
    assert np.max(np.abs(rel[1:])) < 1.1e-4


def test_eq_5_38_is_not_the_law_for_sdd_s_minus_0_25557():
    """With sdd_s = -0.25557 every coefficient is larger in magnitude than in 5.38.

    Measured: +5.33 % on t^3, +1.25 %, +1.14 %, +1.20 %, +1.29 %, +1.37 % on t^4..t^8.
    (Whether -0.25557 is the value eq. 5.37 really gives is not checked here.)
    """
    c = five_bar_law(-0.25557).monomial_coefficients()
    np.testing.assert_allclose(c[:3], 0.0, atol=1e-12)
    excess = np.abs(c[3:]) / np.abs(EQ_5_38) - 1.0
    assert np.all(np.sign(c[3:]) == np.sign(EQ_5_38))
    assert 0.052 < excess[0] < 0.054
    assert np.all((excess[1:] > 0.011) & (excess[1:] < 0.014))


# --- PAMINSA, section 5.3.2.2 --------------------------------------------------------------------

X0, XS, XF, TS = 0.0, 0.25, 0.3, 2.0  # [m], [m], [m], [s]
XD_S, XDD_S = 0.05, -1.32583  # [m/s], [m/s^2] (eqs 5.56, 5.57)
B_PRINTED = np.array([-3.3033, 5.10456, -2.45207, 0.37844])  # b3..b6
B_DIGITS = [4, 5, 5, 5]
C_PRINTED = np.array([1.0, -13.25829, 0.0, 2365.3672, -11953.07236, 16158.76157])  # c1..c6
C_DIGITS = [0, 5, 0, 4, 5, 5]
EQ_5_62 = np.array([72722.7, -206718.3, 244555.2, -154122.4, 54571.1, -10292.9, 807.9])


def paminsa_law(tf, xdd_s=XDD_S):
    return piecewise_crossing_law(0.0, TS, tf, X0, XS, XF, XD_S, xdd_s, jerk_s=0.0)


def b_coefficients(law):
    """Segment 1 in u = (x - x0)/(xs - x0), monomials in t (eq. 5.59): [b0..b6]."""
    return law.segments[0].monomial_coefficients(0.0) / (XS - X0)


def c_coefficients(law):
    """Segment 2 in v = (x - xs)/(xf - xs), monomials in (t - ts) (eq. 5.60): [c0..c6]."""
    c = law.segments[1].monomial_coefficients(TS)
    c[0] -= XS
    return c / (XF - XS)


def test_eq_5_59_segment_one_coefficients():
    b = b_coefficients(paminsa_law(2.4))
    np.testing.assert_allclose(b[:3], 0.0, atol=1e-12)
    # b4 = 5.104565 and b5 = -2.452075 sit on a rounding tie: allow float slack.
    assert np.all(np.abs(b[3:] - B_PRINTED) <= half_unit(B_DIGITS) * (1 + 1e-6))
    # Segment 1 does not depend on tf.
    np.testing.assert_allclose(b, b_coefficients(paminsa_law(2.3)), atol=1e-12)


def test_eq_5_60_coefficients_solve_tf_2_3_not_2_4():
    """Thesis discrepancy: c1..c6 of eq. 5.60 solve tf - ts = 0.3 s, not the stated 0.4 s.

    The text says tf = 2.4 s (section 5.3.2.2), but with tf = 2.4 s the law gives
    c4 = 926.87, c5 = -3415.10, c6 = 3409.18 (c4 off by -61 %). With tf = 2.3 s and the
    printed xdd_s = -1.32583 m/s^2: c4 = 2365.36815, c5 = -11953.07654, c6 = 16158.76680,
    i.e. printed values to <= 4.1e-7 relative; a 1-D least squares over tf gives
    tf - ts = 0.3000000 s. The last-digit residue comes from xdd_s: the printed c2 = -13.25829
    is not -1.32583 / (2 * 0.05) = -13.2583, and every printed c (c2, c4, c5, c6) is met to
    half a unit of its last digit only for xdd_s in [-1.32582858821, -1.32582858648] m/s^2,
    which rounds to the printed -1.32583 (eq. 5.57). The printed eq. 5.60 also has typos:
    powers of (tf - ts) instead of (t - ts), and the c3 term (= 0) omitted.
    """
    c = c_coefficients(paminsa_law(2.3))
    assert c[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(c[1:], C_PRINTED, rtol=5e-7, atol=1e-5)

    c_stated = c_coefficients(paminsa_law(2.4))
    rel = np.abs(c_stated[4:] / C_PRINTED[3:] - 1.0)
    assert np.all(rel > 0.5)
    assert c_stated[4] == pytest.approx(926.87, abs=0.01)

    # Duration recovered from the printed c4..c6.
    durations = np.linspace(0.25, 0.45, 2001)
    errs = [
        np.sum((c_coefficients(paminsa_law(TS + d))[4:] / C_PRINTED[3:] - 1.0) ** 2)
        for d in durations
    ]
    assert durations[int(np.argmin(errs))] == pytest.approx(0.3, abs=1e-4)

    # All printed values (b, c, and the expanded 5.62) to rounding with xdd_s = -1.3258285873.
    law = paminsa_law(2.3, xdd_s=-1.3258285873)
    assert np.all(np.abs(c_coefficients(law)[1:] - C_PRINTED) <= half_unit(C_DIGITS))
    assert np.all(np.abs(b_coefficients(law)[3:] - B_PRINTED) <= half_unit(B_DIGITS))
    assert np.all(np.abs(law.segments[1].monomial_coefficients(0.0) - EQ_5_62) <= 0.05)


def test_eq_5_62_expanded_segment_two_is_tf_2_3_and_unusable_as_printed():
    """Eq. 5.62 (the 2nd line after 5.61) expands segment 2 in absolute t, also for tf = 2.3 s.

    Measured: with tf = 2.3 s its coefficients are matched within 0.09 (0.05 with the refined
    xdd_s above); with tf = 2.4 s the constant term would be 17112.5, not 72722.7. Rounded to
    0.1 with terms up to 2.4e5 t^2 the printed polynomial cancels badly: it gives
    x(2) = -1.90 m, x(2.3) = -4.66 m instead of 0.25 m and 0.30 m.
    """
    exact = paminsa_law(2.3).segments[1].monomial_coefficients(0.0)
    assert np.max(np.abs(exact - EQ_5_62)) < 0.09
    assert paminsa_law(2.4).segments[1].monomial_coefficients(0.0)[0] == pytest.approx(
        17112.52, abs=0.01
    )
    printed = np.polynomial.Polynomial(EQ_5_62)
    assert printed(2.0) == pytest.approx(-1.90, abs=0.01)
    assert printed(2.3) == pytest.approx(-4.66, abs=0.01)


def test_eq_5_61_is_segment_one_in_metres_but_too_coarse():
    """Eq. 5.61 = 0.25 * b_k rounded to 3 decimals; it misses its own crossing conditions.

    Measured: exact coefficients -0.825830, 1.276141, -0.613019, 0.094609 (each within 5e-4
    of the print). The printed polynomial gives x(2) = 0.2720 m instead of 0.25 m (+0.022 m,
    44 % of the remaining 0.05 m of travel), x_d(2) = 0.120 m/s instead of 0.05 m/s and
    x_dd(2) = -1.144 m/s^2 instead of -1.32583 m/s^2. The position miss is exactly the
    propagated rounding, sum_k (printed_k - exact_k) 2^k, dominated by t^6 (0.0946 -> 0.095,
    times 64 = +0.025 m); it stays within the worst-case rounding bound
    sum_k 5e-4 * 2^k = 0.060 m, so the print is too coarse rather than inconsistent.
    """
    printed = np.array([0.0, 0.0, 0.0, -0.826, 1.276, -0.613, 0.095])
    exact = paminsa_law(2.4).segments[0].monomial_coefficients(0.0)
    np.testing.assert_allclose(exact, b_coefficients(paminsa_law(2.4)) * 0.25, atol=1e-14)
    assert np.all(np.abs(exact - printed) <= 5e-4)

    p = np.polynomial.Polynomial(printed)
    powers = 2.0 ** np.arange(7)
    assert p(2.0) == pytest.approx(0.272, abs=1e-9)
    assert p(2.0) - XS == pytest.approx(np.sum((printed - exact) * powers), abs=1e-12)
    assert abs(p(2.0) - XS) > 0.02
    assert abs(p(2.0) - XS) <= np.sum(5e-4 * powers[3:])
    assert p.deriv()(2.0) == pytest.approx(0.12, abs=1e-9)
    assert p.deriv(2)(2.0) == pytest.approx(-1.144, abs=1e-9)


def test_eq_5_58_eighth_order_paminsa_uses_tf_2_4():
    """Eq. 5.58 (8th-order PAMINSA law) is reproduced with the stated tf = 2.4 s.

    This confirms the 0.3 s of eq. 5.60 is specific to the piecewise law.
    """
    printed = np.array([-175.27, 400.63, -365.23, 166.05, -37.65, 3.41])  # t^3..t^8
    law = eighth_order_crossing_law(0.0, TS, 2.4, X0, XS, XF, XD_S, XDD_S)
    c = law.monomial_coefficients()
    np.testing.assert_allclose(c[:3], 0.0, atol=1e-9)
    assert np.all(np.abs(c[3:] - printed) <= half_unit([2] * 6))


def test_eq_5_63_quintic_roughly_matches():
    """Eq. 5.63 is the 0 -> 0.3 m rest-to-rest quintic in 2.4 s, with t^4 misprinted.

    Measured: exact coefficients 0.2170139, -0.1356337, 0.0226056. The t^3 and t^5 terms
    agree to printed rounding, but the printed t^4 = -0.137 is 1.37e-3 (1.0 %) off, beyond
    the 5e-4 rounding; as printed the law ends at x(2.4) = 0.2859 m (not 0.3) with
    x_d(2.4) = -0.0104 m/s. (The exact quintic reaches xs = 0.25 m at t = 1.674 s; the text
    says ts ~ 1.8 s.)
    """
    exact = rest_to_rest_quintic(0.0, 2.4, 0.0, 0.3).monomial_coefficients()
    printed = np.array([0.217, -0.137, 0.023])
    np.testing.assert_allclose(exact[:3], 0.0, atol=1e-12)
    diff = np.abs(exact[3:] - printed)
    assert diff[0] <= 5e-4 and diff[2] <= 5e-4
    assert diff[1] == pytest.approx(1.37e-3, abs=1e-5)
    np.testing.assert_allclose(exact[3:], printed, rtol=0.018)  # t^5: 1.7 %, within rounding
    p = np.polynomial.Polynomial([0, 0, 0, *printed])
    assert p(2.4) == pytest.approx(0.2859, abs=1e-4)
