"""Forward simulation through the Type 2 singularity (issue 5).

Measured numbers (five_bar_thesis, RK4 step 1 ms, cubic effort interpolation) that
the bounds below are set from:
    free motion, no effort, 1.5 s through the locus: relative energy drift 5.4e-11
        (8.8e-10 at 2 ms, 3.3e-12 at 0.5 ms: 4th order), closure residual 8e-12.
    8th-order law, feedforward: max task error 1.9e-10 m, closure 1.6e-12, ends in the
        planned assembly mode after one crossing.
    quintic, unclipped feedforward: 2.3e-7 m (still crosses); saturated at 2x the
        8th-order peak (0.687 N m): 1.1e-3 m; 8th-order law unaffected by that limit.
    robot.m2 x 1.2, 8th-order law: feedforward 1.3e-2 m, pd 8.4e-4 m,
        computed-torque 4.2e-5 m.
    8th-order law, computed-torque, exact model: 2.1e-11 m.
At the coarser step COARSE = 2.5 ms (two RK4 steps per 5 ms plan sample) the tests that
do not reproduce the default-step reference run 2.5x fewer steps; measured there: the
8th-order law 2.0e-10 m, closure 6.5e-11; computed-torque exact 1.8e-10 m; quintic
unclipped 2.3e-7 m, saturated 1.2e-3 m; robot.m2 x 1.2: feedforward 1.3e-2 m, pd 8.4e-4 m,
computed-torque 4.2e-5 m, closure <= 6.8e-11; friction 0.01: 3.6e-2 m, s ends at 0.873.
"""

from __future__ import annotations

import numpy as np
import pytest

from crossing import _pin
from crossing.cli import main
from crossing.errors import ProblemError, TrajectoryFileError
from crossing.kinematics import joint_velocity, solve_pose
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem
from crossing.sim import (
    ClosedLoopDynamics,
    Gains,
    actuated_inertia,
    integrate,
    parse_gains,
    simulate,
)
from crossing.singularity import type2_indicator
from crossing.trajectory import csv_columns, read_csv, write_csv

COARSE = 2.5e-3  # [s] RK4 step of the tests below that the 1 ms default does not need


@pytest.fixture(scope="module")
def problem():
    return load_problem("five_bar_thesis")


@pytest.fixture(scope="module")
def plans(problem, tmp_path_factory):
    d = tmp_path_factory.mktemp("plans")
    out = {}
    for method in ("polynomial", "quintic"):
        sol = plan(problem, method)
        path = d / f"{method}.csv"
        write_csv(sol.trajectory, path)
        out[method] = path
        out[f"{method}_traj"] = sol.trajectory
    return out


@pytest.fixture(scope="module")
def eighth(problem, plans):
    return simulate(problem, plans["polynomial"])


@pytest.fixture(scope="module")
def peak8(eighth):
    return float(np.max(eighth.planned_peak))


