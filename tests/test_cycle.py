"""Tasks of several segments (crossing.task, crossing.cycle): pick-and-place cycles.

References: the crossing condition of each crossing of a cycle is re-verified on the
joined CSV rows with numeric Pinocchio (pinocchio.rnea on the model, the uncontrollable
motion as the null vector of the Type 2 matrix by an SVD of the test's own); the limits
on the cycle's grid from joint accelerations recomputed from the task motion; the
one-segment problems against the thesis problem planned alone.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import crossing
from crossing.cli import main
from crossing.cycle import plan_cycle
from crossing.errors import ProblemError
from crossing.kinematics import motion_state
from crossing.planning import build_mechanism
from crossing.singularity import type2_matrix
from crossing.task import RestOnLocusError, locate_crossings, task_of
from crossing.trajectory import csv_columns
from crossing.verify import LIMIT_RTOL, verify_trajectory

A, B = [0.1, 0.345], [-0.1, 0.145]


@pytest.fixture(scope="module")
def fb_poly():
    p = crossing.load_problem("five_bar_pick_place", ["plan.samples=101"])
    return p, plan_cycle(p, "polynomial")


@pytest.fixture(scope="module")
def fb_topp():
    p = crossing.load_problem("five_bar_pick_place", ["plan.samples=101"])
    return p, plan_cycle(p)


@pytest.fixture(scope="module")
def pam_poly():
    p = crossing.load_problem("paminsa_pick_place", ["plan.samples=61"])
    return p, plan_cycle(p, "piecewise")


def _relative_residual(mech, traj, k) -> float:
    """|n . RNEA| / (|n| |RNEA|) at row k, recomputed from x, xd, xdd (numeric Pinocchio)."""
    st = motion_state(mech, traj.x[k], traj.xd[k], traj.xdd[k], traj.q_full[k], False)
    _, sv, vt = np.linalg.svd(type2_matrix(mech, st.kin))
    n = vt[-1]  # the test's own null vector: the motion the locked actuators allow
    assert sv[-1] < 1e-6 * sv[0]  # on the locus
    tau = pin.rnea(mech.model, mech.model.createData(), st.q, st.qd, st.qdd)
    return abs(float(n @ tau)) / (np.linalg.norm(n) * np.linalg.norm(tau))


def _segment_mech(cp, k):
    return build_mechanism(cp.segments[k].problem)


@pytest.mark.parametrize("which", ["fb_poly", "fb_topp", "pam_poly"])
def test_each_crossing_of_a_cycle_meets_its_condition(which, request):
    p, cp = request.getfixturevalue(which)
    assert cp.status == "ok", cp.solution.message
    tr = cp.solution.trajectory
    assert len(tr.crossing_indices) == 2 == len(cp.segments)
    for k, row in enumerate(tr.crossing_indices):
        assert tr.segment[row] == k
        assert _relative_residual(_segment_mech(cp, k), tr, row) < 1e-7
        # the whole segment re-verified: efforts by RNEA through the closure
        ver = verify_trajectory(_segment_mech(cp, k), cp.segments[k].solution.trajectory)
        assert ver.effort_rel_error < 1e-8 and ver.crossing_residual < 1e-8


def test_the_payload_is_carried_on_its_segment(pam_poly):
    """Picked at A, placed at B: the loaded segment's efforts are the loaded robot's
    (recomputed with numeric Pinocchio through the closure), not the empty one's. On
    this line the PAMINSA's uncontrollable twist (y, phi) is orthogonal to the platform's
    acceleration (x) and weight (z): the crossing condition does not depend on the
    payload, so the loaded crossing also meets the empty robot's condition."""
    _, cp = pam_poly
    tr = cp.solution.trajectory
    assert cp.segments[0].segment.payload == 2.801 and cp.segments[1].segment.payload == 2.301
    seg0 = cp.segments[0].solution.trajectory
    loaded, empty = _segment_mech(cp, 0), _segment_mech(cp, 1)
    assert verify_trajectory(loaded, seg0).effort_rel_error < 1e-8
    assert verify_trajectory(empty, seg0).effort_rel_error > 1e-3
    row = tr.crossing_indices[0]
    assert _relative_residual(loaded, tr, row) < 1e-7
    assert _relative_residual(empty, tr, row) < 1e-7


