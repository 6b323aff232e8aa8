"""--method nlp: fixed-path NLP through the Type 2 crossing (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

from crossing.analysis import analyse_crossing
from crossing.dynamics import efforts
from crossing.errors import ProblemError
from crossing.kinematics import motion_state
from crossing.path import LinePath
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem

PB = "five_bar_thesis"


@pytest.fixture(scope="module")
def poly():
    return plan(load_problem(PB), "polynomial")


@pytest.fixture(scope="module")
def effort_sol():
    return plan(load_problem(PB), "nlp")


def _recompute(mech, traj):
    """Efforts recomputed from the sampled motion (x, xd, xdd) by the core."""
    out = []
    for k in range(len(traj.t)):
        st = motion_state(
            mech, traj.x[k], traj.xd[k], traj.xdd[k], traj.q_full[k], check_workspace=False
        )
        out.append(efforts(mech, st).tau)
    return np.array(out)


def _check_reverified(sol, problem):
    mech = build_mechanism(problem)
    tr = sol.trajectory
    tau = _recompute(mech, tr)
    mask = np.ones(len(tr.t), bool)
    mask[tr.crossing_index] = False
    scale = np.max(np.abs(tr.tau))
    assert np.max(np.abs(tau[mask] - tr.tau[mask])) <= 1e-6 * scale
    assert abs(sol.crossing_residual) < 1e-8
    assert abs(sol.extra["crossing_residual"]) < 1e-8
    assert np.all(np.isfinite(tr.tau))


def test_min_effort_beats_eighth_order(poly, effort_sol):
    sol = effort_sol
    assert sol.found and sol.status == "ok", sol.message
    assert sol.method == "nlp"
    tr = sol.trajectory
    assert tr.effort_integral <= poly.trajectory.effort_integral
    assert np.all(np.isfinite(tr.peak_effort)) and np.max(tr.peak_effort) < 1.0
    assert sol.crossing_time == pytest.approx(1.0)
    assert sol.extra["crossing_speed"] == pytest.approx(1.0, abs=1e-8)
    assert len(sol.locus_times) == 1 and sol.locus_times[0] == pytest.approx(1.0, abs=1e-6)
    for key in ("ipopt_status", "iterations", "solve_time", "max_violation"):
        assert key in sol.extra
    assert sol.extra["model_error_rel"] < 1e-5
    _check_reverified(sol, load_problem(PB))


def test_min_time_under_eighth_order_peak(poly):
    peak = float(np.max(poly.trajectory.peak_effort))
    p = load_problem(PB, ["nlp.objective=time", f"limits.effort={peak}"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["tf"] < 2.0
    assert sol.trajectory.t[-1] == pytest.approx(sol.extra["tf"])
    assert np.max(sol.trajectory.peak_effort) <= peak * (1 + 1e-4)
    assert sol.extra["max_violation"] <= 1e-4 * peak
    _check_reverified(sol, p)


def test_min_peak_lower_than_eighth_order(poly):
    sol = plan(load_problem(PB, ["nlp.objective=peak"]), "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert np.max(sol.trajectory.peak_effort) < np.max(poly.trajectory.peak_effort)
    assert abs(sol.crossing_residual) < 1e-8


def test_without_crossing_constraint_shows_the_pole():
    sol = plan(load_problem(PB, ["nlp.enforce_crossing=false"]), "nlp")
    assert sol.found and sol.status == "crossing_violated", sol.message
    tr = sol.trajectory
    near = np.abs(tr.t - sol.crossing_time) < 0.02
    assert np.max(np.abs(tr.tau[near])) > 10.0  # tens of N m next to ts
    far = np.abs(tr.t - sol.crossing_time) > 0.3
    assert np.max(np.abs(tr.tau[far])) < 2.0  # the pole decays like 1/|t - ts|
    assert abs(sol.crossing_residual) > 1e-3


def test_too_tight_limits_are_infeasible():
    sol = plan(load_problem(PB, ["limits.effort=0.05"]), "nlp")
    assert not sol.found
    assert sol.status in ("infeasible", "solver_failed")
    assert sol.trajectory is None
    assert "limits.effort" in sol.message and "IPOPT" in sol.message


def test_time_needs_effort_limit():
    with pytest.raises(ProblemError, match="limits.effort"):
        plan(load_problem(PB, ["nlp.objective=time"]), "nlp")


def test_path_model_matches_core():
    from crossing.nlp.path_model import fit_path_dynamics

    p = load_problem(PB)
    mech = build_mechanism(p)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    ana = analyse_crossing(mech, path, 1.0)
    model = fit_path_dynamics(mech, path, ana.s_star)
    from crossing.nlp import _model_efforts

    rng = np.random.default_rng(0)
    s = rng.uniform(0, 1, 20)
    s = s[np.abs(s - ana.s_star) > 0.02]
    sd, sdd = rng.uniform(0.2, 1.5, len(s)), rng.uniform(-1, 1, len(s))
    tm = _model_efforts(model, s, sd, sdd)
    for i in range(len(s)):
        x, xd, xdd = path.motion(s[i], sd[i], sdd[i])
        tc = efforts(mech, motion_state(mech, x, xd, xdd)).tau
        assert np.allclose(tm[i], tc, rtol=1e-6, atol=1e-8)
