"""The CasADi twin on every joint kind, rotation closures and rpy tasks, held to numeric
Pinocchio at seeded random states (values, tangent Jacobians, drifts, RNEA) and to finite
differences where the numeric rows are exact only on the closure (rotation rows)."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from test_mechanism_assembly import _welded

from crossing.kinematics import joint_velocity, solve_pose
from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate
from crossing.nlp.symbolic import SymbolicMechanism, time_derivative


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


@pytest.fixture(scope="module")
def mixed():
    """A two-branch tree with RZ, continuous, ball, universal and unaligned prismatic
    joints, a 6-D weld between the branches, tasks roll, pitch, yaw of a tool frame."""
    rng = np.random.default_rng(4)
    m = pin.Model()
    m.gravity = pin.Motion(np.array([0.3, -0.2, -9.81, 0, 0, 0]))

    def place():
        return pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3)), rng.uniform(-0.2, 0.2, 3))

    def body(j):
        m.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())

    j1 = m.addJoint(0, pin.JointModelRZ(), place(), "a1")
    body(j1)
    j2 = m.addJoint(j1, pin.JointModelRUBY(), place(), "cont")
    body(j2)
    j3 = m.addJoint(j2, pin.JointModelSpherical(), place(), "ball")
    body(j3)
    m.addFrame(pin.Frame("end_a", j3, place(), pin.FrameType.OP_FRAME))
    k1 = m.addJoint(0, pin.JointModelRevoluteUnaligned(_unit([0.3, 1, 0.2])), place(), "a2")
    body(k1)
    k2 = m.addJoint(
        k1, pin.JointModelUniversal(_unit([1, 0.2, 0]), _unit([0, 0.1, 1])), place(), "uni"
    )
    body(k2)
    k3 = m.addJoint(k2, pin.JointModelPrismaticUnaligned(_unit([0.2, 0.5, 1])), place(), "slide")
    body(k3)
    m.addFrame(pin.Frame("end_b", k3, place(), pin.FrameType.OP_FRAME))
    m.addFrame(pin.Frame("tool", j3, place(), pin.FrameType.OP_FRAME))
    mech = ClosedLoopMechanism(
        name="mixed",
        model=m,
        closures=[Closure("weld", "end_a", "end_b", ("x", "y", "z"), ("x", "y", "z"))],
        actuated=["a1", "a2", "slide"],
        tasks=[
            TaskCoordinate(n, "tool", k)
            for n, k in (("roll", "rx"), ("pitch", "ry"), ("yaw", "rz"))
        ],
    )
    return mech, SymbolicMechanism(mech)


def _random_q(mech, rng):
    return pin.normalize(mech.model, rng.uniform(-1.2, 1.2, mech.nq))


def test_values_jacobians_and_rnea_at_random_states(mixed):
    mech, sm = mixed
    assert (sm.nq, sm.nv) == (11, 9)
    q = ca.SX.sym("q", mech.nq)
    Jt = ca.Function("Jt", [q], [sm.tangent_jacobian(sm.task(q), q)])
    Jc = ca.Function("Jc", [q], [sm.tangent_jacobian(sm.closure(q), q)])
    rng = np.random.default_rng(8)
    for _ in range(8):
        qv = _random_q(mech, rng)
        v, a = rng.normal(size=(2, mech.nv))
        kin = mech.evaluate(qv)
        np.testing.assert_allclose(np.array(sm.closure_fn(qv)).ravel(), kin.closure, atol=1e-10)
        np.testing.assert_allclose(np.array(sm.task_fn(qv)).ravel(), kin.task, atol=1e-10)
        np.testing.assert_allclose(np.array(Jt(qv)), kin.task_jacobian, atol=1e-10)
        np.testing.assert_allclose(np.array(Jc(qv))[:3], kin.closure_jacobian[:3], atol=1e-10)
        # rotation rows: the numeric rows are the angular velocity difference, exact only
        # on the closure; off it, central differences of the numeric values
        h = 1e-6
        fd = np.array(
            [
                (mech.evaluate(pin.integrate(mech.model, qv, h * e)).closure
                 - mech.evaluate(pin.integrate(mech.model, qv, -h * e)).closure) / (2 * h)
                for e in np.eye(mech.nv)
            ]
        ).T  # fmt: skip
        np.testing.assert_allclose(np.array(Jc(qv)), fd, atol=1e-7)
        ref = pin.rnea(mech.model, mech.model.createData(), qv, v, a)
        ours = np.array(sm.rnea_fn(qv, v, a)).ravel()
        np.testing.assert_allclose(ours, ref, atol=1e-10 * max(1.0, np.max(np.abs(ref))))


def test_task_drifts_along_the_manifold(mixed):
    mech, sm = mixed
    q, v = ca.SX.sym("q", mech.nq), ca.SX.sym("v", mech.nv)
    J = sm.tangent_jacobian(sm.task(q), q)
    drift = ca.Function("d", [q, v], [time_derivative(ca.mtimes(J, v), [(q, sm.qdot(q, v))])])
    rng = np.random.default_rng(9)
    for _ in range(6):
        qv, vv = _random_q(mech, rng), rng.normal(size=mech.nv)
        _, td = mech.drifts(qv, vv)
        np.testing.assert_allclose(np.array(drift(qv, vv)).ravel(), td, atol=1e-9)


def test_weld_rows_on_the_closure_match_numeric(five_bar):
    mech = _welded(five_bar)
    sm = SymbolicMechanism(mech)
    assert sm.nc == 3
    q, v = ca.SX.sym("q", mech.nq), ca.SX.sym("v", mech.nv)
    H = sm.tangent_jacobian(ca.vertcat(sm.closure(q), sm.task(q)), q)
    dr = time_derivative(ca.mtimes(H, v), [(q, sm.qdot(q, v))])
    f = ca.Function("f", [q, v], [H, dr])
    rng = np.random.default_rng(10)
    qs = mech.seed
    for dx in ([0.0, 0.0], [0.02, -0.01], [-0.03, 0.02]):
        kin = solve_pose(mech, mech.evaluate(mech.seed).task + np.array(dx), qs)
        vv = joint_velocity(kin, rng.normal(size=2))
        Hn, dn = (np.array(x) for x in f(kin.q, vv))
        np.testing.assert_allclose(
            Hn, np.vstack([kin.closure_jacobian, kin.task_jacobian]), atol=1e-10
        )
        cd, td = mech.drifts(kin.q, vv)
        np.testing.assert_allclose(dn.ravel(), np.concatenate([cd, td]), atol=1e-9)
