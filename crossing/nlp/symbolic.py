"""CasADi symbolic twin of a closed-loop mechanism, generated from its Pinocchio model.

The ``pin`` wheels have no ``pinocchio.casadi``, so the free-path NLP gets its
kinematics and dynamics from this module: the tree is read once from the Pinocchio
model (:func:`crossing._pin.tree_description`: joint types and axes, placements,
inertias, frames, gravity) and walked with CasADi SX expressions, following
Pinocchio's own conventions (joint placement then joint motion ``liMi = jMi(q)``,
spatial velocities and forces in the local joint frames, gravity as the base
acceleration ``-g``). Nothing is derived by hand for a particular robot: the same
recursion serves every tree of revolute, continuous, prismatic, ball and universal
joints, with rotation closures (6-D, weld) and rpy task kinds (:mod:`crossing.task_kinds`,
the table the numeric kinematics reads too); the tests hold it to numeric Pinocchio
(RNEA, frame placements, closure and task Jacobians) at seeded random states to 1e-10.

Shapes: ``q`` (nq,) joint positions [rad or m; quaternions (x, y, z, w) for ball
joints], ``v`` (nv,) [rad/s or m/s], ``a`` (nv,) [rad/s^2 or m/s^2]; efforts (nv,)
[N m or N]. With ball or continuous joints nq > nv: derivatives along a motion use
:meth:`SymbolicMechanism.qdot` (``time_derivative(expr, [(q, sm.qdot(q, v)), ...])``)
and Jacobians :meth:`SymbolicMechanism.tangent_jacobian`, as Pinocchio's are tangent.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from crossing import _pin, task_kinds
from crossing.errors import CrossingError
from crossing.mechanism import _AXES, ClosedLoopMechanism

__all__ = ["SymbolicMechanism", "time_derivative"]


def _skew(u):
    return ca.vertcat(
        ca.horzcat(0, -u[2], u[1]),
        ca.horzcat(u[2], 0, -u[0]),
        ca.horzcat(-u[1], u[0], 0),
    )


def _rodrigues(axis: np.ndarray, c, s):
    """Rotation about the unit ``axis`` by the angle of cosine ``c`` and sine ``s``."""
    K = ca.DM(np.array(_skew(axis)))
    return ca.DM.eye(3) + s * K + (1 - c) * ca.mtimes(K, K)


def _quat_matrix(x, y, z, w):
    """Rotation matrix of the unit quaternion ``(x, y, z, w)`` (Eigen's convention)."""
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def _log3(R):
    """(3,) rotation vector of ``R`` (Pinocchio's ``log3``), smooth at the identity.

    ``theta / sin(theta) * vee(R - R^T) / 2``, the ratio from its series in
    ``sin^2(theta)`` near the identity (so that derivatives stay finite there); valid for
    rotations below pi (closure residuals).
    """
    v = 0.5 * ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    s2 = ca.dot(v, v)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1)
    sn = ca.sqrt(ca.fmax(s2, 1e-12))
    big = ca.atan2(sn, c) / sn
    small = 1 + s2 / 6 + 3 * s2 * s2 / 40 + 5 * s2 * s2 * s2 / 112
    return ca.if_else(s2 < 1e-6, small, big) * v


def _joint_motion(j: dict, q):
    """(R, p) of the joint transform jMi(q) (rotation and translation in the joint frame)."""
    k, i = j["kind"], j["idx_q"]
    if k == "R":
        return _rodrigues(j["axis"], ca.cos(q[i]), ca.sin(q[i])), ca.DM.zeros(3)
    if k == "RUB":
        return _rodrigues(j["axis"], q[i], q[i + 1]), ca.DM.zeros(3)
    if k == "S":
        return _quat_matrix(q[i], q[i + 1], q[i + 2], q[i + 3]), ca.DM.zeros(3)
    if k == "U":
        R1 = _rodrigues(j["axis"], ca.cos(q[i]), ca.sin(q[i]))
        R2 = _rodrigues(j["axis2"], ca.cos(q[i + 1]), ca.sin(q[i + 1]))
        return ca.mtimes(R1, R2), ca.DM.zeros(3)
    return ca.DM.eye(3), ca.DM(j["axis"]) * q[i]


