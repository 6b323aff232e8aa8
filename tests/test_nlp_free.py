"""--method nlp with nlp.path = "free": the task motion itself is optimised (issue 4b)."""

from __future__ import annotations

import numpy as np
import pytest

from crossing.cli import main
from crossing.dynamics import efforts
from crossing.kinematics import motion_state
from crossing.nlp.effort_weights import weighted_effort_integral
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


def _obj(sol, weights) -> float:
    """The weighted effort objective of a plan's samples (integral of sum w tau^2)."""
    return weighted_effort_integral(sol.trajectory.t, sol.trajectory.tau, weights)


def _beats(sol, other, rel=0.0) -> bool:
    """``sol``'s effort objective <= ``other``'s, both under ``sol``'s weights (the
    ``other`` motion is admissible in ``sol``'s NLP: its optimum can only be lower)."""
    w = sol.extra["effort_weights"]
    return _obj(sol, w) <= _obj(other, w) * (1 + rel)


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
    assert _beats(sol, fixed_effort)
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
    assert _beats(sol, free_effort, rel=1e-6)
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


# ---------------------------------------------------------------- other robots, limits
RRR = "three_rrr_line"
SMALL = ["nlp.nodes=8"]


@pytest.fixture(scope="module")
def rrr_small():
    fixed = plan(load_problem(RRR, SMALL), "nlp")
    free = plan(load_problem(RRR, SMALL + FREE), "nlp")
    return fixed, free


def test_three_rrr_free_path_converges_and_keeps_its_limits(rrr_small):
    fixed, sol = rrr_small
    assert fixed.found and fixed.status == "ok", fixed.message
    assert sol.found and sol.status == "ok", sol.message
    # converged on its own: the free motion, not the give-way to the line
    assert sol.extra["path"] == "free" and sol.extra["ipopt_status"] == "Solve_Succeeded"
    assert _beats(sol, fixed)
    p = load_problem(RRR, SMALL + FREE)
    mech = build_mechanism(p)
    tr = sol.trajectory
    # the loader's own check at every sample: joint ranges of the model file, working mode
    for q, x in zip(tr.q_full, tr.x, strict=True):
        assert mech.check_workspace(q, x) is None
    assert len(sol.locus_times) == 1 and sol.locus_times[0] == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(tr.x[[0, -1]], [p.path_start, p.path_end], atol=1e-9)
    _check_reverified(sol, p)


def test_grid_limit_violation_names_the_joint_and_the_instant(rrr_small):
    from crossing.free_path.grid_checks import grid_limit_violation

    fixed, _ = rrr_small
    mech = build_mechanism(load_problem(RRR))
    tr = fixed.trajectory
    assert grid_limit_violation(mech, tr.t, tr.q_full) is None
    q = tr.q_full.copy()
    lo, hi = mech.model.lowerPositionLimit.copy(), mech.model.upperPositionLimit.copy()
    i = int(np.flatnonzero(np.isfinite(hi) & (hi < 1e10))[0])
    q[37, i] = hi[i] + 0.05  # 0.05 rad past the model file's range, at one sample
    v = grid_limit_violation(mech, tr.t, q)
    assert v is not None and v.t == pytest.approx(tr.t[37])
    assert v.excess == pytest.approx(0.05) and str(mech.model.names[i + 1]) in v.message
    del lo


