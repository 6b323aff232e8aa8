"""End-to-end planning of the thesis five-bar crossing (polynomial, piecewise, quintic)."""

import numpy as np
import pytest

import crossing
from crossing.dynamics import efforts
from crossing.errors import NotSingularError, ProblemError, UnreachablePoseError
from crossing.kinematics import motion_state


def test_thesis_crossing_has_bounded_efforts(thesis_solution):
    sol = thesis_solution
    assert sol.found and sol.status == "ok"
    traj = sol.trajectory
    assert np.max(traj.peak_effort) == pytest.approx(0.344, abs=2e-3)
    # the law meets s(ts) = s*, the path parameter of the locus, not 0.5
    assert float(sol.law(sol.crossing_time, 0)) == pytest.approx(sol.analysis.s_star, abs=1e-12)
    assert sol.analysis.s_star != pytest.approx(0.5, abs=1e-4)
    # the grid contains the crossing instant, and the motion meets the locus only there
    assert traj.t[traj.crossing_index] == sol.crossing_time
    assert len(sol.locus_times) == 1
    assert sol.locus_times[0] == pytest.approx(sol.crossing_time, abs=1e-8)
    assert abs(sol.crossing_residual) < 1e-8
    cols, data = traj.table()
    assert np.all(np.isfinite(data))


def test_piecewise_law_crosses_with_finite_efforts(five_bar_problem):
    sol = crossing.plan(five_bar_problem, "piecewise")
    assert sol.found and sol.status == "ok"
    assert np.max(sol.trajectory.peak_effort) < 1.0
    assert abs(sol.crossing_residual) < 1e-8


def test_quintic_blows_up_like_inverse_distance(quintic_solution, five_bar):
    sol = quintic_solution
    assert sol.found and sol.status == "crossing_violated"
    assert "unbounded" in sol.message
    tc, law, traj = sol.crossing_time, sol.law, sol.trajectory
    p0, p1 = traj.x[0], traj.x[-1]
    k = int(np.argmin(np.abs(traj.t - tc)))

    def tau(t):
        s = [float(law(t, i)) for i in range(3)]
        st = motion_state(
            five_bar, p0 + s[0] * (p1 - p0), s[1] * (p1 - p0), s[2] * (p1 - p0), traj.q_full[k]
        )
        return np.max(np.abs(efforts(five_bar, st).tau))

    for side in (+1, -1):
        r = tau(tc + side * 1e-4) / tau(tc + side * 1e-3)
        assert r == pytest.approx(10.0, rel=0.05)
    # no sample at the pole: every value finite, the largest sample is large
    assert np.max(traj.peak_effort) > 10.0


def test_mass_scaling_scales_efforts(five_bar_problem, thesis_solution):
    """Inertia-only loads: doubling every mass and inertia doubles the efforts, same law."""
    over = [
        f"robot.{k}{i}={2 * v}"
        for k, vals in (("m", (2.81, 1.41, 1.41, 2.81)), ("I", (0.02, 0.01, 0.01, 0.02)))
        for i, v in enumerate(vals, start=1)
    ]
    sol2 = crossing.plan(five_bar_problem.with_overrides(over))
    assert sol2.analysis.s_dd == pytest.approx(thesis_solution.analysis.s_dd, rel=1e-12)
    assert np.allclose(sol2.trajectory.tau, 2 * thesis_solution.trajectory.tau, atol=1e-12)


def test_crossing_speed_enters_quadratically(five_bar_problem, thesis_solution):
    """a s_dd + b s_d^2 = 0 (c = 0 in the horizontal plane): s_dd scales with s_d^2."""
    sol = crossing.plan(five_bar_problem.with_overrides(["timing.crossing_speed=0.5"]))
    assert sol.analysis.s_dd == pytest.approx(thesis_solution.analysis.s_dd / 4, rel=1e-10)


def test_gravity_in_plane_adds_a_constant_term(five_bar_problem):
    """The gravity parameter is along -z, normal to the plane: it does no work."""
    sol = crossing.plan(five_bar_problem.with_overrides(["robot.gravity=0.0"]))
    assert sol.analysis.condition.c == 0.0


def test_path_missing_the_locus_is_misuse(five_bar_problem):
    p = five_bar_problem.with_overrides(["path.end=[0.0, 0.30]"])
    with pytest.raises(NotSingularError, match="never meets the Type 2 locus"):
        crossing.plan(p, "polynomial")
    # but a quintic along it is fine
    assert crossing.plan(p, "quintic").status == "ok"


def test_unreachable_start(five_bar_problem):
    p = five_bar_problem.with_overrides(["path.start=[0.0, 0.6]"])
    with pytest.raises(UnreachablePoseError, match="path.start"):
        crossing.plan(p)


