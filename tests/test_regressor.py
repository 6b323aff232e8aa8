"""The inertial-parameter regressor against numeric Pinocchio RNEA and the core's residual."""

import numpy as np
import pytest

import crossing
from crossing import regressor as rg
from crossing.analysis import analyse_crossing
from crossing.dynamics import crossing_residual, efforts
from crossing.kinematics import motion_state
from crossing.path import LinePath

PROBLEMS = ["five_bar_thesis", "paminsa_thesis", "three_rrr_line"]  # last: a model file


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


@pytest.fixture(scope="module")
def three_rrr():
    return crossing.load_problem("three_rrr_line")


def _inertia_block(problem, body):
    """pi of one model-file body from its keys, by pin.Inertia (not through the loader)."""
    import pinocchio as pin

    rp = problem.robot_params
    ixx, iyy, izz, ixy, ixz, iyz = rp[f"body.{body}.inertia"]
    Ic = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    inertia = pin.Inertia(rp[f"body.{body}.mass"], np.array(rp[f"body.{body}.com"]), Ic)
    return inertia.toDynamicParameters()


def test_body_keys_map_to_the_body_parameters_on_a_model_file_robot(three_rrr):
    # the platform hangs on joint c1, distal2 on b2 (the joint frames are the body frames)
    mech = crossing.build_mechanism(three_rrr)
    names = list(mech.model.names)
    pi = rg.parameters(mech)
    blocks = {"platform": names.index("c1") - 1, "distal2": names.index("b2") - 1}
    for body, j in blocks.items():
        assert np.allclose(pi[10 * j : 10 * j + 10], _inertia_block(three_rrr, body), atol=1e-14)
    keys = [
        "robot.body.platform.mass",
        "robot.body.platform.com[1]",
        "robot.body.platform.inertia[2]",
        "robot.body.distal2.inertia[1]",
        "robot.body.distal2.com[0]",
    ]
    pi0, J = rg.parameter_map(three_rrr, keys)
    assert np.array_equal(pi0, pi)
    for col, key in enumerate(keys):
        body = key.split(".")[2]
        j = blocks[body]
        h = 1e-4
        v = rg.key_value(three_rrr, key)
        ref = [_inertia_block(rg.with_key_values(three_rrr, {key: v + d}), body) for d in (h, -h)]
        fd = (ref[0] - ref[1]) / (2 * h)
        assert np.allclose(J[10 * j : 10 * j + 10, col], fd, atol=1e-9)
        others = np.delete(J[:, col], np.arange(10 * j, 10 * j + 10))
        assert np.all(others == 0)  # no other body moves
        assert np.max(np.abs(fd)) > 0.01  # a real test


def test_body_mass_sensitivity_against_finite_differences_on_a_model_file_robot(three_rrr):
    problem = three_rrr
    mech = crossing.build_mechanism(problem)
    path = _path(problem)
    ana = analyse_crossing(mech, path, problem.crossing_speed, n_scan=41)
    keys = ["robot.body.distal2.mass", "robot.body.platform.com[1]"]
    pi, J = rg.parameter_map(problem, keys)
    rows = rg.condition_rows(mech, ana.kin, path.tangent(0.0), path.curvature(0.0))
    sens = rg.sensitivities(rows, pi, problem.crossing_speed, keys, ["kg", "m"], J)
    h = 1e-4
    for s, key in zip(sens, keys, strict=True):
        v = rg.key_value(problem, key)
        sdd = []
        for dv in (h, -h):
            m2 = crossing.build_mechanism(rg.with_key_values(problem, {key: v + dv}))
            sdd.append(analyse_crossing(m2, path, problem.crossing_speed, n_scan=41).s_dd)
        fd = (sdd[0] - sdd[1]) / (2 * h)
        assert s.d_s_dd == pytest.approx(fd, rel=1e-5)
        assert abs(fd) > 1.0


def test_key_value_refuses_vectors_without_a_component(three_rrr):
    from crossing.errors import ProblemError

    assert rg.key_value(three_rrr, "robot.body.platform.com[1]") == -0.12
    with pytest.raises(ProblemError, match=r"give one component, robot.body.platform.com\[0\]"):
        rg.key_value(three_rrr, "robot.body.platform.com")
    with pytest.raises(ProblemError, match="has no component 3"):
        rg.key_value(three_rrr, "robot.body.platform.com[3]")