def test_a_limit_broken_between_nodes_refines_that_segment(monkeypatch):
    """Every 4+4-interval motion is reported broken before ts: the planner doubles the
    first segment's intervals, re-solves from it, and verifies again (for real)."""
    import crossing.free_path.grid_checks as checks
    import crossing.free_path.solve as nf
    from crossing.free_path.grid_checks import GridViolation

    real = checks.grid_break

    def broken_at_first(mech, res, traj, q_ref):
        worst, sides, walked = real(mech, res, traj, q_ref)
        if res.intervals == (4, 4):
            return GridViolation("joint b1 (test) breaks", 0.1, 0.1, "b1"), (True, False), walked
        return worst, sides, walked

    monkeypatch.setattr(checks, "grid_break", broken_at_first)  # what check_motion calls
    # the bounds this fake refinement chain ends with are not the real problem's
    monkeypatch.setattr(nf, "_BOUNDS", type(nf._BOUNDS)())
    sol = plan(load_problem(RRR, SMALL + FREE), "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["grid_refinements"] == 1
    trail = sol.extra["continuation"]
    assert trail[0].startswith("4+4") and trail[1].startswith("8+4"), trail
    assert sol.extra["intervals"] == (8, 4)


def test_infeasible_limits_name_the_constraint_and_write_no_csv(tmp_path):
    out = tmp_path / "x.csv"
    rc = main(
        ["plan", PB, "--method", "nlp", "--set", "nlp.path=free", "--set", "limits.effort=0.05"]
        + ["--out", str(out)]
    )
    assert rc == 1 and not out.exists()


@pytest.mark.parametrize("key", ["path.start", "path.end"])
def test_rest_pose_on_the_locus_is_refused_with_the_key(key):
    from crossing.errors import ProblemError

    # (0, sqrt(0.06)) is on the five-bar's Type 2 locus (thesis 5.3.1: B, C, D aligned)
    with pytest.raises(ProblemError, match=f"{key} = .* is on the Type 2 locus") as e:
        plan(load_problem(PB, FREE + [f"{key}=[0.0,{np.sqrt(0.06):.17g}]"]), "nlp")
    assert e.value.data["key"] == key and "\n" not in str(e.value)


def test_unreachable_rest_pose_is_refused_in_one_line(capsys):
    rc = main(
        ["plan", PB, "--method", "nlp", "--set", "nlp.path=free"] + ["--set", "path.end=[1.0,1.0]"]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "path.end" in err and len(err.splitlines()) == 1


def test_wall_time_guard_ends_with_a_clear_status(monkeypatch):
    import crossing.free_path.pipeline as nf

    monkeypatch.setattr(nf, "WALL_TIME", 1e-4)
    sol = plan(load_problem(PB, FREE + ["nlp.nodes=8"]), "nlp")
    assert not sol.found and sol.trajectory is None
    assert sol.status == "solver_failed" and "wall-time guard" in sol.message, sol.message


def test_progress_lines_give_iteration_objective_and_violation():
    import io

    import casadi as ca

    from crossing.nlp.progress import IterationPrinter

    x = ca.MX.sym("x", 2)
    out = io.StringIO()
    pr = IterationPrinter(2, 1, "toy", every=1, stream=out)
    opts = {"ipopt.print_level": 0, "print_time": False, "iteration_callback": pr}
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] + x[1]}
    S = ca.nlpsol("toy", "ipopt", nlp, opts)
    pr.start([1.5], [1.5])
    S(x0=[0.0, 0.0], lbg=1.5, ubg=1.5)
    lines = out.getvalue().splitlines()
    assert len(lines) == S.stats()["iter_count"] + 1  # IPOPT calls back at iteration 0 too
    assert lines[0].startswith("toy: IPOPT iteration 1, objective ")
    assert "constraint violation 1.5," in lines[0]  # x0 = 0 violates x0 + x1 = 1.5 by 1.5
    assert pr.last_violation < 1e-8


# path.kind = "free": start and end on opposite sides of the locus, the straight line
# between them leaves the workspace (it passes the left base joint, where the folded
# leg would have to flip: the working mode is lost), so the warm start goes through a
# point of the locus found near the chord's midpoint
VIA_START, VIA_END = [-0.28, -0.04], [-0.16, 0.02]
VIA = [
    "nlp.path=free",
    "path.kind=free",
    f"path.start=[{VIA_START[0]},{VIA_START[1]}]",
    f"path.end=[{VIA_END[0]},{VIA_END[1]}]",
    "nlp.nodes=12",
]


def test_free_kind_crosses_where_the_line_cannot():
    from crossing.errors import UnreachablePoseError
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    p = load_problem(PB, VIA)
    mech = build_mechanism(p)
    sign_start = np.sign(type2_indicator(mech, solve_pose(mech, np.array(VIA_START))))
    sign_end = np.sign(type2_indicator(mech, solve_pose(mech, np.array(VIA_END))))
    assert sign_start == -sign_end != 0  # different assembly modes
    # the straight line is no warm start: followed from the start, it leaves the workspace
    with pytest.raises(UnreachablePoseError, match="working mode"):
        plan(load_problem(PB, [o for o in VIA if o != "path.kind=free"]), "nlp")
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert "warm_path_via" in sol.extra
    tr = sol.trajectory
    assert np.allclose(tr.x[0], VIA_START, atol=1e-9)
    assert np.allclose(tr.x[-1], VIA_END, atol=1e-9)
    assert np.allclose(tr.xd[[0, -1]], 0.0, atol=1e-8)
    # one crossing, from the start's assembly mode to the end's
    assert len(sol.locus_times) == 1
    assert np.sign(tr.type2[0]) == sign_start and np.sign(tr.type2[-1]) == sign_end
    k = tr.crossing_index
    others = np.delete(tr.type2, k)
    assert np.count_nonzero(others[:-1] * others[1:] < 0) == 1
    # on the locus by the geometric reference (links BC, DC aligned), and off the line
    assert _geometric_type2_gap(p, tr.q[k], tr.x[k]) < 1e-8
    assert sol.extra["max_path_deviation"] > 1e-2
    _check_reverified(sol, p)