def test_crossing_method_needs_a_crossing_time(five_bar_problem):
    p = five_bar_problem.with_overrides(["timing.crossing_time=none", "timing.crossing_speed=none"])
    with pytest.raises(ProblemError, match="crossing_time"):
        crossing.plan(p, "polynomial")


def test_extreme_crossing_speed_is_refused(five_bar_problem):
    sol = crossing.plan(five_bar_problem.with_overrides(["timing.crossing_speed=6"]))
    assert not sol.found and sol.status == "invalid_motion"
    assert sol.trajectory is None
    assert "refused" in sol.message


def test_reverification_of_the_thesis_plan(thesis_solution, five_bar):
    from crossing.verify import verify_trajectory

    v = verify_trajectory(five_bar, thesis_solution.trajectory)
    assert v.effort_rel_error < 1e-6
    assert v.crossing_residual < 1e-8
    assert v.closure_residual < 1e-11
    # and it detects a tampered effort
    traj = thesis_solution.trajectory
    import copy

    bad = copy.deepcopy(traj)
    bad.tau[50, 0] += 1e-3
    assert verify_trajectory(five_bar, bad).effort_rel_error > 1e-3


def test_public_law_checks(thesis_solution, five_bar, five_bar_problem):
    from crossing.path import LinePath
    from crossing.sampling import law_remarks, locus_times

    sol = thesis_solution
    path = LinePath(five_bar_problem.path_start, five_bar_problem.path_end)
    notes, bad = law_remarks(five_bar, path, sol.law, 0.0, five_bar_problem.duration)
    assert bad is None and isinstance(notes, list)
    assert locus_times(five_bar, path, sol.law, sol.trajectory) == pytest.approx(
        sol.locus_times, abs=1e-12
    )


def test_sampled_solution_refuses_a_second_crossing(thesis_solution):
    from crossing.solution import refused, sampled_solution

    sol = thesis_solution
    kw = dict(law=sol.law, analysis=sol.analysis, crossing_time=sol.crossing_time)
    args = ("m", "msg", sol.trajectory)
    common = dict(crossing_residual=0.0, timings={}, warnings=[], refusal="m refused: ", **kw)
    ok = sampled_solution(*args, locus=[sol.crossing_time], **common)
    assert ok.found and ok.status == "ok" and ok.trajectory is sol.trajectory
    two = sampled_solution(*args, locus=[0.4, sol.crossing_time], **common)
    assert not two.found and two.status == "invalid_motion" and two.trajectory is None
    assert two.message.startswith("m refused: ") and "t = 0.4 s besides" in two.message
    timings = {"analysis": 1.0}
    r = refused("m", "infeasible", "why", timings=timings, **kw)
    assert not r.found and r.trajectory is None and r.timings is timings and r.extra == {}


def test_polynomial_laws_report_the_limits_they_exceed():
    """Only the NLP plans against limits.*: the other methods say when they break them."""
    p = crossing.load_problem("five_bar_thesis", ["limits.effort=0.1", "limits.velocity=100"])
    sol = crossing.plan(p, "polynomial")
    assert sol.found and sol.status == "ok"
    lines = [w for w in sol.warnings if "limits." in w]
    assert len(lines) == 1 and "limits.effort exceeded by the polynomial law" in lines[0]
    assert "q1 0.3435 > 0.1" in lines[0] and "plan.method = nlp" in lines[0]
    loose = crossing.plan(crossing.load_problem("five_bar_thesis", ["limits.effort=1"]))
    assert not [w for w in loose.warnings if "limits." in w]


def test_unknown_method_lists_every_method():
    with pytest.raises(ProblemError, match="nlp, piecewise, polynomial, quintic"):
        crossing.plan(crossing.load_problem("five_bar_thesis"), "foo")


@pytest.mark.parametrize("ts", [1.4, 0.7])
def test_grid_merges_a_crossing_instant_within_rounding_of_a_sample(ts):
    """tf = 2: linspace gives 1.4000000000000001 and 0.7000000000000001 (1 ulp off ts)."""
    from crossing.sampling import sample_times

    grid = np.linspace(0.0, 2.0, 401)
    assert np.min(np.abs(grid - ts)) < 1e-15 and not np.any(grid == ts)  # the trap exists
    times, tc = sample_times(2.0, 401, ts)
    assert tc == ts and np.sum(times == ts) == 1 and len(times) == 401
    assert np.min(np.diff(times)) > 0.5 * (grid[1] - grid[0])
    over = ["timing.duration=2", f"timing.crossing_time={ts}", "timing.crossing_speed=0.5"]
    sol = crossing.plan(crossing.load_problem("five_bar_thesis", over), "piecewise")
    assert sol.found and sol.status == "ok", sol.message
    t = sol.trajectory.t
    assert np.all(np.diff(t) > 1e-6) and t[sol.trajectory.crossing_index] == ts
    assert np.all(np.isfinite(sol.trajectory.tau))
    # the samples next to the crossing are regular solves, not near-pole ones
    k = sol.trajectory.crossing_index
    peak = np.max(np.abs(sol.trajectory.tau))
    assert np.max(np.abs(sol.trajectory.tau[k - 1 : k + 2])) <= peak


