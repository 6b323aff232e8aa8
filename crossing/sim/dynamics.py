"""Constrained forward dynamics of a closed-loop mechanism (the loop closures as constraints).

The tree (``q``, ``v`` of size nv) with the closures ``phi(q) = 0`` as constraints::

    M(q) a + h(q, v) + F v = S^T tau + Jc^T lam
    Jc a = -Jcdot v - 2 zeta omega Jc v - omega^2 phi(q)        (Baumgarte)

``M`` (:func:`crossing._pin.mass_matrix`: CRBA, or RNEA columns on trees not numbered
depth-first) and ``h`` (nonLinearEffects) come from Pinocchio; ``Jc``, ``phi`` and
``Jcdot v`` from the mechanism. The KKT matrix ``[M Jc^T; Jc 0]`` is regular wherever
``Jc`` has full row rank (M is positive definite), so the forward dynamics is well posed
*through* a Type 2 singularity: only the actuator-locked system ``[Jc; S]`` is singular
there. The KKT matrix is built in one place (:meth:`ClosedLoopDynamics.state`) and solved
for the accelerations under given efforts, or for their affine map in the efforts
(computed torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crossing import _pin
from crossing.errors import ProblemError
from crossing.mechanism import ClosedLoopMechanism

__all__ = [
    "ClosedLoopDynamics",
    "DynamicState",
    "actuated_inertia",
    "locked_sigma_min",
    "regularised_inertia",
]


@dataclass(frozen=True)
class DynamicState:
    """The constrained dynamics at one state (q, v).

    Attributes:
        kkt: (nv + nc, nv + nc) matrix ``[M Jc^T; Jc 0]``.
        h: (nv,) nonlinear effects plus viscous friction [N m or N].
        gamma: (nc,) closure acceleration right-hand side (drift and Baumgarte terms).
        S: (na, nv) actuation selection; kin: the mechanism's evaluation at q.
    """

    kkt: np.ndarray
    h: np.ndarray
    gamma: np.ndarray
    S: np.ndarray
    kin: object

    @property
    def nv(self) -> int:
        """Tree velocity dimension."""
        return self.h.shape[0]

    def acceleration(self, tau: np.ndarray) -> np.ndarray:
        """(nv,) joint accelerations under efforts ``tau`` (na,) [N m or N].

        Raises:
            numpy.linalg.LinAlgError: the KKT matrix is singular (``Jc`` lost rank).
        """
        rhs = np.concatenate([self.S.T @ tau - self.h, self.gamma])
        return np.linalg.solve(self.kkt, rhs)[: self.nv]

    def affine_acceleration(self) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, A)``: accelerations ``a = a0 + A tau``; a0 (nv,), A (nv, na)."""
        nv, na = self.nv, self.S.shape[0]
        rhs = np.zeros((self.kkt.shape[0], 1 + na))
        rhs[:nv, 0], rhs[nv:, 0] = -self.h, self.gamma
        rhs[:nv, 1:] = self.S.T
        sol = np.linalg.solve(self.kkt, rhs)[:nv]
        return sol[:, 0], sol[:, 1:]