def test_free_kind_needs_the_free_nlp():
    from crossing.errors import ProblemError

    for method, extra in (("polynomial", []), ("nlp", []), ("quintic", ["nlp.path=free"])):
        with pytest.raises(ProblemError, match='path.kind = "free" needs') as e:
            plan(load_problem(PB, ["path.kind=free", *extra]), method)
        assert e.value.data["key"] == "path.kind" and "\n" not in str(e.value)


def test_free_kind_through_a_given_crossing_point():
    # a point of the locus below the one the free optimum chose by itself (the via point
    # of the first solve's warm start, checked here on the geometric reference)
    p0 = load_problem(PB, VIA)
    first = plan(p0, "nlp")
    point = np.asarray(first.extra["warm_path_via"])
    mech = build_mechanism(p0)
    from crossing.kinematics import solve_pose

    q_act = solve_pose(mech, point).q[mech.actuated_indices]
    assert _geometric_type2_gap(p0, q_act, point) < 1e-8
    assert np.linalg.norm(np.asarray(first.extra["crossing_point"]) - point) > 1e-2
    pt = f"nlp.crossing_point=[{float(point[0])!r},{float(point[1])!r}]"
    p = load_problem(PB, [*VIA, pt])
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    tr = sol.trajectory
    k = tr.crossing_index
    # the core's own root along the motion, within the NLP's locus tolerance (~1e-6 m)
    assert np.allclose(tr.x[k], point, atol=2e-6)
    assert _geometric_type2_gap(p, tr.q[k], tr.x[k]) < 1e-8
    assert len(sol.locus_times) == 1
    assert np.allclose(tr.x[[0, -1]], [VIA_START, VIA_END], atol=1e-9)
    _check_reverified(sol, p)


def test_free_kind_refuses_ends_in_one_assembly_mode():
    from crossing.errors import ProblemError

    # both inside the locus oval (indicator < 0 there, see the test above)
    same = [*VIA[:2], "path.start=[-0.16,0.02]", "path.end=[-0.1,0.1]", "nlp.nodes=12"]
    with pytest.raises(ProblemError, match="same assembly mode") as e:
        plan(load_problem(PB, same), "nlp")
    assert e.value.data["key"] == "path.end" and "\n" not in str(e.value)


# ---------------------------------------------------------------- the spline, re-plans
def test_two_segment_spline_matches_scipy_bsplines():
    """The Taylor-table evaluation against scipy's BSpline (de Boor), scalar and array."""
    from scipy.interpolate import BSpline

    from crossing.nlp.spline import TwoSegmentSpline, clamped_knots

    rng = np.random.default_rng(3)
    n1, n2, p, ts, tf = 7, 5, 5, 0.8, 2.1
    for shape in ((), (3,)):
        c1, c2 = rng.normal(size=(n1 + p, *shape)), rng.normal(size=(n2 + p, *shape))
        spl = TwoSegmentSpline(c1, c2, n1, n2, p, ts, tf)
        b1, b2 = BSpline(clamped_knots(n1, p), c1, p), BSpline(clamped_knots(n2, p), c2, p)
        t = np.concatenate([np.linspace(-0.1, 2.2, 301), [0.0, ts, tf, ts * 3 / 7]])
        for k in range(4):
            ref = np.array(
                [
                    b1.derivative(k)(np.clip(x / ts, 0, 1)) / ts**k
                    if x <= ts
                    else b2.derivative(k)(np.clip((x - ts) / (tf - ts), 0, 1)) / (tf - ts) ** k
                    for x in t
                ]
            )
            tol = 1e-12 * np.max(np.abs(ref))
            assert np.allclose(spl(t, k), ref, rtol=0, atol=tol)
            assert np.allclose([spl(x, k) for x in t], ref, rtol=0, atol=tol)
        assert isinstance(spl(0.3), float) if shape == () else spl(0.3).shape == shape


