"""The free-path NLP on spatial robots with ball joints: the Delta and the 3-RPS.

The NLP's configuration is (nq,) (unit quaternions), its motion tangent (nv,), and the
Delta's six idle rod spins are held by idle rows (crossing/free_path/nodes.py). Each
solution is held to numeric Pinocchio after the solve: the balance of ``pin.rnea`` by the
planned efforts through the closure rows at every sample, the crossing residual
``n . RNEA`` at the crossing with ``n`` from an SVD of the numeric stack, and the NLP's own
crossing efforts (from the CasADi twin) against the core's (numeric Pinocchio).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import crossing
from crossing.kinematics import motion_state

NODES = 8
"""Spline intervals of the free path: one solve on these trees (nv = 24 and 9)."""


@pytest.fixture(scope="module", params=["delta_line", "three_rps_tilt"])
def free(request):
    """(problem, mechanism, free-path solution), planned once per robot."""
    p = crossing.load_problem(
        request.param, ["nlp.path=free", f"nlp.nodes={NODES}", "plan.samples=61"]
    )
    mech = crossing.build_mechanism(p)
    sol = crossing.plan(p, "nlp")
    return p, mech, sol


def _state(mech, tr, k):
    return motion_state(mech, tr.x[k], tr.xd[k], tr.xdd[k], tr.q_full[k])


def test_free_path_converges_off_the_line(free):
    p, mech, sol = free
    assert mech.nq > mech.nv  # ball joints: the configuration is not the tangent
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["path"] == "free"
    assert sol.extra["ipopt_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert sol.extra["max_path_deviation"] > 1e-3  # [m or rad]: the motion left the line
    # the free optimum is no worse than the line's own (the fixed-path warm start)
    assert sol.extra["objective_value"] <= sol.extra["warm_objective"] * (1 + 1e-6)


def test_planned_efforts_balance_pinocchio_rnea(free):
    p, mech, sol = free
    tr = sol.trajectory
    m, d = mech.model, mech.model.createData()
    scale = float(np.abs(tr.tau).max())
    worst = 0.0
    for k in range(0, len(tr.t), 3):
        if k == tr.crossing_index:
            continue
        st = _state(mech, tr, k)
        for _, i in mech.ball_joints:  # unit quaternions
            assert abs(np.linalg.norm(tr.q_full[k][i : i + 4]) - 1.0) < 1e-12
        r = pin.rnea(m, d, st.q, st.qd, st.qdd) - mech.S.T @ tr.tau[k]
        Jc = st.kin.closure_jacobian  # (nv - na, nv): real closure rows, then idle rows
        lam = np.linalg.lstsq(Jc.T, r, rcond=None)[0]
        worst = max(worst, float(np.abs(r - Jc.T @ lam).max()))
    assert worst < 1e-8 * scale


def test_crossing_residual_and_the_twins_efforts_agree_with_pinocchio(free):
    p, mech, sol = free
    tr = sol.trajectory
    k = tr.crossing_index
    st = _state(mech, tr, k)
    A = np.vstack([st.kin.closure_jacobian, mech.S])  # [Jc; E; S] (nv, nv), singular here
    sv, Vt = np.linalg.svd(A)[1:]
    assert sv[-1] < 1e-6 * sv[0]
    n = Vt[-1]
    rnea = pin.rnea(mech.model, mech.model.createData(), st.q, st.qd, st.qdd)
    scale = float(np.abs(tr.tau).max())
    # the Delta's idle rows in the NLP are the seed's (the core projects them at each q):
    # measured 3e-7 N m on efforts of ~10 N m; the 3-RPS (no idle motion) 1e-11 N
    assert abs(n @ rnea) < 1e-6 * scale
    assert abs(sol.crossing_residual) < 1e-6 * scale
    # the NLP's crossing configuration and efforts (the symbolic twin, its finite limit)
    # are the core's (numeric Pinocchio, its L'Hopital solve): measured 8e-2 N of 159 N on
    # the 3-RPS (the planar five-bar, nq == nv, shows 2e-4 of its crossing efforts too)
    assert sol.extra["branch_gap"] < 1e-6
    tau_nlp = np.asarray(sol.extra["crossing_effort_nlp"])
    assert np.abs(tau_nlp - tr.tau[k]).max() < 1e-3 * scale
