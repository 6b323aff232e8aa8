"""MuJoCo as an independent reference for model-file robots (test helper, not a test).

:class:`MuJoCoTwin` reads the same MJCF file with MuJoCo (``mujoco`` is a test-only
dependency) and maps a configuration of the toolkit's Pinocchio model onto MuJoCo's, joint
by joint and by name: a ball joint is ``(x, y, z, w)`` in Pinocchio and ``(w, x, y, z)`` in
MuJoCo, its velocity the angular velocity in the child frame in both. It gives, from
MuJoCo's own kinematics and dynamics:

- the equality-constraint residual (the closures as MuJoCo reads the ``<connect>``s);
- the actuator efforts of a joint motion: ``mj_inverse`` with the equality constraints,
  whose tree forces ``qfrc_inverse + qfrc_constraint = M qacc + bias`` are split into
  actuator efforts and rigid constraint forces ``S^T tau + J_eq^T lam`` on MuJoCo's own
  constraint Jacobian (MuJoCo's soft constraint forces are not the rigid multipliers);
- an open-loop run: MuJoCo integrates from a given state under given actuator efforts.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY


class MuJoCoTwin:
    """The MJCF file of a mechanism read by MuJoCo, with the joint map to Pinocchio's.

    Args:
        path: the MJCF file.
        mech: the toolkit's mechanism built from it (its Pinocchio model's joint names).
    """

    def __init__(self, path: str | Path, mech) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        pm = mech.model
        self.joints = []
        for j in range(1, pm.njoints):
            mj = self.model.joint(pm.names[j])
            jm = pm.joints[j]
            self.joints.append((jm.idx_q, jm.nq, jm.idx_v, jm.nv, mj.qposadr[0], mj.dofadr[0]))
        self.act = [self.model.joint(n).dofadr[0] for n in mech.actuator_names]

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """(nq_mj,) MuJoCo qpos of the Pinocchio configuration q (nq,)."""
        out = np.zeros(self.model.nq)
        for iq, nq, _iv, _nv, aq, _av in self.joints:
            if nq == 4:
                x, y, z, w = q[iq : iq + 4]
                out[aq : aq + 4] = [w, x, y, z]
            else:
                out[aq : aq + nq] = q[iq : iq + nq]
        return out

    def dofs(self, v: np.ndarray) -> np.ndarray:
        """(nv,) a Pinocchio velocity or acceleration in MuJoCo's dof order."""
        out = np.zeros(self.model.nv)
        for _iq, _nq, iv, nv, _aq, av in self.joints:
            out[av : av + nv] = v[iv : iv + nv]
        return out

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Put the Pinocchio state (q [rad, m], v) into MuJoCo and run its kinematics."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self.qpos(q)
        if v is not None:
            d.qvel[:] = self.dofs(v)
        mujoco.mj_forward(self.model, d)

    def equality_residual(self) -> float:
        """Max |violation| of the equality constraints at the current state [m]."""
        pos = self.data.efc_pos[self.data.efc_type == EQUALITY]
        return float(np.max(np.abs(pos))) if pos.size else 0.0

    def site_position(self, name: str) -> np.ndarray:
        """(3,) world position of a site [m] at the current state."""
        return self.data.site(name).xpos.copy()

    def site_rotation(self, name: str) -> np.ndarray:
        """(3, 3) world rotation of a site at the current state."""
        return self.data.site(name).xmat.reshape(3, 3).copy()

    def inverse_efforts(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Actuator efforts of the joint motion (q, v, a) from MuJoCo's inverse dynamics.

        Returns:
            (na,) efforts [N m or N] and the max residual of ``S^T tau + J^T lam`` against
            the tree forces [N m or N] (what no actuator or closure force balances).
        """
        m, d = self.model, self.data
        self.set_state(q, v)
        d.qacc[:] = self.dofs(a)
        mujoco.mj_inverse(m, d)
        tree = d.qfrc_inverse + d.qfrc_constraint  # M qacc + bias
        J = d.efc_J.reshape(d.nefc, m.nv)[d.efc_type == EQUALITY]
        S = np.zeros((len(self.act), m.nv))
        S[np.arange(len(self.act)), self.act] = 1.0
        A = np.vstack([S, J]).T
        x = np.linalg.lstsq(A, tree, rcond=None)[0]
        return x[: len(self.act)], float(np.max(np.abs(A @ x - tree)))

    def open_loop(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t0: float,
        t1: float,
        efforts: Callable[[float], np.ndarray],
        observe: Callable[[MuJoCoTwin], np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate MuJoCo from (q, v) at t0 to t1 under ``efforts(t)`` (na,).

        The efforts are held over each step at their mid-step value (second order with
        the file's RK4 integrator). Returns the times (K,) [s] and ``observe(self)`` after
        each step (K, ...).
        """
        m, d = self.model, self.data
        self.set_state(q, v)
        d.time = t0
        h = m.opt.timestep
        ts, obs = [], []
        while d.time < t1 - 1e-12:
            d.ctrl[:] = efforts(d.time + 0.5 * h)
            mujoco.mj_step(m, d)
            ts.append(d.time)
            obs.append(observe(self))
        return np.array(ts), np.array(obs)
