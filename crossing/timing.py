"""Timing laws ``s(t)`` of Briot (2007), chapter 5.

Built on :mod:`crossing.polynomial` (single laws) and :mod:`crossing.piecewise_polynomial`
(the two-segment law).

``s`` is a normalised path parameter (``s = 0`` at the start, ``s = 1`` at the end of the path)
or any scalar coordinate; its unit is written ``[-]`` below, and its derivatives are in
``[1/s]`` and ``[1/s^2]`` (multiply by the unit of the coordinate when it is not normalised).

- :func:`rest_to_rest_quintic`: degree 5, rest at both ends (thesis eqs 5.39 and 5.63).
- :func:`eighth_order_crossing_law`: degree 8, rest at both ends, prescribed position,
  velocity and acceleration at the crossing instant (thesis eqs 5.29-5.38, 5.49-5.58).
- :func:`piecewise_crossing_law`: two degree-6 segments joined C3 at the crossing instant
  (thesis eqs 5.59-5.62).
"""

from __future__ import annotations

import math

from crossing.errors import BoundaryConditionError
from crossing.piecewise_polynomial import PiecewisePolynomial, fit_piecewise
from crossing.polynomial import Condition, Polynomial, fit_polynomial

__all__ = ["rest_to_rest_quintic", "eighth_order_crossing_law", "piecewise_crossing_law"]


def _check_times(t0: float, ts: float, tf: float) -> None:
    """Raise unless ``t0 < ts < tf`` (all finite)."""
    if not all(math.isfinite(float(t)) for t in (t0, ts, tf)):
        raise BoundaryConditionError(
            f"times t0={t0}, ts={ts}, tf={tf} must be finite; give finite instants [s]",
            t0=t0,
            ts=ts,
            tf=tf,
        )
    if not t0 < ts:
        raise BoundaryConditionError(
            f"crossing time ts={ts:g} s is not after the start t0={t0:g} s; "
            "increase ts or decrease t0 so that t0 < ts < tf",
            t0=t0,
            ts=ts,
            tf=tf,
        )
    if not ts < tf:
        raise BoundaryConditionError(
            f"final time tf={tf:g} s is not after the crossing ts={ts:g} s; "
            "increase tf or decrease ts so that t0 < ts < tf",
            t0=t0,
            ts=ts,
            tf=tf,
        )


def rest_to_rest_quintic(t0: float, tf: float, s0: float = 0.0, sf: float = 1.0) -> Polynomial:
    """Fifth-order law from rest at ``s0`` to rest at ``sf`` (thesis eqs 5.39, 5.63).

    Conditions: ``s(t0) = s0``, ``s(tf) = sf``, zero velocity and acceleration at both ends,
    i.e. ``s = s0 + (sf - s0)(10 u^3 - 15 u^4 + 6 u^5)`` with ``u = (t - t0)/(tf - t0)``.

    Args:
        t0: start time [s].
        tf: final time [s], ``tf > t0``.
        s0: initial value [-].
        sf: final value [-].

    Returns:
        The degree-5 :class:`~crossing.polynomial.Polynomial` on ``[t0, tf]``.

    Raises:
        BoundaryConditionError: ``tf <= t0`` or non-finite inputs.
    """
    if not (math.isfinite(float(t0)) and math.isfinite(float(tf))) or not tf > t0:
        raise BoundaryConditionError(
            f"final time tf={tf} s must be finite and after t0={t0} s; increase tf",
            t0=t0,
            tf=tf,
        )
    return fit_polynomial(
        [
            Condition(t0, 0, s0),
            Condition(t0, 1, 0.0),
            Condition(t0, 2, 0.0),
            Condition(tf, 0, sf),
            Condition(tf, 1, 0.0),
            Condition(tf, 2, 0.0),
        ]
    )