def test_free_motion_conserves_energy(problem):
    mech = build_mechanism(problem)
    kin = solve_pose(mech, np.array([0.1, 0.345]))
    v0 = joint_velocity(kin, np.array([-0.3, -0.3]))
    dyn = ClosedLoopDynamics(mech)
    t = np.linspace(0.0, 1.5, 151)
    run = integrate(dyn, kin.q, v0, t, lambda t, q, v: np.zeros(2), step=1e-3)
    assert run.completed
    E = np.array([dyn.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-9  # measured 5.4e-11
    closure = max(np.max(np.abs(mech.evaluate(q).closure)) for q in run.q)
    assert closure < 1e-9
    t2 = [type2_indicator(mech, mech.evaluate(q)) for q in (run.q[0], run.q[-1])]
    assert t2[0] * t2[-1] < 0  # the free motion went through the Type 2 locus


def test_eighth_order_law_is_reproduced(eighth, problem, plans):
    r = eighth
    assert r.status == "ok" and len(r.t) == len(read_csv(plans["polynomial"])["t"])
    assert r.max_err_task < 1e-8  # measured 1.9e-10 m
    assert np.all(r.max_err_joint < 1e-7)
    assert r.closure_drift < 1e-10  # measured 1.6e-12
    assert r.crossings == r.crossings_planned == 1
    assert r.mode_ok and r.final_mode == r.planned_mode == -1
    assert not r.saturated
    np.testing.assert_allclose(r.max_effort, r.planned_peak, rtol=1e-6)
    assert 0.34 < np.max(r.max_effort) < 0.35  # thesis law peak ~0.3435 N m


def test_computed_torque_reproduces_the_eighth_order_law(problem, plans):
    r = simulate(problem, plans["polynomial_traj"], controller="computed-torque", step=COARSE)
    assert r.max_err_task < 1e-9  # measured 2.1e-11 m (1 ms), 1.8e-10 m (COARSE)
    assert r.mode_ok and not r.saturated


def test_simulated_csv_has_plan_columns_plus_err_task(eighth, tmp_path):
    out = tmp_path / "sim.csv"
    eighth.write_csv(out)
    cols = read_csv(out)
    assert list(cols) == [*csv_columns(("x", "y"), ("q1", "q2")), "err_task"]
    np.testing.assert_allclose(cols["err_task"], eighth.err_task, atol=1e-15)
    # the simulated motion stays on the planned line: s runs 0 -> 1
    assert abs(cols["s"][0]) < 1e-9 and abs(cols["s"][-1] - 1) < 1e-6


def test_quintic_unclipped_still_crosses_on_the_ideal_model(problem, plans):
    r = simulate(problem, plans["quintic"], step=COARSE)
    assert r.status == "ok" and r.mode_ok
    assert r.max_err_task < 1e-5  # measured 2.3e-7 m: the rigid ideal model follows
    assert np.max(r.max_effort) > 20  # but the plan demands ~27.6 N m near the pole


def test_saturation_breaks_the_quintic_not_the_eighth_order_law(problem, plans, eighth, peak8):
    lim = 2 * peak8
    r8 = simulate(problem, plans["polynomial"], saturate=lim)  # the default step, as eighth
    rq = simulate(problem, plans["quintic"], saturate=lim, step=COARSE)
    assert not r8.saturated
    assert r8.max_err_task == pytest.approx(eighth.max_err_task, rel=1e-9)
    assert rq.saturated and np.all(rq.max_effort <= lim + 1e-12)
    assert rq.max_err_task > 1e-4  # measured 1.1e-3 m
    assert rq.max_err_task > 1e3 * r8.max_err_task


def test_mismatch_raises_error_and_feedback_reduces_it(problem, plans, eighth):
    p, mis = plans["polynomial"], ["robot.m2=1.2"]
    ff = simulate(problem, p, mismatch=mis, step=COARSE)
    pd = simulate(problem, p, controller="pd", mismatch=mis, step=COARSE)
    ct = simulate(problem, p, controller="computed-torque", mismatch={"m2": 1.2}, step=COARSE)
    assert ff.mismatch == {"m2": 1.2}
    assert ff.max_err_task > 1e-3 > 1e3 * eighth.max_err_task  # measured 1.3e-2 m
    assert pd.max_err_task < ff.max_err_task / 5  # measured 8.4e-4 m
    assert ct.max_err_task < pd.max_err_task  # measured 4.2e-5 m
    for r in (ff, pd, ct):
        assert r.mode_ok and r.closure_drift < 1e-10


def test_friction_slows_the_motion(problem, plans, eighth):
    r = simulate(problem, plans["polynomial"], friction=0.01, step=COARSE)
    assert r.max_err_task > 1e3 * eighth.max_err_task
    assert r.s[-1] < 1.0  # lags behind the plan


def _rewrite(src, dst, fn):
    cols = read_csv(src)
    cols = fn(dict(cols))
    names = list(cols)
    rows = np.column_stack([cols[n] for n in names])
    with open(dst, "w") as fh:
        fh.write(",".join(names) + "\n")
        for row in rows:
            fh.write(",".join(f"{v:.12g}" for v in row) + "\n")
    return dst


def test_bad_options_raise(problem, plans):
    p = plans["polynomial"]
    with pytest.raises(ProblemError, match="unknown controller"):
        simulate(problem, p, controller="lqr")
    for lim in (0.0, -1.0):
        with pytest.raises(ProblemError, match="> 0"):
            simulate(problem, p, saturate=lim)
    for bad in (
        ["robot.mode_1=2"],
        ["robot.nope=2"],
        ["m1=1.1"],
        ["robot.m1"],
        ["robot.m1=0"],
        ["robot.m1=-1"],
        ["robot.m1=abc"],
    ):
        with pytest.raises(ProblemError, match="mismatch"):
            simulate(problem, p, mismatch=bad)
    with pytest.raises(ProblemError, match="friction"):
        simulate(problem, p, friction=-0.1)


def test_csv_not_matching_the_robot(problem, plans, tmp_path):
    src = plans["polynomial"]

    def drop(c):
        del c["tau_q2"]
        return c

    def rename(c):
        return {k.replace("q1", "a1").replace("q2", "a2"): v for k, v in c.items()}

    with pytest.raises(TrajectoryFileError, match="tau_q2"):
        simulate(problem, _rewrite(src, tmp_path / "a.csv", drop))
    with pytest.raises(TrajectoryFileError, match="actuators a1, a2"):
        simulate(problem, _rewrite(src, tmp_path / "b.csv", rename))

    def other_robot(c):  # a superset: the PAMINSA's columns include x, y, q1, q2, ...
        c["z"] = c["z_d"] = c["z_dd"] = 0.0 * c["x"]
        return c

    with pytest.raises(TrajectoryFileError, match="columns z, z_d, z_dd are not those"):
        simulate(problem, _rewrite(src, tmp_path / "d.csv", other_robot))
    text = src.read_text().splitlines()
    text[3], text[4] = text[4], text[3]
    (tmp_path / "c.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(TrajectoryFileError, match="not strictly increasing"):
        simulate(problem, tmp_path / "c.csv")


def test_cli_misuse_exit_2_and_no_output(plans, tmp_path, capsys):
    out = tmp_path / "sim.csv"
    p = str(plans["polynomial"])
    for extra in (["--controller", "bogus"], ["--saturate", "0"], ["--mismatch", "robot.zz=1.1"]):
        rc = main(["simulate", "five_bar_thesis", p, "--out", str(out), *extra])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("crossing: error:") and err.count("\n") == 1
        assert not out.exists()


def test_cli_writes_csv_and_plot(plans, tmp_path, capsys):
    out, png = tmp_path / "sim.csv", tmp_path / "sim.png"
    rc = main(
        [
            "simulate",
            "five_bar_thesis",
            str(plans["quintic"]),
            "--saturate",
            "0.687",
            "--tolerance",  # measured 1.2e-3 m: off_plan at the default 1e-3 m
            "5e-3",
            "--step",
            "2.5e-3",
            "--out",
            str(out),
            "--plot",
            str(png),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0 and out.exists() and png.stat().st_size > 10_000
    assert "saturation      hit" in text and "as planned" in text
    assert read_csv(out)["err_task"].max() > 1e-4


# ------------------------------------------------------------------- PAMINSA-4D3L
#
# Measured (paminsa_thesis, piecewise law, 241 samples, RK4 step 5 ms unless said):
#     free motion without gravity or efforts, 0.5 s through the locus: relative energy
#         drift 1.0e-9 (1.7e-8 at 10 ms, 6.0e-11 at 2.5 ms), closure 3.4e-10; with
#         Pinocchio's CRBA mass matrix (wrong on this non-depth-first tree) 7.4e-3 at
#         any step.
#     feedforward, ideal model: position error 1.6e-7 m, phi 2.8e-7 rad, closure 1.9e-9,
#         one crossing as planned, ends in the planned mode (+1). The error is the cubic
#         interpolation of the efforts between the 10 ms samples: 2.0e-8 m with 481
#         samples, the same at 1 ms and 0.5 ms steps (0.12 m before the mass matrix fix).
#     robot.m_pl x 1.2: feedforward 0.64 m (falls, 4 crossings, wrong mode); pd with the
#         default five-bar-sized gains 0.42 m; pd at 30 rad/s bandwidth 8.8e-4 m;
#         computed-torque 5.7e-3 m.

PAM_STEP = 5e-3


@pytest.fixture(scope="module")
def pam_problem():
    return load_problem("paminsa_thesis")


@pytest.fixture(scope="module")
def pam_plan(pam_problem, tmp_path_factory):
    sol = plan(pam_problem)  # the problem's default: the two-piece sixth-order law
    assert sol.found and sol.method == "piecewise"
    path = tmp_path_factory.mktemp("pam") / "piecewise.csv"
    write_csv(sol.trajectory, path)
    return path


@pytest.fixture(scope="module")
def pam_ff(pam_problem, pam_plan):
    return simulate(pam_problem, pam_plan, step=PAM_STEP)


def _actuated_to_joint_velocity(kin, mech, qa_d):
    nc = kin.closure_jacobian.shape[0]
    A = np.vstack([kin.closure_jacobian, mech.S])
    return np.linalg.solve(A, np.concatenate([np.zeros(nc), qa_d]))


def test_depth_first_order_and_the_mass_matrix():
    from crossing._pin import tree_is_depth_first

    five = build_mechanism(load_problem("five_bar_thesis"))
    pam = build_mechanism(load_problem("paminsa_thesis"))
    assert tree_is_depth_first(five.model.parents)
    assert not tree_is_depth_first(pam.model.parents)
    assert tree_is_depth_first([0, 0, 1, 1, 3]) and not tree_is_depth_first([0, 0, 0, 1])
    # M from the simulator against kinetic energies at random velocities (any order)
    rng = np.random.default_rng(1)
    for mech, pose in ((five, [0.1, 0.345]), (pam, [0.1, 0.02, -0.45, 0.1])):
        kin = solve_pose(mech, np.array(pose))
        dyn = ClosedLoopDynamics(mech)
        M = dyn.mass_matrix(kin.q)
        for _ in range(3):
            v = rng.normal(size=mech.nv)
            k, _ = _pin.energies(mech.model, mech.data, kin.q, v)
            assert 0.5 * v @ M @ v == pytest.approx(k, rel=1e-12)
        ma = actuated_inertia(mech, kin)
        qa_d = rng.normal(size=mech.n_act)
        k, _ = _pin.energies(
            mech.model, mech.data, kin.q, _actuated_to_joint_velocity(kin, mech, qa_d)
        )
        assert 0.5 * qa_d @ ma @ qa_d == pytest.approx(k, rel=1e-10)


def test_paminsa_free_motion_conserves_energy():
    problem = load_problem("paminsa_thesis", ["robot.gravity=0"])
    mech = build_mechanism(problem)
    kin = solve_pose(mech, np.array([0.2, 0.0, -0.45, 0.0]))
    v0 = joint_velocity(kin, np.array([0.1, 0.02, 0.0, 0.2]))
    dyn = ClosedLoopDynamics(mech)
    t = np.linspace(0.0, 0.5, 51)
    run = integrate(dyn, kin.q, v0, t, lambda t, q, v: np.zeros(4), step=PAM_STEP)
    assert run.completed
    E = np.array([dyn.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8  # measured 1.0e-9 (CRBA's M: 7.4e-3)
    assert max(np.max(np.abs(mech.evaluate(q).closure)) for q in run.q) < 1e-8  # 3.4e-10
    t2 = [type2_indicator(mech, mech.evaluate(q)) for q in (run.q[0], run.q[-1])]
    assert t2[0] < 0 < t2[-1]  # through the Type 2 circle


def test_paminsa_feedforward_reproduces_the_planned_crossing(pam_ff, pam_plan):
    r = pam_ff
    assert r.status == "ok" and len(r.t) == len(read_csv(pam_plan)["t"])
    assert r.crossings == r.crossings_planned == 1
    assert r.mode_ok and r.final_mode == r.planned_mode == 1
    assert r.max_err_task < 1e-6  # measured 1.6e-7 m (x, y, z)
    assert r.angular_tasks == ("phi",) and r.max_err_angle < 1e-6  # measured 2.8e-7 rad
    assert r.closure_drift < 1e-8  # measured 1.9e-9
    assert not r.saturated
    np.testing.assert_allclose(r.max_effort, r.planned_peak, rtol=1e-5)
    line = [ln for ln in r.summary() if ln.startswith("assembly mode")][0]
    assert "as planned" in line and "Type 2 crossings: 1, planned 1" in line


def test_paminsa_pd_tracks_a_heavier_platform(pam_problem, pam_plan, pam_ff):
    mis = ["robot.m_pl=1.2"]
    ff = simulate(pam_problem, pam_plan, step=PAM_STEP, mismatch=mis)
    pd = simulate(pam_problem, pam_plan, "pd", step=PAM_STEP, mismatch=mis, pd_bandwidth=30.0)
    assert ff.max_err_task > 0.1 and not ff.mode_ok  # measured 0.64 m: the platform falls
    assert ff.status == "wrong_assembly_mode"  # worst first; 4 crossings, 0.64 m
    assert ff.findings == ["wrong_assembly_mode", "extra_crossings", "off_plan"]
    g = pd.extra["gains"]
    np.testing.assert_allclose(g.kp, [394.4, 394.4, 394.4, 48962], rtol=1e-3)
    assert pd.status == "ok" and pd.mode_ok and pd.crossings == 1
    assert pd.max_err_task < 2e-3  # measured 8.8e-4 m
    assert pd.closure_drift < 1e-7


def test_crossings_counted_on_plans_with_the_former_indicator_scale(problem, plans, tmp_path):
    def rescale(c):
        c["type2"] = c["type2"] * 1e-14  # the old determinant was this small on the PAMINSA
        return c

    p = _rewrite(plans["polynomial"], tmp_path / "old.csv", rescale)
    r = simulate(problem, p, step=1e-2)
    assert r.crossings_planned == 1 and r.planned_mode == -1


def test_gain_and_step_options(problem, plans):
    p = plans["polynomial"]
    r = simulate(problem, p, "pd", step=1e-2, gains=Gains(kp=(50.0, 80.0), kd=2.0))
    np.testing.assert_allclose(r.extra["gains"].kp, [50, 80])
    np.testing.assert_allclose(r.extra["gains"].kd, [2, 2])
    assert parse_gains("400,400,400,49000") == (400.0, 400.0, 400.0, 49000.0)
    with pytest.raises(ProblemError, match="--kd"):
        parse_gains("1,x", "--kd")
    with pytest.raises(ProblemError, match="one per actuator"):
        simulate(problem, p, "pd", gains=Gains(kp=(1.0, 2.0, 3.0)))
    with pytest.raises(ProblemError, match=">= 0"):
        simulate(problem, p, "pd", gains=Gains(kd=-1.0))
    with pytest.raises(ProblemError, match="> 0"):
        simulate(problem, p, "pd", pd_bandwidth=0.0)
    for step in (0.0, -1e-3, float("nan")):
        with pytest.raises(ProblemError, match="step"):
            simulate(problem, p, step=step)


def test_cli_takes_step_and_gains(plans, tmp_path, capsys):
    """The simulate verb's options (``--step``, ``--kp``, ``--kd``, ``--pd-bandwidth``),
    parsed in crossing/cli/simulate.py into the library's typed arguments."""
    base = ["simulate", "five_bar_thesis", str(plans["polynomial"]), "--controller", "pd"]
    base += ["--mismatch", "robot.m2=1.2", "--step", "1e-2"]

    def run(*extra):
        rc = main([*base, *extra])
        return rc, capsys.readouterr().err

    assert run("--kp", "100,200", "--kd", "5", "--out", str(tmp_path / "a.csv"))[0] == 0
    a = read_csv(tmp_path / "a.csv")["err_task"].max()
    assert run("--pd-bandwidth", "60", "--out", str(tmp_path / "b.csv"))[0] == 0
    b = read_csv(tmp_path / "b.csv")["err_task"].max()
    assert b < a  # stiffer gains track the heavier link better
    rc, err = run("--kp", "1,2,3", "--out", str(tmp_path / "c.csv"))
    assert rc == 2 and "--kp" in err and err.count("\n") == 1
    assert not (tmp_path / "c.csv").exists()
    for ctrl in ("feedforward", "computed-torque"):  # gains of pd only: never ignored
        rc = main(
            ["simulate", "five_bar_thesis", str(plans["polynomial"]), "--controller", ctrl]
            + ["--pd-bandwidth", "30", "--out", str(tmp_path / "c.csv")]
        )
        assert rc == 2 and "--controller pd" in capsys.readouterr().err
    assert not (tmp_path / "c.csv").exists()
