"""Poses along a motion: closure solves with continuation (the ONE place that does it).

Every sequence of task poses (a path's scan, a law's samples) is solved here, so that a
better continuation solver replaces this one function.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from crossing.errors import UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.mechanism import ClosedLoopMechanism, KinematicState

__all__ = ["path_poses"]


def path_poses(
    mech: ClosedLoopMechanism,
    X: np.ndarray,
    q0: np.ndarray | None = None,
    *,
    check_workspace: bool = True,
    labels: Callable[[int], str] | None = None,
) -> list[KinematicState]:
    """Closure solutions along the (N, nt) task poses ``X``, in order, by continuation.

    Each solve starts from a secant prediction through the two previous solutions
    (scaled by the projection of the pose step on the previous step), which usually
    needs a single Newton step; it falls back to the previous solution, then to the
    robot's analytic guess. ``q0``: (nq,) start for the first pose (else the analytic
    inverse kinematics).

    Raises:
        UnreachablePoseError: a pose has no assembly or violates a workspace limit;
            ``labels(k)`` (e.g. ``"at t = 0.3 s"``) prefixes the message.
    """
    X = np.atleast_2d(np.asarray(X, float))
    out: list[KinematicState] = []
    q_prev = q0
    for k in range(len(X)):
        guesses = []
        if k >= 2:
            d0 = X[k - 1] - X[k - 2]
            n0 = float(d0 @ d0)
            if n0 > 0.0:
                r = float(np.clip((X[k] - X[k - 1]) @ d0 / n0, -2.0, 2.0))
                guesses.append(out[-1].q + r * (out[-1].q - out[-2].q))
        guesses.append(q_prev)
        err = None
        for g in guesses:
            try:
                kin = solve_pose(mech, X[k], g, check_workspace=check_workspace)
                break
            except UnreachablePoseError as e:
                err = e
        else:
            assert err is not None
            if labels is None:
                raise err
            raise UnreachablePoseError(f"{labels(k)}: {err}", x=X[k], index=k) from None
        out.append(kin)
        q_prev = kin.q
    return out


def geometry_key(mech: ClosedLoopMechanism, path) -> tuple | None:
    """A hashable key of what a timing-independent cache along ``path`` depends on.

    The robot (name, parameters and a fingerprint of the Pinocchio model's placements,
    inertias, gravity and joint limits, so that a model edited in place is a new key)
    and the path (a :class:`~crossing.path.LinePath`'s ends). None for other paths (a
    free-path motion is not cached).
    """
    from crossing.path import LinePath

    if not isinstance(path, LinePath):
        return None
    m = mech.model
    parts = [np.asarray(m.gravity.linear, float).ravel()]
    for j in range(m.njoints):
        parts.append(np.asarray(m.jointPlacements[j].translation, float).ravel())
        parts.append(np.asarray(m.jointPlacements[j].rotation, float).ravel())
        inert = m.inertias[j]
        parts.append(np.array([inert.mass], float))
        parts.append(np.asarray(inert.lever, float).ravel())
        parts.append(np.asarray(inert.inertia, float).ravel())
    parts.append(np.asarray(m.lowerPositionLimit, float).ravel())
    parts.append(np.asarray(m.upperPositionLimit, float).ravel())
    fp = np.concatenate(parts).tobytes()
    return (
        mech.name,
        repr(sorted((str(k), repr(v)) for k, v in dict(mech.params).items())),
        hash(fp),
        fp,
        np.asarray(path.start, float).tobytes(),
        np.asarray(path.end, float).tobytes(),
    )