def test_a_replan_starts_from_the_refined_bounds():
    """Min time under a limit, 16 intervals: the samples exceed the limit between the
    nodes; one tightening of the bounds leaves it exceeded, so the segment after ts gets
    twice the intervals (8+8 -> 8+16), where one tightening holds it. The same problem
    planned again starts each level from the bounds it ended with (no re-solve) and
    reaches the same optimum, every limit held."""
    sets = FREE + ["nlp.objective=time", "limits.effort=0.3435", "nlp.nodes=16"]
    p = load_problem(PB, sets)
    first = plan(p, "nlp")
    again = plan(p, "nlp")
    for sol in (first, again):
        assert sol.found and sol.status == "ok" and sol.extra["path"] == "free", sol.message
        assert np.max(sol.trajectory.peak_effort) <= 0.3435 * (1 + 1e-4)
    assert first.extra["refinements"] >= 1 and again.extra["refinements"] == 0
    assert first.extra["grid_refinements"] >= 1
    assert first.extra["continuation"][0].startswith("8+8")
    assert sum(first.extra["intervals"]) > 16
    assert again.extra["tf"] == pytest.approx(first.extra["tf"], rel=1e-6)


# ---------------------------------------------------------------- free <= fixed, 3-RRR
@pytest.mark.parametrize("objective", ["peak"])
def test_three_rrr_free_path_beats_the_line_on_its_own_objective(objective):
    """Against the fixed path's own optimum, without the give-way rule (min effort: see
    above; min time, against the line's TOPP-RA optimum: benchmarks/free_bench.py, its
    three levels of intervals take ~25 s on a loaded machine)."""
    default = plan(load_problem(RRR), "polynomial")
    sets = SMALL + [f"nlp.objective={objective}"]
    if objective == "time":
        peaks = ",".join(f"{v:.6g}" for v in default.trajectory.peak_effort)
        sets.append(f"limits.effort=[{peaks}]")
    fixed = plan(load_problem(RRR, sets), "nlp")
    sol = plan(load_problem(RRR, sets + FREE), "nlp")
    assert fixed.found and sol.found and sol.status == "ok", sol.message
    assert sol.extra["path"] == "free"  # the free motion itself, not the line kept
    tr, ftr = sol.trajectory, fixed.trajectory
    if objective == "time":
        assert "TOPP" in fixed.message
        assert tr.t[-1] < ftr.t[-1]
        assert np.all(tr.peak_effort <= np.asarray(load_problem(RRR, sets).effort_limit) * 1.0001)
    else:
        assert np.max(tr.peak_effort) < np.max(ftr.peak_effort)
    assert len(sol.locus_times) == 1


# ---------------------------------------------------------------- path.kind = free, 3-RRR
# start and end in opposite assembly modes of the 3-RRR (the locus is near phi = -0.736
# rad here), not on the shipped line; when and how fast to cross left free
RRR_START, RRR_END = [0.06, 0.04, -0.45], [-0.05, 0.06, -1.0]
RRR_FREE_KIND = [
    "nlp.path=free",
    "path.kind=free",
    f"path.start=[{RRR_START[0]},{RRR_START[1]},{RRR_START[2]}]",
    f"path.end=[{RRR_END[0]},{RRR_END[1]},{RRR_END[2]}]",
    "timing.crossing_time=none",
    "timing.crossing_speed=none",
    "nlp.nodes=8",
]


def test_three_rrr_free_kind_changes_assembly_mode_once():
    from crossing.free_path.grid_checks import grid_limit_violation
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    p = load_problem(RRR, RRR_FREE_KIND)
    mech = build_mechanism(p)
    ends = [solve_pose(mech, np.array(x, float)) for x in (RRR_START, RRR_END)]
    signs = [np.sign(type2_indicator(mech, k)) for k in ends]
    assert signs[0] == -signs[1] != 0  # the given poses are in different assembly modes
    sol = plan(p, "nlp")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["path"] == "free"
    tr = sol.trajectory
    # starts and ends at rest in the given poses, in the given assembly modes
    assert np.allclose(tr.x[[0, -1]], [RRR_START, RRR_END], atol=1e-9)
    assert np.allclose(tr.xd[[0, -1]], 0.0, atol=1e-8)
    assert np.sign(tr.type2[0]) == signs[0] and np.sign(tr.type2[-1]) == signs[1]
    assert np.allclose(tr.q_full[0], ends[0].q, atol=1e-6)  # the model's working mode
    # crosses the locus exactly once, where and when the optimiser chose
    assert len(sol.locus_times) == 1
    others = np.delete(tr.type2, tr.crossing_index)
    assert np.count_nonzero(others[:-1] * others[1:] < 0) == 1
    assert 0.0 < sol.crossing_time < p.duration
    # every limit verified on the grid: the model file's joint ranges, the loader's check
    assert grid_limit_violation(mech, tr.t, tr.q_full, tr.q_full[0]) is None
    for q, x in zip(tr.q_full, tr.x, strict=True):
        assert mech.check_workspace(q, x) is None
    _check_reverified(sol, p)


