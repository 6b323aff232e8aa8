"""Singularity analysis: Type 1 / Type 2 indicators, uncontrollable motion, locus search.

With actuators locked (``S v = 0``) and the closure kept (``Jc v = 0``), the mechanism
is rigid unless the square matrix ``A2 = [Jc; S]`` (nv x nv) is singular: that is a
Type 2 (parallel) singularity; its null vector ``n`` is the joint-space uncontrollable
motion and ``t_s = Jt n`` the platform's uncontrollable twist (task coordinates).
With the platform fixed (``Jt v = 0``), ``A1 = [Jc; Jt]`` singular is a Type 1 (serial)
singularity. Idle motions (motions the closures allow with the actuators locked that move
no task coordinate, e.g. a rod spinning between two ball joints) are not Type 2
singularities: their rows ``E(q)`` are part of ``Jc`` (see
:class:`crossing.mechanism.ClosedLoopMechanism`), so ``[Jc; S]`` stays regular and ``n``
excludes them.

The indicators are signed inverse condition numbers of those matrices with
unit-normalised rows: ``sign(det A) * sigma_min(A) / sigma_max(A)``, dimensionless and in
[-1, 1]. The sign is the determinant's (a crossing shows as a sign change; it marks the
assembly mode, as the plain determinant did); the magnitude is the relative distance of
``A`` to the nearest singular matrix (Eckart-Young), which vanishes linearly across the
locus (a simple, sign-changing zero wherever ``sigma_min`` is a simple singular value)
and does not shrink with the size of the matrix. (The determinant of the row-normalised
matrix, the former scale, is the product of all nv singular values: on the PAMINSA's
31x31 ``[Jc; S]`` it is about 1e-15 everywhere, so that absolute thresholds took it for
zero; its inverse condition number is about 5e-3 away from the locus.)

Exactly on the locus the value is at the level of the SVD's rounding (``~ nv * eps``),
so tests of "on the locus" use thresholds like 1e-12. Its values along the shipped
problems' laws: docs/planning.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.roots import brentq

__all__ = [
    "type1_indicator",
    "type2_indicator",
    "type2_sign",
    "signed_rcond_batch",
    "normalised_signs",
    "signed_rcond_of",
    "type2_indicators",
    "UncontrollableMotion",
    "uncontrollable_motion",
    "find_sign_changes",
]


def _normalised(A: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(A, axis=-1)
    norms[norms == 0] = 1.0
    return A / norms[..., None]


def _signed_rcond(A: np.ndarray, sign_only: bool = False) -> float:
    """``sign(det An) * sigma_min(An) / sigma_max(An)``, ``An`` = ``A`` with unit rows.

    With ``sign_only``: ``sign(det An)`` alone (no SVD).
    """
    An = _normalised(A)
    sign, _ = np.linalg.slogdet(An)
    if sign == 0.0 or sign_only:
        return float(sign)
    sv = np.linalg.svd(An, compute_uv=False)
    if not sv[0] > 0.0:
        return 0.0
    return float(sign * sv[-1] / sv[0])


def signed_rcond_batch(A: np.ndarray) -> np.ndarray:
    """(N,) signed rcond of a stack (N, n, n) with unit rows, slogdets and SVDs batched.

    The scale of :func:`type2_indicator` (and :func:`type1_indicator`) for many matrices.
    """
    An, sign = normalised_signs(A)
    return signed_rcond_of(An, sign)


def normalised_signs(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(``An`` (N, n, n) the stack ``A`` with unit rows, ``sign(det An)`` (N,)): LUs only.

    The first half of :func:`signed_rcond_batch` (its signs, bit for bit); the second
    half, :func:`signed_rcond_of`, adds the SVDs.
    """
    An = _normalised(A)
    sign, _ = np.linalg.slogdet(An)
    return An, sign


