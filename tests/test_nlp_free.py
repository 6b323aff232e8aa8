"""--method nlp with nlp.path = "free": the task motion itself is optimised (issue 4b)."""

from __future__ import annotations

import numpy as np
import pytest

from crossing.cli import main
from crossing.dynamics import efforts
from crossing.kinematics import motion_state
from crossing.planning import build_mechanism, plan
from crossing.problem import load_problem
from crossing.trajectory import read_csv

PB = "five_bar_thesis"
FREE = ["nlp.path=free"]


@pytest.fixture(scope="module")
def fixed_effort():
    return plan(load_problem(PB), "nlp")


@pytest.fixture(scope="module")
def free_effort():
    return plan(load_problem(PB, FREE), "nlp")


def _geometric_type2_gap(p, q_act, x):
    """|sin| of the angle between links BC and DC (0 when B, C, D align: thesis 5.3.1).

    An independent reference for the five-bar's Type 2 locus, from its geometry only.
    """
    r = p.robot_params
    a = r["a"]
    B = np.array([-a, 0.0]) + r["L1"] * np.array([np.cos(q_act[0]), np.sin(q_act[0])])
    D = np.array([a, 0.0]) + r["L4"] * np.array([np.cos(q_act[1]), np.sin(q_act[1])])
    u, w = x - B, x - D
    return abs(u[0] * w[1] - u[1] * w[0]) / (np.linalg.norm(u) * np.linalg.norm(w))


def _check_reverified(sol, problem):
    """Efforts recomputed from the CSV motion agree; residual tiny; no NaN."""
    mech = build_mechanism(problem)
    tr = sol.trajectory
    assert np.all(np.isfinite(tr.tau))
    scale = np.max(np.abs(tr.tau))
    for k in range(0, len(tr.t), 7):
        if k == tr.crossing_index:
            continue
        st = motion_state(mech, tr.x[k], tr.xd[k], tr.xdd[k], tr.q_full[k], check_workspace=False)
        assert np.allclose(efforts(mech, st).tau, tr.tau[k], rtol=0, atol=1e-6 * scale)
    assert abs(sol.crossing_residual) < 1e-8


def test_free_path_min_effort_beats_fixed_path(fixed_effort, free_effort):
    sol = free_effort
    assert sol.found and sol.status == "ok", sol.message
    p = load_problem(PB, FREE)
    tr = sol.trajectory
    # the line is one of the admissible free motions: the optimum can only be lower
    assert tr.effort_integral <= fixed_effort.trajectory.effort_integral
    assert sol.extra["path"] == "free" and sol.extra["max_path_deviation"] > 1e-4
    # rest to rest between the problem's poses, crossing where the problem says
    assert np.allclose(tr.x[0], p.path_start, atol=1e-9)
    assert np.allclose(tr.x[-1], p.path_end, atol=1e-9)
    assert np.allclose(tr.xd[[0, -1]], 0.0, atol=1e-8)
    assert sol.crossing_time == pytest.approx(1.0)
    assert sol.extra["crossing_speed"] == pytest.approx(1.0, abs=1e-8)
    assert len(sol.locus_times) == 1 and sol.locus_times[0] == pytest.approx(1.0, abs=1e-6)
    _check_reverified(sol, p)


def test_free_crossing_point_is_on_the_locus_and_efforts_match_the_limit(free_effort):
    sol = free_effort
    p = load_problem(PB, FREE)
    tr = sol.trajectory
    k = tr.crossing_index
    # geometric reference: links BC and DC aligned at the crossing
    assert _geometric_type2_gap(p, tr.q[k], tr.x[k]) < 1e-8
    # the crossing point moved off the printed line, along the locus
    assert np.linalg.norm(tr.x[k] - [0.0, np.sqrt(0.06)]) > 1e-3
    # the NLP's exact limit (jerk included) vs the core's bordered finite differences
    assert np.allclose(sol.extra["crossing_effort_nlp"], tr.tau[k], rtol=1e-3, atol=1e-5)
    # bounded efforts either side of ts (no pole)
    near = np.abs(tr.t - sol.crossing_time) < 0.02
    assert np.max(np.abs(tr.tau[near])) < 1.0