def _joint_velocity(j: dict, q, v, a):
    """Joint motion in the child frame: (S v, S a + c) as (linear, angular) pairs.

    ``S`` the motion subspace, ``c`` the bias acceleration (zero but for the universal
    joint, whose subspace turns with its second angle).
    """
    k, i, iv = j["kind"], j["idx_q"], j["idx_v"]
    z = ca.DM.zeros(3)
    if k == "P":
        u = ca.DM(j["axis"])
        return (u * v[iv], z), (u * a[iv], z)
    if k in ("R", "RUB"):
        u = ca.DM(j["axis"])
        return (z, u * v[iv]), (z, u * a[iv])
    if k == "S":
        w, dw = v[iv : iv + 3], a[iv : iv + 3]
        return (z, w), (z, dw)
    # universal: omega = R2^T a1 qd1 + a2 qd2 in the child frame
    a1, a2 = ca.DM(j["axis"]), ca.DM(j["axis2"])
    R2 = _rodrigues(j["axis2"], ca.cos(q[i + 1]), ca.sin(q[i + 1]))
    b1 = ca.mtimes(R2.T, a1)
    w = b1 * v[iv] + a2 * v[iv + 1]
    c = -ca.cross(a2 * v[iv + 1], b1) * v[iv]
    return (z, w), (z, b1 * a[iv] + a2 * a[iv + 1] + c)


def _joint_effort(j: dict, q, fl, fn) -> list:
    """``S^T f``: the joint's (nv_j) efforts from the force (linear fl, angular fn)."""
    k, i = j["kind"], j["idx_q"]
    if k == "P":
        return [ca.dot(ca.DM(j["axis"]), fl)]
    if k in ("R", "RUB"):
        return [ca.dot(ca.DM(j["axis"]), fn)]
    if k == "S":
        return [fn[0], fn[1], fn[2]]
    R2 = _rodrigues(j["axis2"], ca.cos(q[i + 1]), ca.sin(q[i + 1]))
    b1 = ca.mtimes(R2.T, ca.DM(j["axis"]))
    return [ca.dot(b1, fn), ca.dot(ca.DM(j["axis2"]), fn)]


