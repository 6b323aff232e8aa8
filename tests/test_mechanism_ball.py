"""Ball joints (nq != nv) and an idle rod spin in a closed loop: the spatial RSSR four-bar.

References: numeric Pinocchio forward kinematics called directly, finite differences
along curves on the configuration manifold (pin.integrate), the rod axis (the spin is
about it), the virtual-power balance of the tree RNEA.
"""

import numpy as np
import pinocchio as pin
import pytest
from mechanism_models import rssr

from crossing.continuation import follow_path
from crossing.dynamics import efforts
from crossing.errors import ModelError
from crossing.kinematics import joint_acceleration, joint_velocity, motion_state, solve_pose
from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate
from crossing.singularity import type2_indicator, uncontrollable_motion


@pytest.fixture(scope="module")
def rig():
    return rssr()


def _pin_closure_task(mech, q):
    """(closure (3,), roll) from Pinocchio's frame placements, read independently."""
    m = mech.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    a = d.oMf[m.getFrameId("rod_end")].translation
    b = d.oMf[m.getFrameId("rocker_tip")].translation
    roll = pin.rpy.matrixToRpy(d.oMf[m.getFrameId("rocker_frame")].rotation)[0]
    return a - b, roll


def test_idle_spin_found_by_rank(rig):
    mech, _ = rig
    assert (mech.nq, mech.nv) == (6, 5)
    assert mech.idle.count == 1 and mech.idle.joints == ("ball",)
    assert mech.mobility == 2  # nv 5 less 3 closure rows: the crank and the spin
    N = mech.idle.basis[:, 0]
    # the spin is about the rod's own axis: local x of the ball's child frame
    np.testing.assert_allclose(np.abs(N), [0, 1, 0, 0, 0], atol=1e-12)


def test_poses_solved_on_the_manifold(rig):
    mech, q0 = rig
    q = q0
    for roll in np.linspace(0.6, 0.8, 5):
        kin = solve_pose(mech, np.array([roll]), q)
        q = kin.q
        c, r = _pin_closure_task(mech, q)
        assert np.max(np.abs(c)) < 1e-12 and abs(r - roll) < 1e-12
        assert abs(np.linalg.norm(q[1:5]) - 1.0) < 1e-14


def test_velocity_acceleration_finite_differences_and_min_norm(rig):
    mech, q0 = rig
    kin = solve_pose(mech, np.array([0.7]), q0)
    rng = np.random.default_rng(3)
    xd, xdd = rng.normal(size=1), rng.normal(size=1)
    qd = joint_velocity(kin, xd)
    qdd = joint_acceleration(mech, kin, qd, xdd)
    N = mech.idle.basis[:, 0]
    assert abs(qd @ N) < 1e-14 and abs(qdd @ N) < 1e-13  # zero idle velocity / acceleration
    h = 1e-4

    def at(t):
        return _pin_closure_task(mech, pin.integrate(mech.model, kin.q, t * qd + 0.5 * t * t * qdd))

    (cm, rm), (c0, r0), (cp, rp) = at(-h), at(0.0), at(h)
    assert abs((rp - rm) / (2 * h) - xd[0]) < 1e-7
    assert abs((rp - 2 * r0 + rm) / h**2 - xdd[0]) < 1e-5
    np.testing.assert_allclose((cp - cm) / (2 * h), 0, atol=1e-8)
    np.testing.assert_allclose((cp - 2 * c0 + cm) / h**2, 0, atol=1e-5)


def test_idle_motion_is_not_a_type2_singularity(rig):
    mech, q0 = rig
    kin = solve_pose(mech, np.array([0.7]), q0)
    real = np.vstack([kin.closure_jacobian[: mech.n_rows], mech.S])  # (4, 5)
    null = np.linalg.svd(real)[2][-1]
    np.testing.assert_allclose(abs(null @ mech.idle.basis[:, 0]), 1.0, atol=1e-9)
    assert abs(type2_indicator(mech, kin)) > 1e-3
    um = uncontrollable_motion(mech, kin)
    assert abs(um.n @ mech.idle.basis[:, 0]) < 1e-9  # n excludes the idle motion


