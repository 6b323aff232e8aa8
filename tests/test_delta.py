"""The Delta of robots/models/delta.xml (problems/delta_line.toml) against MuJoCo.

MuJoCo reads the same MJCF file on its own (tests/mujoco_reference.py): its closures,
mass matrix, inverse dynamics and forward integration are the references; the forearm
geometry (the rods' directions u_i, the hinge axes t_i) read from MuJoCo's kinematics
gives the Type 2 locus by its definition, det[u_1 u_2 u_3] = 0.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from mujoco_reference import MuJoCoTwin
from scipy.interpolate import CubicSpline

import crossing
from crossing.analysis import analyse_crossing
from crossing.kinematics import motion_state
from crossing.path import LinePath

MODEL = Path(__file__).resolve().parents[1] / "robots" / "models" / "delta.xml"
SAMPLES = 121
WINDOW = 0.04
"""Half-width [s] of the open-loop window around the crossing (27 % of tf = 0.3 s)."""
OPEN_LOOP_TOL = 1e-6
"""Task error [m] allowed to MuJoCo driven open loop over the window: measured 6.6e-8 m
(MuJoCo's closures nearly rigid, violation 1e-8 m; RK4 at 0.2 ms; efforts a cubic spline of
the samples); a 1 % error on the platform mass gives 1e-5 m (test below)."""


@pytest.fixture(scope="module")
def delta():
    """(problem, mechanism, polynomial solution, MuJoCo twin), planned once."""
    p = crossing.load_problem("delta_line", [f"plan.samples={SAMPLES}"])
    mech = crossing.build_mechanism(p)
    sol = crossing.plan(p)
    assert sol.found and sol.status == "ok", sol.message
    return p, mech, sol, MuJoCoTwin(MODEL, mech)


@pytest.fixture(scope="module")
def csv(delta, tmp_path_factory):
    """The plan's CSV columns, written and read back."""
    out = tmp_path_factory.mktemp("delta") / "delta.csv"
    crossing.write_csv(delta[2].trajectory, out)
    return crossing.read_csv(out)


