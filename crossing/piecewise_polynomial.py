"""Piecewise polynomials: :class:`~crossing.polynomial.Polynomial` segments joined end to end.

A :class:`PiecewisePolynomial` holds contiguous, increasing segments (each one a
:class:`~crossing.polynomial.Polynomial` with its own normalised time) and evaluates the
segment in force at each time; :meth:`PiecewisePolynomial.jumps_at` and
:meth:`PiecewisePolynomial.continuity_at` report how smoothly the pieces join.
:func:`fit_piecewise` fits every segment to its own boundary conditions with
:func:`~crossing.polynomial.fit_polynomial` and joins them; continuity at a breakpoint is
whatever the conditions impose there (e.g. the thesis's two-piece crossing law,
:func:`crossing.timing.piecewise_crossing_law`).

This module builds on :mod:`crossing.polynomial` (the single polynomial and its fit), which
never imports it back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from crossing.errors import BoundaryConditionError
from crossing.polynomial import Condition, Polynomial, fit_polynomial

__all__ = ["PiecewisePolynomial", "fit_piecewise"]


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