def test_efforts_balance_virtual_power(rig):
    mech, q0 = rig
    st = motion_state(mech, np.array([0.7]), np.array([0.8]), np.array([-1.5]), q0)
    eff = efforts(mech, st)
    tau_tree = pin.rnea(mech.model, mech.model.createData(), st.q, st.qd, st.qdd)
    # any closure-compatible, idle-free virtual velocity: the actuator does the tree's power
    for xd in (np.array([1.0]), np.array([-0.3])):
        dq = joint_velocity(st.kin, xd)
        assert abs(eff.tau @ (mech.S @ dq) - tau_tree @ dq) < 1e-10


def test_continuation_along_roll(rig):
    mech, q0 = rig
    pp = follow_path(mech, lambda s: np.array([0.6 + 0.3 * s]), np.linspace(0, 1, 7), q0)
    for q, x in zip(pp.q, pp.x, strict=True):
        c, r = _pin_closure_task(mech, q)
        assert np.max(np.abs(c)) < 1e-11 and abs(r - x[0]) < 1e-12
    assert pp.type2_changes == []


def test_count_rule_names_the_idle_motion(rig):
    mech, q0 = rig
    with pytest.raises(
        ModelError, match=r"1 of them idle.*joints ball.*task coordinates are too many"
    ):
        ClosedLoopMechanism(
            name="rssr2",
            model=mech.model,
            closures=mech.declared_closures,
            actuated=["crank"],
            tasks=[
                TaskCoordinate("roll", "rocker_frame", "rx"),
                TaskCoordinate("z", "rocker_tip", "z"),
            ],
            seed=q0,
        )


def test_task_coordinate_that_cannot_move(rig):
    mech, q0 = rig
    with pytest.raises(ModelError, match=r"task coordinate x .*cannot move"):
        ClosedLoopMechanism(
            name="rssr3",
            model=mech.model,
            closures=[Closure("S2", "rod_end", "rocker_tip")],
            actuated=["crank"],
            tasks=[TaskCoordinate("x", "rocker_tip", "x")],
            seed=q0,
        )


def test_sampled_trajectory_writes_ball_joints_as_quaternion_columns(rig, tmp_path):
    from crossing.path import LinePath
    from crossing.sampling import sample_law
    from crossing.trajectory import ball_joint_columns, csv_columns, read_csv, write_csv

    mech, _ = rig

    def law(t, k):
        t = np.asarray(t, float)
        return [3 * t**2 - 2 * t**3, 6 * t - 6 * t**2, 6 - 12 * t][k]

    traj = sample_law(mech, LinePath(np.array([0.6]), np.array([0.8])), law, np.linspace(0, 1, 21))
    assert traj.ball_joints == (("ball", 1),)
    path = tmp_path / "rssr.csv"
    write_csv(traj, path)
    cols = read_csv(path)
    assert list(cols) == csv_columns(("roll",), ("crank",), ["ball"])
    assert list(cols)[-4:] == ["q_ball_qx", "q_ball_qy", "q_ball_qz", "q_ball_qw"]
    back = ball_joint_columns(cols)["ball"]
    np.testing.assert_allclose(back, traj.q_full[:, 1:5], atol=1e-11)
    # the crank column is the crank joint's q entry (idx_q 0), the roll the rocker's angle
    np.testing.assert_allclose(cols["crank"], traj.q_full[:, 0], atol=1e-11)
    np.testing.assert_allclose(cols["roll"], traj.q_full[:, 5], atol=1e-11)


