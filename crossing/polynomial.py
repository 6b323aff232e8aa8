"""Polynomials that meet boundary conditions (Hermite/Birkhoff interpolation).

A :class:`Polynomial` lives on an interval ``[t_start, t_end]`` of length ``h`` and is stored
as monomial coefficients ``a_k`` in the normalised time ``u = (t - t_start) / h``::

    p(t) = sum_k a_k u**k,        d^r p / dt^r = h**-r * sum_k a_k k!/(k-r)! u**(k-r).

On ``u`` in ``[0, 1]`` this basis stays well conditioned whatever the units of ``t`` (an
eighth-order law on ``[0, 100]`` s is as easy to fit as one on ``[0, 1]`` s), whereas the
absolute monomials ``t**k`` would give a Vandermonde matrix with entries up to ``100**8``.
:meth:`Polynomial.monomial_coefficients` converts to absolute-time monomials for comparison
with printed formulas.

:func:`fit_polynomial` solves the linear system of the conditions (:class:`Condition`) in
``u`` and then verifies the result; every way the conditions can be unusable raises
:class:`~crossing.errors.BoundaryConditionError` with a one-line message saying what to change.

Piecewise laws (segments joined end to end) live in :mod:`crossing.piecewise_polynomial`,
which builds on this module; this module never imports it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from crossing.errors import BoundaryConditionError

__all__ = ["Condition", "Polynomial", "fit_polynomial"]

#: Relative tolerance of the residual check done after every fit.
RESIDUAL_RTOL = 1e-9
#: Reciprocal condition number (of the row-normalised system in ``u``) below which the
#: conditions are declared not independent.
RCOND_LIMIT = 1e-12

_ORDER_NAMES = ("value", "velocity", "acceleration", "jerk")


@dataclass(frozen=True)
class Condition:
    """One boundary condition ``d^order p / dt^order (time) = value``.

    Attributes:
        time: instant of the condition [s] (or the unit of the independent variable).
        order: derivative order, 0 = position, 1 = velocity, 2 = acceleration, ...
        value: prescribed value [unit of p / s**order].
    """

    time: float
    order: int
    value: float

    def describe(self) -> str:
        """Return a short human-readable form such as ``p''(1) = -0.25``."""
        return f"p{chr(39) * self.order}({self.time:g}) = {self.value:g}"


def _falling(k: int, r: int) -> float:
    """Return ``k! / (k - r)!`` (0 when ``r > k``)."""
    return float(math.perm(k, r)) if r <= k else 0.0


@functools.cache
def _falling_table(n: int) -> NDArray[np.float64]:
    """``(n, n)`` read-only table of ``k! / (k - r)!`` at ``[r, k]`` (0 when ``r > k``)."""
    table = np.array([[_falling(k, r) for k in range(n)] for r in range(n)])
    table.setflags(write=False)
    return table


def _derivative_u(coefficients: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """Coefficients (in ``u``) of the ``order``-th derivative with respect to ``u``."""
    n = coefficients.size
    if order >= n:
        return np.zeros(1)
    return coefficients[order:] * _falling_table(n)[order, order:]


class Polynomial:
    """A scalar polynomial on ``[t_start, t_end]`` stored in normalised time.

    Args:
        coefficients: ``(degree + 1,)`` monomial coefficients ``a_k`` in
            ``u = (t - t_start) / (t_end - t_start)``, lowest order first [unit of p].
        interval: ``(t_start, t_end)`` [s] with ``t_end > t_start``.

    The polynomial is defined for every real ``t`` (evaluation outside the interval
    extrapolates); the interval only fixes the normalisation.
    """

    def __init__(self, coefficients: ArrayLike, interval: tuple[float, float]) -> None:
        coeffs = np.atleast_1d(np.asarray(coefficients, dtype=float))
        if coeffs.ndim != 1 or coeffs.size == 0:
            raise BoundaryConditionError(
                "polynomial coefficients must be a non-empty 1-D sequence; pass (degree+1,) values",
                coefficients=coefficients,
            )
        t_start, t_end = float(interval[0]), float(interval[1])
        if not (math.isfinite(t_start) and math.isfinite(t_end)) or not t_end > t_start:
            raise BoundaryConditionError(
                f"interval ({t_start:g}, {t_end:g}) must be finite with t_end > t_start; widen it",
                interval=interval,
            )
        self._a = coeffs.copy()
        self._a.setflags(write=False)
        self._t_start = t_start
        self._t_end = t_end
        self._h = t_end - t_start

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """``(degree + 1,)`` read-only coefficients ``a_k`` in normalised time ``u``."""
        return self._a

    @property
    def degree(self) -> int:
        """Nominal degree (number of coefficients - 1; the leading one may be zero)."""
        return self._a.size - 1

    @property
    def interval(self) -> tuple[float, float]:
        """``(t_start, t_end)`` [s] of the normalisation."""
        return (self._t_start, self._t_end)

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64] | float:
        """Evaluate ``d^order p / dt^order`` at ``t``.

        Args:
            t: scalar or array of any shape of times [s].
            order: derivative order >= 0.

        Returns:
            Values of the same shape as ``t`` [unit of p / s**order] (a float for scalar ``t``).
        """
        if order < 0:
            raise BoundaryConditionError(
                f"derivative order {order} is negative; use order >= 0", order=order
            )
        t_arr = np.asarray(t, dtype=float)
        u = (t_arr - self._t_start) / self._h
        d = _derivative_u(self._a, order)
        values = np.polynomial.polynomial.polyval(u, d) / self._h**order
        if np.ndim(values) == 0:
            return float(values)
        return values

    def derivative(self, order: int = 1) -> Polynomial:
        """Return ``d^order p / dt^order`` as a :class:`Polynomial` on the same interval."""
        if order < 0:
            raise BoundaryConditionError(
                f"derivative order {order} is negative; use order >= 0", order=order
            )
        return Polynomial(_derivative_u(self._a, order) / self._h**order, self.interval)

    def monomial_coefficients(self, origin: float = 0.0) -> NDArray[np.float64]:
        """Coefficients in absolute time about ``origin``.

        Args:
            origin: expansion point [s].

        Returns:
            ``(degree + 1,)`` coefficients ``c_k`` with ``p(t) = sum_k c_k (t - origin)**k``
            [unit of p / s**k], lowest order first (Taylor coefficients ``p^(k)(origin)/k!``).
        """
        return np.array(
            [self(origin, k) / math.factorial(k) for k in range(self.degree + 1)], dtype=float
        )

    def __repr__(self) -> str:
        return f"Polynomial(coefficients={self._a.tolist()!r}, interval={self.interval!r})"


def _as_condition(item: Condition | Sequence[float], index: int) -> Condition:
    """Accept a :class:`Condition` or a ``(time, order, value)`` triple."""
    if isinstance(item, Condition):
        cond = item
    else:
        try:
            time, order, value = item
        except (TypeError, ValueError) as exc:
            raise BoundaryConditionError(
                f"condition #{index} {item!r} is not a Condition or a (time, order, value) triple",
                condition=item,
            ) from exc
        cond = Condition(float(time), order, float(value))
    order = cond.order
    if isinstance(order, bool) or int(order) != order or order < 0:
        raise BoundaryConditionError(
            f"condition #{index} has derivative order {order!r}; use an integer >= 0",
            condition=cond,
        )
    if not (math.isfinite(cond.time) and math.isfinite(cond.value)):
        raise BoundaryConditionError(
            f"condition #{index} {cond} has a non-finite time or value; give finite numbers",
            condition=cond,
        )
    return Condition(float(cond.time), int(order), float(cond.value))


def _dependent_group(matrix: NDArray[np.float64]) -> list[int]:
    """Indices of rows taking part in the weakest linear dependence of ``matrix``'s rows."""
    u_mat, _, _ = np.linalg.svd(matrix)
    y = np.abs(u_mat[:, -1])
    return [int(i) for i in np.flatnonzero(y > 1e-6 * y.max())]


