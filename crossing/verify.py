"""Independent re-verification of a sampled trajectory with numeric Pinocchio.

Whatever produced a trajectory (polynomial law, NLP), this recomputes from its task
motion alone (x, xd, xdd columns) the joint motion, the efforts through the closure and
the crossing residual, and compares them with what the trajectory claims.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing.dynamics import crossing_residual, efforts
from crossing.kinematics import motion_state
from crossing.mechanism import ClosedLoopMechanism
from crossing.trajectory import Trajectory

__all__ = [
    "LIMIT_KEYS",
    "LIMIT_RTOL",
    "BindingLimit",
    "LimitExcess",
    "Verification",
    "binding_limit",
    "joint_jerk",
    "limit_excesses",
    "limit_values",
    "verify_trajectory",
]

LIMIT_RTOL = 1e-4
"""The tolerance on ``limits.effort``, ``limits.velocity``, ``limits.acceleration`` and
``limits.jerk``, relative to each limit: the one place it is set. A plan whose re-sampled
peak |tau|, |qd|, |qdd| or |qddd| of an actuator exceeds
its limit by more than this fraction of it is never ``ok`` (:func:`crossing.planning.plan`
says so); within it, the plan's message names the excess and the tolerance. The
time-optimal timing re-solves with tightened bounds until its re-sampled peaks are
within it (``crossing.time_optimal.REFINE_RTOL``, the same value)."""

LIMIT_KEYS: tuple[str, ...] = (
    "limits.effort",
    "limits.velocity",
    "limits.acceleration",
    "limits.jerk",
)
"""The drive limits, in the order they are checked and reported."""


@dataclass(frozen=True)
class LimitExcess:
    """An actuator's peak over its limit.

    Attributes:
        key: one of :data:`LIMIT_KEYS`.
        actuator: the actuator's name.
        peak: the sampled peak |tau| [N m or N], |qd| [rad/s or m/s], |qdd| [rad/s^2 or
            m/s^2] or |qddd| [rad/s^3 or m/s^3].
        limit: the limit [same unit].
        relative: ``(peak - limit) / limit`` [-], > 0.
    """

    key: str
    actuator: str
    peak: float
    limit: float
    relative: float

    def describe(self) -> str:
        """``limits.effort: q1 0.3437 > 0.3435 (relative 5.8e-04)``."""
        return (
            f"{self.key}: {self.actuator} {self.peak:.4g} > {self.limit:.4g} "
            f"(relative {self.relative:.2g})"
        )


def joint_jerk(traj: Trajectory) -> np.ndarray:
    """(N, na) actuated joint jerk [rad/s^3 or m/s^3] of a sampled motion.

    The time derivative of the sampled ``qdd`` by second-order finite differences on the
    trajectory's own (possibly non-uniform) time grid (:func:`numpy.gradient`): the
    verification grid is the sample grid. A law whose acceleration jumps (the
    time-optimal law, piecewise-constant ``s_dd``) has an unbounded jerk; its sampled
    jerk is then of the order of the jump over the sample spacing, which is what a drive
    sees at that rate. Fewer than 3 samples: zeros.
    """
    qdd = np.asarray(traj.qdd, float)
    t = np.asarray(traj.t, float)
    if len(t) < 3:
        return np.zeros_like(qdd)
    return np.gradient(qdd, t, axis=0, edge_order=2)


def limit_values(traj: Trajectory) -> dict[str, np.ndarray]:
    """The sampled quantity bounded by each of :data:`LIMIT_KEYS`: key -> (N, na)."""
    return {
        "limits.effort": np.asarray(traj.tau, float),
        "limits.velocity": np.asarray(traj.qd, float),
        "limits.acceleration": np.asarray(traj.qdd, float),
        "limits.jerk": joint_jerk(traj),
    }


def _limits_of(
    effort_limit, velocity_limit, acceleration_limit, jerk_limit
) -> dict[str, np.ndarray | None]:
    return dict(
        zip(LIMIT_KEYS, (effort_limit, velocity_limit, acceleration_limit, jerk_limit), strict=True)
    )


def limit_excesses(
    traj: Trajectory,
    effort_limit: np.ndarray | None,
    velocity_limit: np.ndarray | None,
    acceleration_limit: np.ndarray | None = None,
    jerk_limit: np.ndarray | None = None,
) -> list[LimitExcess]:
    """Every actuator whose sampled peak exceeds its limit (any excess), largest first.

    Args:
        traj: the sampled motion (``tau``, ``qd``, ``qdd`` (N, na); the jerk from
            :func:`joint_jerk`).
        effort_limit: (na,) ``limits.effort`` [N m or N], or None.
        velocity_limit: (na,) ``limits.velocity`` [rad/s or m/s], or None.
        acceleration_limit: (na,) ``limits.acceleration`` [rad/s^2 or m/s^2], or None.
        jerk_limit: (na,) ``limits.jerk`` [rad/s^3 or m/s^3], or None.
    """
    lims = _limits_of(effort_limit, velocity_limit, acceleration_limit, jerk_limit)
    if all(v is None for v in lims.values()):
        return []
    vals = limit_values(traj) if jerk_limit is not None else None
    out = []
    for key, lim in lims.items():
        if lim is None:
            continue
        values = vals[key] if vals is not None else _cheap(traj, key)
        peak = np.max(np.abs(values), axis=0)
        for name, p, v in zip(traj.actuator_names, peak, np.asarray(lim, float), strict=True):
            if p > v:
                out.append(LimitExcess(key, name, float(p), float(v), float((p - v) / v)))
    return sorted(out, key=lambda e: -e.relative)


def _cheap(traj: Trajectory, key: str) -> np.ndarray:
    """The sampled values of ``key`` without the jerk's differences."""
    return np.asarray(
        {"limits.effort": traj.tau, "limits.velocity": traj.qd, "limits.acceleration": traj.qdd}[
            key
        ],
        float,
    )