def test_continuous_actuated_crank():
    """The crank as a continuous joint (nq = 2): same poses as the revolute crank."""
    cont, qc = rssr(continuous=True)
    plain, qp = rssr()
    assert (cont.nq, cont.nv) == (7, 5) and cont.idle.count == 1
    for roll in (0.62, 0.7, 0.78):
        kc = solve_pose(cont, np.array([roll]), qc)
        kp = solve_pose(plain, np.array([roll]), qp)
        qc, qp = kc.q, kp.q
        np.testing.assert_allclose(cont.actuated_positions(kc.q), kp.q[:1], atol=1e-12)
        np.testing.assert_allclose(kc.q[2:], kp.q[1:], atol=1e-12)
        assert abs(np.hypot(*kc.q[:2]) - 1) < 1e-14


def test_batched_evaluation_with_idle_rows_and_rpy_tasks_bit_for_bit(rig):
    mech, q0 = rig
    rng = np.random.default_rng(12)
    Q = np.array(
        [pin.integrate(mech.model, q0, 0.05 * rng.normal(size=mech.nv)) for _ in range(40)]
    )
    states, vals, jacs = mech.evaluate_many(Q, stacks=True)
    for q, k, v, j in zip(Q, states, vals, jacs, strict=True):
        one = mech.evaluate(q)
        assert np.array_equal(one.values, v) and np.array_equal(one.jacobian, j)
        assert np.array_equal(one.closure, k.closure) and np.array_equal(
            one.task_jacobian, k.task_jacobian
        )


def test_free_motion_integrates_on_the_manifold_and_keeps_energy(rig):
    """Unactuated RSSR under gravity, the rod spinning: RK4 on the Lie group keeps unit
    quaternions, the closure (Baumgarte) and the energy (no friction: a physics check)."""
    from crossing.sim.dynamics import ClosedLoopDynamics
    from crossing.sim.integration import integrate

    mech, q0 = rig
    dyn = ClosedLoopDynamics(mech, friction=0.0, baumgarte=(20.0, 1.0))
    v0 = joint_velocity(mech.evaluate(q0), np.array([0.5])) + 2.0 * mech.idle.basis[:, 0]
    run = integrate(dyn, q0, v0, np.linspace(0.0, 0.3, 31), lambda t, q, v: np.zeros(1), step=5e-4)
    assert run.completed and run.q.shape == (31, 6)
    assert np.max(np.abs(np.linalg.norm(run.q[:, 1:5], axis=1) - 1)) < 1e-12
    gaps = [np.max(np.abs(_pin_closure_task(mech, q)[0])) for q in run.q]
    assert max(gaps) < 1e-6
    energy = np.array([dyn.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
    assert np.ptp(energy) < 1e-5 * max(1.0, abs(energy[0]))


def test_type2_crossing_of_the_idle_mechanism_is_the_geometric_one(rig):
    """The crossing found on the RSSR is where the rocker tip's velocity is normal to the
    rod (the rod, crank locked, cannot resist the rocker's motion): geometry, not the spin."""
    from mechanism_models import A_CRANK, B_ROCKER

    from crossing.analysis import analyse_crossing
    from crossing.path import LinePath

    mech, _ = rig
    ana = analyse_crossing(mech, LinePath(np.array([0.6]), np.array([-0.6])), 1.0)
    assert 0.0 < ana.s_star < 1.0
    q = ana.kin.q
    th1, th2 = q[0], q[5]
    P1 = np.array([A_CRANK * np.cos(th1), A_CRANK * np.sin(th1), 0.0])
    m = mech.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    P2 = d.oMf[m.getFrameId("rocker_tip")].translation
    t = B_ROCKER * np.array([0.0, -np.sin(th2), np.cos(th2)])  # dP2 / d theta2
    rod = P2 - P1
    assert abs(rod @ t) / (np.linalg.norm(rod) * np.linalg.norm(t)) < 1e-9
    um = uncontrollable_motion(mech, ana.kin)
    assert abs(um.n @ mech.idle.basis[:, 0]) < 1e-12  # the spin is not in n
