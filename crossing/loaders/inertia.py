"""A body's mass and inertia checked as physics, not entry by entry.

A rigid body's inertia about its centre of mass is a symmetric positive semi-definite
matrix whose principal moments ``I1 <= I2 <= I3`` satisfy the triangle inequality
``I3 <= I1 + I2`` (each moment is a sum of two of the three second moments of the mass
distribution). Products of inertia are signed, and CAD exports carry rounding noise
(1e-16 to 1e-114 in published files): every test is within :data:`REL_TOL` of the
largest moment plus :data:`ABS_TOL`. A mass of 0 is allowed for a body that carries no
inertia (the intermediate links of a 3R spherical joint); a body fixed to the world is
not checked like a moving one (its inertia never enters the dynamics). Values that are
physics but implausible for a robot (a CAD default density: 654,498 kg) are warned
about, naming the body (:func:`implausible`), not refused.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "ABS_TOL",
    "REL_TOL",
    "MASS_WARN",
    "INERTIA_WARN",
    "ModelWarning",
    "inertia_error",
    "implausible",
]

REL_TOL = 1e-9
"""Tolerance of the PSD and triangle tests, relative to the largest principal moment."""
ABS_TOL = 1e-12
"""Absolute tolerance of the same tests [kg m^2] (and of "no inertia" for a 0 mass)."""
MASS_WARN = 1e4
"""A body heavier than this [kg] is warned about (a CAD default density?)."""
INERTIA_WARN = 1e4
"""A principal moment above this [kg m^2] is warned about."""


class ModelWarning(UserWarning):
    """A model file's value that is physics but implausible (the file is still read)."""


def _matrix(six: Sequence[float]) -> np.ndarray:
    xx, yy, zz, xy, xz, yz = (float(a) for a in six)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def inertia_error(mass: float, inertia: Sequence[float]) -> str | None:
    """Why ``(mass, inertia)`` is not a rigid body's, or None if it is.

    Args:
        mass: [kg].
        inertia: (6,) about the centre of mass [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2];
            products signed as in URDF (``ixy`` is the matrix entry).

    Returns:
        The rule broken, with the numbers (to follow "robot.body.<b>.inertia: "), or None.
    """
    m = float(mass)
    six = np.asarray(inertia, dtype=float)
    if not np.isfinite(m) or six.shape != (6,) or not np.all(np.isfinite(six)):
        return "needs a finite mass and 6 finite numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]"
    if m < 0:
        return f"a mass of {m:g} kg is negative; give a mass >= 0"
    lam = np.linalg.eigvalsh(_matrix(six))  # ascending principal moments
    tol = REL_TOL * float(np.max(np.abs(lam))) + ABS_TOL
    moments = ", ".join(f"{v:.6g}" for v in lam)
    if lam[0] < -tol:
        return (
            f"is not positive semi-definite (principal moments {moments} kg m^2); the "
            "diagonal entries must dominate the products of inertia"
        )
    if lam[2] > lam[0] + lam[1] + tol:
        return (
            f"breaks the triangle inequality of principal moments ({lam[2]:.6g} > "
            f"{lam[0]:.6g} + {lam[1]:.6g} kg m^2): no mass distribution has it; each "
            "principal moment must be at most the sum of the other two"
        )
    if m == 0 and lam[2] > tol:
        return (
            f"has principal moments {moments} kg m^2 on a body of mass 0; give the body a "
            "mass or a zero inertia"
        )
    return None


def implausible(mass: float, inertia: Sequence[float], body: str = "<b>") -> str | None:
    """Why ``(mass, inertia)`` of ``body`` looks like a modelling slip, or None (a warning)."""
    lam = np.linalg.eigvalsh(_matrix(inertia))
    if mass > MASS_WARN:
        return (
            f"mass {mass:.6g} kg is above {MASS_WARN:g} kg (a CAD default density?); "
            f"check the file or set robot.body.{body}.mass"
        )
    if lam[-1] > INERTIA_WARN:
        return (
            f"principal moment {lam[-1]:.6g} kg m^2 is above {INERTIA_WARN:g} kg m^2; check the "
            f"file or set robot.body.{body}.inertia"
        )
    return None