class SymbolicMechanism:
    """SX expressions of the tree kinematics, closures, tasks and RNEA of a mechanism.

    Attributes:
        mech: the numeric mechanism (the single source of truth).
        nq, nv, nc, nt, na: sizes (positions, velocities, closure rows, tasks, actuators);
            ``nc`` counts the real closure rows (``mech.n_rows``), not the idle rows.
        n_idle: the mechanism's idle motions (the twin has no rows for them).
        S: (na, nv) actuation selection matrix.
        closure_fn: ``Function(q) -> (nc,)`` closure residual [m, rad].
        task_fn: ``Function(q) -> (nt,)`` task coordinates [m or rad].
        rnea_fn: ``Function(q, v, a) -> (nv,)`` tree inverse dynamics [N m or N].
    """

    def __init__(self, mech: ClosedLoopMechanism):
        self.mech = mech
        try:
            self.desc = _pin.tree_description(mech.model)
        except ValueError as e:
            raise CrossingError(f"{mech.name}: {e}") from None
        self.nq, self.nv = mech.nq, mech.nv
        self.nc, self.nt, self.na = mech.n_rows, mech.n_task, mech.n_act
        self.n_idle = mech.n_idle
        self.S = np.asarray(mech.S, float)
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nv)
        a = ca.SX.sym("a", self.nv)
        self.closure_fn = ca.Function("closure", [q], [self.closure(q)], ["q"], ["c"])
        self.task_fn = ca.Function("task", [q], [self.task(q)], ["q"], ["x"])
        self.rnea_fn = ca.Function(
            "rnea", [q, v, a], [self.rnea(q, v, a)], ["q", "v", "a"], ["tau"]
        )

    # the configuration manifold --------------------------------------------------
    def qdot(self, q, v):
        """(nq,) time derivative of the configuration for the tangent velocity ``v`` (nv,).

        ``dq/dt`` of ``integrate(q, t v)`` at t = 0: ``v`` itself for revolute and
        prismatic joints, ``(-sin, cos) w`` for a continuous joint, ``q (x) (w, 0) / 2``
        for a ball joint's quaternion.
        """
        out = [None] * self.nq
        for j in self.desc["joints"]:
            i, iv, k = j["idx_q"], j["idx_v"], j["kind"]
            if k == "RUB":
                out[i], out[i + 1] = -q[i + 1] * v[iv], q[i] * v[iv]
            elif k == "S":
                e, w, om = q[i : i + 3], q[i + 3], v[iv : iv + 3]
                de = 0.5 * (w * om + ca.cross(e, om))
                out[i : i + 3] = [de[0], de[1], de[2]]
                out[i + 3] = -0.5 * ca.dot(e, om)
            else:
                for c in range(j["nv"]):
                    out[i + c] = v[iv + c]
        return ca.vertcat(*out)

    def tangent_jacobian(self, expr, q):
        """(rows, nv) Jacobian of ``expr(q)`` along tangent velocities (Pinocchio's)."""
        v = ca.SX.sym("v_tangent", self.nv)
        return ca.jacobian(ca.jtimes(expr, q, self.qdot(q, v)), v)

    # kinematics ------------------------------------------------------------------
    def _local(self, q):
        """Per joint (R, p) of liMi = placement * jMi(q) in the parent joint frame."""
        out = []
        for j in self.desc["joints"]:
            Rj, pj = _joint_motion(j, q)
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
        """(nc,) closure residual as :meth:`ClosedLoopMechanism.evaluate` reads it [m, rad].

        World components ``axes`` of ``p_a - p_b``, then ``rot_axes`` of
        ``-R_a log3(R_a^T R_b)`` (the relative rotation in world axes).
        """
        oM = self.placements(q)
        rows = []
        for c in self.mech.closures:
            Ra, pa = self.frame_placement(q, c.frame_a, oM)
            Rb, pb = self.frame_placement(q, c.frame_b, oM)
            rows += [pa[_AXES[ax]] - pb[_AXES[ax]] for ax in c.axes]
            if c.rot_axes:
                w = ca.mtimes(Ra, _log3(ca.mtimes(Ra.T, Rb)))
                rows += [-w[_AXES[ax]] for ax in c.rot_axes]
        return ca.vertcat(*rows)

    def task(self, q):
        """(nt,) task coordinates, as :meth:`ClosedLoopMechanism.evaluate` reads them."""
        oM = self.placements(q)
        rows = []
        for t in self.mech.tasks:
            R, p = self.frame_placement(q, t.frame, oM)
            k = task_kinds.index(t.kind)
            if task_kinds.is_rotation(t.kind):
                rows.append(task_kinds.rpy_angle(R, k, ca.atan2, ca.sqrt))
            else:
                rows.append(p[k])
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
        for j, (R, p) in zip(joints, local, strict=True):
            sv, sa = _joint_velocity(j, q, v, a)
            vl, wl = vel[j["parent"]]
            al, bl = acc[j["parent"]]
            # actInv of (R, p): w' = R^T w, v' = R^T (v - p x w)
            vi = (ca.mtimes(R.T, vl - ca.cross(p, wl)) + sv[0], ca.mtimes(R.T, wl) + sv[1])
            ai0 = (ca.mtimes(R.T, al - ca.cross(p, bl)), ca.mtimes(R.T, bl))
            # a_i = actInv(a_parent) + S qdd + c + v_i x (S qd)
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
        tau = [None] * self.nv
        for idx in range(len(joints) - 1, -1, -1):
            j = joints[idx]
            fl, fn = forces[idx]
            for c, e in enumerate(_joint_effort(j, q, fl, fn)):
                tau[j["idx_v"] + c] = e
            par = j["parent"]
            if par > 0:
                R, p = local[idx]
                # act of (R, p): f' = R f, n' = R n + p x (R f)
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