@dataclass(frozen=True)
class BindingLimit:
    """The limit nearest to binding: the largest sampled peak / limit over keys, actuators.

    Attributes:
        key: one of :data:`LIMIT_KEYS`.
        actuator: the actuator's name.
        peak: its sampled peak [the limit's unit].
        limit: the limit [same unit].
        ratio: ``peak / limit`` [-] (1: the limit binds; > 1: exceeded).
    """

    key: str
    actuator: str
    peak: float
    limit: float
    ratio: float

    def describe(self) -> str:
        """``limits.effort q1: peak 0.3435 = 1 x limit``."""
        return (
            f"{self.key} {self.actuator}: peak {self.peak:.4g} = {self.ratio:.4g} x limit "
            f"{self.limit:.4g}"
        )


def binding_limit(
    traj: Trajectory,
    effort_limit: np.ndarray | None,
    velocity_limit: np.ndarray | None,
    acceleration_limit: np.ndarray | None = None,
    jerk_limit: np.ndarray | None = None,
) -> BindingLimit | None:
    """The :class:`BindingLimit` of ``traj`` under the given limits (None: no limit set).

    Args: as :func:`limit_excesses`.
    """
    lims = _limits_of(effort_limit, velocity_limit, acceleration_limit, jerk_limit)
    if all(v is None for v in lims.values()):
        return None
    vals = limit_values(traj) if jerk_limit is not None else None
    best = None
    for key, lim in lims.items():
        if lim is None:
            continue
        values = vals[key] if vals is not None else _cheap(traj, key)
        peak = np.max(np.abs(values), axis=0)
        for name, p, v in zip(traj.actuator_names, peak, np.asarray(lim, float), strict=True):
            r = float(p / v)
            if best is None or r > best.ratio:
                best = BindingLimit(key, name, float(p), float(v), r)
    return best


@dataclass(frozen=True)
class Verification:
    """Result of :func:`verify_trajectory`.

    Attributes:
        effort_rel_error: max over regular samples of |tau - tau_recomputed| / max|tau|.
        crossing_residual: |n . RNEA| at the crossing sample [N or N m] (None if none).
        closure_residual: max closure residual of the recomputed joint positions [m].
        checked: number of samples recomputed.
    """

    effort_rel_error: float
    crossing_residual: float | None
    closure_residual: float
    checked: int


def verify_trajectory(
    mech: ClosedLoopMechanism, traj: Trajectory, skip_near_crossing: float = 1e-9
) -> Verification:
    """Recompute efforts and the crossing residual of ``traj`` from its task motion.

    Samples within ``skip_near_crossing`` [s] of the crossing instant are compared only
    through the residual (the direct solve is singular there).
    """
    scale = max(float(np.max(np.abs(traj.tau))), 1e-12)
    err, clos = 0.0, 0.0
    res = None
    q = None
    tc = traj.t[traj.crossing_index] if traj.crossing_index is not None else None
    for k in range(len(traj.t)):
        st = motion_state(mech, traj.x[k], traj.xd[k], traj.xdd[k], q, check_workspace=False)
        q = st.q
        clos = max(clos, float(np.max(np.abs(st.kin.closure))) if st.kin.closure.size else 0.0)
        if tc is not None and abs(traj.t[k] - tc) <= skip_near_crossing:
            res = abs(crossing_residual(mech, st.kin, st.qd, st.qdd))
            continue
        tau = efforts(mech, st).tau
        err = max(err, float(np.max(np.abs(tau - traj.tau[k]))) / scale)
    return Verification(
        effort_rel_error=err, crossing_residual=res, closure_residual=clos, checked=len(traj.t)
    )