def _forearms(tw: MuJoCoTwin) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) unit forearm directions u_i (rows, rod i-b) and hinge axes t_i, from MuJoCo."""
    d = tw.data
    u = np.array([d.site(f"rod{i}b_end").xpos - d.body(f"rod{i}b").xpos for i in (1, 2, 3)])
    axes = np.array([d.joint(f"a{i}").xaxis for i in (1, 2, 3)])
    return u / np.linalg.norm(u, axis=1)[:, None], axes


def _task_state(p, csv, k):
    names = list(p.robot_spec().task_names)
    x = np.array([csv[n][k] for n in names])
    xd = np.array([csv[f"{n}_d"][k] for n in names])
    xdd = np.array([csv[f"{n}_dd"][k] for n in names])
    return x, xd, xdd


def test_mujoco_reads_the_file_as_the_toolkit_does(delta):
    p, mech, sol, tw = delta
    tr = sol.trajectory
    for k in range(0, len(tr.t), 30):
        q = tr.q_full[k]
        tw.set_state(q)
        assert tw.equality_residual() < 1e-12  # MuJoCo's connects hold on the plan
        np.testing.assert_allclose(tw.site_position("centre"), tr.x[k], atol=1e-12)
        M = np.zeros((tw.model.nv, tw.model.nv))
        mujoco.mj_fullM(tw.model, tw.data, M)
        Mpin = pin.crba(mech.model, mech.model.createData(), q)
        Mpin = np.triu(Mpin) + np.triu(Mpin, 1).T
        perm = np.array([tw.dofs(np.eye(mech.nv)[i]) for i in range(mech.nv)])  # (nv, nv)
        np.testing.assert_allclose(perm.T @ Mpin @ perm, M, atol=1e-12 * np.abs(M).max())


def test_six_idle_rod_spins_found_and_passive(delta):
    p, mech, sol, tw = delta
    assert mech.n_idle == 6
    assert set(mech.idle.joints) <= {"e1a", "e1b", "e2a", "e2b", "e3a", "e3b", "p1a"}
    # MuJoCo: with the hinges locked, the closures allow exactly six motions, none of
    # which moves the platform (translation or rotation)
    tw.set_state(mech.seed)
    m, d = tw.model, tw.data
    J = d.efc_J.reshape(d.nefc, m.nv)[d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    S = np.zeros((3, m.nv))
    S[np.arange(3), tw.act] = 1.0
    sv, Vt = np.linalg.svd(np.vstack([J, S]))[1:]
    null = Vt[np.sum(sv > 1e-9 * sv[0]) :]
    assert null.shape[0] == 6
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site("centre").id)
    assert np.abs(np.vstack([jp, jr]) @ null.T).max() < 1e-9
    # each is a spin of a rod about its own axis: its angular velocity is along the rod
    for i in (1, 2, 3):
        body = m.body(f"rod{i}b").id
        u = d.site(f"rod{i}b_end").xpos - d.body(f"rod{i}b").xpos
        jr_rod = np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, None, jr_rod, body)
        w = jr_rod @ null.T  # (3, 6) angular velocities of the rod under the six motions
        assert np.abs(np.cross(u / np.linalg.norm(u), w.T)).max() < 1e-9


def test_crossing_where_the_forearms_become_coplanar_off_the_flat_pose(delta):
    p, mech, sol, tw = delta
    tr = sol.trajectory
    k = tr.crossing_index
    ana = analyse_crossing(mech, LinePath(np.asarray(p.path_start), np.asarray(p.path_end)))
    s = sol.trajectory.s[k]
    assert ana.s_star == pytest.approx(s, abs=1e-9)
    dets = []
    for j in (0, k, len(tr.t) - 1):
        tw.set_state(tr.q_full[j])
        u, axes = _forearms(tw)
        dets.append(np.linalg.det(u))
    assert dets[0] * dets[2] < 0  # the path goes through det[u1 u2 u3] = 0 ...
    assert abs(dets[1]) < 1e-9 * max(abs(dets[0]), abs(dets[2]))  # ... at the crossing
    tw.set_state(tr.q_full[k])
    u, axes = _forearms(tw)
    t_s = np.asarray(ana.t_s)  # over (x, y, z): a translation
    assert np.abs(u @ t_s).max() < 1e-8  # normal to the plane of the forearms
    tilt = np.degrees(np.arccos(abs(t_s[2])))
    assert 10.0 < tilt < 30.0  # nearly vertical, not the all-flat pose's vertical
    assert np.abs(u[:, 2]).max() > 0.1  # the forearms are not all horizontal
    # the platform cannot tilt anywhere on the plan (parallelogram planes never share a
    # direction: det[t_i x u_i] != 0), so t_s is the only uncontrollable motion
    w_min = []
    for j in range(0, len(tr.t), 10):
        tw.set_state(tr.q_full[j])
        u, axes = _forearms(tw)
        w_min.append(np.linalg.svd(np.cross(axes, u), compute_uv=False)[-1])
    assert min(w_min) > 0.02


def test_mujoco_inverse_dynamics_matches_the_csv_away_from_the_crossing(delta, csv):
    p, mech, sol, tw = delta
    ts = sol.crossing_time
    t = csv["t"]
    names = mech.actuator_names
    tau_csv = np.stack([csv[f"tau_{a}"] for a in names], axis=1)
    scale = np.abs(tau_csv).max()
    worst, checked = 0.0, 0
    for k in range(0, len(t), 4):
        if abs(t[k] - ts) < 0.01:
            continue
        st = motion_state(mech, *_task_state(p, csv, k), sol.trajectory.q_full[k])
        tau, resid = tw.inverse_efforts(st.q, st.qd, st.qdd)
        assert resid < 1e-4 * scale  # only the rods' spin inertia is unbalanced
        worst = max(worst, float(np.abs(tau - tau_csv[k]).max()))
        checked += 1
    assert checked >= 25
    assert worst < 1e-8 * scale


def _open_loop(delta, csv, scale_platform_mass=1.0):
    p, mech, sol, tw = delta
    ts = sol.crossing_time
    t = csv["t"]
    names = list(p.robot_spec().task_names)
    ka = int(np.argmin(np.abs(t - (ts - WINDOW))))
    st = motion_state(mech, *_task_state(p, csv, ka), sol.trajectory.q_full[ka])
    tau = CubicSpline(t, np.stack([csv[f"tau_{a}"] for a in mech.actuator_names], axis=1))
    x_plan = CubicSpline(t, np.stack([csv[n] for n in names], axis=1))
    body = tw.model.body("platform").id
    mass = tw.model.body_mass[body]
    tw.model.body_mass[body] = mass * scale_platform_mass
    try:

        def observe(tw):
            u, _ = _forearms(tw)
            return np.r_[tw.site_position("centre"), np.linalg.det(u), tw.equality_residual()]

        times, obs = tw.open_loop(st.q, st.qd, t[ka], ts + WINDOW, tau, observe)
    finally:
        tw.model.body_mass[body] = mass
    return times, obs, x_plan(times)


def test_mujoco_open_loop_follows_the_plan_through_the_crossing(delta, csv):
    times, obs, x_plan = _open_loop(delta, csv)
    err = np.linalg.norm(obs[:, :3] - x_plan, axis=1)
    assert err.max() < OPEN_LOOP_TOL
    assert obs[0, 3] * obs[-1, 3] < 0  # MuJoCo's forearms pass through coplanarity
    assert obs[:, 4].max() < 1e-7  # its closures held
    # the tolerance discriminates: a 1 % heavier platform in MuJoCo leaves the plan
    times, obs, x_plan = _open_loop(delta, csv, scale_platform_mass=1.01)
    assert np.linalg.norm(obs[:, :3] - x_plan, axis=1).max() > 10 * OPEN_LOOP_TOL


def test_piecewise_law_and_fixed_path_nlp_cross(delta):
    p = delta[0]
    for method in ("piecewise", "nlp"):
        sol = crossing.plan(p, method)
        assert sol.found and sol.status == "ok", sol.message
        assert sol.locus_times == pytest.approx([p.crossing_time], abs=1e-9)
        assert abs(sol.crossing_residual) < 1e-9 * max(1.0, float(np.abs(sol.trajectory.tau).max()))


def test_simulate_computed_torque_follows_the_plan(delta):
    from crossing.sim import simulate

    p, mech, sol, tw = delta
    res = simulate(p, sol.trajectory, controller="computed-torque", step=2e-3)
    assert res.status == "ok", res.summary() if hasattr(res, "summary") else res.status