def test_batched_sampling_matches_the_per_sample_core(thesis_solution, five_bar):
    """sample_law's batched indicator and efforts equal the per-sample core functions."""
    from crossing.singularity import type2_indicator

    tr = thesis_solution.trajectory
    for k in (0, 57, 233, len(tr.t) - 1):
        if k == tr.crossing_index:
            continue
        st = motion_state(five_bar, tr.x[k], tr.xd[k], tr.xdd[k], tr.q_full[k])
        assert tr.type2[k] == pytest.approx(type2_indicator(five_bar, st.kin), abs=1e-14)
        assert np.allclose(efforts(five_bar, st).tau, tr.tau[k], rtol=1e-10, atol=1e-13)


def test_methods_registry_is_lazy_and_complete():
    import subprocess
    import sys

    from crossing import methods

    assert methods.NAMES == ("polynomial", "piecewise", "quintic", "nlp")
    for n in methods.NAMES:
        assert methods.get(n).name == n
    code = (
        "import sys, crossing; p = crossing.load_problem('five_bar_thesis'); "
        "crossing.plan(p, 'polynomial'); "
        "print('casadi' in sys.modules, 'scipy.optimize' in sys.modules)"
    )
    import os

    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "False"  # no CasADi for a polynomial plan
    bare = subprocess.run(
        [sys.executable, "-c", "import sys, crossing; print('scipy.optimize' in sys.modules)"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert bare.stdout.strip() == "False"


def test_backwards_warning_names_the_crossing_time_that_avoids_it():
    import re

    over = ["timing.crossing_time=0.5", "plan.samples=51"]
    sol = crossing.plan(crossing.load_problem("five_bar_thesis", over), "piecewise")
    back = [w for w in sol.warnings if "runs backwards" in w]
    assert len(back) == 1 and "--" not in back[0]
    s_star, tf = sol.analysis.s_star, 2.0
    assert f"near s* tf = {s_star * tf:.4g} s" in back[0]
    m = re.search(
        r"timing.crossing_time = ([0-9.]+) s with timing.crossing_speed = ([0-9.]+) 1/s avoids",
        back[0],
    )
    assert m, back[0]
    # following the advice removes the warning (an independent plan, sampled densely)
    fixed = [f"timing.crossing_time={m.group(1)}", f"timing.crossing_speed={m.group(2)}"]
    sol2 = crossing.plan(crossing.load_problem("five_bar_thesis", fixed), "piecewise")
    assert sol2.status == "ok" and not [w for w in sol2.warnings if "runs backwards" in w]
    assert np.all(sol2.trajectory.s_d >= -1e-9)


def test_plan_refuses_bad_objects_with_library_errors():
    p = crossing.load_problem("five_bar_thesis")
    for args in ((None,), (p, ["nlp"]), (p, 3)):
        with pytest.raises(ProblemError) as e:
            crossing.plan(*args)
        assert "\n" not in str(e.value)
    with pytest.raises(ProblemError, match="plan.method"):
        crossing.plan(p, "foo")


def test_caches_follow_the_geometry(five_bar_problem):
    """A model edited in place, or other robot parameters, is never served a stale analysis."""
    import pinocchio as pin

    from crossing.analysis import _analyse, analyse_crossing
    from crossing.path import LinePath

    p = five_bar_problem
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    mech = crossing.build_mechanism(p)
    a0 = analyse_crossing(mech, path, 1.0)
    assert analyse_crossing(mech, path, 1.0).condition == a0.condition  # cached
    j = mech.model.njoints - 1
    old = mech.model.inertias[j]
    mech.model.inertias[j] = pin.Inertia(old.mass * 3.0, old.lever, old.inertia * 3.0)
    mech.data = mech.model.createData()
    a1 = analyse_crossing(mech, path, 1.0)
    fresh = _analyse(mech, path, 201)  # computed from scratch, no cache
    assert a1.condition == fresh.condition and a1.condition != a0.condition
    other = crossing.load_problem("five_bar_thesis", ["robot.m2=2.0"])
    a2 = analyse_crossing(crossing.build_mechanism(other), path, 1.0)
    assert a2.condition != a0.condition
    assert a2.condition == _analyse(crossing.build_mechanism(other), path, 201).condition


def test_plan_method_choices_are_the_registry():
    """One source of truth: the schema's plan.method choices are crossing.methods.NAMES."""
    import crossing.problem as problem_pkg
    from crossing import methods
    from crossing.problem import schema
    from crossing.problem.robot import robot_keys

    assert schema.METHODS is methods.NAMES and problem_pkg.METHODS is methods.NAMES
    assert schema.sections(robot_keys(None))["plan"]["method"].choices == methods.NAMES
    with pytest.raises(ProblemError, match="plan.method must be one of") as e:
        crossing.load_problem("five_bar_thesis", ["plan.method=nope"])
    assert all(n in str(e.value) for n in methods.NAMES)


def test_no_plan_is_ok_beyond_the_tolerance_on_limits(thesis_solution, five_bar_problem):
    """One tolerance on limits (crossing.verify.LIMIT_RTOL): a method that plans against
    the limits and exceeds one by more than it is not ok (evidence kept, the excess
    named); within it, ok, and the message names the excess and the tolerance."""
    import copy

    from crossing.planning import _check_limits
    from crossing.time_optimal import REFINE_RTOL
    from crossing.verify import LIMIT_RTOL

    assert LIMIT_RTOL == REFINE_RTOL == 1e-4  # the time optimum refines to this tolerance
    peak = np.max(np.abs(thesis_solution.trajectory.tau), axis=0)

    def checked(factor, plans_limits=True):
        p = five_bar_problem.with_overrides({"limits.effort": (peak / factor).tolist()})
        sol = copy.copy(thesis_solution)
        sol.warnings = []
        _check_limits(p, sol, plans_limits)
        return sol

    beyond = checked(1 + 3 * LIMIT_RTOL)
    assert beyond.status == "solver_failed" and beyond.trajectory is not None
    assert "NOT ok: beyond the tolerance 0.0001 on limits (limits.effort: q1" in beyond.message
    within = checked(1 + 0.5 * LIMIT_RTOL)
    assert within.status == "ok" and "limits met within the tolerance 0.0001" in within.message
    assert "relative 5e-05" in within.message
    clean = checked(0.5)
    assert clean.status == "ok" and clean.message == thesis_solution.message
    law = checked(1 + 3 * LIMIT_RTOL, plans_limits=False)
    assert law.status == "ok" and "tolerance 0.0001" in law.warnings[0]
    assert checked(1 + 0.5 * LIMIT_RTOL, plans_limits=False).warnings == []


def test_the_readme_first_command_prints_no_warning(tmp_path, capsys):
    """The thesis law dips below s = 0 by ~1.1e-5 just after the start (within the
    documented tolerance on the segment, crossing.sampling.SEGMENT_TOL): no warning; the
    thesis peaks are unchanged."""
    from crossing.cli import main
    from crossing.sampling import SEGMENT_TOL

    assert main(["plan", "five_bar_thesis", "--out", str(tmp_path / "five_bar.csv")]) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "peak |tau| = 0.3435, 0.3051" in cap.out
    s = crossing.read_csv(tmp_path / "five_bar.csv")["s"]
    assert -SEGMENT_TOL < s.min() < -1e-6  # the dip is there, within the tolerance
    assert SEGMENT_TOL == 1e-4


def test_law_remarks_tolerance_on_the_segment(five_bar, five_bar_problem):
    """A law leaving [0, 1] (or running back) by less than SEGMENT_TOL: no remark; by more:
    both remarks, naming the tolerance (an independent law, not a planned one)."""
    from crossing.path import LinePath
    from crossing.sampling import SEGMENT_TOL, law_remarks

    path = LinePath(five_bar_problem.path_start, five_bar_problem.path_end)

    def dip(m):
        # s(t) = t^2 (3 - 2t) - d sin(pi t) on [0, 1]: starts backwards, its minimum near
        # t = 0 is about -(d pi)^2 / 12 = -m
        depth = np.sqrt(12 * m) / np.pi

        def law(t, order):
            t = np.asarray(t, float)
            if order == 0:
                return t**2 * (3 - 2 * t) - depth * np.sin(np.pi * t)
            return 6 * t * (1 - t) - depth * np.pi * np.cos(np.pi * t)

        return law

    notes, bad = law_remarks(five_bar, path, dip(0.3 * SEGMENT_TOL), 0.0, 1.0)
    assert bad is None and notes == []
    notes, bad = law_remarks(five_bar, path, dip(3 * SEGMENT_TOL), 0.0, 1.0)
    assert bad is None and len(notes) == 2
    assert "leaves the segment" in notes[0] and "tolerance 0.0001" in notes[0]
    assert notes[1].startswith("the law runs backwards") and "tolerance 0.0001" in notes[1]
