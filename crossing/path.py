"""Geometric paths x(s) in task space, s in [0, 1] (dimensionless)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LinePath"]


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
