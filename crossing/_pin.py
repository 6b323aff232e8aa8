"""Every call into Pinocchio goes through this module, so API drift lives in one place.

Tested with Pinocchio 4.1 (PyPI ``pin``). Frames are addressed by id; all Jacobians and
accelerations are returned in ``LOCAL_WORLD_ALIGNED`` (origin at the frame, axes of the
world), i.e. linear rows are the world velocity of the frame origin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

__all__ = [
    "pin",
    "frame_id",
    "joint_id",
    "kinematics",
    "frame_pose",
    "frame_jacobian",
    "frame_classical_acceleration",
    "rnea",
    "rnea_derivatives",
    "mass_matrix",
    "tree_is_depth_first",
    "nonlinear_effects",
    "energies",
    "integrate",
    "difference",
    "normalize",
    "neutral",
    "rpy_of",
    "rpy_jacobian_inverse",
    "rpy_jacobian_derivative",
    "joint_dofs",
]


def integrate(model: pin.Model, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(nq,) configuration reached from ``q`` (nq,) by the tangent motion ``v`` (nv,).

    ``q (+) v`` on the configuration manifold (Lie group): plain ``q + v`` for revolute
    and prismatic joints, the exponential map for ball joints (unit quaternions) and
    continuous joints (unit complex numbers).
    """
    return pin.integrate(model, np.asarray(q, float), np.asarray(v, float))


