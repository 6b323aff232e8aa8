"""The ``crossing-aware`` controller (issue 26): it crosses where computed torque fails.

The case is the issue's own: the PAMINSA thesis plan (piecewise law, 2.4 s, one Type 2
crossing) on a robot whose platform is 20 % heavier than the controller's model
(``robot.m_pl x 1.2``). Task-space computed torque on the nominal model ends
``off_plan`` (5.7e-3 m, measured at steps 2, 2.5 and 5 ms alike); the crossing-aware law
(planned efforts + PD on the actuated joints shaped by the regularised actuated inertia
along the plan, 30 rad/s) ends ``ok`` (8.6e-4 m, one crossing, planned assembly mode).
Why: computed torque damps its inversion where the effort-to-task map loses rank, so
its authority drops near the crossing, exactly where the heavier platform pulls the
motion off; the crossing-aware gains grow there with the (bounded) actuated inertia.
"""

from __future__ import annotations

import numpy as np
import pytest

from crossing.kinematics import solve_pose
from crossing.planning import plan
from crossing.problem import load_problem
from crossing.sim import read_plan, simulate
from crossing.sim.control import plan_inertia
from crossing.sim.dynamics import actuated_inertia, locked_sigma_min, regularised_inertia

STEP = 5e-3  # the results below are those of 2 and 2.5 ms to 3 digits


@pytest.fixture(scope="module")
def paminsa():
    pb = load_problem("paminsa_thesis")
    return pb, plan(pb).trajectory


def test_crossing_aware_crosses_where_computed_torque_fails(paminsa):
    pb, tr = paminsa
    ct = simulate(pb, tr, "computed-torque", mismatch={"m_pl": 1.2}, step=STEP)
    ca = simulate(pb, tr, "crossing-aware", mismatch={"m_pl": 1.2}, step=STEP)
    assert ct.status == "off_plan" and ct.max_err_task > 3e-3
    assert ca.status == "ok" and ca.max_err_task < 1e-3
    assert ca.crossings == ca.crossings_planned == 1 and ca.final_mode == ca.planned_mode


def test_regularised_inertia_exact_away_bounded_at_the_singularity():
    pb = load_problem("five_bar_thesis")
    mech = pb.robot_spec().build(pb.robot_params)
    tr = plan(pb, "polynomial").trajectory
    motion = read_plan(tr, mech)
    kin0 = solve_pose(mech, motion.x[0])
    mu = 0.1 * locked_sigma_min(mech, kin0)
    exact = actuated_inertia(mech, kin0)
    reg = regularised_inertia(mech, kin0, mu)
    assert np.linalg.norm(reg - exact) < 2e-2 * np.linalg.norm(exact)  # O(0.1^2)
    # along the plan: finite everywhere, bounded at the crossing sample
    inertia = plan_inertia(motion, mech, 0.1)
    ks = int(np.argmin(np.abs(motion.type2)))
    assert np.all(np.isfinite(inertia))
    assert np.max(np.linalg.eigvalsh(inertia[ks])) < 10 * np.max(np.linalg.eigvalsh(exact))
