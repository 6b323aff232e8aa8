"""The inertial-parameter regressor against numeric Pinocchio RNEA and the core's residual."""

import numpy as np
import pytest

import crossing
from crossing import regressor as rg
from crossing.analysis import analyse_crossing
from crossing.dynamics import crossing_residual, efforts
from crossing.kinematics import motion_state
from crossing.path import LinePath

PROBLEMS = ["five_bar_thesis", "paminsa_thesis"]


def _path(problem):
    return LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))


@pytest.fixture(scope="module", params=PROBLEMS)
def case(request):
    problem = crossing.load_problem(request.param)
    mech = crossing.build_mechanism(problem)
    ana = analyse_crossing(mech, _path(problem), problem.crossing_speed, n_scan=41)
    return problem, mech, ana


def test_regressor_times_parameters_is_rnea_at_random_states(case):
    _, mech, _ = case
    rng = np.random.default_rng(7)
    pi = rg.parameters(mech)
    assert pi.shape == (10 * (mech.model.njoints - 1),)
    assert len(rg.parameter_names(mech)) == pi.size == len(rg.parameter_units(mech))
    for _ in range(5):
        q, qd, qdd = rng.uniform(-1, 1, size=(3, mech.nv))
        tau = mech.rnea(q, qd, qdd)
        Y = rg.regressor(mech, q, qd, qdd)
        assert np.max(np.abs(Y @ pi - tau)) <= 1e-12 * max(1.0, np.max(np.abs(tau)))


def test_regressor_is_right_where_crba_is_not(case):
    # the PAMINSA tree is not depth-first (CRBA misses entries): the regressor's mass
    # matrix columns, Y(q, 0, e_k) - Y(q, 0, 0), must equal RNEA's, not CRBA's
    _, mech, _ = case
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, mech.nv)
    z = np.zeros(mech.nv)
    pi = rg.parameters(mech)
    Y0 = rg.regressor(mech, q, z, z)
    for k in rng.choice(mech.nv, 4, replace=False):
        e = np.eye(mech.nv)[k]
        col_y = (rg.regressor(mech, q, z, e) - Y0) @ pi
        col_rnea = mech.rnea(q, z, e) - mech.rnea(q, z, z)
        assert np.allclose(col_y, col_rnea, atol=1e-12, rtol=0)


def test_condition_rows_match_core_condition(case):
    _, mech, ana = case
    pi = rg.parameters(mech)
    rows = rg.condition_rows(mech, ana.kin, _path_tangent(case), np.zeros(mech.n_task))
    a, b, c = rows.coefficients(pi)
    cond = ana.condition
    scale = max(abs(cond.a), abs(cond.b), abs(cond.c))
    assert abs(a - cond.a) <= 1e-9 * scale
    assert abs(b - cond.b) <= 1e-9 * scale
    assert abs(c - cond.c) <= 1e-9 * scale
    assert rows.required_acceleration(pi, ana.s_d) == pytest.approx(ana.s_dd, rel=1e-9)


def _path_tangent(case):
    problem = case[0]
    return _path(problem).tangent(0.0)


def test_crossing_row_equals_core_residual_off_condition(case):
    # at the crossing pose with a motion that violates the condition, n . Y pi == n . RNEA
    _, mech, ana = case
    rng = np.random.default_rng(11)
    for _ in range(3):
        xd, xdd = rng.uniform(-0.3, 0.3, size=(2, mech.n_task))
        st = motion_state(mech, ana.point, xd, xdd, ana.kin.q, check_workspace=False)
        ref = crossing_residual(mech, st.kin, st.qd, st.qdd)
        val = rg.crossing_row(mech, st.kin, st.qd, st.qdd) @ rg.parameters(mech)
        assert val == pytest.approx(ref, abs=1e-10 * max(1.0, abs(ref)))
        assert abs(ref) > 1e-6  # a real test: the motion is off the condition


def test_effort_rows_match_direct_efforts(case):
    problem, mech, ana = case
    path = _path(problem)
    st = motion_state(mech, path(0.3), path.tangent(0.3) * 0.4, path.tangent(0.3) * 0.2)
    E = rg.effort_rows(mech, st.kin, st.qd, st.qdd)
    ref = efforts(mech, st).tau
    assert np.allclose(E @ rg.parameters(mech), ref, atol=1e-9 * max(1, np.max(np.abs(ref))))


def test_sensitivity_of_required_acceleration_against_finite_differences():
    # PAMINSA counterweight: d s_dd / d m_cw from the regressor vs re-analysed problems
    problem = crossing.load_problem("paminsa_thesis")
    mech = crossing.build_mechanism(problem)
    path = _path(problem)
    ana = analyse_crossing(mech, path, problem.crossing_speed, n_scan=41)
    pi, J = rg.parameter_map(problem, ["robot.m_cw", "robot.m_pl"])
    rows = rg.condition_rows(mech, ana.kin, path.tangent(0.0), path.curvature(0.0))
    sens = rg.sensitivities(
        rows, pi, problem.crossing_speed, ["robot.m_cw", "robot.m_pl"], ["kg", "kg"], J
    )
    h = 1e-3
    for s, key in zip(sens, ["robot.m_cw", "robot.m_pl"], strict=True):
        v = problem.robot_params[key.removeprefix("robot.")]
        sdd = []
        for dv in (h, -h):
            p2 = problem.with_overrides({key: v + dv})
            m2 = crossing.build_mechanism(p2)
            sdd.append(analyse_crossing(m2, path, problem.crossing_speed, n_scan=41).s_dd)
        fd = (sdd[0] - sdd[1]) / (2 * h)
        assert s.d_s_dd == pytest.approx(fd, rel=1e-5)
    # the figure: about 10 m/s^2 of x_dd per kg of counterweight (x = 0.3 s)
    assert 0.3 * sens[0].d_s_dd == pytest.approx(-10, rel=0.3)


def test_form_rows_match_core_crossing_form(case):
    _, mech, ana = case
    names, R = rg.form_rows(mech, ana.kin)
    ref = dict(ana.form.terms())
    vals = R @ rg.parameters(mech)
    scale = max(abs(v) for v in ref.values())
    assert names == [k for k, _ in ana.form.terms()]
    for k, v in zip(names, vals, strict=True):
        assert v == pytest.approx(ref[k], abs=1e-9 * scale)
