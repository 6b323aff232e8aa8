"""Time-optimal timing on a fixed path through the crossing (crossing.time_optimal).

References, all independent of the code under test:
- the issue's measurements: the NLP's time optimum 1.6236 s on the five-bar under
  0.3435 N m, and a fine-grid TOPP-RA run extrapolated to 1.5971 s;
- plain ``toppra`` written here (its own spline path, its own coefficient extraction from
  an inverse-dynamics callback, its own forward pass, the pole skipped instead of the
  crossing condition imposed) on the same number of uniform stages;
- the core's efforts (numeric Pinocchio) at the sampled states and its finite limit.
"""

import numpy as np
import pytest

import crossing
from crossing.analysis import analyse_crossing
from crossing.dynamics import efforts
from crossing.kinematics import motion_state
from crossing.path import LinePath
from crossing.sampling import sample_law
from crossing.time_optimal import (
    ConstantAccelerationLaw,
    crossing_grid,
    path_coefficients,
    plan_time_optimal,
    solve_topp,
)

LIMIT = 0.3435  # N m, the five-bar limit
NLP_TIME = 1.6236  # s, the NLP's time optimum reported in the issue
FINE_TOPP = 1.5971  # s, fine-grid TOPP-RA extrapolated, reported in the issue
N = 200  # stages: small for test speed


def _problem(*sets):
    return crossing.load_problem(
        "five_bar_thesis", ["nlp.objective=time", "plan.method=nlp", "plan.samples=121", *sets]
    )


def _path(p):
    return LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))


@pytest.fixture(scope="module")
def fb():
    p = _problem(f"limits.effort={LIMIT}")
    mech = crossing.build_mechanism(p)
    path = _path(p)
    ana = analyse_crossing(mech, path, None)
    return p, mech, path, ana


@pytest.fixture(scope="module")
def sol(fb):
    p, mech, path, _ = fb
    return plan_time_optimal(p, mech, path, n_grid=N)


def test_beats_the_nlp_and_not_the_optimum(sol):
    assert sol.found and sol.status == "ok" and sol.method == "nlp"
    tf = sol.extra["tf"]
    assert tf < NLP_TIME
    # a strictly feasible law cannot beat the true optimum; 200 stages are within 0.2 %
    assert FINE_TOPP * (1 - 1e-4) <= tf <= FINE_TOPP * 1.002
    assert sol.trajectory.t[-1] == pytest.approx(tf, rel=1e-12)