def signed_rcond_of(An: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """(N,) ``sign * sigma_min / sigma_max`` of the unit-row stack ``An`` (N, n, n).

    ``An`` and ``sign`` from :func:`normalised_signs`; 0 where the sign is 0.
    """
    sv = np.linalg.svd(An, compute_uv=False)
    big = sv[:, 0] > 0.0
    out = np.where(big, sign * sv[:, -1] / np.where(big, sv[:, 0], 1.0), 0.0)
    out[sign == 0.0] = 0.0
    return out


def type2_matrix(mech: ClosedLoopMechanism, kin: KinematicState) -> np.ndarray:
    """(nv, nv) matrix ``[Jc; S]``: closure rows then actuated-joint selection."""
    return np.vstack([kin.closure_jacobian, mech.S])


def type2_indicator(mech: ClosedLoopMechanism, kin: KinematicState) -> float:
    """Signed Type 2 indicator in [-1, 1] (0 on the locus; see the module docstring).

    ``sign(det) * sigma_min / sigma_max`` of ``[Jc; S]`` with unit rows: the sign is the
    determinant's (the assembly mode), the magnitude the inverse condition number.
    """
    return _signed_rcond(type2_matrix(mech, kin))


def type2_sign(mech: ClosedLoopMechanism, kin: KinematicState) -> float:
    """The sign (-1, 0 or 1) of :func:`type2_indicator` without its SVD (one LU).

    The same ``slogdet`` of the same row-normalised matrix as the indicator, so the same
    sign bit for bit; for loops that only watch sign changes.
    """
    return _signed_rcond(type2_matrix(mech, kin), sign_only=True)


def type2_indicators(mech: ClosedLoopMechanism, kins) -> np.ndarray:
    """(N,) :func:`type2_indicator` of many states, the SVDs batched (same values)."""
    if not len(kins):
        return np.zeros(0)
    return signed_rcond_batch(np.array([type2_matrix(mech, k) for k in kins]))


def type1_indicator(mech: ClosedLoopMechanism, kin: KinematicState) -> float:
    """Signed Type 1 indicator in [-1, 1]: as :func:`type2_indicator`, of ``[Jc; Jt]``."""
    return _signed_rcond(np.vstack([kin.closure_jacobian, kin.task_jacobian]))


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


DIP_DROP = 0.5
"""A sampled local minimum of ``|f|`` whose parabola through it and its neighbours
drops below ``DIP_DROP`` times its value is searched for two roots between the samples
(:func:`find_sign_changes`)."""


def find_sign_changes(
    f: Callable[[float], float],
    grid: np.ndarray,
    values: np.ndarray | None = None,
    xtol: float = 1e-13,
) -> list[float]:
    """Roots of a scalar function, bracketed by sign changes of ``f`` over ``grid``.

    Two roots between two samples leave no sign change on the grid (a path that dips
    through the locus and back within one cell): where ``|f|`` has a sampled local
    minimum that the parabola through it and its neighbours says may reach zero
    (:data:`DIP_DROP`), ``f`` is minimised there (bounded Brent) and, if it changes sign,
    both roots are added. A dip that touches zero without changing sign (a tangency) is
    not a root.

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
    rtol = 4 * np.finfo(float).eps
    roots: list[float] = []
    for i in range(len(g) - 1):
        a, b = v[i], v[i + 1]
        if a == 0.0:
            if not roots or roots[-1] != g[i]:
                roots.append(float(g[i]))
        elif a * b < 0:
            roots.append(float(brentq(f, g[i], g[i + 1], xtol=xtol, rtol=rtol)))
    if v[-1] == 0.0 and (not roots or roots[-1] != g[-1]):
        roots.append(float(g[-1]))
    for lo, hi, sign in _dips(g, v):
        roots += _dip_roots(f, lo, hi, sign, xtol, rtol)
    return sorted(roots)


def _dips(g: np.ndarray, v: np.ndarray) -> list[tuple[float, float, float]]:
    """Brackets of the dips of ``|v|`` that may hide two roots, with the sign of ``v`` there.

    ``(g[i-1], g[i+1], sign)`` (clipped to the grid) around each sampled local minimum of
    ``|v|`` with no sign change around it whose parabola may reach zero.
    """
    n = len(g)
    if n < 3:
        return []
    h = np.abs(v)
    out = []
    for i in range(n):
        lo, hi = max(i - 1, 0), min(i + 1, n - 1)
        if v[i] == 0.0 or v[lo] * v[i] <= 0 or v[hi] * v[i] <= 0:
            continue  # a zero or a sign change: found by the brackets
        if h[i] > h[lo] or (h[i] >= h[hi] if hi > i else h[i] >= h[lo]):
            continue  # not a local minimum of |f| (of equal samples, the right one is)
        j = min(max(i - 1, 0), n - 3)  # the 3 samples the parabola goes through
        x, y = g[j : j + 3], h[j : j + 3]
        c2, c1, c0 = np.polyfit(x - x[1], y, 2)
        if c2 <= 0:
            continue
        xm = min(max(-c1 / (2 * c2), g[lo] - x[1]), g[hi] - x[1])
        if c0 + c1 * xm + c2 * xm * xm < DIP_DROP * h[i]:
            out.append((float(g[lo]), float(g[hi]), float(np.sign(v[i]))))
    return out


class _SignChangedError(Exception):
    """Raised by the dip search at the first abscissa where ``f`` changed sign."""

    def __init__(self, x: float) -> None:
        self.x = x


def _dip_roots(
    f: Callable[[float], float], lo: float, hi: float, sign: float, xtol: float, rtol: float
) -> list[float]:
    """The two roots in ``[lo, hi]`` if ``sign * f`` goes below zero there, else [].

    Bounded Brent minimisation of ``sign * f``, stopped at the first point below zero.
    """
    from scipy.optimize import minimize_scalar

    def g(x: float) -> float:
        y = sign * f(x)
        if y < 0:
            raise _SignChangedError(x)
        return y

    try:
        minimize_scalar(
            g, bounds=(lo, hi), method="bounded", options={"xatol": xtol, "maxiter": 100}
        )
    except _SignChangedError as below:
        xm = below.x
        return [
            float(brentq(f, lo, xm, xtol=xtol, rtol=rtol)),
            float(brentq(f, xm, hi, xtol=xtol, rtol=rtol)),
        ]
    return []