def fit_polynomial(
    conditions: Sequence[Condition | Sequence[float]],
    *,
    interval: tuple[float, float] | None = None,
    degree: int | None = None,
) -> Polynomial:
    """Return the polynomial meeting every boundary condition.

    The system is built in normalised time ``u``: the row of condition ``(t, r, v)`` is
    ``k!/(k-r)! u**(k-r)`` with right-hand side ``v * h**r`` (the chain-rule scale ``(1/h)**r``
    moved to the right). Rows are normalised, the reciprocal condition number is checked,
    the system is solved and every condition is re-verified.

    Args:
        conditions: ``Condition`` objects (or ``(time, order, value)`` triples); times [s],
            values [unit of p / s**order].
        interval: ``(t_start, t_end)`` [s] of the normalisation; default ``(min time, max time)``.
        degree: polynomial degree; default ``len(conditions) - 1``. Must equal
            ``len(conditions) - 1`` (the fit is interpolation, not least squares).

    Returns:
        The unique :class:`Polynomial` of the given degree meeting all conditions.

    Raises:
        BoundaryConditionError: no conditions; wrong count for ``degree``; a repeated
            ``(time, order)``; a non-finite time or value; a zero-length interval; conditions
            that are not independent (only derivatives, a non-poised Birkhoff scheme, an
            order above the degree); or a residual above ``RESIDUAL_RTOL`` after solving.
    """
    if conditions is None or len(conditions) == 0:
        raise BoundaryConditionError(
            "no boundary conditions given; pass at least one Condition(time, order, value)",
            conditions=conditions,
        )
    conds = [_as_condition(c, i) for i, c in enumerate(conditions)]
    n = len(conds)

    if degree is not None:
        if isinstance(degree, bool) or int(degree) != degree or degree < 0:
            raise BoundaryConditionError(f"degree {degree!r} is not an integer >= 0", degree=degree)
        degree = int(degree)
        if n != degree + 1:
            word = "too few" if n < degree + 1 else "too many"
            raise BoundaryConditionError(
                f"{word} conditions: {n} given but degree {degree} needs exactly {degree + 1}; "
                f"{'add' if n < degree + 1 else 'remove'} {abs(degree + 1 - n)} or use "
                f"degree={n - 1}",
                n_conditions=n,
                degree=degree,
            )
    else:
        degree = n - 1

    seen: dict[tuple[float, int], Condition] = {}
    for c in conds:
        key = (c.time, c.order)
        if key in seen:
            other = seen[key]
            if other.value != c.value:
                raise BoundaryConditionError(
                    f"inconsistent conditions: {other.describe()} and {c.describe()} prescribe "
                    "the same derivative at the same time; keep one",
                    conditions=(other, c),
                )
            raise BoundaryConditionError(
                f"duplicate condition {c.describe()} given twice; remove one and add an "
                "independent condition",
                conditions=(other, c),
            )
        seen[key] = c

    if interval is None:
        times = [c.time for c in conds]
        t_start, t_end = min(times), max(times)
        if not t_end > t_start:
            raise BoundaryConditionError(
                f"all conditions are at t = {t_start:g}, so the default interval has zero "
                "length; pass interval=(t_start, t_end) with t_end > t_start",
                time=t_start,
            )
    else:
        t_start, t_end = float(interval[0]), float(interval[1])
        if not (math.isfinite(t_start) and math.isfinite(t_end)) or not t_end > t_start:
            raise BoundaryConditionError(
                f"interval ({t_start:g}, {t_end:g}) has zero or negative length or is not "
                "finite; pass finite (t_start, t_end) with t_end > t_start",
                interval=interval,
            )
    h = t_end - t_start

    for c in conds:
        if c.order > degree:
            raise BoundaryConditionError(
                f"condition {c.describe()} is on derivative order {c.order} but a degree-"
                f"{degree} polynomial has that derivative identically 0; lower the order or "
                "add conditions to raise the degree",
                condition=c,
                degree=degree,
            )

    k = np.arange(degree + 1)
    falling = _falling_table(degree + 1)
    A = np.zeros((n, degree + 1))
    b = np.zeros(n)
    for i, c in enumerate(conds):
        r = c.order
        A[i, r:] = falling[r, r:] * ((c.time - t_start) / h) ** (k[r:] - r)
        b[i] = c.value * h**r
    row_norm = np.linalg.norm(A, axis=1)
    An = A / row_norm[:, None]
    bn = b / row_norm

    sv = np.linalg.svd(An, compute_uv=False)
    rcond = sv[-1] / sv[0]
    if not rcond > RCOND_LIMIT:
        group = _dependent_group(An)
        names = ", ".join(conds[i].describe() for i in group)
        rank = int(np.sum(sv > RCOND_LIMIT * sv[0]))
        raise BoundaryConditionError(
            f"conditions cannot be met together (singular system, rank {rank} of {n}): "
            f"{names} are not independent; prescribe a value (order 0) or move one of them "
            "to another time",
            conditions=[conds[i] for i in group],
            rcond=float(rcond),
        )

    a = np.linalg.solve(An, bn)

    # Re-verify every condition, relative to the size of the terms that were summed.
    residual = An @ a - bn
    scale = np.maximum(np.abs(An) @ np.abs(a), np.abs(bn))
    scale = np.where(scale > 0, scale, 1.0)
    bad = np.flatnonzero(np.abs(residual) > RESIDUAL_RTOL * scale)
    if bad.size:
        i = int(bad[np.argmax(np.abs(residual[bad]) / scale[bad])])
        raise BoundaryConditionError(
            f"condition {conds[i].describe()} not met after solving (relative residual "
            f"{abs(residual[i]) / scale[i]:.1e} > {RESIDUAL_RTOL:.0e}); the conditions are "
            "too ill-conditioned, spread their times or lower the degree",
            condition=conds[i],
            residual=float(residual[i]),
        )
    return Polynomial(a, (t_start, t_end))
