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
"""

from __future__ import annotations

import numpy as np
import pytest

from crossing.cli import main
from crossing.errors import ProblemError, TrajectoryFileError
from crossing.kinematics import joint_velocity, solve_pose
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem
from crossing.simulate import ClosedLoopDynamics, integrate, simulate
from crossing.singularity import type2_indicator
from crossing.trajectory import csv_columns, read_csv, write_csv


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
    r = simulate(problem, plans["polynomial_traj"], controller="computed-torque")
    assert r.max_err_task < 1e-9  # measured 2.1e-11 m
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
    r = simulate(problem, plans["quintic"])
    assert r.status == "ok" and r.mode_ok
    assert r.max_err_task < 1e-5  # measured 2.3e-7 m: the rigid ideal model follows
    assert np.max(r.max_effort) > 20  # but the plan demands ~27.6 N m near the pole


def test_saturation_breaks_the_quintic_not_the_eighth_order_law(problem, plans, eighth, peak8):
    lim = 2 * peak8
    r8 = simulate(problem, plans["polynomial"], saturate=lim)
    rq = simulate(problem, plans["quintic"], saturate=lim)
    assert not r8.saturated
    assert r8.max_err_task == pytest.approx(eighth.max_err_task, rel=1e-9)
    assert rq.saturated and np.all(rq.max_effort <= lim + 1e-12)
    assert rq.max_err_task > 1e-4  # measured 1.1e-3 m
    assert rq.max_err_task > 1e3 * r8.max_err_task


def test_mismatch_raises_error_and_feedback_reduces_it(problem, plans, eighth):
    ff = simulate(problem, plans["polynomial"], mismatch=["robot.m2=1.2"])
    pd = simulate(problem, plans["polynomial"], controller="pd", mismatch=["robot.m2=1.2"])
    ct = simulate(problem, plans["polynomial"], controller="computed-torque", mismatch={"m2": 1.2})
    assert ff.mismatch == {"m2": 1.2}
    assert ff.max_err_task > 1e-3 > 1e3 * eighth.max_err_task  # measured 1.3e-2 m
    assert pd.max_err_task < ff.max_err_task / 5  # measured 8.4e-4 m
    assert ct.max_err_task < pd.max_err_task  # measured 4.2e-5 m
    for r in (ff, pd, ct):
        assert r.mode_ok and r.closure_drift < 1e-10


def test_friction_slows_the_motion(problem, plans, eighth):
    r = simulate(problem, plans["polynomial"], friction=0.01)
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
