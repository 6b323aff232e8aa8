"""--method nlp: fixed-path NLP through the Type 2 crossing (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

from crossing.analysis import analyse_crossing
from crossing.dynamics import efforts
from crossing.errors import ProblemError
from crossing.kinematics import motion_state
from crossing.nlp.effort_weights import weighted_effort_integral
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


def _obj(sol, weights) -> float:
    """The weighted effort objective of a plan's samples (integral of sum w tau^2)."""
    return weighted_effort_integral(sol.trajectory.t, sol.trajectory.tau, weights)


def _recompute(mech, traj):
    """Efforts recomputed from the sampled motion (x, xd, xdd) by the core.

    The crossing sample (where the direct solve is singular: its efforts are the finite
    limit) is left NaN.
    """
    out = []
    for k in range(len(traj.t)):
        if k == traj.crossing_index:
            out.append(np.full(traj.tau.shape[1], np.nan))
            continue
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
    w = sol.extra["effort_weights"]
    assert _obj(sol, w) <= _obj(poly, w)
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


# fixed duration and crossing speed s_d(ts) = 1: the efforts must exceed 0.05 N m and the
# joints must move faster than 0.3 rad/s somewhere
@pytest.mark.parametrize("key, value", [("limits.effort", 0.05), ("limits.velocity", 0.3)])
def test_too_tight_limits_are_infeasible(key, value):
    sol = plan(load_problem(PB, [f"{key}={value}"]), "nlp")
    assert not sol.found
    assert sol.status in ("infeasible", "solver_failed")
    assert sol.trajectory is None
    assert key in sol.message and "IPOPT" in sol.message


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
    from crossing.nlp import model_efforts

    rng = np.random.default_rng(0)
    s = rng.uniform(0, 1, 20)
    s = s[np.abs(s - ana.s_star) > 0.02]
    sd, sdd = rng.uniform(0.2, 1.5, len(s)), rng.uniform(-1, 1, len(s))
    tm = model_efforts(model, s, sd, sdd)
    for i in range(len(s)):
        x, xd, xdd = path.motion(s[i], sd[i], sdd[i])
        tc = efforts(mech, motion_state(mech, x, xd, xdd)).tau
        assert np.allclose(tm[i], tc, rtol=1e-6, atol=1e-8)


# ---------------------------------------------------------------- velocity limits


@pytest.fixture(scope="module")
def min_time(poly):
    peak = float(np.max(poly.trajectory.peak_effort))
    sets = ["nlp.objective=time", f"limits.effort={peak}"]
    return sets, plan(load_problem(PB, sets), "nlp")


