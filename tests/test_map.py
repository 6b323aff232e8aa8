"""Workspace maps (crossing.map): reach by continuation, loci, crossability, CLI."""

import json

import numpy as np
import pytest

import crossing
from crossing.analysis import analyse_crossing
from crossing.continuation import continue_to, leg_groups, leg_indicators
from crossing.kinematics import solve_pose
from crossing.path import LinePath
from crossing.singularity import type2_indicator
from crossing.workspace_map import STATUSES, _Classifier, crossability, parse_axis


@pytest.fixture(scope="module")
def five_bar_map(five_bar_problem):
    # 13 x 13 over the thesis workspace: the column x = 0 is on the grid
    return crossing.map(five_bar_problem, ["x=-0.3:0.3:13", "y=0.0:0.48:13"])


def test_map_reaches_by_continuation_and_marks_the_rest(five_bar_map, five_bar):
    wm = five_bar_map
    c = wm.counts
    assert c["ok"] > 60 and c["unreachable"] > 10  # the grid spills out of the workspace
    assert sum(c.values()) == 13 * 13
    # every reached pose: an assembly at its grid pose, with the map's Type 2 sign, as
    # continued from the seed along the straight line (another route than the flood)
    seed = solve_pose(five_bar, np.array([0.1, 0.345]))
    ok = np.argwhere(wm.reachable[0])
    for i, j in ok[:: max(1, len(ok) // 12)]:
        x = np.array([wm.axes[0].values[i], wm.axes[1].values[j]])
        kin = continue_to(five_bar, x, seed.q)
        assert type2_indicator(five_bar, kin) == pytest.approx(wm.type2[0, i, j], abs=1e-9)
    # unreachable poses: no assembly in the seed's working mode, or one on the Type 1
    # locus (a leg stretched: its indicator vanishes)
    groups = leg_groups(five_bar)
    for i, j in np.argwhere(wm.status[0] == STATUSES.index("unreachable")):
        x = np.array([wm.axes[0].values[i], wm.axes[1].values[j]])
        try:
            kin = solve_pose(five_bar, x)
        except crossing.UnreachablePoseError:
            continue
        assert np.min(np.abs(leg_indicators(five_bar, kin, groups))) < 1e-6


def test_locus_points_are_on_the_thesis_locus(five_bar_map, five_bar):
    wm = five_bar_map
    assert wm.meets_locus and 0 < int(wm.locus.sum()) < 60
    seed = solve_pose(five_bar, np.array([0.1, 0.345]))
    for cr in wm.crossings.values():
        kin = continue_to(five_bar, cr.point, seed.q)
        assert abs(type2_indicator(five_bar, kin)) < 1e-8
    # on the symmetry axis x = 0 the locus is at y = sqrt(0.06) (the exact singular point)
    on_axis = [cr.point for cr in wm.crossings.values() if abs(cr.point[0]) < 1e-12]
    assert on_axis and min(abs(p[1] - np.sqrt(0.06)) for p in on_axis) < 1e-8


@pytest.mark.parametrize("name, speed", [("five_bar_thesis", 1.0), ("three_rrr_line", 0.5)])
def test_crossability_matches_the_piecewise_plan_at_its_crossing(name, speed):
    """a, b, c are the analysis's; tau* the efforts of a zero-jerk law at its crossing."""
    problem = crossing.load_problem(name, ["plan.method=piecewise"])
    mech = crossing.build_mechanism(problem)
    path = LinePath(np.asarray(problem.path_start), np.asarray(problem.path_end))
    ana = analyse_crossing(mech, path, speed)
    cr = crossability(mech, ana.kin, path.tangent(0.5))
    assert (cr.a, cr.b, cr.c) == pytest.approx(
        (ana.condition.a, ana.condition.b, ana.condition.c), rel=1e-12, abs=1e-12
    )
    for sd in (speed, 1.4 * speed):
        sol = crossing.plan(problem.with_overrides({"timing.crossing_speed": sd}))
        tau = sol.trajectory.tau[sol.trajectory.crossing_index]
        # the plan's finite limit differences across ts, where the fourth derivative of
        # the two pieces jumps: an O(h) error (h = 1e-5 s), 1.5e-4 relative on the five-bar
        assert cr.efforts_at(sd) == pytest.approx(tau, abs=5e-4 * np.max(np.abs(tau)))


def test_speed_range_and_least_peak_against_a_scan():
    problem = crossing.load_problem("three_rrr_line")
    mech = crossing.build_mechanism(problem)
    path = LinePath(np.asarray(problem.path_start), np.asarray(problem.path_end))
    ana = analyse_crossing(mech, path, 0.5)
    free = crossability(mech, ana.kin, path.tangent(0.5))
    speeds = np.linspace(0.0, 5.0, 5001)
    peaks = np.array([np.max(np.abs(free.efforts_at(s))) for s in speeds])
    assert free.least_peak <= peaks.min() + 1e-12
    assert free.least_peak == pytest.approx(peaks.min(), rel=1e-3)
    limit = np.full(mech.n_act, 1.2 * free.least_peak)
    cr = crossability(mech, ana.kin, path.tangent(0.5), limit)
    lo, hi = cr.speed_range
    inside = (speeds > lo + 1e-6) & (speeds < hi - 1e-6)
    assert inside.any() and np.all(peaks[inside] <= limit[0])
    assert np.all(peaks[(speeds < lo - 1e-6) | (speeds > hi + 1e-6)] > limit[0])
    low = np.full(mech.n_act, 0.5 * free.least_peak)
    assert crossability(mech, ana.kin, path.tangent(0.5), low).speed_range is None


def test_paminsa_locus_is_the_thesis_circle():
    """At phi = 0 the Type 2 locus is the circle of radius 0.25 m (thesis 3.x / 5.3.2.2)."""
    problem = crossing.load_problem("paminsa_thesis")
    wm = crossing.map(problem, ["x=-0.3:0.3:7", "z=-0.5:-0.4:3"])
    assert wm.meets_locus
    radii = [np.hypot(cr.point[0], cr.point[1]) for cr in wm.crossings.values()]
    assert radii and np.allclose(radii, 0.25, atol=1e-7)


def test_a_map_that_misses_the_locus_says_so(five_bar_problem):
    wm = crossing.map(five_bar_problem, ["x=0.05:0.12:4", "y=0.32:0.36:4"])
    assert wm.counts["ok"] == 16 and not wm.meets_locus
    assert "never meets the Type 2 locus" in wm.message


def test_another_working_mode_is_type1(five_bar_problem, five_bar):
    other = crossing.build_mechanism(five_bar_problem.with_overrides({"robot.mode_1": -1}))
    x = np.array([0.0, 0.3])
    groups = leg_groups(five_bar)
    kin = solve_pose(five_bar, x)
    ref = np.sign(leg_indicators(five_bar, kin, groups))
    flipped = solve_pose(other, x)  # the same pose, the left leg in its other mode
    codes = _Classifier(five_bar, groups, ref)([kin, flipped], np.array([x, x]))
    assert [STATUSES[c] for c in codes] == ["ok", "type1"]


def test_bad_axes_are_misuse(five_bar_problem):
    with pytest.raises(crossing.ProblemError, match="--over"):
        parse_axis("w=0:1:3", ["x", "y"])
    with pytest.raises(crossing.ProblemError, match="LO:HI:N"):
        parse_axis("x=0:1", ["x", "y"])
    with pytest.raises(crossing.ProblemError, match="distinct"):
        crossing.map(five_bar_problem, ["x=0:0.1:3", "x=0:0.1:3"])


def test_cli_map_writes_csv_record_and_figure(tmp_path, capsys):
    from crossing.cli.run import main

    out, png = tmp_path / "m.csv", tmp_path / "m.png"
    code = main(
        ["map", "five_bar_thesis", "--over", "x=-0.25:0.25:7", "--over", "y=0.05:0.4:7",
         "--set", "limits.effort=0.5", "--out", str(out), "--plot", str(png)]
    )  # fmt: skip
    assert code == 0
    text = out.read_text()
    head = text.splitlines()[0].split(",")
    assert head[:7] == ["x", "y", "reachable", "status", "type1", "type2", "transmission"]
    assert "speed_min" in head and "least_peak" in head
    assert "nan" not in text.lower()
    rows = [r.split(",") for r in text.splitlines()[1:]]
    assert len(rows) == 49
    assert all((r[2] == "1") == (r[3] == "ok") for r in rows)
    rec = json.loads((tmp_path / "m.json").read_text())
    assert rec["kind"] == "map" and rec["columns"] == head
    import hashlib

    assert rec["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["map", "five_bar_thesis", "--over", "x=0:1:3"]) == 2  # one axis only
    capsys.readouterr()


def test_check_names_the_nearest_locus_point_when_the_path_misses_it(capsys):
    from crossing.cli.run import main

    assert main(["check", "five_bar_thesis", "--set", "path.end=[0.05,0.3]"]) == 2
    err = capsys.readouterr().err
    assert "never meets the Type 2 locus" in err
    assert "the nearest Type 2 locus point of the reachable region" in err
    # the point named is on the locus: y on the thesis locus for its x (sqrt(0.06) at 0)
    import re

    x, y = (float(v) for v in re.search(r"is \(x = (\S+), y = (\S+)\)", err).groups())
    five_bar = crossing.build_mechanism(crossing.load_problem("five_bar_thesis"))
    seed = solve_pose(five_bar, np.array([0.1, 0.345]))
    kin = continue_to(five_bar, np.array([x, y]), seed.q)
    assert abs(type2_indicator(five_bar, kin)) < 1e-5  # 6 digits printed


def test_check_passes_a_path_without_crossing_when_quintic_plans_it(capsys, tmp_path):
    """``check`` tests what ``plan`` needs: the quintic plans a path that misses the locus,
    so ``check`` with plan.method = quintic passes (exit 0) where the crossing laws' fails."""
    from crossing.cli.run import main

    sets = ["--set", "path.end=[0.05,0.3]", "--set", "plan.method=quintic"]
    assert main(["check", "five_bar_thesis", *sets]) == 0
    out = capsys.readouterr().out
    assert "crossing       none: the path does not meet the Type 2 locus" in out
    assert "the nearest Type 2 locus point of the reachable region" in out
    # what check promised: the plan runs (the independent side of the claim)
    assert main(["plan", "five_bar_thesis", *sets, "--out", str(tmp_path / "q.csv")]) == 0
    assert (tmp_path / "q.csv").is_file()


def test_paminsa_xy_locus_at_a_yaw_is_thesis_eq_3_12():
    """x^2 + y^2 = Rb^2 + Rpl^2 - 2 Rpl Rb cos(phi) at any altitude (thesis eq. 3.12)."""
    problem = crossing.load_problem("paminsa_thesis")
    phi = 0.4
    wm = crossing.map(problem, ["x=-0.33:0.33:7", "y=-0.33:0.33:7"], at={"phi": phi})
    rb, rpl = problem.robot_params["Rb"], problem.robot_params["Rpl"]
    r = np.sqrt(rb**2 + rpl**2 - 2 * rb * rpl * np.cos(phi))
    radii = [np.hypot(cr.point[0], cr.point[1]) for cr in wm.crossings.values()]
    assert len(radii) >= 8 and np.allclose(radii, r, atol=1e-7)


def test_a_third_axis_gives_slices():
    problem = crossing.load_problem("three_rrr_line")
    wm = crossing.map(problem, ["x=-0.02:0.02:4", "phi=-0.9:-0.6:5", "y=-0.01:0.01:2"])
    assert wm.status.shape == (2, 4, 5) and wm.slices.name == "y"
    assert wm.meets_locus and all(k[0] in (0, 1) for k in wm.crossings)
    head, *rows = wm.csv_bytes().decode().splitlines()
    assert head.split(",")[:4] == ["x", "phi", "y", "reachable"] and len(rows) == 40
    for (k, _, _), cr in wm.crossings.items():  # each slice's locus points lie in it
        assert cr.point[1] == pytest.approx(wm.slices.values[k], abs=1e-12)
