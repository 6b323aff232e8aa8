"""Redundant closure rows (a 6-D weld on the planar five-bar) and assembly from a start.

References: the thesis five-bar with its two independent closure rows (the same robot
solved by a second, independent mechanism), numeric Pinocchio frame placements.
"""

import numpy as np
import pinocchio as pin
import pytest
from mechanism_models import rssr

from crossing.assembly import assemble
from crossing.dynamics import efforts
from crossing.errors import AssemblyError, CrossingError
from crossing.kinematics import motion_state, solve_pose
from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate

X0 = np.array([0.02, 0.2])


def _welded(five_bar, seed=True):
    """The thesis five-bar with a massless revolute qC at C and a 6-D weld closure."""
    m = five_bar.model.copy()
    jB = m.getJointId("qB")
    cl = m.frames[m.getFrameId("C_left")].placement
    jC = m.addJoint(jB, pin.JointModelRZ(), cl, "qC")
    m.addFrame(pin.Frame("C_weld", jC, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    q = None
    if seed:
        q1, qB, q2, qD = solve_pose(five_bar, X0).q
        q = np.array([q1, qB, q2, qD, q2 + qD - q1 - qB])
    return ClosedLoopMechanism(
        name="five_bar_weld",
        model=m,
        closures=[Closure("weld", "C_weld", "C_right", ("x", "y", "z"), ("x", "y", "z"))],
        actuated=["q1", "q2"],
        tasks=[TaskCoordinate("x", "C_left", "x"), TaskCoordinate("y", "C_left", "y")],
        seed=q,
    )


@pytest.fixture(scope="module")
def welded(five_bar):
    return _welded(five_bar)


def test_six_d_closure_on_a_planar_robot_keeps_three_rows(welded):
    assert welded.n_rows == 3 and welded.n_idle == 0 and welded.mobility == 2
    kept = welded.closures[0]
    assert kept.axes == ("x", "y") and kept.rot_axes == ("z",)


def test_welded_five_bar_matches_the_thesis_robot(five_bar, welded):
    rng = np.random.default_rng(5)
    q = welded.seed
    for _ in range(4):
        x = X0 + rng.uniform(-0.03, 0.03, 2)
        xd, xdd = rng.normal(size=2) * 0.3, rng.normal(size=2)
        ref = motion_state(five_bar, x, xd, xdd)
        st = motion_state(welded, x, xd, xdd, q)
        q = st.q
        np.testing.assert_allclose(st.q[:4], ref.q, atol=1e-11)
        np.testing.assert_allclose(st.qd[:4], ref.qd, atol=1e-10)
        np.testing.assert_allclose(st.qdd[:4], ref.qdd, atol=1e-9)
        np.testing.assert_allclose(efforts(welded, st).tau, efforts(five_bar, ref).tau, atol=1e-9)


def test_redundant_rows_without_seed_ask_for_assembly(five_bar):
    mech = _welded(five_bar, seed=False)
    with pytest.raises(CrossingError, match="give the mechanism a seed"):
        solve_pose(mech, X0)
    q, rep = assemble(mech, np.zeros(mech.nq))
    mech.set_seed(q)
    r, _ = mech.declared_closure(q)
    assert np.max(np.abs(r)) < 1e-12
    # q = 0 assembles only onto a degenerate pose (both legs on the x axis): moved off
    assert rep.moved == "passive" and rep.perturbation > 0
    assert max(abs(q[0]), abs(q[2])) <= rep.perturbation  # actuators kept (perturbed start)
    assert mech.n_rows == 3 and rep.idle == 0
    assert "Type 2 indicator" in rep.describe()
    solve_pose(mech, mech.evaluate(q).task + 0.001, q)


def test_unassembled_start_of_a_ball_joint_loop():
    mech, q_ok = rssr()
    start = q_ok.copy()
    start[1:5] = [0.0, 0.0, 0.0, 1.0]  # identity quaternion: the rod points along x
    q, rep = assemble(mech, start)
    m = mech.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    gap = d.oMf[m.getFrameId("rod_end")].translation - d.oMf[m.getFrameId("rocker_tip")].translation
    assert np.max(np.abs(gap)) < 1e-12 and rep.residual < 1e-12
    assert abs(np.linalg.norm(q[1:5]) - 1) < 1e-14 and q[0] == start[0]
    assert rep.idle == 1 and np.sign(rep.type2) != 0


def test_unassemblable_start_is_refused_with_the_residual(five_bar):
    mech = _welded(five_bar, seed=False)
    m = mech.model
    for j in range(1, m.njoints):  # shrink every link: the legs cannot meet
        M = m.jointPlacements[j]
        m.jointPlacements[j] = pin.SE3(M.rotation, 0.1 * M.translation)
    mech = ClosedLoopMechanism(
        name="short",
        model=m,
        closures=mech.declared_closures,
        actuated=mech.actuated,
        tasks=mech.tasks,
    )
    with pytest.raises(AssemblyError, match=r"does not assemble.*best residual"):
        assemble(mech, np.zeros(mech.nq))


RSSR_MJCF = """<mujoco model="rssr">
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="crank" pos="0 0 0">
      <joint name="crank" type="hinge" axis="0 0 1"/>
      <inertial pos="0.05 0 0" mass="0.5" diaginertia="1e-4 4e-4 4e-4"/>
      <body name="rod" pos="0.1 0 0">
        <joint name="ball" type="ball"/>
        <inertial pos="0.1 0.1 0.02" mass="0.3" diaginertia="1e-3 1e-3 1e-5"/>
        <site name="rod_end" pos="0.05 0.2 0.05"/>
      </body>
    </body>
    <body name="rocker" pos="0.15 0.2 0.05">
      <joint name="rocker" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0.075 0" mass="0.4" diaginertia="7e-4 1e-5 7e-4"/>
      <site name="rocker_tip" pos="0 0.15 0"/>
    </body>
  </worldbody>
  <equality>
    <connect site1="rod_end" site2="rocker_tip"/>
  </equality>
  <actuator><motor joint="crank"/></actuator>
</mujoco>
"""


def test_mjcf_ball_joint_loop_assembles_from_its_qpos0(tmp_path):
    """An MJCF with a ball joint and a site-form connect, read as the loaders read it, is
    assembled from its qpos0 (not assembled) on the manifold; one idle spin is found."""
    from crossing import _pin
    from crossing.loaders.files import read_model_file

    path = tmp_path / "rssr.xml"
    path.write_text(RSSR_MJCF)
    mf = read_model_file(path)
    model = mf.model
    closures = []
    for name, _kind, j1, M1, j2, M2 in mf.closures:
        _pin.add_frame(model, f"{name}_a", j1, M1)
        _pin.add_frame(model, f"{name}_b", j2, M2)
        closures.append(Closure(name, f"{name}_a", f"{name}_b"))
    mech = ClosedLoopMechanism(
        name="rssr_mjcf",
        model=model,
        closures=closures,
        actuated=["crank"],
        tasks=[TaskCoordinate("z", "rocker_tip", "z")],
    )
    assert np.max(np.abs(mech.declared_closure(mf.qpos0)[0])) > 0.1  # qpos0 is not assembled
    q, rep = assemble(mech, mf.qpos0)
    d = model.createData()
    pin.framesForwardKinematics(model, d, q)
    gap = (
        d.oMf[model.getFrameId("connect1_a")].translation
        - d.oMf[model.getFrameId("connect1_b")].translation
    )
    assert np.max(np.abs(gap)) < 1e-12 and rep.moved == "passive"
    assert rep.idle == 1 and abs(np.linalg.norm(q[1:5]) - 1) < 1e-14
    mech.set_seed(q)
    assert mech.idle.joints == ("ball",)