def difference(model: pin.Model, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """(nv,) tangent motion ``v`` with ``integrate(q0, v) = q1`` (``q1 (-) q0``)."""
    return pin.difference(model, np.asarray(q0, float), np.asarray(q1, float))


def normalize(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """(nq,) ``q`` with its quaternions (ball joints) and unit complex numbers normalised."""
    out = np.array(q, dtype=float)
    pin.normalize(model, out)
    return out


def neutral(model: pin.Model) -> np.ndarray:
    """(nq,) neutral configuration (zero angles, identity quaternions)."""
    return pin.neutral(model)


def joint_dofs(model: pin.Model) -> list[tuple[str, int, int, int, int, str]]:
    """(name, idx_q, nq, idx_v, nv, shortname) of every joint 1..njoints-1."""
    out = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        out.append((model.names[j], jm.idx_q, jm.nq, jm.idx_v, jm.nv, jm.shortname()))
    return out


def rpy_of(R: np.ndarray) -> np.ndarray:
    """(3,) roll, pitch, yaw [rad] of a rotation, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    return pin.rpy.matrixToRpy(np.asarray(R, float))


def rpy_jacobian_inverse(rpy: np.ndarray) -> np.ndarray:
    """(3, 3) ``Jinv`` with ``d(rpy)/dt = Jinv omega``, omega in world axes [rad/s].

    Singular at pitch = +-pi/2 (gimbal lock): entries grow like 1 / cos(pitch).
    """
    return pin.rpy.computeRpyJacobianInverse(np.asarray(rpy, float), pin.ReferenceFrame.WORLD)


def rpy_jacobian_derivative(rpy: np.ndarray, rpy_dot: np.ndarray) -> np.ndarray:
    """(3, 3) time derivative of the world rpy Jacobian (``omega = J d(rpy)/dt``)."""
    return pin.rpy.computeRpyJacobianTimeDerivative(
        np.asarray(rpy, float), np.asarray(rpy_dot, float), pin.ReferenceFrame.WORLD
    )


def frame_rotation(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(3, 3) world rotation of a frame from the joint placements (after forward kinematics)."""
    f = model.frames[fid]
    return data.oMi[f.parentJoint].rotation @ f.placement.rotation


def frame_velocity(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(6,) velocity [linear; angular] of a frame in LOCAL_WORLD_ALIGNED (after FK with v)."""
    return pin.getFrameVelocity(model, data, fid, LWA).vector.copy()


def frame_id(model: pin.Model, name: str) -> int:
    """Id of frame ``name``; raises ``KeyError`` with the known names if absent."""
    if not model.existFrame(name):
        raise KeyError(f"no frame {name!r} in model; frames: {[f.name for f in model.frames]}")
    return model.getFrameId(name)


def joint_id(model: pin.Model, name: str) -> int:
    """Id of joint ``name``; raises ``KeyError`` with the known names if absent."""
    if not model.existJointName(name):
        raise KeyError(f"no joint {name!r} in model; joints: {list(model.names)}")
    return model.getJointId(name)


def kinematics(model: pin.Model, data: pin.Data, q: np.ndarray) -> None:
    """Placements of joints and frames and the joint Jacobians at ``q`` (nq,)."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)


def frame_pose(data: pin.Data, fid: int) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,) [m], rotation (3, 3)) of a frame; needs :func:`kinematics` first."""
    M = data.oMf[fid]
    return M.translation.copy(), M.rotation.copy()


def frame_jacobian(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(6, nv) Jacobian [linear; angular] of a frame in LOCAL_WORLD_ALIGNED."""
    return pin.getFrameJacobian(model, data, fid, LWA)


def frame_classical_acceleration(
    model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> None:
    """Run forward kinematics at (q, v, a); then read accelerations with :func:`frame_acc`."""
    pin.forwardKinematics(model, data, q, v, a)


def frame_acc(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(6,) classical acceleration [linear; angular] of a frame in LOCAL_WORLD_ALIGNED."""
    return pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.copy()


def rnea(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray):
    """Tree inverse dynamics (nv,): joint efforts of the *open* tree [N m or N]."""
    return pin.rnea(model, data, q, v, a).copy()


def rnea_derivatives(model: pin.Model, data: pin.Data, q, v, a):
    """(dtau/dq, dtau/dv, dtau/da), each (nv, nv), of the tree inverse dynamics."""
    pin.computeRNEADerivatives(model, data, q, v, a)
    M = data.M.copy()
    M = np.triu(M) + np.triu(M, 1).T
    return data.dtau_dq.copy(), data.dtau_dv.copy(), M


def tree_is_depth_first(parents) -> bool:
    """Whether joints 1..n of a tree (``parents[i] < i``) are numbered depth-first.

    Depth-first (preorder) means every subtree is a contiguous range of joints: the
    parent of joint ``i`` is joint ``i - 1`` or one of its ancestors. CRBA assumes it.
    """
    p = [int(k) for k in parents]
    for i in range(2, len(p)):
        a = i - 1
        while a > p[i]:
            a = p[a]
        if a != p[i]:
            return False
    return True


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """(nv, nv) joint-space mass matrix of the tree, symmetrised, right for any joint order.

    Pinocchio's CRBA is only right when joints are numbered depth-first (pinocchio issue
    #1897): the PAMINSA tree is not (its leg joints interleave), and CRBA there misses
    entries coupling the legs to the platform (up to 0.32 kg m on ``paminsa_thesis``).
    Such trees get their columns from RNEA, ``M e_k = RNEA(q, 0, e_k) - RNEA(q, 0, 0)``
    (nv + 1 RNEA calls: ~0.17 ms for the PAMINSA's 31 joints, against 0.02 ms for CRBA).
    """
    if tree_is_depth_first(model.parents):
        M = pin.crba(model, data, q)
        return np.triu(M) + np.triu(M, 1).T
    z = np.zeros(model.nv)
    g = pin.rnea(model, data, q, z, z).copy()
    cols = [pin.rnea(model, data, q, z, e).copy() - g for e in np.eye(model.nv)]
    M = np.array(cols).T
    return 0.5 * (M + M.T)


def nonlinear_effects(model: pin.Model, data: pin.Data, q, v) -> np.ndarray:
    """(nv,) Coriolis, centrifugal and gravity efforts of the tree."""
    return pin.nonLinearEffects(model, data, q, v).copy()


def energies(model: pin.Model, data: pin.Data, q, v) -> tuple[float, float]:
    """(kinetic [J], potential [J]) energy of the tree at (q, v)."""
    kin = pin.computeKineticEnergy(model, data, q, v)
    pot = pin.computePotentialEnergy(model, data, q)
    return float(kin), float(pot)


def tree_description(model: pin.Model) -> dict:
    """The tree as plain numpy data, for code generators (:mod:`crossing.nlp.symbolic`).

    Returns:
        dict with ``joints``: one dict per joint 1..njoints-1 (``parent`` joint index,
        ``kind`` "R" (revolute), "RUB" (continuous: ``(cos, sin)``, nq = 2), "P"
        (prismatic), "S" (ball: quaternion ``(x, y, z, w)``, nq = 4, nv = 3, angular
        velocity in the child frame) or "U" (universal: ``axis`` then ``axis2``),
        ``axis`` (3,) unit vector in the joint frame, ``idx_q``, ``nq``, ``idx_v``,
        ``nv``, ``R`` (3, 3) and ``p`` (3,) of the placement in the parent joint frame
        [m], ``mass`` [kg], ``com`` (3,) [m] and ``inertia`` (3, 3) about the COM
        [kg m^2]); ``frames``: name -> (parent joint, R (3, 3), p (3,)); ``gravity``
        (3,) [m/s^2].

    Raises:
        ValueError: a joint of another type (free-flyer, planar, ...; name and type given).
    """
    axes = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}
    joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        name = jm.shortname()
        kind, axis, axis2 = None, None, None
        for pre, k in (("JointModelRUB", "RUB"), ("JointModelR", "R"), ("JointModelP", "P")):
            if kind is None and name.startswith(pre) and name[len(pre) :] in axes:
                kind, axis = k, axes[name[len(pre) :]]
        if kind is None and name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            kind = "R" if "Revolute" in name else "P"
            axis = np.asarray(jm.extract().axis, float).copy()
        if kind is None and name == "JointModelRevoluteUnboundedUnaligned":
            kind, axis = "RUB", np.asarray(jm.extract().axis, float).copy()
        if kind is None and name == "JointModelSpherical":
            kind, axis = "S", np.zeros(3)
        if kind is None and name == "JointModelUniversal":
            kind = "U"
            axis = np.asarray(jm.extract().axis1, float).copy()
            axis2 = np.asarray(jm.extract().axis2, float).copy()
        if kind is None:
            raise ValueError(
                f"joint {model.names[i]!r} is a {name}: the symbolic twin supports revolute, "
                "continuous, prismatic, ball (spherical) and universal joints"
            )
        M = model.jointPlacements[i]
        Y = model.inertias[i]
        joints.append(
            {
                "name": model.names[i],
                "parent": int(model.parents[i]),
                "kind": kind,
                "axis": axis,
                "axis2": axis2,
                "idx_q": int(jm.idx_q),
                "nq": int(jm.nq),
                "idx_v": int(jm.idx_v),
                "nv": int(jm.nv),
                "R": M.rotation.copy(),
                "p": M.translation.copy(),
                "mass": float(Y.mass),
                "com": Y.lever.copy(),
                "inertia": Y.inertia.copy(),
            }
        )
    frames = {
        f.name: (int(f.parentJoint), f.placement.rotation.copy(), f.placement.translation.copy())
        for f in model.frames
    }
    return {"joints": joints, "frames": frames, "gravity": model.gravity.linear.copy()}


def joint_torque_regressor(model: pin.Model, data: pin.Data, q, v, a) -> np.ndarray:
    """(nv, 10 (njoints - 1)) regressor ``Y`` with ``RNEA(q, v, a) = Y pi`` (any joint order).

    ``pi`` is :func:`dynamic_parameters`: 10 per body, in joint order.
    """
    return pin.computeJointTorqueRegressor(model, data, q, v, a).copy()


def dynamic_parameters(model: pin.Model) -> np.ndarray:
    """(10 (njoints - 1),) inertial parameters of the bodies, in joint order.

    Per body ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` [kg, kg m,
    kg m^2] in the joint frame, the inertia about the joint origin.
    """
    return np.concatenate(
        [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    )


# model files -------------------------------------------------------------------------


def build_mjcf(path: str) -> tuple[pin.Model, list[tuple[str, int, pin.SE3, int, pin.SE3]]]:
    """Tree and loop closures of an MJCF file (``buildModelAndConstraintsFromMJCF``).

    Returns:
        (model, closures): each closure is ``(kind, joint1, placement1, joint2,
        placement2)``, ``kind`` "connect" (3 rows, ``PointAnchorConstraintModel``) or
        "weld" (6 rows, ``FrameAnchorConstraintModel``), connects first then welds, each
        kind in file order; placements in the joint frames.

    Raises:
        RuntimeError: Pinocchio cannot read the file (its message).
    """
    model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
    out = []
    for kind, cons in (("connect", points), ("weld", frames)):
        for c in cons:
            out.append(
                (
                    kind,
                    int(c.joint1_id),
                    pin.SE3(c.joint1_placement),
                    int(c.joint2_id),
                    pin.SE3(c.joint2_placement),
                )
            )
    return model, out


def build_urdf(path: str) -> pin.Model:
    """Tree of a URDF file (fixed joints become frames), no root joint."""
    return pin.buildModelFromUrdf(str(path))


def copy_model(model: pin.Model) -> pin.Model:
    """An independent copy of ``model`` (editing one leaves the other as it was)."""
    return model.copy()


def set_gravity(model: pin.Model, g) -> None:
    """Set the gravity vector (3,) [m/s^2] of ``model``."""
    model.gravity = pin.Motion(np.concatenate([np.asarray(g, float), np.zeros(3)]))


def joint_placements(model: pin.Model, data: pin.Data, q: np.ndarray) -> list:
    """World placements (``pin.SE3``) of every joint at ``q`` (nq,)."""
    pin.forwardKinematics(model, data, q)
    return [pin.SE3(M) for M in data.oMi]


def add_frame(model: pin.Model, name: str, joint: int, placement: pin.SE3) -> int:
    """Add an operational frame on ``joint`` at ``placement`` (joint frame); its id."""
    return model.addFrame(pin.Frame(name, joint, placement, pin.FrameType.OP_FRAME))


def frame_names(model: pin.Model) -> list[str]:
    """Names of the body, operational (site) and joint frames (not the universe)."""
    return [f.name for f in model.frames if f.name != "universe"]


def frame_support(model: pin.Model, fid: int) -> list[int]:
    """Indices in v of the joints that move frame ``fid`` (root to frame; every dof)."""
    jid = model.frames[fid].parentJoint
    return [
        model.joints[j].idx_v + c
        for j in model.supports[jid]
        if j > 0
        for c in range(model.joints[j].nv)
    ]


def joint_table(model: pin.Model) -> list[tuple[str, int, float, float]]:
    """(name, idx_q, lower, upper) of every joint; limits [rad or m], +-inf if none.

    Joints with more than one position coordinate (ball joints' quaternions, continuous
    joints' unit complex numbers) have no position range: (-inf, inf).
    """
    lo, up = model.lowerPositionLimit, model.upperPositionLimit
    out = []
    for j in range(1, model.njoints):
        iq = model.joints[j].idx_q
        if model.joints[j].nq != 1:
            out.append((model.names[j], iq, -np.inf, np.inf))
            continue
        out.append((model.names[j], iq, float(lo[iq]), float(up[iq])))
    return out


def set_position_limits(model: pin.Model, lower: np.ndarray, upper: np.ndarray) -> None:
    """Set the joint position limits (nq,) [rad or m] of ``model``."""
    model.lowerPositionLimit = np.asarray(lower, float).copy()
    model.upperPositionLimit = np.asarray(upper, float).copy()


# model files (crossing.loaders) ---------------------------------------------------


def frame_in_joint(model: pin.Model, name: str) -> tuple[int, pin.SE3]:
    """(parent joint id, placement in that joint's frame) of frame ``name``."""
    f = model.frames[frame_id(model, name)]
    return int(f.parentJoint), pin.SE3(f.placement)


def frame_parent_joints(model: pin.Model) -> dict[str, int]:
    """Frame name -> id of its parent joint (0: fixed to the world), first frame of a name."""
    out: dict[str, int] = {}
    for f in model.frames:
        out.setdefault(f.name, int(f.parentJoint))
    return out


def se3(R: np.ndarray, p: np.ndarray) -> pin.SE3:
    """The rigid transform of rotation ``R`` (3, 3) and translation ``p`` (3,) [m]."""
    return pin.SE3(np.asarray(R, float), np.asarray(p, float))


def neutral_configuration(model: pin.Model) -> np.ndarray:
    """(nq,) ``pin.neutral``: zero angles, unit complex numbers and quaternions."""
    return pin.neutral(model)


def joint_coordinates(model: pin.Model) -> list[tuple[str, int, int]]:
    """(name, idx_q, nq) of every joint 1..njoints-1."""
    return [
        (model.names[j], model.joints[j].idx_q, model.joints[j].nq) for j in range(1, model.njoints)
    ]


def reduced_model(model: pin.Model, joints: list[int], q: np.ndarray) -> pin.Model:
    """``model`` with ``joints`` (ids) made fixed at their values in ``q`` (nq,) [rad, m].

    ``pin.buildReducedModel``: frames (added ones too) are kept, moved to the joint that
    now carries them; the locked joints' frames become fixed-joint frames.
    """
    return pin.buildReducedModel(model, list(joints), np.asarray(q, float))
