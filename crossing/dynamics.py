"""Inverse dynamics through the closure, the crossing residual and its finite limit.

The tree inverse dynamics of Pinocchio, ``RNEA(q, qd, qdd)`` (nv,), is balanced by the
actuator efforts ``tau`` (na,) and the closure forces ``lam`` (nc,)::

    RNEA(q, qd, qdd) = S^T tau + Jc^T lam   <=>   [S; Jc]^T [tau; lam] = RNEA

The matrix ``[S; Jc]^T`` is singular exactly at Type 2 singularities, with left null
vector the uncontrollable motion ``n``: a motion is consistent there only if
``n . RNEA = 0`` (the crossing condition). With ``n`` scaled so that ``t_s = Jt n`` has
unit norm, ``n . RNEA`` equals the thesis's ``t_s . W_p`` (eq. 5.11): the power of the
inertia, gravity and external loads along the uncontrollable motion.

With idle motions (a rod spinning between two ball joints), ``Jc`` carries the idle rows
``E(q)`` after the real closure rows (:class:`crossing.mechanism.ClosedLoopMechanism`):
the part of ``RNEA`` along the idle directions is taken by their multipliers (the last
``n_idle`` entries of ``closure_forces``), none by the actuators, and ``n`` (the null
vector of ``[Jc; E; S]``) has no idle component, so the crossing residual excludes them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from crossing.kinematics import MotionState, joint_acceleration, joint_velocity
from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.singularity import uncontrollable_motion

__all__ = [
    "Efforts",
    "efforts",
    "crossing_residual",
    "CrossingForm",
    "crossing_form",
    "PathCondition",
    "path_condition",
    "efforts_limit",
]


@dataclass(frozen=True)
class Efforts:
    """Actuator efforts and closure forces at one instant.

    Attributes:
        tau: (na,) actuator efforts [N m or N].
        closure_forces: (nc,) closure multipliers [N or N m]: the real closure rows', then
            the idle rows' (the efforts along the idle directions, which no actuator gives).
        method: "direct" (regular solve) or "limit" (finite limit at a crossing instant).
        balance: (nv, nv) the balance matrix ``[S; Jc]^T`` the efforts were solved with.
        rcond: reciprocal condition number of ``[S; Jc]^T`` (0 at a Type 2 singularity),
            computed (one SVD) only when read: most callers want ``tau`` alone.
    """

    tau: np.ndarray
    closure_forces: np.ndarray
    method: str = "direct"
    balance: np.ndarray | None = field(default=None, repr=False, compare=False)

    @cached_property
    def rcond(self) -> float:
        """``sigma_min / sigma_max`` of :attr:`balance` (NaN without it)."""
        if self.balance is None:
            return float("nan")
        sv = np.linalg.svd(self.balance, compute_uv=False)
        return float(sv[-1] / sv[0])


def _balance_matrix(mech: ClosedLoopMechanism, kin: KinematicState) -> np.ndarray:
    return np.vstack([mech.S, kin.closure_jacobian]).T


def efforts(mech: ClosedLoopMechanism, state: MotionState) -> Efforts:
    """Actuator efforts from the tree RNEA through the closure (regular instants).

    Near a Type 2 singularity the solve is ill-conditioned and the efforts grow like
    ``1/|t - ts|`` unless the crossing condition holds; use :func:`efforts_limit` *at*
    the crossing instant.
    """
    M = _balance_matrix(mech, state.kin)
    b = mech.rnea(state.q, state.qd, state.qdd)
    y = np.linalg.solve(M, b)
    na = mech.n_act
    return Efforts(tau=y[:na], closure_forces=y[na:], balance=M)


def crossing_residual(
    mech: ClosedLoopMechanism, kin: KinematicState, qd: np.ndarray, qdd: np.ndarray
) -> float:
    """``n . RNEA(q, qd, qdd)`` with ``|t_s| = 1``: the thesis's ``t_s . W_p`` [N or N m].

    Meaningful at a Type 2 singularity; elsewhere it is the work rate along the motion
    nearest to singular.
    """
    um = uncontrollable_motion(mech, kin)
    return float(um.n @ mech.rnea(kin.q, qd, qdd))


@dataclass(frozen=True)
class CrossingForm:
    """The crossing residual at a configuration as a polynomial in the task motion.

    ``residual(xd, xdd) = constant + linear . xdd + xd^T quadratic xd`` exactly (the
    RNEA is affine in qdd and quadratic in qd, and qd, qdd are linear in xd, xdd and
    quadratic in xd): the generalisation of thesis eqs 5.28 and 5.48.

    Attributes:
        constant: gravity and external-load term [N or N m].
        linear: (nt,) coefficients of the task accelerations.
        quadratic: (nt, nt) symmetric coefficients of the task velocity products.
        names: task coordinate names.
    """

    constant: float
    linear: np.ndarray
    quadratic: np.ndarray
    names: tuple[str, ...]

    def __call__(self, xd: np.ndarray, xdd: np.ndarray) -> float:
        """Value of the residual for task velocity ``xd`` and acceleration ``xdd``."""
        xd = np.asarray(xd, dtype=float)
        return float(self.constant + self.linear @ xdd + xd @ self.quadratic @ xd)

    def terms(self) -> list[tuple[str, float]]:
        """Named coefficients in thesis order: accelerations, constant, squares, products."""
        n = self.names
        out = [(f"{a}_dd", float(c)) for a, c in zip(n, self.linear, strict=True)]
        out.append(("1", self.constant))
        out += [(f"{a}_d^2", float(self.quadratic[i, i])) for i, a in enumerate(n)]
        for i in range(len(n)):
            for j in range(i + 1, len(n)):
                out.append((f"{n[i]}_d*{n[j]}_d", float(2 * self.quadratic[i, j])))
        return out


def crossing_form(mech: ClosedLoopMechanism, kin: KinematicState) -> CrossingForm:
    """Coefficients of the crossing residual at ``kin`` (see :class:`CrossingForm`).

    Evaluated exactly from a few RNEA calls: the residual's polynomial structure makes
    the finite combinations exact, not approximations.
    """
    nt = mech.n_task
    um = uncontrollable_motion(mech, kin)

    def r(xd, xdd):
        qd = joint_velocity(kin, xd)
        qdd = joint_acceleration(mech, kin, qd, xdd)
        return float(um.n @ mech.rnea(kin.q, qd, qdd))

    z = np.zeros(nt)
    c = r(z, z)
    E = np.eye(nt)
    lin = np.array([r(z, E[i]) - c for i in range(nt)])
    Q = np.zeros((nt, nt))
    diag = [r(E[i], z) - c for i in range(nt)]
    for i in range(nt):
        Q[i, i] = diag[i]
        for j in range(i + 1, nt):
            Q[i, j] = Q[j, i] = 0.5 * (r(E[i] + E[j], z) - c - diag[i] - diag[j])
    return CrossingForm(constant=c, linear=lin, quadratic=Q, names=tuple(mech.task_names))


@dataclass(frozen=True)
class PathCondition:
    """The crossing condition along a path x(s): ``a s_dd + b s_d^2 + c = 0``.

    Attributes:
        a: coefficient of s_dd [N m s^2 or N s^2 per unit s].
        b: coefficient of s_d^2.
        c: gravity / external-load term (0 for the horizontal five-bar).
    """

    a: float
    b: float
    c: float

    def required_acceleration(self, crossing_speed: float) -> float:
        """s_dd(ts) [1/s^2] for the crossing speed s_d(ts) [1/s]: ``-(b s_d^2 + c) / a``."""
        return -(self.b * crossing_speed**2 + self.c) / self.a


def path_condition(form: CrossingForm, dx_ds: np.ndarray, d2x_ds2: np.ndarray) -> PathCondition:
    """Reduce a :class:`CrossingForm` to a path x(s) with tangent ``dx_ds`` (nt,).

    With ``xd = x' s_d`` and ``xdd = x' s_dd + x'' s_d^2``.
    """
    a = float(form.linear @ dx_ds)
    b = float(dx_ds @ form.quadratic @ dx_ds + form.linear @ d2x_ds2)
    return PathCondition(a=a, b=b, c=form.constant)


def efforts_limit(
    mech: ClosedLoopMechanism,
    state_at: Callable[[float], MotionState],
    ts: float,
    h: float | None = None,
) -> tuple[Efforts, float]:
    """Finite limit of the efforts at a crossing instant ``ts`` of a motion.

    At ``ts`` the balance ``M y = b`` (``M = [S; Jc]^T``, ``y = [tau; lam]``) has a
    singular ``M`` with left null vector ``n``; a least-squares solve returns the
    minimum-norm ``y``, which is *not* the limit of ``y(t)`` as t -> ts. Differentiating
    ``M y = b`` once in time (L'Hopital) and projecting on ``n`` adds the missing row:
    the bordered system ``[M; n^T M'] y = [b; n^T b']`` has the limit as its unique
    solution. ``M'`` and ``b'`` are central differences along the motion.

    Args:
        mech: the mechanism.
        state_at: ``state_at(t) -> MotionState`` along the motion (continuation inside).
        ts: crossing instant [s].
        h: time step of the differences [s] (default ``1e-5 * max(1, |ts|)``).

    Returns:
        (efforts at ts with ``method="limit"``, the crossing residual ``n . RNEA`` at ts).
    """
    h = 1e-5 * max(1.0, abs(ts)) if h is None else h
    s0, sp, sm = state_at(ts), state_at(ts + h), state_at(ts - h)
    M0 = _balance_matrix(mech, s0.kin)
    b0 = mech.rnea(s0.q, s0.qd, s0.qdd)
    Mp, Mm = _balance_matrix(mech, sp.kin), _balance_matrix(mech, sm.kin)
    bp, bm = mech.rnea(sp.q, sp.qd, sp.qdd), mech.rnea(sm.q, sm.qd, sm.qdd)
    dM = (Mp - Mm) / (2 * h)
    db = (bp - bm) / (2 * h)
    um = uncontrollable_motion(mech, s0.kin)
    n = um.n
    A = np.vstack([M0, n @ dM])
    rhs = np.concatenate([b0, [n @ db]])
    y = np.linalg.lstsq(A, rhs, rcond=None)[0]
    na = mech.n_act
    eff = Efforts(tau=y[:na], closure_forces=y[na:], method="limit", balance=M0)
    return eff, float(n @ b0)
