"""CasADi symbolic twin of a closed-loop mechanism, generated from its Pinocchio model.

The ``pin`` wheels have no ``pinocchio.casadi``, so the free-path NLP gets its
kinematics and dynamics from this module: the tree is read once from the Pinocchio
model (:func:`crossing._pin.tree_description`: joint types and axes, placements,
inertias, frames, gravity) and walked with CasADi SX expressions, following
Pinocchio's own conventions (joint placement then joint motion ``liMi = jMi(q)``,
spatial velocities and forces in the local joint frames, gravity as the base
acceleration ``-g``). Nothing is derived by hand for a particular robot: the same
recursion serves every tree of revolute and prismatic joints, and the tests hold it to
numeric Pinocchio (RNEA, frame placements, closure and task Jacobians) at seeded
random states to 1e-10.

Shapes: ``q`` (nq,) joint positions [rad or m], ``v`` (nv,) [rad/s or m/s], ``a`` (nv,)
[rad/s^2 or m/s^2]; efforts (nv,) [N m or N]. nq == nv for these trees.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from crossing import _pin
from crossing.errors import CrossingError
from crossing.mechanism import _AXES, ClosedLoopMechanism

__all__ = ["SymbolicMechanism", "time_derivative"]


def _skew(u):
    return ca.vertcat(
        ca.horzcat(0, -u[2], u[1]),
        ca.horzcat(u[2], 0, -u[0]),
        ca.horzcat(-u[1], u[0], 0),
    )


def _joint_motion(kind: str, axis: np.ndarray, qi):
    """(R, p) of the joint transform jMi(q_i) for a revolute or prismatic joint."""
    u = ca.DM(axis)
    if kind == "R":
        K = ca.DM(np.array(_skew(axis)))
        R = ca.DM.eye(3) + ca.sin(qi) * K + (1 - ca.cos(qi)) * ca.mtimes(K, K)
        return R, ca.DM.zeros(3)
    return ca.DM.eye(3), u * qi


class SymbolicMechanism:
    """SX expressions of the tree kinematics, closures, tasks and RNEA of a mechanism.

    Attributes:
        mech: the numeric mechanism (the single source of truth).
        nq, nv, nc, nt, na: sizes (positions, velocities, closure rows, tasks, actuators).
        S: (na, nv) actuation selection matrix.
        closure_fn: ``Function(q) -> (nc,)`` closure residual [m].
        task_fn: ``Function(q) -> (nt,)`` task coordinates [m or rad].
        rnea_fn: ``Function(q, v, a) -> (nv,)`` tree inverse dynamics [N m or N].
    """

    def __init__(self, mech: ClosedLoopMechanism):
        self.mech = mech
        try:
            self.desc = _pin.tree_description(mech.model)
        except ValueError as e:
            raise CrossingError(f"{mech.name}: {e}") from None
        for c in mech.closures:
            if c.rot_axes:
                raise CrossingError(
                    f"{mech.name}: closure {c.name} constrains rotations; the symbolic twin "
                    'supports point-coincidence closures only (use nlp.path = "fixed")'
                )
        self.nq = self.nv = mech.nv
        self.nc, self.nt, self.na = mech.n_closure, mech.n_task, mech.n_act
        self.S = np.asarray(mech.S, float)
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nv)
        a = ca.SX.sym("a", self.nv)
        self.closure_fn = ca.Function("closure", [q], [self.closure(q)], ["q"], ["c"])
        self.task_fn = ca.Function("task", [q], [self.task(q)], ["q"], ["x"])
        self.rnea_fn = ca.Function(
            "rnea", [q, v, a], [self.rnea(q, v, a)], ["q", "v", "a"], ["tau"]
        )

    # kinematics ------------------------------------------------------------------
    def _local(self, q):
        """Per joint (R, p) of liMi = placement * jMi(q) in the parent joint frame."""
        out = []
        for j in self.desc["joints"]:
            Rj, pj = _joint_motion(j["kind"], j["axis"], q[j["idx_q"]])
            R0, p0 = ca.DM(j["R"]), ca.DM(j["p"])
            out.append((ca.mtimes(R0, Rj), p0 + ca.mtimes(R0, pj)))
        return out

    def placements(self, q) -> list:
        """World placements (R, p) of joints 0 (universe) .. njoints-1."""
        oM = [(ca.DM.eye(3), ca.DM.zeros(3))]
        for j, (R, p) in zip(self.desc["joints"], self._local(q), strict=True):
            Rp, pp = oM[j["parent"]]
            oM.append((ca.mtimes(Rp, R), pp + ca.mtimes(Rp, p)))
        return oM

    def frame_placement(self, q, name: str, oM=None):
        """World (R (3, 3), p (3,)) of frame ``name``."""
        parent, R, p = self.desc["frames"][name]
        oM = self.placements(q) if oM is None else oM
        Rp, pp = oM[parent]
        return ca.mtimes(Rp, ca.DM(R)), pp + ca.mtimes(Rp, ca.DM(p))

    def closure(self, q):
        """(nc,) closure residual: world components ``axes`` of ``p_a - p_b`` [m]."""
        oM = self.placements(q)
        rows = []
        for c in self.mech.closures:
            pa = self.frame_placement(q, c.frame_a, oM)[1]
            pb = self.frame_placement(q, c.frame_b, oM)[1]
            rows += [pa[_AXES[ax]] - pb[_AXES[ax]] for ax in c.axes]
        return ca.vertcat(*rows)

    def task(self, q):
        """(nt,) task coordinates, as :meth:`ClosedLoopMechanism.evaluate` reads them."""
        oM = self.placements(q)
        rows = []
        for t in self.mech.tasks:
            R, p = self.frame_placement(q, t.frame, oM)
            rows.append(ca.atan2(R[1, 0], R[0, 0]) if t.kind == "rz" else p[_AXES[t.kind]])
        return ca.vertcat(*rows)

    # dynamics ----------------------------------------------------------------------
    def rnea(self, q, v, a):
        """(nv,) RNEA(q, v, a) of the open tree (gravity included) [N m or N]."""
        joints = self.desc["joints"]
        local = self._local(q)
        g = ca.DM(self.desc["gravity"])
        # spatial motions as (linear, angular) in the local joint frame
        vel = [(ca.DM.zeros(3), ca.DM.zeros(3))]
        acc = [(-g, ca.DM.zeros(3))]
        forces = []
        for i, (j, (R, p)) in enumerate(zip(joints, local, strict=True)):
            u = ca.DM(j["axis"])
            k = j["idx_q"]
            sv = (u * v[k], ca.DM.zeros(3)) if j["kind"] == "P" else (ca.DM.zeros(3), u * v[k])
            sa = (u * a[k], ca.DM.zeros(3)) if j["kind"] == "P" else (ca.DM.zeros(3), u * a[k])
            vl, wl = vel[j["parent"]]
            al, bl = acc[j["parent"]]
            # actInv of (R, p): w' = R^T w, v' = R^T (v - p x w)
            vi = (ca.mtimes(R.T, vl - ca.cross(p, wl)) + sv[0], ca.mtimes(R.T, wl) + sv[1])
            ai0 = (ca.mtimes(R.T, al - ca.cross(p, bl)), ca.mtimes(R.T, bl))
            # a_i = actInv(a_parent) + S qdd + v_i x (S qd)
            cross_l = ca.cross(vi[1], sv[0]) + ca.cross(vi[0], sv[1])
            cross_a = ca.cross(vi[1], sv[1])
            ai = (ai0[0] + sa[0] + cross_l, ai0[1] + sa[1] + cross_a)
            vel.append(vi)
            acc.append(ai)
            m, c, Ic = j["mass"], ca.DM(j["com"]), ca.DM(j["inertia"])

            def inertia_mul(x, m=m, c=c, Ic=Ic):
                fl = m * (x[0] - ca.cross(c, x[1]))
                return fl, ca.mtimes(Ic, x[1]) + ca.cross(c, fl)

            fa = inertia_mul(ai)
            hv = inertia_mul(vi)
            # f = I a + v x* (I v)
            fl = fa[0] + ca.cross(vi[1], hv[0])
            fn = fa[1] + ca.cross(vi[1], hv[1]) + ca.cross(vi[0], hv[0])
            forces.append([fl, fn])
            del i
        tau = [None] * self.nv
        for idx in range(len(joints) - 1, -1, -1):
            j = joints[idx]
            fl, fn = forces[idx]
            u = ca.DM(j["axis"])
            tau[j["idx_q"]] = ca.dot(u, fl) if j["kind"] == "P" else ca.dot(u, fn)
            par = j["parent"]
            if par > 0:
                R, p = local[idx]
                # act of (R, p) on a force: f' = R f, n' = R n + p x (R f)
                Rf = ca.mtimes(R, fl)
                forces[par - 1][0] = forces[par - 1][0] + Rf
                forces[par - 1][1] = forces[par - 1][1] + ca.mtimes(R, fn) + ca.cross(p, Rf)
        return ca.vertcat(*tau)


def time_derivative(expr, pairs):
    """d/dt of ``expr`` along a motion: sum of ``jtimes(expr, x, x_dot)`` over ``pairs``.

    Args:
        expr: SX expression of the variables in ``pairs``.
        pairs: [(x, x_dot), ...], e.g. ``[(q, qd), (qd, qdd)]``.
    """
    out = 0
    for x, xd in pairs:
        out = out + ca.jtimes(expr, x, xd)
    return out