def eighth_order_crossing_law(
    t0: float,
    ts: float,
    tf: float,
    s0: float,
    s_s: float,
    sf: float,
    crossing_speed: float,
    crossing_acceleration: float,
) -> Polynomial:
    """Eighth-order law through the crossing state (thesis eqs 5.29-5.38 and 5.49-5.58).

    Nine conditions: ``s(t0) = s0``, ``s(ts) = s_s``, ``s(tf) = sf``;
    ``s_d(t0) = s_d(tf) = 0``, ``s_d(ts) = crossing_speed``; ``s_dd(t0) = s_dd(tf) = 0``,
    ``s_dd(ts) = crossing_acceleration``.

    Args:
        t0: start time [s].
        ts: crossing time [s], ``t0 < ts < tf``.
        tf: final time [s].
        s0: value at ``t0`` [-].
        s_s: value at the crossing [-].
        sf: value at ``tf`` [-].
        crossing_speed: velocity at the crossing [1/s].
        crossing_acceleration: acceleration at the crossing [1/s^2] (from the crossing
            condition, eq. 5.11).

    Returns:
        The degree-8 :class:`~crossing.polynomial.Polynomial` on ``[t0, tf]``.

    Raises:
        BoundaryConditionError: the times are not ordered ``t0 < ts < tf``, or non-finite data.
    """
    _check_times(t0, ts, tf)
    return fit_polynomial(
        [
            Condition(t0, 0, s0),
            Condition(ts, 0, s_s),
            Condition(tf, 0, sf),
            Condition(t0, 1, 0.0),
            Condition(tf, 1, 0.0),
            Condition(ts, 1, crossing_speed),
            Condition(t0, 2, 0.0),
            Condition(tf, 2, 0.0),
            Condition(ts, 2, crossing_acceleration),
        ],
        interval=(t0, tf),
    )


def piecewise_crossing_law(
    t0: float,
    ts: float,
    tf: float,
    s0: float,
    s_s: float,
    sf: float,
    crossing_speed: float,
    crossing_acceleration: float,
    jerk_s: float = 0.0,
) -> PiecewisePolynomial:
    """Two sixth-order segments joined C3 at the crossing (thesis eqs 5.59-5.62).

    Segment 1 on ``[t0, ts]``: ``(s, s_d, s_dd) = (s0, 0, 0)`` at ``t0`` and
    ``(s, s_d, s_dd, s_ddd) = (s_s, crossing_speed, crossing_acceleration, jerk_s)`` at
    ``ts``. Segment 2 on ``[ts, tf]``: the same four at ``ts`` and ``(sf, 0, 0)`` at
    ``tf``. Both segments share position, velocity, acceleration and jerk at ``ts``, so
    the law is C3 there. At ``t = ts`` the law evaluates segment 2 (see
    :class:`~crossing.piecewise_polynomial.PiecewisePolynomial`).

    Args:
        t0: start time [s].
        ts: crossing time [s], ``t0 < ts < tf``.
        tf: final time [s].
        s0: value at ``t0`` [-].
        s_s: value at the crossing [-].
        sf: value at ``tf`` [-].
        crossing_speed: velocity at the crossing [1/s].
        crossing_acceleration: acceleration at the crossing [1/s^2].
        jerk_s: jerk at the crossing [1/s^3] (the thesis uses 0).

    Returns:
        A :class:`~crossing.piecewise_polynomial.PiecewisePolynomial` with breakpoints
        ``[t0, ts, tf]``.

    Raises:
        BoundaryConditionError: the times are not ordered ``t0 < ts < tf``, or non-finite data.
    """
    _check_times(t0, ts, tf)
    crossing = [
        Condition(ts, 0, s_s),
        Condition(ts, 1, crossing_speed),
        Condition(ts, 2, crossing_acceleration),
        Condition(ts, 3, jerk_s),
    ]
    start = [Condition(t0, 0, s0), Condition(t0, 1, 0.0), Condition(t0, 2, 0.0)]
    end = [Condition(tf, 0, sf), Condition(tf, 1, 0.0), Condition(tf, 2, 0.0)]
    return fit_piecewise([(t0, ts, [*start, *crossing]), (ts, tf, [*crossing, *end])])
