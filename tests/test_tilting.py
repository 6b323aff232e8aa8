"""The 3-RPS tilting platform of robots/models/three_rps.xml (problems/three_rps_tilt.toml).

Task z, rx, ry (roll and pitch, R = Rz Ry Rx). References: MuJoCo reading the same file
(tests/mujoco_reference.py): the platform's roll and pitch from MuJoCo's site rotation by
the formulas of the convention, the Type 2 singularity as a rank drop of MuJoCo's own
closure Jacobian with the actuators locked, its inverse dynamics against the CSV.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco_reference import MuJoCoTwin

import crossing
from crossing.analysis import analyse_crossing
from crossing.kinematics import motion_state
from crossing.path import LinePath

MODEL = Path(__file__).resolve().parents[1] / "robots" / "models" / "three_rps.xml"
SAMPLES = 101


@pytest.fixture(scope="module")
def rps():
    """(problem, mechanism, polynomial solution, MuJoCo twin), planned once."""
    p = crossing.load_problem("three_rps_tilt", [f"plan.samples={SAMPLES}"])
    mech = crossing.build_mechanism(p)
    sol = crossing.plan(p)
    assert sol.found and sol.status == "ok", sol.message
    return p, mech, sol, MuJoCoTwin(MODEL, mech)


def _z_roll_pitch(tw: MuJoCoTwin) -> np.ndarray:
    """(z [m], roll, pitch [rad]) of the site "centre" from MuJoCo's rotation matrix."""
    R = tw.site_rotation("centre")
    roll = np.arctan2(R[2, 1], R[2, 2])
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    return np.array([tw.site_position("centre")[2], roll, pitch])


def _locked_jacobian(tw: MuJoCoTwin) -> np.ndarray:
    """(9, 9) MuJoCo's equality Jacobian stacked with the actuated-joint selector."""
    m, d = tw.model, tw.data
    J = d.efc_J.reshape(d.nefc, m.nv)[d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    S = np.zeros((3, m.nv))
    S[np.arange(3), tw.act] = 1.0
    return np.vstack([J, S])


def test_task_angles_are_roll_and_pitch_of_mujocos_rotation(rps):
    p, mech, sol, tw = rps
    tr = sol.trajectory
    assert mech.n_idle == 0 and mech.nq == mech.nv + 1  # one ball joint in the tree
    for k in range(0, len(tr.t), 10):
        tw.set_state(tr.q_full[k])
        assert tw.equality_residual() < 1e-12
        np.testing.assert_allclose(_z_roll_pitch(tw), tr.x[k], atol=1e-12)
    # the path is a straight line in (z, roll, pitch): 0.65 rad of roll
    assert np.ptp(tr.x[:, 1]) == pytest.approx(0.65, abs=1e-9)


def test_crossing_is_a_rank_drop_of_mujocos_locked_closure(rps):
    p, mech, sol, tw = rps
    tr = sol.trajectory
    k = tr.crossing_index
    ratio = []
    for j in (0, k, len(tr.t) - 1):
        tw.set_state(tr.q_full[j])
        sv = np.linalg.svd(_locked_jacobian(tw), compute_uv=False)
        ratio.append(sv[-1] / sv[0])
    assert ratio[1] < 1e-9 and min(ratio[0], ratio[2]) > 1e-3
    # the motion MuJoCo allows with the actuators locked is the toolkit's t_s (a roll),
    # read by central differences of MuJoCo's (z, roll, pitch)
    tw.set_state(tr.q_full[k])
    null = np.linalg.svd(_locked_jacobian(tw))[2][-1]
    eps = 1e-6
    moved = []
    for sign in (1.0, -1.0):
        qpos = tr.q_full[k].copy()
        q = tw.qpos(qpos)
        mujoco.mj_integratePos(tw.model, q, sign * eps * null, 1.0)
        tw.data.qpos[:] = q
        mujoco.mj_forward(tw.model, tw.data)
        moved.append(_z_roll_pitch(tw))
    twist = (moved[0] - moved[1]) / (2 * eps)
    ana = analyse_crossing(mech, LinePath(np.asarray(p.path_start), np.asarray(p.path_end)))
    cos = abs(twist @ ana.t_s) / np.linalg.norm(twist)
    assert cos > 1 - 1e-6
    assert abs(ana.t_s[1]) > 0.99  # an uncontrollable roll


def test_mujoco_inverse_dynamics_matches_the_plan_away_from_the_crossing(rps):
    p, mech, sol, tw = rps
    tr = sol.trajectory
    scale = np.abs(tr.tau).max()
    worst = 0.0
    for k in range(0, len(tr.t), 5):
        if abs(tr.t[k] - sol.crossing_time) < 0.01:
            continue
        st = motion_state(mech, tr.x[k], tr.xd[k], tr.xdd[k], tr.q_full[k])
        tau, resid = tw.inverse_efforts(st.q, st.qd, st.qdd)
        assert resid < 1e-9 * scale  # no idle motion: every joint balanced
        worst = max(worst, float(np.abs(tau - tr.tau[k]).max()))
    assert worst < 1e-8 * scale


def test_piecewise_law_crosses_and_computed_torque_follows(rps):
    from crossing.sim import simulate

    p = rps[0]
    sol = crossing.plan(p, "piecewise")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.locus_times == pytest.approx([p.crossing_time], abs=1e-9)
    res = simulate(p, sol.trajectory, controller="computed-torque", step=2e-3)
    assert res.status == "ok"
