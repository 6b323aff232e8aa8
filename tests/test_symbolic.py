"""The CasADi symbolic twin is held to numeric Pinocchio at seeded random states."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from crossing.dynamics import efforts, efforts_limit
from crossing.free_path.nodes import node_functions
from crossing.kinematics import joint_velocity, motion_state, solve_pose
from crossing.nlp.symbolic import SymbolicMechanism, time_derivative
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem
from crossing.singularity import uncontrollable_motion
from problems import REGISTRY as PROBLEMS

CASES = ["five_bar_thesis", "paminsa_thesis"]
assert set(CASES) <= set(PROBLEMS)


@pytest.fixture(scope="module", params=CASES)
def twin(request):
    p = load_problem(request.param)
    mech = build_mechanism(p)
    return p, mech, SymbolicMechanism(mech)


def test_rnea_matches_pinocchio(twin):
    _, mech, sm = twin
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, v, a = rng.uniform(-2, 2, (3, mech.nv))
        ours = np.array(sm.rnea_fn(q, v, a)).ravel()
        ref = mech.rnea(q, v, a)
        assert np.allclose(ours, ref, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(ref))))


def test_closure_and_jacobians_match_pinocchio(twin):
    _, mech, sm = twin
    q = ca.SX.sym("q", mech.nq)
    jac = ca.Function("J", [q], [ca.jacobian(sm.closure(q), q)])
    rng = np.random.default_rng(2)
    for _ in range(10):
        qv = rng.uniform(-2, 2, mech.nq)
        kin = mech.evaluate(qv)
        assert np.allclose(np.array(sm.closure_fn(qv)).ravel(), kin.closure, atol=1e-12)
        assert np.allclose(np.array(sm.task_fn(qv)).ravel(), kin.task, atol=1e-12)
        assert np.allclose(np.array(jac(qv)), kin.closure_jacobian, atol=1e-10)


def test_task_jacobian_and_drifts_on_closed_configurations(twin):
    """On the closed-loop set (where the core's rz row is exact) Jacobians and drifts agree.

    The core reads the rotation rate of an ``rz`` task from the angular velocity, which
    equals d/dt atan2(R10, R00) only while the frame does not tilt (true on the
    PAMINSA's closed configurations and motions): hence closed ones here.
    """
    p, mech, sm = twin
    q, qd = ca.SX.sym("q", mech.nq), ca.SX.sym("qd", mech.nv)
    h = ca.vertcat(sm.closure(q), sm.task(q))
    H = ca.jacobian(h, q)
    drift = time_derivative(ca.mtimes(H, qd), [(q, qd)])
    fun = ca.Function("f", [q, qd], [H, drift])
    rng = np.random.default_rng(3)
    start, end = np.asarray(p.path_start), np.asarray(p.path_end)
    for s in (0.1, 0.35, 0.8):
        kin = solve_pose(mech, start + s * (end - start))
        qdv = joint_velocity(kin, rng.normal(size=mech.n_task))  # closure-consistent
        Hn, dn = (np.array(v) for v in fun(kin.q, qdv))
        ref_H = np.vstack([kin.closure_jacobian, kin.task_jacobian])
        assert np.allclose(Hn, ref_H, atol=1e-10)
        cd, td = mech.drifts(kin.q, qdv)
        assert np.allclose(dn.ravel(), np.concatenate([cd, td]), atol=1e-9)


def test_node_residuals_vanish_on_a_core_state(twin):
    """A regular state of the core satisfies the NLP's node equations to round-off."""
    p, mech, sm = twin
    F, _ = node_functions(sm)
    start, end = np.asarray(p.path_start), np.asarray(p.path_end)
    d = end - start
    st = motion_state(mech, start + 0.3 * d, 0.7 * d, -0.4 * d)
    e = efforts(mech, st)
    r = np.array(F(st.q, st.qd, st.qdd, e.tau, e.closure_forces, st.x, st.xd, st.xdd)).ravel()
    scale = max(1.0, float(np.max(np.abs(mech.rnea(st.q, st.qd, st.qdd)))))
    assert np.max(np.abs(r)) < 1e-9 * scale


def test_crossing_node_reproduces_the_core_limit():
    """Five-bar 8th-order law at ts: the crossing-node equations hold with the core's limit.

    The core's limit is a bordered solve with central differences (1e-5 s); the node
    function differentiates exactly. Their agreement checks both.
    """
    p = load_problem("five_bar_thesis")
    mech = build_mechanism(p)
    sm = SymbolicMechanism(mech)
    sol = plan(p, "polynomial")
    law = sol.law
    start, end = np.asarray(p.path_start), np.asarray(p.path_end)
    d = end - start
    ts = sol.crossing_time

    def state_at(t):
        return motion_state(mech, start + law(t, 0) * d, law(t, 1) * d, law(t, 2) * d)

    st = state_at(ts)
    h = 1e-4
    qddd = (state_at(ts + h).qdd - state_at(ts - h).qdd) / (2 * h)
    lim, _ = efforts_limit(mech, state_at, ts)
    n = uncontrollable_motion(mech, st.kin).n
    n = n / np.linalg.norm(n)
    _, Fx = node_functions(sm)
    r = np.array(
        Fx(
            st.q, st.qd, st.qdd, qddd, n, lim.tau, lim.closure_forces,
            st.x, st.xd, st.xdd, law(ts, 3) * d,
        )
    ).ravel()  # fmt: skip
    nv = mech.nv
    assert np.max(np.abs(r[: 3 * nv])) < 1e-10  # pose, velocity, acceleration
    assert np.max(np.abs(r[3 * nv : 4 * nv])) < 1e-8  # balance (crossing condition)
    assert np.max(np.abs(r[4 * nv : 5 * nv])) < 1e-5  # jerk (finite-difference qddd)
    assert np.max(np.abs(r[5 * nv : 6 * nv + 1])) < 1e-8  # on the locus, |n| = 1
    assert abs(r[-1]) < 1e-4  # L'Hopital row, to the finite-difference accuracy
