"""Two-segment B-spline timing law ``s(t)``, joined C3 at the crossing instant.

Segment 1 covers ``[0, ts]`` and segment 2 ``[ts, tf]``; each is a clamped B-spline of
degree ``p`` in its normalised time ``tau = (t - t_start) / T`` with uniform knots, so
the crossing is always at the joint, wherever ``ts`` is (a decision variable for free
crossing time and minimum time). Derivatives in time: ``d^k s / dt^k = s^(k)(tau) / T^k``.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

__all__ = [
    "clamped_knots",
    "basis",
    "gauss_nodes",
    "TwoSegmentSpline",
    "TwoSegmentLaw",
    "TwoSegmentMotion",
]


def clamped_knots(n_intervals: int, degree: int) -> np.ndarray:
    """Knots of a clamped uniform B-spline on [0, 1]."""
    inner = np.linspace(0.0, 1.0, n_intervals + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def basis(n_intervals: int, degree: int, tau: np.ndarray, order: int) -> np.ndarray:
    """(len(tau), n_intervals + degree) matrix of ``order``-th tau-derivatives of the basis."""
    k = clamped_knots(n_intervals, degree)
    nb = n_intervals + degree
    spl = BSpline(k, np.eye(nb), degree, extrapolate=True)
    if order:
        spl = spl.derivative(order)
    return np.atleast_2d(spl(np.clip(np.asarray(tau, float), 0.0, 1.0)))


def gauss_nodes(n_intervals: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes of ``n_intervals`` uniform intervals of [0, 1].

    Returns:
        ``(tau, w, interval)``: (n m,) nodes in normalised time, their quadrature weights
        (summing to 1) and the index of each node's interval.
    """
    x, w = np.polynomial.legendre.leggauss(m)
    x, w = 0.5 * (x + 1), 0.5 * w
    k = np.arange(n_intervals)[:, None]
    tau = ((k + x[None, :]) / n_intervals).ravel()
    return tau, np.tile(w / n_intervals, n_intervals), np.repeat(np.arange(n_intervals), m)


class TwoSegmentSpline:
    """Two clamped B-splines in time joined at ``ts``: a law ``s(t)`` or a motion ``x(t)``.

    ``spline(t, order)`` (order 0..3) is ``d^order / dt^order`` at ``t`` (scalar or (N,)
    array): for scalar control points (a timing law) a float or (N,), for (nb, nt)
    control points (a task motion) (nt,) or (N, nt).

    Attributes:
        ts, tf: crossing (junction) and final instants [s].
        c1, c2: control points of the segments, (n_i + degree,) or (n_i + degree, nt).
        n1, n2, degree: intervals per segment, spline degree.
    """

    def __init__(self, c1, c2, n1: int, n2: int, degree: int, ts: float, tf: float):
        self.c1, self.c2 = np.asarray(c1, float), np.asarray(c2, float)
        self.n1, self.n2, self.degree = n1, n2, degree
        self.ts, self.tf = float(ts), float(tf)
        self._s1 = BSpline(clamped_knots(n1, degree), self.c1, degree)
        self._s2 = BSpline(clamped_knots(n2, degree), self.c2, degree)
        self._d1 = [self._s1] + [self._s1.derivative(k) for k in (1, 2, 3)]
        self._d2 = [self._s2] + [self._s2.derivative(k) for k in (1, 2, 3)]

    def __call__(self, t, order: int = 0):
        """``d^order / dt^order`` at ``t`` [per s^order]."""
        t_arr = np.asarray(t, float)
        scalar = t_arr.ndim == 0
        t_arr = np.atleast_1d(t_arr)
        T1, T2 = self.ts, self.tf - self.ts
        out = np.empty(t_arr.shape + self.c1.shape[1:])
        first = t_arr <= self.ts
        u1 = np.clip(t_arr[first] / T1, 0.0, 1.0)
        u2 = np.clip((t_arr[~first] - self.ts) / T2, 0.0, 1.0)
        out[first] = self._d1[order](u1) / T1**order
        out[~first] = self._d2[order](u2) / T2**order
        if scalar:
            return float(out[0]) if out.ndim == 1 else out[0]
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(degree={self.degree}, intervals=({self.n1}, {self.n2}), "
            f"ts={self.ts:.6g}, tf={self.tf:.6g})"
        )


TwoSegmentLaw = TwoSegmentSpline
"""The timing law ``s(t)`` of the fixed-path NLP (scalar control points)."""
TwoSegmentMotion = TwoSegmentSpline
"""The task motion ``x(t)`` of the free-path NLP ((nb, nt) control points)."""
