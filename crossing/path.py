"""Geometric paths x(s) in task space, s in [0, 1] (dimensionless)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["LinePath", "TimedPath", "ViaPath"]


@dataclass(frozen=True)
class LinePath:
    """Straight line ``x(s) = start + s (end - start)`` (thesis eqs 5.27 and 5.59).

    Attributes:
        start: (nt,) task pose at s = 0 [m, rad].
        end: (nt,) task pose at s = 1 [m, rad].
    """

    start: np.ndarray
    end: np.ndarray

    def __call__(self, s: float) -> np.ndarray:
        """(nt,) pose at s."""
        return self.start + s * (self.end - self.start)

    def tangent(self, s: float) -> np.ndarray:
        """(nt,) dx/ds [m or rad per unit s]."""
        return self.end - self.start

    def curvature(self, s: float) -> np.ndarray:
        """(nt,) d2x/ds2 (zero for a line)."""
        return np.zeros_like(self.start)

    def motion(self, s: float, s_d: float, s_dd: float):
        """(x, xd, xdd) for the path parameter, its rate [1/s] and acceleration [1/s^2]."""
        t1, t2 = self.tangent(s), self.curvature(s)
        return self(s), t1 * s_d, t1 * s_dd + t2 * s_d**2


@dataclass(frozen=True)
class TimedPath:
    """A task motion given in time, ``x(t)`` on ``[0, tf]``, seen as a path of ``s = t/tf``.

    The free-path NLP optimises the task motion itself; this wraps it so that the core's
    sampler (path ``x(s)`` + law ``s(t)``) serves it unchanged with the law ``s = t/tf``
    (:meth:`law`): the trajectory's ``s`` column is then the normalised time.

    Attributes:
        motion_fn: ``motion_fn(t, order) -> (nt,)``: ``d^order x / dt^order`` at ``t`` [s]
            (order 0..3) [m or rad per s^order].
        tf: duration [s].
    """

    motion_fn: Callable[[float, int], np.ndarray]
    tf: float

    @property
    def start(self) -> np.ndarray:
        """(nt,) pose at t = 0."""
        return self(0.0)

    @property
    def end(self) -> np.ndarray:
        """(nt,) pose at t = tf."""
        return self(1.0)

    def __call__(self, s: float) -> np.ndarray:
        """(nt,) pose at s = t/tf."""
        return np.asarray(self.motion_fn(s * self.tf, 0), float)

    def tangent(self, s: float) -> np.ndarray:
        """(nt,) dx/ds = tf dx/dt."""
        return self.tf * np.asarray(self.motion_fn(s * self.tf, 1), float)

    def curvature(self, s: float) -> np.ndarray:
        """(nt,) d2x/ds2 = tf^2 d2x/dt2."""
        return self.tf**2 * np.asarray(self.motion_fn(s * self.tf, 2), float)

    def motion(self, s: float, s_d: float, s_dd: float):
        """(x, xd, xdd) for the path parameter, its rate [1/s] and acceleration [1/s^2]."""
        t1, t2 = self.tangent(s), self.curvature(s)
        return self(s), t1 * s_d, t1 * s_dd + t2 * s_d**2

    def law(self, t, order: int = 0):
        """The law ``s(t) = t / tf`` (vectorised), with its derivatives."""
        t = np.asarray(t, float)
        if order == 0:
            out = t / self.tf
        elif order == 1:
            out = np.full_like(t, 1.0 / self.tf)
        else:
            out = np.zeros_like(t)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class ViaPath:
    """The parabola ``x(s)`` from ``start`` (s = 0) through ``via`` (s = 1/2) to ``end``.

    ``x(s) = start + s (end - start) + 4 s (1 - s) (via - (start + end) / 2)``: a smooth
    path through a chosen point (the free path's warm start through a locus point when
    the straight line does not cross the locus once). Vectorised in ``s``.

    Attributes:
        start: (nt,) task pose at s = 0 [m, rad].
        via: (nt,) task pose at s = 1/2 [m, rad].
        end: (nt,) task pose at s = 1 [m, rad].
    """

    start: np.ndarray
    via: np.ndarray
    end: np.ndarray

    @property
    def _bow(self) -> np.ndarray:
        return np.asarray(self.via, float) - 0.5 * (np.asarray(self.start) + self.end)

    def __call__(self, s) -> np.ndarray:
        """(nt,) pose at s ((N, nt) for an array of s)."""
        s = np.asarray(s, float)
        return (
            self.start
            + np.multiply.outer(s, self.end - self.start)
            + np.multiply.outer(4.0 * s * (1.0 - s), self._bow)
        )

    def tangent(self, s) -> np.ndarray:
        """(nt,) dx/ds [m or rad per unit s]."""
        s = np.asarray(s, float)
        return np.multiply.outer(np.ones_like(s), self.end - self.start) + np.multiply.outer(
            4.0 - 8.0 * s, self._bow
        )

    def curvature(self, s) -> np.ndarray:
        """(nt,) d2x/ds2 (constant: ``-8 (via - midpoint)``)."""
        return np.multiply.outer(np.ones_like(np.asarray(s, float)), -8.0 * self._bow)

    def motion(self, s: float, s_d: float, s_dd: float):
        """(x, xd, xdd) for the path parameter, its rate [1/s] and acceleration [1/s^2]."""
        t1, t2 = self.tangent(s), self.curvature(s)
        return self(s), t1 * s_d, t1 * s_dd + t2 * s_d**2
