"""Drive limits: limits.acceleration and limits.jerk on every plan (issue 25).

References: the actuated joint accelerations are recomputed from the task motion alone
with numeric Pinocchio (crossing.kinematics.motion_state), never read from the law; the
jerk of the verification grid is checked against an analytic derivative.
"""

from __future__ import annotations

import numpy as np
import pytest

import crossing
from crossing.errors import ProblemError
from crossing.kinematics import motion_state
from crossing.planning import build_mechanism
from crossing.verify import LIMIT_RTOL, binding_limit, joint_jerk, limit_excesses

TIME = ["plan.method=nlp", "nlp.objective=time", "limits.effort=0.3435", "plan.samples=201"]


@pytest.fixture(scope="module")
def free_of_acc():
    p = crossing.load_problem("five_bar_thesis", TIME)
    return p, crossing.plan(p)


@pytest.fixture(scope="module")
def with_acc():
    p = crossing.load_problem("five_bar_thesis", [*TIME, "limits.acceleration=[1.0, 1.5]"])
    return p, crossing.plan(p)


def _recomputed_qdd(p, traj) -> np.ndarray:
    """(N, na) actuated joint accelerations from x, xd, xdd with numeric Pinocchio."""
    mech = build_mechanism(p)
    out, q = [], None
    for k in range(len(traj.t)):
        st = motion_state(mech, traj.x[k], traj.xd[k], traj.xdd[k], q, check_workspace=False)
        q = st.q
        out.append(st.qdd[mech.actuated_indices])
    return np.array(out)


def test_time_optimal_meets_the_acceleration_limit_on_the_grid(with_acc):
    p, sol = with_acc
    assert sol.status == "ok", sol.message
    qdd = _recomputed_qdd(p, sol.trajectory)
    peak = np.max(np.abs(qdd), axis=0)
    assert np.all(peak <= np.array([1.0, 1.5]) * (1 + LIMIT_RTOL))
    # the limit binds: the optimum is on it (not merely under it)
    assert np.max(peak / np.array([1.0, 1.5])) > 0.999
    assert sol.extra["binding_limit"]["key"] == "limits.acceleration"
    assert "binding limit limits.acceleration" in sol.message
    # the efforts still hold and the crossing condition too
    assert np.all(sol.trajectory.peak_effort <= 0.3435 * (1 + LIMIT_RTOL))
    assert abs(sol.extra["crossing_residual"]) < 1e-6


def test_acceleration_limit_slows_the_optimum_and_unset_changes_nothing(free_of_acc, with_acc):
    p0, s0 = free_of_acc
    _, s1 = with_acc
    assert s1.trajectory.t[-1] > s0.trajectory.t[-1] * 1.05
    # without limits.acceleration the joint accelerations exceed the limit given above
    assert np.max(np.abs(_recomputed_qdd(p0, s0.trajectory))[:, 0]) > 1.0
    assert s0.extra["binding_limit"]["key"] == "limits.effort"
    # a loose acceleration limit leaves the optimum as it was
    loose = crossing.plan(p0.with_overrides(["limits.acceleration=100"]))
    assert loose.trajectory.t[-1] == pytest.approx(s0.trajectory.t[-1], rel=1e-9)


def test_jerk_of_the_grid_is_the_derivative_of_the_acceleration(free_of_acc):
    _, sol = free_of_acc
    import dataclasses

    t = np.sort(np.concatenate([np.linspace(0, 2, 301), [0.7351]]))  # non-uniform grid
    tr = dataclasses.replace(
        sol.trajectory,
        t=t,
        qdd=np.stack([np.sin(3 * t), t**3], axis=1),
    )
    ref = np.stack([3 * np.cos(3 * t), 3 * t**2], axis=1)
    assert np.max(np.abs(joint_jerk(tr) - ref)) < 2e-3


def test_jerk_is_checked_and_reported_for_every_method():
    p = crossing.load_problem("five_bar_thesis", ["limits.jerk=1.0", "plan.samples=201"])
    sol = crossing.plan(p)
    assert sol.status == "ok"  # a fixed law: checked, reported, not refused
    assert any(w.startswith("limits.jerk exceeded by the polynomial law") for w in sol.warnings)
    peak = np.max(np.abs(joint_jerk(sol.trajectory)), axis=0)
    ex = limit_excesses(sol.trajectory, None, None, None, np.array([1.0, 1.0]))
    assert {e.actuator for e in ex} == {"q1", "q2"}
    assert max(e.peak for e in ex) == pytest.approx(np.max(peak))
    b = binding_limit(sol.trajectory, None, None, None, np.array([1.0, 1.0]))
    assert b.key == "limits.jerk" and b.ratio == pytest.approx(np.max(peak))


def test_limits_read_like_effort_and_velocity():
    p = crossing.load_problem("five_bar_thesis", ["limits.acceleration=2", "limits.jerk=[3, 4]"])
    assert p.acceleration_limit.tolist() == [2.0, 2.0] and p.jerk_limit.tolist() == [3.0, 4.0]
    assert crossing.load_problem("five_bar_thesis").acceleration_limit is None
    with pytest.raises(ProblemError, match="limits.acceleration"):
        crossing.load_problem("five_bar_thesis", ["limits.acceleration=-1"])
    with pytest.raises(ProblemError, match="limits.jerk"):
        crossing.load_problem("five_bar_thesis", ["limits.jerk=[1, 2, 3]"])


def test_sweep_rows_and_design_see_acceleration_and_jerk_limits():
    """The sweep's max_limit_violation and design's validity check count every drive
    limit, not only effort and velocity (recomputed here from the sampled arrays)."""
    from crossing.design.objectives import limits_violation
    from crossing.sweep.worker import _limit_violation

    base = crossing.load_problem("five_bar_thesis", ["plan.samples=101"])
    traj = crossing.plan(base, "polynomial").trajectory
    peak_qdd = np.max(np.abs(traj.qdd), axis=0)
    p = base.with_overrides({"limits.acceleration": (0.5 * peak_qdd).tolist()})
    assert _limit_violation(p, traj) == pytest.approx(float(np.max(0.5 * peak_qdd)), rel=1e-12)
    assert limits_violation(p, traj).startswith("limits.acceleration: ")
    dt = np.gradient(traj.qdd, traj.t, axis=0, edge_order=2)  # the jerk the grid sees
    peak_jerk = np.max(np.abs(dt), axis=0)
    pj = base.with_overrides({"limits.jerk": (0.5 * peak_jerk).tolist()})
    assert _limit_violation(pj, traj) == pytest.approx(float(np.max(0.5 * peak_jerk)), rel=1e-9)
    assert limits_violation(pj, traj).startswith("limits.jerk: ")
    loose = base.with_overrides({"limits.acceleration": (2 * peak_qdd).tolist()})
    assert _limit_violation(loose, traj) == 0.0 and limits_violation(loose, traj) is None
