"""Two-segment B-spline timing law ``s(t)``, joined C3 at the crossing instant.

Segment 1 covers ``[0, ts]`` and segment 2 ``[ts, tf]``; each is a clamped B-spline of
degree ``p`` in its normalised time ``tau = (t - t_start) / T`` with uniform knots, so
the crossing is always at the joint, wherever ``ts`` is (a decision variable for free
crossing time and minimum time). Derivatives in time: ``d^k s / dt^k = s^(k)(tau) / T^k``.
"""

from __future__ import annotations

import functools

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
    """(len(tau), n_intervals + degree) matrix of ``order``-th tau-derivatives of the basis.

    Read-only: the matrices depend on the structure only (intervals, degree, the
    normalised times), so they are computed once per process and shared
    (:data:`BASIS_CACHE_SIZE` of them), e.g. by every warm re-plan of one structure.
    """
    t = np.clip(np.asarray(tau, float), 0.0, 1.0)
    return _basis(int(n_intervals), int(degree), int(order), t.shape, t.tobytes())


BASIS_CACHE_SIZE = 512
"""Basis matrices kept per process by :func:`basis` (the least recently used dropped)."""


@functools.lru_cache(maxsize=BASIS_CACHE_SIZE)
def _basis(n_intervals: int, degree: int, order: int, shape: tuple, data: bytes) -> np.ndarray:
    t = np.frombuffer(data, float).reshape(shape)
    nb = n_intervals + degree
    spl = BSpline(clamped_knots(n_intervals, degree), np.eye(nb), degree, extrapolate=True)
    if order:
        spl = spl.derivative(order)
    out = np.atleast_2d(spl(t))
    out.setflags(write=False)
    return out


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


def _piece_table(c: np.ndarray, n: int, degree: int) -> list[np.ndarray]:
    """Taylor coefficients of a clamped uniform B-spline about each interval's midpoint.

    Args:
        c: (n + degree,) or (n + degree, nt) control points.
        n: uniform intervals of [0, 1].
        degree: spline degree.

    Returns:
        ``tables[k]``: (n, degree + 1 - k, ...) coefficients of the k-th derivative (k =
        0..3) in powers of ``u - mid_j``, lowest first. Exact: each piece is a polynomial
        of ``degree``, expanded about a point inside it.
    """
    mid = (np.arange(n) + 0.5) / n
    taylor = np.stack(
        [np.tensordot(basis(n, degree, mid, m), c, axes=1) for m in range(degree + 1)], axis=1
    )  # (n, degree + 1, ...) derivatives at the midpoints (linear in c: cached bases)
    fact = np.array([float(np.prod(np.arange(1, m + 1))) for m in range(degree + 1)])
    shape = (1, degree + 1) + (1,) * (taylor.ndim - 2)
    coef = taylor / fact.reshape(shape)  # (n, degree + 1, ...) Taylor coefficients
    tables = []
    for k in range(4):
        m = np.arange(k, degree + 1)
        falling = np.array([np.prod(np.arange(j - k + 1, j + 1)) for j in m], float)
        sh = (1, m.size) + (1,) * (taylor.ndim - 2)
        tables.append(coef[:, k:] * falling.reshape(sh))
    return tables


class TwoSegmentSpline:
    """Two clamped B-splines in time joined at ``ts``: a law ``s(t)`` or a motion ``x(t)``.

    ``spline(t, order)`` (order 0..3) is ``d^order / dt^order`` at ``t`` (scalar or (N,)
    array): for scalar control points (a timing law) a float or (N,), for (nb, nt)
    control points (a task motion) (nt,) or (N, nt). Evaluated from per-interval Taylor
    tables (:func:`_piece_table`, built once): an array of times costs a few vector
    operations, a scalar a few microseconds (the core's sampler calls it per sample).

    Attributes:
        ts, tf: crossing (junction) and final instants [s].
        c1, c2: control points of the segments, (n_i + degree,) or (n_i + degree, nt).
        n1, n2, degree: intervals per segment, spline degree.
    """

    def __init__(self, c1, c2, n1: int, n2: int, degree: int, ts: float, tf: float):
        self.c1, self.c2 = np.asarray(c1, float), np.asarray(c2, float)
        self.n1, self.n2, self.degree = n1, n2, degree
        self.ts, self.tf = float(ts), float(tf)
        self._tab = (_piece_table(self.c1, n1, degree), _piece_table(self.c2, n2, degree))

    def _segment(self, seg: int, u, order: int):
        """``order``-th derivative in normalised time of segment ``seg`` at ``u`` in [0, 1]."""
        n = self.n1 if seg == 0 else self.n2
        tab = self._tab[seg][order]
        if np.ndim(u) == 0:
            j = min(int(u * n), n - 1)
            h = u - (j + 0.5) / n
            return np.power(h, np.arange(tab.shape[1])) @ tab[j]
        j = np.minimum((u * n).astype(int), n - 1)
        h = u - (j + 0.5) / n
        c = tab[j]  # (N, terms, ...)
        hh = h.reshape((-1,) + (1,) * (c.ndim - 2))
        out = c[:, -1]
        for m in range(c.shape[1] - 2, -1, -1):  # Horner
            out = out * hh + c[:, m]
        return out

    def __call__(self, t, order: int = 0):
        """``d^order / dt^order`` at ``t`` [per s^order]."""
        T1, T2 = self.ts, self.tf - self.ts
        if np.ndim(t) == 0:
            t = float(t)
            if t <= self.ts:
                v = self._segment(0, min(max(t / T1, 0.0), 1.0), order) / T1**order
            else:
                v = self._segment(1, min(max((t - self.ts) / T2, 0.0), 1.0), order) / T2**order
            return float(v) if np.ndim(v) == 0 else v
        t_arr = np.atleast_1d(np.asarray(t, float))
        out = np.empty(t_arr.shape + self.c1.shape[1:])
        first = t_arr <= self.ts
        u1 = np.clip(t_arr[first] / T1, 0.0, 1.0)
        u2 = np.clip((t_arr[~first] - self.ts) / T2, 0.0, 1.0)
        if u1.size:
            out[first] = self._segment(0, u1, order) / T1**order
        if u2.size:
            out[~first] = self._segment(1, u2, order) / T2**order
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
