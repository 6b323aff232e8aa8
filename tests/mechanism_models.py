"""Tiny mechanisms built in Python for the tests of ball joints, idle motions, redundant
closure rows and assembly (no model file, no robot module)."""

import numpy as np
import pinocchio as pin

from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate

A_CRANK = 0.1  # crank length [m]
B_ROCKER = 0.15  # rocker length [m]
B_POINT = np.array([0.15, 0.2, 0.05])  # rocker axis point [m]


def _rod_inertia(m, length, axis=0):
    """A slender rod along local ``axis`` with its centre of mass at mid-length."""
    c = np.zeros(3)
    c[axis] = 0.5 * length
    d = np.full(3, m * length**2 / 12)
    d[axis] = 1e-4 * m * length**2  # a small axial inertia: the spin is a real motion
    return pin.Inertia(m, c, np.diag(d))


def _rssr_start(theta1, theta2):
    P1 = np.array([A_CRANK * np.cos(theta1), A_CRANK * np.sin(theta1), 0.0])
    P2 = B_POINT + B_ROCKER * np.array([0.0, np.cos(theta2), np.sin(theta2)])
    return P1, P2


def rssr(theta1=0.3, theta2=0.6, tilt=0.0, continuous=False):
    """Spatial RSSR four-bar: crank (actuated hinge about z), ball, rod, ball, rocker.

    The second ball is the closure (a point coincidence of the rod's end with the rocker
    tip); the rod spins freely about its own axis (one idle motion). Task: the roll of
    the rocker frame (the rocker turns about world x). Returns (mech, q_seed): the seed is
    assembled exactly by construction (rod length = distance of the two ball centres at
    ``theta1``, ``theta2``); ``tilt`` (rad) spins the rod about its axis in the seed.
    ``continuous``: the crank is a continuous joint (``(cos, sin)``, nq = 2).
    """
    P1, P2 = _rssr_start(theta1, theta2)
    L = float(np.linalg.norm(P2 - P1))
    m = pin.Model()
    m.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0, 0, 0]))
    crank = pin.JointModelRUBZ() if continuous else pin.JointModelRZ()
    j1 = m.addJoint(0, crank, pin.SE3.Identity(), "crank")
    m.appendBodyToJoint(j1, _rod_inertia(0.5, A_CRANK), pin.SE3.Identity())
    jb = m.addJoint(
        j1, pin.JointModelSpherical(), pin.SE3(np.eye(3), np.array([A_CRANK, 0, 0])), "ball"
    )
    m.appendBodyToJoint(jb, _rod_inertia(0.3, L), pin.SE3.Identity())
    m.addFrame(
        pin.Frame("rod_end", jb, pin.SE3(np.eye(3), np.array([L, 0, 0])), pin.FrameType.OP_FRAME)
    )
    j2 = m.addJoint(0, pin.JointModelRX(), pin.SE3(np.eye(3), B_POINT), "rocker")
    m.appendBodyToJoint(j2, _rod_inertia(0.4, B_ROCKER, axis=1), pin.SE3.Identity())
    m.addFrame(
        pin.Frame(
            "rocker_tip", j2, pin.SE3(np.eye(3), np.array([0, B_ROCKER, 0])), pin.FrameType.OP_FRAME
        )
    )
    m.addFrame(pin.Frame("rocker_frame", j2, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    # ball orientation: rod (local x) from P1 to P2, in the crank frame (Rz(theta1))
    d_world = (P2 - P1) / L
    Rc = pin.rpy.rpyToMatrix(0.0, 0.0, theta1)
    d_local = Rc.T @ d_world
    R = pin.Quaternion.FromTwoVectors(np.array([1.0, 0, 0]), d_local).matrix()
    R = R @ pin.rpy.rpyToMatrix(tilt, 0.0, 0.0)  # spin about the rod axis
    quat = pin.Quaternion(R).coeffs()  # (x, y, z, w)
    c1 = [np.cos(theta1), np.sin(theta1)] if continuous else [theta1]
    q = np.concatenate([c1, quat, [theta2]])
    mech = ClosedLoopMechanism(
        name="rssr",
        model=m,
        closures=[Closure("S2", "rod_end", "rocker_tip")],
        actuated=["crank"],
        tasks=[TaskCoordinate("roll", "rocker_frame", "rx")],
        seed=q,
    )
    return mech, q
