"""Polynomials that meet boundary conditions (Hermite/Birkhoff interpolation), and piecewise laws.

A :class:`Polynomial` lives on an interval ``[t_start, t_end]`` of length ``h`` and is stored
as monomial coefficients ``a_k`` in the normalised time ``u = (t - t_start) / h``::

    p(t) = sum_k a_k u**k,        d^r p / dt^r = h**-r * sum_k a_k k!/(k-r)! u**(k-r).

On ``u`` in ``[0, 1]`` this basis stays well conditioned whatever the units of ``t`` (an
eighth-order law on ``[0, 100]`` s is as easy to fit as one on ``[0, 1]`` s), whereas the
absolute monomials ``t**k`` would give a Vandermonde matrix with entries up to ``100**8``.
:meth:`Polynomial.monomial_coefficients` converts to absolute-time monomials for comparison
with printed formulas.

:func:`fit_polynomial` solves the linear system of the conditions in ``u`` and then verifies
the result; every way the conditions can be unusable raises
:class:`~crossing.errors.BoundaryConditionError` with a one-line message saying what to change.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from crossing.errors import BoundaryConditionError

__all__ = [
    "Condition",
    "Polynomial",
    "PiecewisePolynomial",
    "fit_polynomial",
    "fit_piecewise",
]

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


class PiecewisePolynomial:
    """Polynomial segments joined end to end.

    Args:
        segments: :class:`Polynomial` pieces whose intervals are contiguous and increasing:
            ``segments[i].interval[1] == segments[i + 1].interval[0]``.

    Evaluation at a breakpoint uses the segment on its right, except at the last end
    ``t_end`` which belongs to the last segment. Times before the first breakpoint or after
    the last extrapolate the first or last segment.
    """

    def __init__(self, segments: Sequence[Polynomial]) -> None:
        segs = list(segments)
        if not segs:
            raise BoundaryConditionError(
                "a piecewise polynomial needs at least one segment; pass a non-empty list",
                segments=segments,
            )
        for i in range(len(segs) - 1):
            end, start = segs[i].interval[1], segs[i + 1].interval[0]
            if not math.isclose(end, start, rel_tol=1e-12, abs_tol=1e-12):
                raise BoundaryConditionError(
                    f"segment {i} ends at t = {end:g} but segment {i + 1} starts at "
                    f"t = {start:g}; make the segments contiguous",
                    index=i,
                    end=end,
                    start=start,
                )
        self._segments = tuple(segs)
        self._breaks = np.array([s.interval[0] for s in segs] + [segs[-1].interval[1]])
        self._breaks.setflags(write=False)

    @property
    def segments(self) -> tuple[Polynomial, ...]:
        """The pieces, in time order."""
        return self._segments

    @property
    def breakpoints(self) -> NDArray[np.float64]:
        """``(n_segments + 1,)`` read-only times [s]: start of each segment, then the end."""
        return self._breaks

    @property
    def interval(self) -> tuple[float, float]:
        """``(t_start, t_end)`` [s] covered by the segments."""
        return (float(self._breaks[0]), float(self._breaks[-1]))

    def segment_index(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the segment used at each time (same shape as ``t``)."""
        t_arr = np.asarray(t, dtype=float)
        idx = np.searchsorted(self._breaks, t_arr, side="right") - 1
        return np.clip(idx, 0, len(self._segments) - 1)

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64] | float:
        """Evaluate ``d^order p / dt^order`` at ``t``.

        Args:
            t: scalar or array of any shape of times [s].
            order: derivative order >= 0.

        Returns:
            Values of the same shape as ``t`` [unit of p / s**order] (a float for scalar ``t``).
        """
        t_arr = np.asarray(t, dtype=float)
        idx = self.segment_index(t_arr)
        out = np.empty(t_arr.shape)
        for i, seg in enumerate(self._segments):
            mask = idx == i
            if np.any(mask):
                out[mask] = seg(t_arr[mask], order)
        if out.ndim == 0:
            return float(out)
        return out

    def jumps_at(self, index: int, max_order: int) -> NDArray[np.float64]:
        """Right minus left derivatives at interior breakpoint ``breakpoints[index]``.

        Args:
            index: interior breakpoint index, ``1 <= index <= n_segments - 1``.
            max_order: highest derivative order compared.

        Returns:
            ``(max_order + 1,)`` jumps ``p_right^(r)(t_b) - p_left^(r)(t_b)`` [unit / s**r].
        """
        if not 1 <= index <= len(self._segments) - 1:
            raise BoundaryConditionError(
                f"breakpoint index {index} is not interior; use 1..{len(self._segments) - 1}",
                index=index,
            )
        tb = float(self._breaks[index])
        left, right = self._segments[index - 1], self._segments[index]
        return np.array([right(tb, r) - left(tb, r) for r in range(max_order + 1)])

    def continuity_at(self, t_break: float, max_order: int, rtol: float = 1e-8) -> int:
        """Highest derivative order up to which the pieces agree at an interior breakpoint.

        Derivative ``r`` agrees when ``|jump| <= rtol * max(1, |left|, |right|)``.

        Args:
            t_break: an interior breakpoint [s] (matched to ``breakpoints`` within 1e-12).
            max_order: highest order checked.
            rtol: relative tolerance of the comparison.

        Returns:
            ``k`` such that derivatives ``0..k`` agree (``max_order`` if all agree, ``-1`` if
            even the values jump): the law is ``C^k`` at ``t_break``.
        """
        matches = np.flatnonzero(np.isclose(self._breaks[1:-1], t_break, rtol=1e-12, atol=1e-12))
        if matches.size == 0:
            raise BoundaryConditionError(
                f"t = {t_break:g} is not an interior breakpoint; use one of "
                f"{self._breaks[1:-1].tolist()}",
                t_break=t_break,
            )
        index = int(matches[0]) + 1
        tb = float(self._breaks[index])
        left, right = self._segments[index - 1], self._segments[index]
        for r in range(max_order + 1):
            lv, rv = left(tb, r), right(tb, r)
            if abs(rv - lv) > rtol * max(1.0, abs(lv), abs(rv)):
                return r - 1
        return max_order

    def __repr__(self) -> str:
        return f"PiecewisePolynomial(breakpoints={self._breaks.tolist()!r})"