def test_free_crossing_time_and_speed(free_effort):
    p = load_problem(PB, FREE + ["timing.crossing_time=none", "timing.crossing_speed=none"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.trajectory.effort_integral <= free_effort.trajectory.effort_integral * (1 + 1e-6)
    assert 0.0 < sol.crossing_time < p.duration
    _check_reverified(sol, p)


def test_free_path_min_time_is_shorter_than_fixed():
    poly = plan(load_problem(PB), "polynomial")
    peak = float(np.max(poly.trajectory.peak_effort))
    sets = ["nlp.objective=time", f"limits.effort={peak}"]
    fixed = plan(load_problem(PB, sets), "nlp")
    p = load_problem(PB, FREE + sets)
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["tf"] <= fixed.extra["tf"] * (1 + 1e-6) < 2.0
    assert np.max(sol.trajectory.peak_effort) <= peak * (1 + 1e-4)
    _check_reverified(sol, p)


def test_free_path_is_never_worse_than_the_line():
    """The line is a free motion: a worse local optimum gives way to the line's solution.

    Measured on this vertical line: the free NLP stops at tf = 0.912 s, the line's
    min-time law takes 0.879 s.
    """
    sets = ["path.start=[0.0,0.35]", "path.end=[0.0,0.15]", "nlp.objective=time"]
    sets.append("limits.effort=0.5")
    fixed = plan(load_problem(PB, sets), "nlp")
    p = load_problem(PB, FREE + sets)
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["tf"] <= fixed.extra["tf"] * (1 + 1e-6)
    if sol.extra["path"] != "free":
        assert any("worse than its warm start" in w for w in sol.warnings)
    _check_reverified(sol, p)


def test_free_path_too_tight_limits_fail_cleanly():
    sol = plan(load_problem(PB, FREE + ["limits.effort=0.05"]), "nlp")
    assert not sol.found and sol.trajectory is None
    assert sol.status in ("infeasible", "solver_failed")
    assert "limits.effort" in sol.message


def _locus_point_on_vertical(x0: float) -> np.ndarray:
    """Where the vertical line x = x0 meets the five-bar's Type 2 locus (core analysis)."""
    from crossing.analysis import analyse_crossing
    from crossing.path import LinePath

    mech = build_mechanism(load_problem(PB))
    ana = analyse_crossing(mech, LinePath(np.array([x0, 0.3]), np.array([x0, 0.2])))
    return np.asarray(ana.point, float)


def test_free_path_through_a_given_locus_point():
    point = _locus_point_on_vertical(0.03)
    p = load_problem(PB, FREE + [f"nlp.crossing_point=[{point[0]:.17g},{point[1]:.17g}]"])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    tr = sol.trajectory
    k = tr.crossing_index
    assert np.allclose(tr.x[k], point, atol=1.1e-6)
    assert _geometric_type2_gap(p, tr.q[k], tr.x[k]) < 1e-8  # geometry, not the code
    _check_reverified(sol, p)


def test_crossing_point_off_the_locus_is_refused():
    from crossing.errors import NotSingularError, ProblemError, UnreachablePoseError

    with pytest.raises(NotSingularError, match="not on the Type 2 locus"):
        plan(load_problem(PB, FREE + ["nlp.crossing_point=[0.03,0.2]"]), "nlp")
    with pytest.raises(UnreachablePoseError):
        plan(load_problem(PB, FREE + ["nlp.crossing_point=[1.0,1.0]"]), "nlp")
    with pytest.raises(ProblemError, match='nlp.path = "free"'):
        plan(load_problem(PB, ["nlp.crossing_point=[0.0,0.245]"]), "nlp")


def test_free_path_refuses_the_fixed_path_diagnostic():
    from crossing.errors import ProblemError

    with pytest.raises(ProblemError, match='nlp.path = "fixed"'):
        plan(load_problem(PB, FREE + ["nlp.enforce_crossing=false"]), "nlp")


def test_cli_free_path_writes_csv(tmp_path):
    out = tmp_path / "free.csv"
    rc = main(["plan", PB, "--method", "nlp", "--set", "nlp.path=free", "--out", str(out)])
    assert rc == 0
    cols = read_csv(out)
    assert np.all(np.isfinite(np.column_stack(list(cols.values()))))
    assert cols["t"][-1] == pytest.approx(2.0)
