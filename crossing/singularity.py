"""Singularity analysis: Type 1 / Type 2 indicators, uncontrollable motion, locus search.

With actuators locked (``S v = 0``) and the closure kept (``Jc v = 0``), the mechanism
is rigid unless the square matrix ``A2 = [Jc; S]`` (nv x nv) is singular: that is a
Type 2 (parallel) singularity; its null vector ``n`` is the joint-space uncontrollable
motion and ``t_s = Jt n`` the platform's uncontrollable twist (task coordinates).
With the platform fixed (``Jt v = 0``), ``A1 = [Jc; Jt]`` singular is a Type 1 (serial)
singularity.

The indicators are determinants of those matrices with unit-normalised rows, so they
are signed (a crossing shows as a sign change), dimensionless and in [-1, 1].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from crossing.mechanism import ClosedLoopMechanism, KinematicState

__all__ = [
    "type1_indicator",
    "type2_indicator",
    "UncontrollableMotion",
    "uncontrollable_motion",
    "find_sign_changes",
]


def _normalised_det(A: np.ndarray) -> float:
    norms = np.linalg.norm(A, axis=1)
    norms[norms == 0] = 1.0
    return float(np.linalg.det(A / norms[:, None]))


def type2_matrix(mech: ClosedLoopMechanism, kin: KinematicState) -> np.ndarray:
    """(nv, nv) matrix ``[Jc; S]``: closure rows then actuated-joint selection."""
    return np.vstack([kin.closure_jacobian, mech.S])


def type2_indicator(mech: ClosedLoopMechanism, kin: KinematicState) -> float:
    """Signed Type 2 indicator: det of ``[Jc; S]`` with unit rows (0 on the locus)."""
    return _normalised_det(type2_matrix(mech, kin))


def type1_indicator(mech: ClosedLoopMechanism, kin: KinematicState) -> float:
    """Signed Type 1 indicator: det of ``[Jc; Jt]`` with unit rows (0 on the locus)."""
    return _normalised_det(np.vstack([kin.closure_jacobian, kin.task_jacobian]))


@dataclass(frozen=True)
class UncontrollableMotion:
    """The uncontrollable motion at (or nearest to) a Type 2 singularity.

    Attributes:
        n: (nv,) joint-space motion allowed by the closure with actuators locked, scaled
            so that the platform twist ``t_s`` has unit norm.
        t_s: (nt,) uncontrollable platform twist in task coordinates, unit norm, sign
            fixed so that its largest-magnitude component is positive.
        sigma_min: smallest singular value of the row-normalised ``[Jc; S]``
            (0 exactly on the locus), and ``sigma_ratio`` = sigma_min / sigma_second.
    """

    n: np.ndarray
    t_s: np.ndarray
    sigma_min: float
    sigma_ratio: float


def uncontrollable_motion(mech: ClosedLoopMechanism, kin: KinematicState) -> UncontrollableMotion:
    """Null vector of ``[Jc; S]`` and the matching platform twist at ``kin``."""
    A = type2_matrix(mech, kin)
    norms = np.linalg.norm(A, axis=1)
    norms[norms == 0] = 1.0
    _, sv, Vt = np.linalg.svd(A / norms[:, None])
    n = Vt[-1]
    t = kin.task_jacobian @ n
    tn = np.linalg.norm(t)
    if tn < 1e-12:
        tn = 1.0  # the motion does not move the platform (architecture singularity)
    n, t = n / tn, t / tn
    k = int(np.argmax(np.abs(t)))
    if t[k] < 0:
        n, t = -n, -t
    return UncontrollableMotion(
        n=n, t_s=t, sigma_min=float(sv[-1]), sigma_ratio=float(sv[-1] / max(sv[-2], 1e-300))
    )


def find_sign_changes(
    f: Callable[[float], float],
    grid: np.ndarray,
    values: np.ndarray | None = None,
    xtol: float = 1e-13,
) -> list[float]:
    """Roots of a scalar function, bracketed by sign changes of ``f`` over ``grid``.

    Args:
        f: the function (e.g. the Type 2 indicator along a path parameter or time).
        grid: (N,) increasing abscissae.
        values: (N,) f on grid if already known.
        xtol: absolute tolerance of Brent's method on the abscissa.

    Returns:
        The roots, increasing. Exact zeros on the grid count once.
    """
    g = np.asarray(grid, dtype=float)
    v = np.array([f(x) for x in g]) if values is None else np.asarray(values, dtype=float)
    roots: list[float] = []
    for i in range(len(g) - 1):
        a, b = v[i], v[i + 1]
        if a == 0.0:
            if not roots or roots[-1] != g[i]:
                roots.append(float(g[i]))
        elif a * b < 0:
            roots.append(float(brentq(f, g[i], g[i + 1], xtol=xtol, rtol=4 * np.finfo(float).eps)))
    if v[-1] == 0.0 and (not roots or roots[-1] != g[-1]):
        roots.append(float(g[-1]))
    return roots