def test_velocity_limit_is_met_and_slows_the_motion(min_time):
    sets, free = min_time
    assert free.found, free.message
    vmax = float(np.max(np.abs(free.trajectory.qd)))
    limit = 0.8 * vmax
    p = load_problem(PB, [*sets, f"limits.velocity={limit}"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    qd = np.abs(sol.trajectory.qd)  # re-verified by the core on the sample grid
    assert np.max(qd) <= limit * (1 + 1e-4)
    assert np.max(qd) >= limit * (1 - 1e-2)  # the limit is active
    assert sol.extra["tf"] > free.extra["tf"] + 0.05
    assert sol.extra["max_violation_rel"] <= 1e-4
    assert np.max(sol.trajectory.peak_effort) <= p.effort_limit[0] * (1 + 1e-4)
    _check_reverified(sol, p)


# ---------------------------------------------------------------- helpers, caching


def test_limit_violations():
    from types import SimpleNamespace

    from crossing.nlp import limit_violations

    tr = SimpleNamespace(tau=np.array([[0.5, -1.2], [0.1, 0.2]]), qd=np.array([[3.0, 0.0]] * 2))
    none = SimpleNamespace(effort_limit=None, velocity_limit=None)
    assert limit_violations(tr, none) == (0.0, 0.0)
    eff = SimpleNamespace(effort_limit=np.array([1.0, 1.0]), velocity_limit=None)
    assert limit_violations(tr, eff) == pytest.approx((0.2, 0.2))
    both = SimpleNamespace(effort_limit=np.array([1.0, 2.0]), velocity_limit=np.array([2.0, 1.0]))
    assert limit_violations(tr, both) == pytest.approx((1.0, 0.5))
    loose = SimpleNamespace(effort_limit=np.array([9.0, 9.0]), velocity_limit=np.array([9.0, 9]))
    assert limit_violations(tr, loose) == (0.0, 0.0)


def test_solver_is_reused_with_new_parameters(effort_sol):
    from crossing.nlp import fixed

    assert effort_sol.found
    p = load_problem(PB, ["timing.crossing_speed=0.9"])
    sol = plan(p, "nlp")  # same structure as effort_sol: built once
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["nlp_cached"] and sol.extra["build_time"] == 0.0
    assert sol.extra["crossing_speed"] == pytest.approx(0.9, abs=1e-8)
    assert abs(sol.crossing_residual) < 1e-8
    # a freshly built NLP gives the same optimum
    fixed.SOLVER_CACHE.clear()
    fresh = plan(p, "nlp")
    assert not fresh.extra["nlp_cached"]
    assert fresh.trajectory.effort_integral == pytest.approx(
        sol.trajectory.effort_integral, rel=1e-9
    )


def test_truncation_per_block_ignores_noise_columns():
    from crossing.nlp.path_model import _truncate

    na, deg = 2, 30
    k = np.arange(deg + 1)[:, None]
    decay = 0.5**k * np.ones((1, 4 * na))
    coef = decay.copy()
    coef[:, 1] = 1e-17 * np.cos(k[:, 0])  # a joint that does not move: round-off noise
    coef[:, 2 * na : 3 * na] = 0.0  # G_C vanishes (no gravity work along the path)
    out, sizes = _truncate(coef, na, 1e-8)
    assert sizes[2] == 0
    assert 26 <= sizes[0] <= 29 and sizes[0] == sizes[1] == sizes[3]
    assert out.shape[0] == max(sizes)
    assert np.all(out[:, 2 * na : 3 * na] == 0.0)


# ---------------------------------------------------------------- joint limits


def _limited(monkeypatch, lower=None, upper=None):
    """Make plan() build mechanisms with the given joint position limits (index: value)."""
    from crossing import planning

    real = planning.build_mechanism

    def build(problem):
        mech = real(problem)
        lo = np.array(mech.model.lowerPositionLimit)
        hi = np.array(mech.model.upperPositionLimit)
        for i, v in (lower or {}).items():
            lo[i] = v
        for i, v in (upper or {}).items():
            hi[i] = v
        mech.model.lowerPositionLimit, mech.model.upperPositionLimit = lo, hi
        return mech

    monkeypatch.setattr(planning, "build_mechanism", build)


def test_thesis_robots_set_no_joint_limits(five_bar):
    from crossing.nlp import joint_position_bounds

    lo, hi = joint_position_bounds(five_bar)
    assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))


def test_path_outside_joint_limits_is_refused(monkeypatch, effort_sol):
    q = effort_sol.trajectory.q_full
    mid = 0.5 * (q[:, 0].min() + q[:, 0].max())
    _limited(monkeypatch, upper={0: mid})
    sol = plan(load_problem(PB), "nlp")
    assert not sol.found and sol.status == "invalid_motion"
    assert sol.trajectory is None
    assert "joint limits" in sol.message and "path.start" in sol.message
    assert f"{mid:.6g}" in sol.message


def test_joint_limits_that_hold_are_accepted(monkeypatch, effort_sol):
    q = effort_sol.trajectory.q_full
    _limited(monkeypatch, lower={0: q[:, 0].min() - 0.01}, upper={0: q[:, 0].max() + 0.01})
    sol = plan(load_problem(PB), "nlp")
    assert sol.found and sol.status == "ok", sol.message


def test_joint_limit_violation_names_the_joint(five_bar):
    from crossing.nlp import joint_limit_violation

    q = np.zeros((3, five_bar.model.nq))
    assert joint_limit_violation(five_bar, q) is None  # no limits in the model
    m = five_bar.model
    hi0 = np.array(m.upperPositionLimit)
    try:
        hi = hi0.copy()
        hi[1] = -0.5
        m.upperPositionLimit = hi
        msg = joint_limit_violation(five_bar, q, ["t = 0", "t = 1", "t = 2"])
        assert msg is not None and str(m.names[2]) in msg and "t = 0" in msg
        assert "-0.5" in msg
    finally:
        m.upperPositionLimit = hi0


# ---------------------------------------------------------------- PAMINSA-4D3L

PM = "paminsa_thesis"


@pytest.fixture(scope="module")
def pam_piecewise():
    return plan(load_problem(PM), "piecewise")


@pytest.fixture(scope="module")
def pam_effort():
    return plan(load_problem(PM), "nlp")


def test_paminsa_min_effort_beats_piecewise(pam_piecewise, pam_effort):
    sol = pam_effort
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["warm_start"].startswith("piecewise")
    w = sol.extra["effort_weights"]
    assert _obj(sol, w) < _obj(pam_piecewise, w)
    assert abs(sol.crossing_residual) < 1e-8
    assert sol.extra["model_error_rel"] < 1e-5
    assert sol.crossing_time == pytest.approx(2.0)


