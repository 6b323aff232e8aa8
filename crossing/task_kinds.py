"""Task-coordinate kinds: what each kind reads from a frame (the ONE table of them).

A task coordinate reads one number from a frame's world placement:

- ``x``, ``y``, ``z``: a world component of the frame origin [m];
- ``rx``, ``ry``, ``rz``: roll, pitch, yaw of the frame rotation [rad], with
  ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (Pinocchio's ``rpy`` convention)::

      roll  = atan2(R[2, 1], R[2, 2])
      pitch = atan2(-R[2, 0], sqrt(R[0, 0]^2 + R[1, 0]^2))
      yaw   = atan2(R[1, 0], R[0, 0])

  These angles have their own singularity at pitch = +-pi/2 (gimbal lock: roll and
  yaw then turn about the same axis and their rates are undefined); keep tilting
  platforms' paths away from it. For a platform that only yaws (planar robots), yaw is
  the rotation angle about world z and its rate the angular velocity's z component.

The numeric kinematics (:class:`crossing.mechanism.ClosedLoopMechanism`) and the
symbolic twin (:mod:`crossing.nlp.symbolic`) both read this module: the formulas above
are written once, over an ``atan2``/``sqrt`` pair (numpy's or CasADi's).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

KINDS: dict[str, tuple[str, int]] = {
    "x": ("position", 0),
    "y": ("position", 1),
    "z": ("position", 2),
    "rx": ("rpy", 0),
    "ry": ("rpy", 1),
    "rz": ("rpy", 2),
}
"""kind -> (``"position"`` or ``"rpy"``, index of the world axis or of roll/pitch/yaw)."""


def is_rotation(kind: str) -> bool:
    """True for ``rx``, ``ry``, ``rz`` (an rpy angle of the frame rotation)."""
    return KINDS[kind][0] == "rpy"


def index(kind: str) -> int:
    """World axis (position kinds) or rpy index (rotation kinds) of ``kind``."""
    return KINDS[kind][1]


def rpy_angle(R: Any, i: int, atan2: Callable, sqrt: Callable) -> Any:
    """Roll (i = 0), pitch (1) or yaw (2) [rad] of the (3, 3) rotation ``R``.

    ``R`` may be a numpy array or a CasADi matrix, with the matching ``atan2``/``sqrt``.
    """
    if i == 0:
        return atan2(R[2, 1], R[2, 2])
    if i == 1:
        return atan2(-R[2, 0], sqrt(R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0]))
    return atan2(R[1, 0], R[0, 0])
