"""Task kinds rx, ry, rz: roll, pitch, yaw of a frame (R = Rz(yaw) Ry(pitch) Rx(roll)).

A serial wrist with tilted axes (no closure): values against pin.rpy.matrixToRpy of
Pinocchio's frame placement, Jacobian rows and drifts against finite differences along
curves of the joint space.
"""

import numpy as np
import pinocchio as pin
import pytest

from crossing import task_kinds
from crossing.mechanism import ClosedLoopMechanism, TaskCoordinate


@pytest.fixture(scope="module")
def wrist():
    m = pin.Model()
    axes = [np.array([0.2, 0.1, 1.0]), np.array([0.0, 1.0, 0.3]), np.array([1.0, -0.2, 0.1])]
    parent = 0
    for i, u in enumerate(axes):
        M = pin.SE3(pin.rpy.rpyToMatrix(0.1 * i, -0.2, 0.3), np.array([0.0, 0.05 * i, 0.1]))
        parent = m.addJoint(
            parent, pin.JointModelRevoluteUnaligned(u / np.linalg.norm(u)), M, f"j{i}"
        )
        m.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    m.addFrame(
        pin.Frame(
            "tool",
            parent,
            pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.2, -0.1), np.array([0.1, 0, 0])),
            pin.FrameType.OP_FRAME,
        )
    )
    return ClosedLoopMechanism(
        name="wrist",
        model=m,
        closures=[],
        actuated=["j0", "j1", "j2"],
        tasks=[TaskCoordinate(n, "tool", n) for n in ("rx", "ry", "rz")],
    )


def test_kinds_in_one_table():
    assert set(task_kinds.KINDS) == {"x", "y", "z", "rx", "ry", "rz"}
    assert [task_kinds.index(k) for k in ("rx", "ry", "rz")] == [0, 1, 2]


def test_rpy_values_jacobian_and_drift(wrist):
    m = wrist.model
    d = m.createData()
    fid = m.getFrameId("tool")

    def rpy(q):
        pin.framesForwardKinematics(m, d, q)
        return pin.rpy.matrixToRpy(d.oMf[fid].rotation)

    rng = np.random.default_rng(11)
    for _ in range(5):
        q = rng.uniform(-0.6, 0.6, 3)
        v = rng.normal(size=3)
        kin = wrist.evaluate(q)
        np.testing.assert_allclose(kin.task, rpy(q), atol=1e-14)
        h = 1e-5
        fd = (rpy(q + h * v) - rpy(q - h * v)) / (2 * h)
        np.testing.assert_allclose(kin.task_jacobian @ v, fd, atol=1e-9)
        _, drift = wrist.drifts(q, v)  # second derivative along q + t v (qdd = 0)
        h = 1e-4
        fd2 = (rpy(q + h * v) - 2 * rpy(q) + rpy(q - h * v)) / h**2
        np.testing.assert_allclose(drift, fd2, atol=1e-6)