def test_casadi_openblas_runs_one_thread_unless_the_user_chose(monkeypatch):
    """IPOPT's bundled OpenBLAS gains nothing from more threads here (they only spin);
    a user's OPENBLAS_NUM_THREADS / OMP_NUM_THREADS is left alone."""
    import ctypes
    import glob
    import os

    import casadi

    from crossing.nlp import threads

    found = glob.glob(os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas.so*"))
    if not found:
        pytest.skip("this CasADi build bundles no OpenBLAS")  # PyPI's wheels do
    lib = ctypes.CDLL(sorted(found)[0])
    before = lib.openblas_get_num_threads()
    try:
        lib.openblas_set_num_threads(2)
        monkeypatch.setattr(threads, "_DONE", [])
        monkeypatch.setenv("OMP_NUM_THREADS", "2")
        assert threads.single_threaded_blas() is False
        assert lib.openblas_get_num_threads() == 2
        monkeypatch.setattr(threads, "_DONE", [])
        monkeypatch.delenv("OMP_NUM_THREADS")
        monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
        assert threads.single_threaded_blas() is True
        assert lib.openblas_get_num_threads() == 1
        assert threads.single_threaded_blas() is False  # once per process
    finally:
        lib.openblas_set_num_threads(before)


def test_a_fixed_path_plan_sets_one_blas_thread(monkeypatch):
    from crossing.nlp import threads

    calls = []
    monkeypatch.setattr(threads, "_DONE", [])
    real = threads.single_threaded_blas
    monkeypatch.setattr(
        "crossing.nlp.fixed_graph.single_threaded_blas", lambda: calls.append(1) or real()
    )
    from crossing.nlp import fixed

    monkeypatch.setattr(fixed, "SOLVER_CACHE", {})  # built here, not taken from the cache
    assert plan(load_problem(PB, ["nlp.nodes=10"]), "nlp").found
    assert calls  # where the solver is built


def test_paminsa_free_path_converges_small_and_beats_its_line():
    """The PAMINSA (nv = 31, the MX graph with SX node derivatives) at 8 intervals: the
    free motion itself converges, lowers the fixed-path NLP's own optimum of the same
    size, stays in the robot's workspace (slider strokes, folds: robots/paminsa.py's own
    check) at every sample, and the efforts re-verify from the motion."""
    small = ["nlp.nodes=8"]
    p = load_problem("paminsa_thesis", small + FREE)
    fixed = plan(load_problem("paminsa_thesis", small), "nlp")
    sol = plan(p, "nlp")
    assert fixed.found and fixed.status == "ok", fixed.message
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["path"] == "free" and sol.extra["ipopt_status"] == "Solve_Succeeded"
    assert _beats(sol, fixed)
    mech = build_mechanism(p)
    tr = sol.trajectory
    for q, x in zip(tr.q_full, tr.x, strict=True):
        assert mech.check_workspace(q, x) is None
    assert len(sol.locus_times) == 1
    assert np.allclose(tr.x[[0, -1]], [p.path_start, p.path_end], atol=1e-9)
    _check_reverified(sol, p)


@pytest.fixture(scope="module")
def paminsa_free():
    """The PAMINSA free path at the default 40 intervals (the one slow solve here), with
    m_cw moved by 1e-13 relative: the round-off of another machine. Before the effort
    weights (issue 22) this very problem, like the thesis one on a fresh clone, ended in
    a local optimum worse than its warm start (integral tau^2 227591 against 226293)
    and returned the line."""
    p = load_problem("paminsa_thesis", FREE + ["robot.m_cw=2.7999999999999"])
    return p, plan(p, "nlp")


def test_paminsa_free_path_converges_at_40_intervals(paminsa_free):
    """The free motion itself (not the line kept), crossing once at ts, in the
    workspace at every sample, efforts re-verified, and clearly better than the line's
    own optimum under the same weights (measured 0.90: docs/free_path.md)."""
    p, sol = paminsa_free
    assert sol.found and sol.status == "ok", sol.message
    assert sol.extra["path"] == "free", sol.message
    assert sol.extra["ipopt_status"] == "Solve_Succeeded"
    assert sol.extra["effort_weights_from"] == "warm-start peaks"
    assert sol.extra["effort_objective"] < 0.97 * sol.extra["fixed_objective"]
    assert len(sol.locus_times) == 1 and abs(sol.locus_times[0] - 2.0) < 1e-6
    mech = build_mechanism(p)
    tr = sol.trajectory
    assert all(mech.check_workspace(q, x) is None for q, x in zip(tr.q_full, tr.x, strict=True))
    assert np.allclose(tr.x[[0, -1]], [p.path_start, p.path_end], atol=1e-9)
    _check_reverified(sol, p)