class ClosedLoopDynamics:
    """Constrained forward dynamics of a :class:`ClosedLoopMechanism`.

    Args:
        mech: the mechanism.
        friction: viscous coefficient on every tree joint [N m s/rad or N s/m], >= 0.
        baumgarte: (omega [rad/s], zeta [-]) of the closure stabilisation, both >= 0.

    Raises:
        ProblemError: friction or the Baumgarte pair not finite and >= 0.
    """

    def __init__(
        self,
        mech: ClosedLoopMechanism,
        friction: float = 0.0,
        baumgarte: tuple[float, float] = (20.0, 1.0),
    ) -> None:
        if not isinstance(mech, ClosedLoopMechanism):
            raise ProblemError(
                f"dynamics: expected a ClosedLoopMechanism, got {type(mech).__name__}",
                argument="mech",
            )
        try:
            friction = float(friction)
            omega, zeta = (float(v) for v in baumgarte)
        except (TypeError, ValueError):
            raise ProblemError(
                "friction and baumgarte must be numbers (baumgarte = (omega, zeta))",
                argument="baumgarte",
                value=repr(baumgarte),
            ) from None
        for name, value in (("friction", friction), ("baumgarte", omega), ("baumgarte", zeta)):
            if not (math.isfinite(value) and value >= 0):
                raise ProblemError(f"{name} {value:g}: must be finite and >= 0", argument=name)
        self.mech = mech
        self.friction = friction
        self.omega, self.zeta = omega, zeta

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(nv, nv) tree mass matrix at ``q``, right for any joint order.

        :func:`crossing._pin.mass_matrix`: Pinocchio's CRBA is wrong on trees not numbered
        depth-first (the PAMINSA's), which made the planned efforts drive the simulated
        robot 0.12 m away from the plan; such trees get RNEA columns there.
        """
        m = self.mech
        return _pin.mass_matrix(m.model, m.data, q)

    def state(self, q: np.ndarray, v: np.ndarray) -> DynamicState:
        """The KKT system at (q (nq,), v (nv,)): built once, solved by the caller."""
        m = self.mech
        kin = m.evaluate(q)
        cdrift, _ = m.drifts(q, v)
        M = self.mass_matrix(q)
        h = _pin.nonlinear_effects(m.model, m.data, q, v) + self.friction * v
        nr = m.n_rows  # the real closure rows: idle motions are free in the dynamics
        Jc, phi, cdrift = kin.closure_jacobian[:nr], kin.closure[:nr], cdrift[:nr]
        nv, nc = M.shape[0], Jc.shape[0]
        K = np.zeros((nv + nc, nv + nc))
        K[:nv, :nv], K[:nv, nv:], K[nv:, :nv] = M, Jc.T, Jc
        gamma = -cdrift - 2 * self.zeta * self.omega * (Jc @ v) - self.omega**2 * phi
        return DynamicState(kkt=K, h=h, gamma=gamma, S=m.S, kin=kin)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(nv,) joint accelerations under actuator efforts ``tau`` (na,) [N m or N]."""
        return self.state(q, v).acceleration(tau)

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic + potential energy of the tree [J]."""
        k, p = _pin.energies(self.mech.model, self.mech.data, q, v)
        return k + p


def actuated_inertia(mech: ClosedLoopMechanism, kin) -> np.ndarray:
    """(na, na) inertia seen by the actuators at ``kin``: ``G^T M G`` [kg m^2 or kg].

    ``G`` (nv, na) maps actuated-joint velocities to all joint velocities through the
    closure (``[Jc; S] G = [0; I]``), so the kinetic energy is ``qda^T (G^T M G) qda / 2``.
    Values at the thesis start poses: docs/simulation.md.

    Raises:
        ProblemError: ``kin`` is a Type 2 singular pose (``[Jc; S]`` not invertible).
    """
    nc, na = kin.closure_jacobian.shape[0], mech.n_act
    A = np.vstack([kin.closure_jacobian, mech.S])
    rhs = np.vstack([np.zeros((nc, na)), np.eye(na)])
    try:
        G = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        raise ProblemError(
            f"{mech.name}: no actuated inertia at a Type 2 singular pose; give the gains",
            robot=mech.name,
        ) from None
    M = ClosedLoopDynamics(mech).mass_matrix(kin.q)
    return G.T @ M @ G


def regularised_inertia(mech: ClosedLoopMechanism, kin, mu: float) -> np.ndarray:
    """(na, na) actuated inertia ``G^T M G`` with ``G`` a damped solve, bounded at Type 2.

    ``A = [Jc; S]`` loses rank at a Type 2 singularity and the exact
    ``G = A^-1 [0; I]`` (:func:`actuated_inertia`) grows without bound near it (the
    actuators must then drive the uncontrollable motion). Here
    ``G = (A^T A + mu^2 I)^-1 A^T [0; I]`` (Tikhonov): the exact ``G`` to
    ``O(mu^2 / sigma_min^2)`` where the smallest singular value of ``A`` is well above
    ``mu``, bounded (by ``1 / (2 mu)`` per unit velocity) at the singularity.

    Args:
        mech: the mechanism.
        kin: its evaluation at a pose (singular or not).
        mu: the damping, > 0 (units of ``A``'s singular values).

    Returns:
        (na, na) symmetric positive semi-definite [kg m^2 or kg].
    """
    nc, na = kin.closure_jacobian.shape[0], mech.n_act
    A = np.vstack([kin.closure_jacobian, mech.S])
    rhs = np.vstack([np.zeros((nc, na)), np.eye(na)])
    G = np.linalg.solve(A.T @ A + mu**2 * np.eye(A.shape[1]), A.T @ rhs)
    M = ClosedLoopDynamics(mech).mass_matrix(kin.q)
    Ma = G.T @ M @ G
    return (Ma + Ma.T) / 2


def locked_sigma_min(mech: ClosedLoopMechanism, kin) -> float:
    """Smallest singular value of ``[Jc; S]`` at ``kin`` (0 at a Type 2 singularity)."""
    A = np.vstack([kin.closure_jacobian, mech.S])
    return float(np.linalg.svd(A, compute_uv=False)[-1])