def test_paminsa_effort_weights_normalise_each_actuator(pam_piecewise, pam_effort):
    """Issue 22: N m and N are not summed as they come. By default each actuator is
    weighted by 1/peak^2 of the NLP's warm law, the thesis's piecewise law (eqs
    5.59-5.60), whose peaks the piecewise plan samples independently; the optimum then
    keeps every rotary peak near the thesis law's (the plain sum, nlp.effort_weights =
    1, lets the slider's ~315 N dominate: rotary peaks about 60 / 29 / 60 N m against
    16 / 3 / 13), and the solution says which weights it used."""
    sol = pam_effort
    ref = pam_piecewise.trajectory.peak_effort
    w = np.array(sol.extra["effort_weights"])
    assert sol.extra["effort_weights_from"] == "warm-start peaks"
    assert np.allclose(w * ref**2, 1.0, rtol=0.1)  # the NLP's grid peaks vs the samples
    assert np.all(sol.trajectory.peak_effort[:3] < 1.5 * ref[:3])
    assert "from warm-start peaks" in sol.message
    assert sol.extra["effort_objective"] == pytest.approx(_obj(sol, w), rel=1e-12)
    plain = plan(load_problem(PM, ["nlp.effort_weights=1"]), "nlp")
    assert plain.found and plain.status == "ok", plain.message
    assert plain.extra["effort_weights"] == [1.0] * 4
    assert plain.extra["effort_weights_from"] == "nlp.effort_weights"
    # each is the optimum of its own objective (both motions are admissible in both NLPs)
    assert _obj(plain, None) < _obj(sol, None)
    assert _obj(sol, w) < _obj(plain, w)
    assert np.all(plain.trajectory.peak_effort[:3] > 1.8 * ref[:3])


def test_effort_weights_from_limits_and_refused_values():
    """With limits.effort the weights are 1/limit^2 (efforts as fractions of what each
    actuator gives); a weight that is not positive, or a list of the wrong length, is
    refused naming nlp.effort_weights."""
    sol = plan(load_problem("five_bar_thesis", ["limits.effort=[0.5, 0.4]"]), "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["effort_weights_from"] == "limits.effort"
    assert np.allclose(sol.extra["effort_weights"], [1 / 0.5**2, 1 / 0.4**2], rtol=1e-12)
    for bad in ("-1", "0", "[1, 2, 3]"):
        with pytest.raises(ProblemError, match="nlp.effort_weights"):
            load_problem(PM, [f"nlp.effort_weights={bad}"])


def test_paminsa_min_peak_converges(pam_piecewise):
    sol = plan(load_problem(PM, ["nlp.objective=peak"]), "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["ipopt_status"] == "Solve_Succeeded"
    assert sol.extra["iterations"] < 200
    # the peak over all actuators (qv, about 310 N, gravity) is lowered
    assert np.max(sol.trajectory.peak_effort) < np.max(pam_piecewise.trajectory.peak_effort)
    assert len(sol.extra["peak_scale"]) == 4
    assert abs(sol.crossing_residual) < 1e-8
    # one single pass, also between the NLP grid points (the small actuators are free)
    assert not sol.warnings
    assert np.min(sol.law(np.linspace(0.0, 2.4, 20001), 1)) >= -1e-12


def test_paminsa_min_time_under_piecewise_peaks(pam_piecewise):
    peaks = pam_piecewise.trajectory.peak_effort
    lim = "[" + ",".join(f"{float(v)!r}" for v in peaks * 1.0001) + "]"
    p = load_problem(PM, ["nlp.objective=time", f"limits.effort={lim}"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["tf"] < 2.4
    assert np.all(sol.trajectory.peak_effort <= p.effort_limit * (1 + 1e-4))
    assert abs(sol.crossing_residual) < 1e-8


def test_min_time_says_it_frees_the_crossing_keys(min_time):
    _, sol = min_time
    freed = [w for w in sol.warnings if "frees" in w]
    assert len(freed) == 1
    assert "timing.crossing_time and timing.crossing_speed" in freed[0]
    # they really were free: the optimum crosses at another speed than the given one
    p = load_problem(PB)
    assert abs(sol.extra["crossing_speed"] - p.crossing_speed) > 1e-3
    effort = plan(load_problem(PB, ["plan.samples=51"]), "nlp")
    assert not [w for w in effort.warnings if "frees" in w]


def test_ipopt_statuses_map_once():
    from crossing.nlp.result import IPOPT_INFEASIBLE, IPOPT_OK, solution_status

    assert {solution_status(s) for s in IPOPT_OK} == {"ok"}
    assert {solution_status(s) for s in IPOPT_INFEASIBLE} == {"infeasible"}
    assert solution_status("Maximum_Iterations_Exceeded") == "solver_failed"
