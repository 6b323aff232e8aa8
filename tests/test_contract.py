"""Contract over every registered robot and every shipped problem.

Each shipped problem loads, plans with its own method (few samples), and the solution is
found and ok; the crossing residual recomputed with numeric Pinocchio from the sampled
task motion is ~0; efforts are finite and agree with an independent recomputation; the
CSV has the documented columns and round-trips through read_csv.
"""

import numpy as np
import pytest

import crossing
import problems
import robots
from crossing.trajectory import csv_columns
from crossing.verify import verify_trajectory

SAMPLES = 41


@pytest.fixture(scope="module")
def planned():
    cache = {}

    def get(name):
        if name not in cache:
            p = crossing.load_problem(name, [f"plan.samples={SAMPLES}"])
            cache[name] = (p, crossing.build_mechanism(p), crossing.plan(p))
        return cache[name]

    return get


@pytest.mark.parametrize("robot", sorted(robots.REGISTRY))
def test_every_robot_has_a_shipped_problem_that_builds(robot):
    names = [n for n in problems.REGISTRY if crossing.load_problem(n).robot == robot]
    assert names, f"robot {robot!r} has no shipped problem (problems/*.toml)"
    mech = crossing.build_mechanism(crossing.load_problem(names[0]))
    assert mech.n_act == len(mech.actuator_names) > 0 and mech.nq == mech.nv


@pytest.mark.parametrize("name", sorted(problems.REGISTRY))
def test_shipped_problem_plans_and_reverifies(name, planned, tmp_path):
    p, mech, sol = planned(name)
    assert sol.found and sol.status == "ok", sol.message
    tr = sol.trajectory
    assert np.all(np.isfinite(tr.tau)) and np.all(np.isfinite(tr.q_full))
    # independent recomputation from the task motion only (numeric Pinocchio)
    ver = verify_trajectory(mech, tr)
    assert ver.crossing_residual is not None and ver.crossing_residual < 1e-9
    scale = float(np.max(np.abs(tr.tau)))
    assert abs(sol.crossing_residual) < 1e-9 * max(1.0, scale)
    assert ver.effort_rel_error < 1e-8 and ver.closure_residual < 1e-9
    # one crossing, at the planned instant
    assert sol.locus_times == pytest.approx([sol.crossing_time], abs=1e-9)
    # the CSV: documented columns, strictly increasing times, round trip
    out = tmp_path / f"{name}.csv"
    crossing.write_csv(tr, out)
    back = crossing.read_csv(out)
    assert list(back) == csv_columns(tr.task_names, tr.actuator_names)
    assert list(back)[:1] == ["t"] and list(back)[-4:] == ["type2", "s", "s_d", "s_dd"]
    assert len(back["t"]) == len(tr.t) and np.all(np.diff(back["t"]) > 0)
    for j, a in enumerate(tr.actuator_names):
        assert np.allclose(back[f"tau_{a}"], tr.tau[:, j], rtol=1e-10, atol=1e-12 * scale)