def _plain_toppra(mech, path, lim, n, s_star):
    """Plain TOPP-RA time on n uniform stages, the grid point nearest the pole dropped."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    x0, x1 = path.start, path.end
    spline = toppra.SplineInterpolator([0.0, 0.5, 1.0], np.array([x0, 0.5 * (x0 + x1), x1]))
    last = {"q": None, "x": None}

    def inv_dyn(x, xd, xdd):
        far = last["x"] is None or np.linalg.norm(x - last["x"]) > 0.05
        st = motion_state(mech, x, xd, xdd, None if far else last["q"], check_workspace=False)
        last["x"], last["q"] = np.array(x), st.q
        return efforts(mech, st).tau

    lim = np.asarray(lim, float)
    pc = toppra.constraint.SecondOrderConstraint.joint_torque_constraint(
        inv_dyn, np.column_stack([-lim, lim]), np.zeros(len(lim)), discretization_scheme=1
    )
    pc.dof = len(x0)
    grid = np.linspace(0.0, 1.0, n + 1)
    grid = grid[(np.abs(grid - s_star) > 0.25 / n) | (grid == 0) | (grid == 1)]
    algo = toppra.algorithm.TOPPRA([pc], spline, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    return float(np.sum(2 * np.diff(grid) / (sd[1:] + sd[:-1])))


def test_agrees_with_plain_toppra_on_the_same_stages(fb):
    p, mech, path, ana = fb
    s, k = crossing_grid(N, ana.s_star, grading=0.0)
    co = path_coefficients(mech, path, s, k, ana.condition)
    ours = solve_topp(co, p.effort_limit).duration
    ref = _plain_toppra(mech, path, p.effort_limit, N, ana.s_star)
    # same discretisation away from the pole; the pole's two stages differ: O(1/N^2)
    assert ours == pytest.approx(ref, rel=2e-4)


def test_efforts_within_limits_on_a_fine_verification_grid(fb, sol):
    p, mech, path, _ = fb
    law, ts = sol.law, sol.crossing_time
    tf = law.duration
    times = np.unique(np.concatenate([np.linspace(0.0, tf, 601), law.t, [ts]]))
    traj = sample_law(mech, path, law, times, crossing_time=ts)
    peak = np.max(np.abs(traj.tau), axis=0)
    # the stated tolerance: 1e-4 relative (between grid points, REFINE_RTOL)
    assert np.all(peak <= LIMIT * (1 + 1e-4))
    assert np.max(peak) >= LIMIT * (1 - 1e-3)  # bang-bang: a limit is reached
    assert sol.extra["max_violation_rel"] <= 1e-4


def test_crossing_condition_and_finite_limit(fb, sol):
    p, mech, path, ana = fb
    traj = sol.trajectory
    assert abs(sol.crossing_residual) < 1e-8
    assert len(sol.locus_times) == 1
    assert sol.locus_times[0] == pytest.approx(sol.crossing_time, abs=1e-9)
    k = traj.crossing_index
    assert traj.s[k] == pytest.approx(ana.s_star, abs=1e-12)
    sd, sdd = traj.s_d[k], traj.s_dd[k]
    assert sdd == pytest.approx(ana.condition.required_acceleration(sd), rel=1e-8)
    # the efforts at ts (the core's efforts_limit) are finite, within the limit, and the
    # limit of the directly solved efforts on both sides (s_dd is constant across ts)
    assert np.all(np.abs(traj.tau[k]) <= LIMIT * (1 + 1e-4))
    ts, eps = sol.crossing_time, 1e-5
    side = sample_law(mech, path, sol.law, np.array([ts - eps, ts + eps]))
    np.testing.assert_allclose(side.tau, [traj.tau[k]] * 2, atol=1e-4 * LIMIT)


def test_limit_rows_are_the_cores_finite_limit(fb):
    """Row at s* against efforts_limit (L'Hopital in time) of a constant-s_dd motion."""
    p, mech, path, ana = fb
    s, k = crossing_grid(50, ana.s_star)
    co = path_coefficients(mech, path, s, k, ana.condition)
    for sd in (0.5, 1.3):
        u = ana.condition.required_acceleration(sd)
        x0, x1 = sd**2 - 0.02 * u, sd**2 + 0.02 * u  # x(s) = x* + 2 u (s - s*)
        law = ConstantAccelerationLaw(
            np.array([ana.s_star - 0.01, ana.s_star + 0.01]),
            np.array([x0, x1]),
            np.array([u]),
            np.array([0.04 / (np.sqrt(x0) + np.sqrt(x1))]),
        )
        t_star = _instant(law, ana.s_star)
        assert law(t_star, 1) == pytest.approx(sd, rel=1e-9)
        tr = sample_law(mech, path, law, np.array([t_star]), crossing_time=t_star)
        row = co.A[k] * u + co.B[k] * sd**2 + co.C[k]
        np.testing.assert_allclose(row, tr.tau[0], rtol=1e-5, atol=1e-7)


def _instant(law, s_target):
    from scipy.optimize import brentq

    return brentq(lambda t: law(t, 0) - s_target, 0.0, law.duration, xtol=1e-15)


def test_coefficients_reproduce_the_cores_efforts(fb):
    p, mech, path, ana = fb
    s, k = crossing_grid(20, ana.s_star)
    co = path_coefficients(mech, path, s, k, ana.condition)
    rng = np.random.default_rng(3)
    for i in (1, 5, 9, 14, 19):
        sd, sdd = rng.uniform(0.2, 1.5), rng.uniform(-2.0, 2.0)
        x, xd, xdd = path.motion(s[i], sd, sdd)
        tau = efforts(mech, motion_state(mech, x, xd, xdd)).tau
        np.testing.assert_allclose(co.A[i] * sdd + co.B[i] * sd**2 + co.C[i], tau, atol=1e-10)


def test_law_derivatives_are_consistent(sol):
    law = sol.law
    t = np.linspace(0.01, law.duration - 0.01, 37)
    h = 1e-6
    np.testing.assert_allclose((law(t + h) - law(t - h)) / (2 * h), law(t, 1), atol=1e-6)
    # s_dd is piecewise constant: compare away from the stage boundaries
    mid = 0.5 * (law.t[1:] + law.t[:-1])[::17]
    d2 = (law(mid + h, 1) - law(mid - h, 1)) / (2 * h)
    np.testing.assert_allclose(d2, law(mid, 2), atol=1e-5)
    assert law(0.0) == 0.0 and law(law.duration) == 1.0
    assert law(0.0, 1) == 0.0 and law(law.duration, 1) == 0.0
    assert isinstance(law(0.3, 1), float)


def test_velocity_limit_is_met_and_slows_the_motion(fb, sol):
    p, mech, path, _ = fb
    vmax = 0.8 * float(np.max(sol.extra["peak_velocity"]))
    pv = _problem(f"limits.effort={LIMIT}", f"limits.velocity={vmax}")
    slow = plan_time_optimal(pv, mech, path, n_grid=N)
    assert slow.found
    assert slow.extra["tf"] > sol.extra["tf"]
    assert np.max(np.abs(slow.trajectory.qd)) <= vmax * (1 + 1e-4)


PAMINSA_PEAKS = "[15.6867,2.98469,13.1428,314.379]"  # its piecewise law's peaks [N m, N]
PAMINSA_NLP_TIME = 0.9807  # s, the NLP's time optimum reported in the issue
PAMINSA_FINE_TOPP = 0.952  # s, fine-grid TOPP-RA reported in the issue


@pytest.fixture(scope="module")
def pam():
    p = crossing.load_problem("paminsa_thesis", ["nlp.objective=time", "plan.method=nlp"])
    return crossing.build_mechanism(p), _path(p)


def test_paminsa_under_its_piecewise_peaks(pam):
    mech, path = pam
    p = crossing.load_problem(
        "paminsa_thesis",
        [
            "nlp.objective=time",
            "plan.method=nlp",
            "plan.samples=61",
            f"limits.effort={PAMINSA_PEAKS}",
        ],
    )
    out = plan_time_optimal(p, mech, path, n_grid=120)
    assert out.found and out.status == "ok"
    assert out.extra["tf"] < PAMINSA_NLP_TIME
    # first order in the stage length: about +1.3 % at 120 stages (0.07 % at 2000)
    assert PAMINSA_FINE_TOPP * (1 - 1e-3) <= out.extra["tf"] <= PAMINSA_FINE_TOPP * 1.02
    assert out.extra["max_violation_rel"] <= 1e-4
    assert abs(out.crossing_residual) < 1e-8


def test_too_tight_limits_are_infeasible(pam):
    """The PAMINSA's gravity needs efforts at rest: 1 mN m / 1 mN cannot hold it."""
    mech, path = pam
    p = crossing.load_problem(
        "paminsa_thesis", ["nlp.objective=time", "plan.method=nlp", "limits.effort=0.001"]
    )
    out = plan_time_optimal(p, mech, path, n_grid=60)
    assert not out.found
    assert out.status == "infeasible" and "limits.effort" in out.message
    assert out.trajectory is None


def test_needs_an_effort_limit(fb):
    _, mech, path, _ = fb
    with pytest.raises(crossing.ProblemError, match="limits.effort"):
        plan_time_optimal(_problem(), mech, path, n_grid=N)


def test_exact_controllable_sets_match_toppras_lp_solver(fb):
    """Our closed-form 2D LPs against toppra's Seidel LPs on the same rows."""
    p, mech, path, ana = fb
    s, k = crossing_grid(80, ana.s_star)
    co = path_coefficients(mech, path, s, k, ana.condition)
    for vel in (None, np.array([0.9, 0.9])):
        ours = solve_topp(co, p.effort_limit, vel)
        ref = solve_topp(co, p.effort_limit, vel, backend="toppra")
        assert ours.ok and ref.ok
        np.testing.assert_allclose(ours.K, ref.K, rtol=1e-9, atol=1e-12)
        assert ours.duration == pytest.approx(ref.duration, rel=1e-12)


def test_a_path_without_crossing_is_plain_topp(fb):
    p, mech, path, _ = fb
    short = LinePath(path.start, path(0.4))  # stops before the locus (s* ~ 0.5)
    out = plan_time_optimal(p, mech, short, n_grid=60)
    assert out.found and out.status == "ok"
    assert out.crossing_time is None and out.trajectory.crossing_index is None
    assert out.extra["max_violation_rel"] <= 1e-4
    assert np.max(np.abs(out.trajectory.tau)) >= LIMIT * (1 - 1e-2)


# ---------------------------------------------------------------- the nlp method's route


def test_cli_nlp_time_is_the_true_optimum(tmp_path):
    """`crossing plan --method nlp --set nlp.objective=time`: TOPP-RA through the crossing.

    References: the issue's fine-grid TOPP-RA time (1.5971 s) and the NLP's 1.6236 s; the
    CSV's efforts are the core's (numeric Pinocchio) on the sample grid.
    """
    import os
    import pathlib
    import subprocess
    import sys

    root = pathlib.Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "mt.csv"
    cmd = [sys.executable, "-m", "crossing", "plan", "five_bar_thesis", "--method", "nlp"]
    cmd += ["--set", "nlp.objective=time", "--set", f"limits.effort={LIMIT}", "--out", str(out)]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "TOPP-RA" in r.stdout + r.stderr
    data = crossing.read_csv(out)  # refuses NaN / non-finite values
    tf = float(data["t"][-1])
    assert abs(tf / FINE_TOPP - 1) <= 1e-3  # within 0.1 % of the fine-grid optimum
    assert tf < NLP_TIME * (1 - 1e-2)
    tau = np.column_stack([data["tau_q1"], data["tau_q2"]])
    assert np.max(np.abs(tau)) <= LIMIT * (1 + 1e-4)
    assert np.max(np.abs(tau)) >= LIMIT * (1 - 1e-3)  # the limit is active


def test_nlp_method_time_routes_to_topp_and_beats_the_spline_nlp(fb):
    from crossing.methods._nlp_fixed import plan_fixed

    p, mech, path, _ = fb
    sol = crossing.plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["algorithm"].startswith("topp-ra")
    assert abs(sol.crossing_residual) < 1e-8
    assert any("frees timing.crossing_time" in w for w in sol.warnings)
    # a second method on the same path and limits: the B-spline NLP's own time optimum
    spline = plan_fixed(p, mech, path, time_optimal=False)
    assert spline.found and spline.status == "ok", spline.message
    assert "ipopt_status" in spline.extra
    assert sol.extra["tf"] < spline.extra["tf"]
    assert spline.extra["tf"] == pytest.approx(NLP_TIME, rel=5e-3)
    assert np.max(spline.trajectory.peak_effort) <= LIMIT * (1 + 1e-4)


def test_nlp_method_time_without_the_crossing_condition_stays_on_the_nlp(fb):
    p = _problem(f"limits.effort={LIMIT}", "nlp.enforce_crossing=false")
    sol = crossing.plan(p, "nlp")
    assert "ipopt_status" in sol.extra and "IPOPT" in sol.message
    assert "algorithm" not in sol.extra