def fit_piecewise(
    segments: Sequence[tuple[float, float, Sequence[Condition | Sequence[float]]]],
) -> PiecewisePolynomial:
    """Fit each segment to its own conditions and join them.

    Args:
        segments: ``(t_start, t_end, conditions)`` per segment [s], contiguous and increasing;
            each segment's degree is ``len(conditions) - 1``.

    Returns:
        The :class:`PiecewisePolynomial` of the fitted segments. Continuity at breakpoints is
        whatever the conditions impose; check it with
        :meth:`PiecewisePolynomial.continuity_at`.

    Raises:
        BoundaryConditionError: no segments, a segment with ``t_end <= t_start``, a gap or
            overlap between segments, or any :func:`fit_polynomial` error (prefixed with the
            segment index).
    """
    if not segments:
        raise BoundaryConditionError(
            "no segments given; pass a list of (t_start, t_end, conditions)", segments=segments
        )
    pieces: list[Polynomial] = []
    previous_end: float | None = None
    for i, (t_start, t_end, conds) in enumerate(segments):
        t_start, t_end = float(t_start), float(t_end)
        if not t_end > t_start:
            raise BoundaryConditionError(
                f"segment {i} runs from t = {t_start:g} to t = {t_end:g}; make t_end > t_start",
                index=i,
                interval=(t_start, t_end),
            )
        if previous_end is not None and not math.isclose(
            previous_end, t_start, rel_tol=1e-12, abs_tol=1e-12
        ):
            raise BoundaryConditionError(
                f"segment {i} starts at t = {t_start:g} but segment {i - 1} ends at "
                f"t = {previous_end:g}; make the segments contiguous and increasing",
                index=i,
                start=t_start,
                previous_end=previous_end,
            )
        try:
            pieces.append(fit_polynomial(conds, interval=(t_start, t_end)))
        except BoundaryConditionError as exc:
            raise BoundaryConditionError(f"segment {i}: {exc}", **{**exc.data, "index": i}) from exc
        previous_end = t_end
    return PiecewisePolynomial(pieces)