def test_crossings_are_roots_of_the_type2_indicator(fb_poly):
    p, cp = fb_poly
    mech = build_mechanism(p)
    roots = locate_crossings(mech, task_of(p))
    assert [len(r) for r in roots] == [1, 1]
    for seg, (s,) in zip(cp.task.segments, roots, strict=True):
        kin = crossing.kinematics.solve_pose(mech, seg.path(s))
        assert abs(crossing.singularity.type2_indicator(mech, kin)) < 1e-8
    # out and back along the same line: the same point of the locus
    assert roots[0][0] == pytest.approx(1 - roots[1][0], abs=1e-9)


def test_time_optimal_cycle_holds_the_limits_on_the_grid(fb_topp):
    p, cp = fb_topp
    tr = cp.solution.trajectory
    mech = build_mechanism(p)
    qdd = []
    for k in range(len(tr.t)):
        st = motion_state(mech, tr.x[k], tr.xd[k], tr.xdd[k], tr.q_full[k], False)
        qdd.append(st.qdd[mech.actuated_indices])
    peak_acc = np.max(np.abs(qdd), axis=0)
    assert np.all(peak_acc <= p.acceleration_limit * (1 + LIMIT_RTOL))
    assert np.all(tr.peak_effort <= p.effort_limit * (1 + LIMIT_RTOL))
    b = cp.solution.extra["binding_limit"]
    assert b["ratio"] == pytest.approx(1.0, abs=1e-3)
    # the cycle: both segments, the dwells between them
    durs = [s["duration"] for s in cp.solution.extra["cycle"]]
    assert cp.cycle_time == pytest.approx(sum(durs) + 0.1, rel=1e-12)
    # rest at every waypoint
    for k, seg in enumerate(cp.segments):
        st = seg.solution.trajectory
        assert abs(st.s_d[0]) < 1e-12 and abs(st.s_d[-1]) < 1e-9, k


def test_cycle_csv_has_the_plan_columns_and_a_segment_column(fb_poly, tmp_path):
    _, cp = fb_poly
    tr = cp.solution.trajectory
    out = tmp_path / "cycle.csv"
    crossing.write_csv(tr, out)
    back = crossing.read_csv(out)
    assert list(back) == [*csv_columns(tr.task_names, tr.actuator_names), "segment"]
    assert np.all(np.diff(back["t"]) > 0)
    assert set(np.unique(back["segment"])) == {0.0, 1.0}
    assert np.all(np.diff(back["segment"]) >= 0)
    # back at A at the end, at rest; at B during the dwell
    np.testing.assert_allclose([back["x"][-1], back["y"][-1]], A, atol=1e-12)
    at_b = np.isclose(back["x"], B[0], atol=1e-12) & np.isclose(back["y"], B[1], atol=1e-12)
    assert np.ptp(back["t"][at_b]) == pytest.approx(0.1, abs=1e-9)  # the dwell at B
    # the joint positions join (no 2 pi jump at B)
    assert np.max(np.abs(np.diff(back["q1"]))) < 0.1


def test_one_segment_problems_are_unchanged():
    """The task problem's own path is the thesis problem: one-segment verbs plan it the
    same; no task -> no cycle."""
    thesis = crossing.load_problem("five_bar_thesis", ["plan.samples=101"])
    task = crossing.load_problem(
        "five_bar_pick_place",
        [
            "plan.samples=101",
            "plan.method=polynomial",
            "limits.effort=none",
            "limits.acceleration=none",
        ],
    )
    a, b = crossing.plan(thesis), crossing.plan(task)
    np.testing.assert_array_equal(a.trajectory.tau, b.trajectory.tau)
    assert task_of(thesis) is None
    with pytest.raises(ProblemError, match="has no task"):
        plan_cycle(thesis)


def _waypoints(*poses):
    return {"task.waypoints": [{"pose": list(x), "name": f"P{i}"} for i, x in enumerate(poses)]}


