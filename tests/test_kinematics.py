"""Closed-loop kinematics of the five-bar against finite differences and geometry."""

import numpy as np
import pytest

from crossing.errors import UnreachablePoseError
from crossing.kinematics import joint_acceleration, joint_velocity, motion_state, solve_pose

RNG = np.random.default_rng(7)


def random_poses(n):
    # inside the workspace of the thesis robot, away from the singular circle's top
    return [np.array([RNG.uniform(-0.08, 0.08), RNG.uniform(0.14, 0.36)]) for _ in range(n)]


def test_closure_solved_to_machine_precision(five_bar):
    for x in random_poses(20):
        kin = solve_pose(five_bar, x)
        assert np.max(np.abs(kin.closure)) < 1e-14
        assert np.allclose(kin.task, x, atol=1e-14)


def test_geometry_of_thesis_singular_pose(five_bar):
    """At C = (0, sqrt(0.06)) the links BC, DC are aligned: B = (-0.25, y), D = (0.25, y)."""
    kin = solve_pose(five_bar, np.array([0.0, np.sqrt(0.06)]))
    q1, qB, q2, qD = kin.q
    B = np.array([-0.2, 0]) + 0.25 * np.array([np.cos(q1), np.sin(q1)])
    D = np.array([0.2, 0]) + 0.25 * np.array([np.cos(q2), np.sin(q2)])
    assert np.allclose(B, [-0.25, np.sqrt(0.06)], atol=1e-12)
    assert np.allclose(D, [0.25, np.sqrt(0.06)], atol=1e-12)


def test_velocity_and_acceleration_against_finite_differences(five_bar):
    """q(t) from the closure solve along x(t) = x0 + v t + a t^2/2, differentiated numerically."""
    h = 1e-5
    for x0 in random_poses(5):
        v = RNG.normal(size=2) * 0.3
        a = RNG.normal(size=2) * 0.5
        qs = [solve_pose(five_bar, x0 + v * t + 0.5 * a * t * t).q for t in (-h, 0.0, h)]
        qd_fd = (qs[2] - qs[0]) / (2 * h)
        qdd_fd = (qs[2] - 2 * qs[1] + qs[0]) / h**2
        st = motion_state(five_bar, x0, v, a)
        assert np.allclose(st.qd, qd_fd, rtol=1e-6, atol=1e-8)
        assert np.allclose(st.qdd, qdd_fd, rtol=1e-4, atol=1e-4)
        # the closure holds at velocity and acceleration level
        kin = solve_pose(five_bar, x0)
        qd = joint_velocity(kin, v)
        assert np.max(np.abs(kin.closure_jacobian @ qd)) < 1e-12
        qdd = joint_acceleration(five_bar, kin, qd, a)
        assert np.allclose(qdd, st.qdd)


def test_unreachable_pose_message(five_bar):
    with pytest.raises(UnreachablePoseError, match="reach|not reachable"):
        solve_pose(five_bar, np.array([0.0, 0.9]))


def test_wrong_working_mode_is_rejected(five_bar):
    """A start guess in the other working mode converges there; the check names the mode."""
    x = np.array([0.0, 0.3])
    kin = solve_pose(five_bar, x)
    q_other = kin.q.copy()
    # fold leg 1 the other way: mirror B about the line A-C
    A, C = np.array([-0.2, 0.0]), x
    B = A + 0.25 * np.array([np.cos(q_other[0]), np.sin(q_other[0])])
    u = (C - A) / np.linalg.norm(C - A)
    Bm = A + 2 * np.dot(B - A, u) * u - (B - A)
    q_other[0] = np.arctan2(Bm[1], Bm[0] + 0.2)
    q_other[1] = np.arctan2(C[1] - Bm[1], C[0] - Bm[0]) - q_other[0]
    with pytest.raises(UnreachablePoseError, match="mode_1"):
        solve_pose(five_bar, x, q_other)
