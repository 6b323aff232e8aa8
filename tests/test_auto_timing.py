"""Automatic timing: timing.crossing_time / crossing_speed = "auto" (crossing.auto_timing)."""

import numpy as np
import pytest

import crossing

AUTO = {"timing.crossing_time": "auto", "timing.crossing_speed": "auto"}
SHIPPED = ["five_bar_thesis", "paminsa_thesis", "three_rrr_line", "five_bar_mjcf", "five_bar_urdf"]


def _valid(sol):
    """A found law the core verified, forward and on the segment."""
    assert sol.found and sol.status == "ok", sol.message
    assert not [w for w in sol.warnings if "backwards" in w or "leaves" in w], sol.warnings
    tr = sol.trajectory
    assert np.min(np.diff(tr.s)) >= -1e-12 and tr.s[0] >= -1e-9 and tr.s[-1] <= 1 + 1e-9
    locus = sol.locus_times  # meets the locus once, at the planned instant
    assert len(locus) == 1 and locus[0] == pytest.approx(sol.crossing_time, abs=1e-9)


@pytest.fixture(scope="module", params=SHIPPED)
def shipped_auto(request):
    problem = crossing.load_problem(request.param)
    return problem, crossing.plan(problem.with_overrides(AUTO))


def test_auto_finds_a_valid_law_on_each_shipped_problem(shipped_auto):
    problem, sol = shipped_auto
    _valid(sol)
    rec = sol.extra["auto_timing"]
    assert sol.crossing_time == pytest.approx(rec["crossing_time"])
    assert sol.trajectory.s_d[sol.trajectory.crossing_index] == pytest.approx(
        rec["crossing_speed"], rel=1e-9
    )
    assert "automatic timing: timing.crossing_time =" in sol.message
    # the search's screened peak is the sampled plan's (another evaluation of the efforts)
    res = sol.extra["auto_search"]
    i = int(np.argmin(np.abs(res.times - rec["crossing_time"])))
    j = int(np.argmin(np.abs(res.speeds - rec["crossing_speed"])))
    assert res.peak[i, j] == pytest.approx(np.max(np.abs(sol.trajectory.tau)), rel=2e-3)
    # no worse than the problem's own explicit timing, when that one is valid
    own = crossing.plan(problem)
    if own.found and not own.warnings:
        assert np.max(np.abs(sol.trajectory.tau)) <= np.max(np.abs(own.trajectory.tau)) * 1.001


@pytest.mark.parametrize(
    "name, change",
    [
        ("five_bar_thesis", ["timing.duration=1.3"]),  # explicit law runs off the path
        ("five_bar_thesis", ["timing.crossing_time=0.5"]),
        ("three_rrr_line", ["timing.duration=1.2"]),
        ("five_bar_mjcf", ["timing.duration=1.3"]),
        ("five_bar_urdf", ["path.end=[-0.1,0.2]"]),  # explicit law leaves [0, 1]
        ("paminsa_thesis", ["path.start=[0.2,0.0,-0.45,0.0]"]),
    ],
)
def test_auto_succeeds_where_the_explicit_timing_fails(name, change):
    problem = crossing.load_problem(name, change)
    own = crossing.plan(problem)
    assert not own.found or any("leaves" in w or "backwards" in w for w in own.warnings)
    _valid(crossing.plan(problem.with_overrides(AUTO)))


def test_auto_speed_alone_keeps_the_given_crossing_time():
    problem = crossing.load_problem("five_bar_thesis", ["timing.crossing_speed=auto"])
    sol = crossing.plan(problem)
    _valid(sol)
    assert sol.crossing_time == 1.0
    assert sol.extra["auto_search"].times.tolist() == [1.0]


def test_least_duration_is_above_the_time_optimum_and_within_the_limit():
    """The least duration of the laws under 0.3435 N m is no less than TOPP-RA's 1.5974 s."""
    problem = crossing.load_problem(
        "five_bar_thesis",
        ["limits.effort=0.3435", "timing.auto_objective=duration", "timing.crossing_speed=auto"],
    )
    sol = crossing.plan(problem.with_overrides({"timing.crossing_time": 0.9}))  # one ts: fast
    _valid(sol)
    tf = sol.trajectory.t[-1]
    assert 1.5974 <= tf < 2.0  # below the thesis's 2 s, above the true optimum
    assert np.max(np.abs(sol.trajectory.tau)) <= 0.3435 * (1 + 1e-3)
    # just shorter, no valid law of the plane (the bisection's bracket)
    res = sol.extra["auto_search"]
    assert min(d for d in res.durations if d < tf) < tf  # shorter durations were tried


def test_no_valid_law_says_what_was_searched_and_why():
    problem = crossing.load_problem("five_bar_thesis", ["limits.effort=0.05"])
    sol = crossing.plan(problem.with_overrides(AUTO))
    assert not sol.found
    assert "searched 49 crossing times in [0.04, 1.96] s x 40 crossing speeds" in sol.message
    assert "effort limit" in sol.message and "runs backwards" in sol.message


def test_auto_is_misuse_for_other_methods_and_duration_needs_a_limit():
    problem = crossing.load_problem("five_bar_thesis", ["timing.crossing_time=auto"])
    with pytest.raises(crossing.ProblemError, match="polynomial or piecewise"):
        crossing.plan(problem, "nlp")
    dur = problem.with_overrides({"timing.auto_objective": "duration"})
    with pytest.raises(crossing.ProblemError, match="needs limits.effort"):
        crossing.plan(dur)
    with pytest.raises(crossing.ProblemError, match='or "auto"'):
        crossing.load_problem("five_bar_thesis", ["timing.crossing_time=fast"])


def test_check_timing_prints_and_draws_the_plane(tmp_path, capsys):
    from crossing.cli.run import main

    png = tmp_path / "plane.png"
    assert main(["check", "five_bar_thesis", "--timing", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "searched 49 crossing times" in out and "runs backwards" in out
    assert "best         timing.crossing_time = 0.96 s" in out
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_design_with_auto_timing_is_misuse(capsys):
    from crossing.cli.run import main

    code = main(
        ["design", "five_bar_thesis", "--vary", "robot.m1=1:3", "--set",
         "timing.crossing_speed=auto"]
    )  # fmt: skip
    assert code == 2
    assert 'timing.crossing_speed = "auto" is for crossing plan' in capsys.readouterr().err