def test_a_rest_on_the_locus_is_refused_naming_the_waypoint(fb_poly):
    p, _ = fb_poly
    mech = build_mechanism(p)
    (s,) = locate_crossings(mech, task_of(p))[0]
    star = (np.array(A) + s * (np.array(B) - np.array(A))).tolist()
    bad = p.with_overrides(_waypoints(A, B, star))
    with pytest.raises(RestOnLocusError, match=r'task.waypoints\[2\] \("P2"\)') as e:
        plan_cycle(bad, "polynomial")
    assert "cannot rest" in str(e.value) and e.value.data["index"] == 2
    # the CLI: exit 2, one line naming the waypoint
    code = main(["cycle", "five_bar_pick_place", "--set", f"task.waypoints={_toml(A, B, star)}"])
    assert code == 2


def _toml(*poses) -> str:
    return (
        "[" + ", ".join(f'{{name = "P{i}", pose = {list(x)}}}' for i, x in enumerate(poses)) + "]"
    )


def test_task_misuse_is_refused_with_the_key():
    p = crossing.load_problem("five_bar_pick_place")
    with pytest.raises(ProblemError, match=r"unknown key 'speed' in task.waypoints\[0\]"):
        p.with_overrides({"task.waypoints": [{"pose": A, "speed": 1}, {"pose": B}]})
    with pytest.raises(ProblemError, match=r"differs from path.start"):
        task_of(p.with_overrides(_waypoints(B, A)))
    with pytest.raises(ProblemError, match=r"rest = false"):
        task_of(p.with_overrides({"task.waypoints": [{"pose": A, "rest": False}, {"pose": B}]}))
    with pytest.raises(ProblemError, match=r"at least two"):
        task_of(p.with_overrides(_waypoints(A)))
    with pytest.raises(ProblemError, match=r"missing required key task.waypoints\[1\].pose"):
        p.with_overrides({"task.waypoints": [{"pose": A}, {"dwell": 1.0}]})


def test_cli_cycle_writes_one_csv_and_record(tmp_path, capsys):
    out, png = tmp_path / "c.csv", tmp_path / "c.png"
    code = main(
        ["cycle", "five_bar_pick_place", "--method", "polynomial", "--set", "plan.samples=51",
         "--out", str(out), "--plot", str(png)]
    )  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0, text
    assert "segment 0 A -> B: ok" in text and "segment 1 B -> A: ok" in text
    rec = crossing.record.read_record(out)
    assert rec["kind"] == "cycle" and [s["status"] for s in rec["solver"]["cycle"]] == ["ok"] * 2
    assert rec["columns"][-1] == "segment"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_cycle_simulates_segment_by_segment(fb_poly, tmp_path):
    from crossing.cycle_simulation import simulate_cycle

    _, cp = fb_poly
    sim = simulate_cycle(cp, step=4e-3)
    assert sim.status == "ok", sim.message
    assert [r.status for r in sim.results] == ["ok", "ok"]
    assert "segment 1 (B -> A): ok" in sim.message
    # each segment followed through its crossing: one sign change of type2 per segment
    for r in sim.results:
        assert r.crossings == r.crossings_planned == 1
    # a cycle's CSV is not simulated as one segment: the message says how
    out = tmp_path / "c.csv"
    assert main(["cycle", "five_bar_pick_place", "--method", "polynomial", "--set",
                 "plan.samples=51", "--out", str(out)]) == 0  # fmt: skip
    assert main(["simulate", str(out)]) == 2


def test_a_task_problem_pickles_and_round_trips_through_its_record():
    """Sweeps send problems to Dask workers (pickle) and records rebuild them (JSON)."""
    import json
    import pickle

    from crossing.record import jsonable

    p = crossing.load_problem("paminsa_pick_place")
    q = pickle.loads(pickle.dumps(p))
    assert q == p and [s.payload for s in task_of(q).segments] == [2.801, 2.301]
    assert crossing.load_problem(json.loads(json.dumps(jsonable(p.data)))) == p
