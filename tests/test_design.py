"""Design of the dynamic parameters for the crossing, against the thesis and the core."""

import json

import numpy as np
import pytest

import crossing
from crossing import design as dz
from crossing.analysis import analyse_crossing
from crossing.cli import main
from crossing.dynamics import crossing_form, efforts
from crossing.errors import ProblemError
from crossing.kinematics import motion_state, solve_pose
from crossing.path import LinePath


@pytest.fixture(scope="module")
def paminsa():
    return crossing.load_problem("paminsa_thesis")


@pytest.fixture(scope="module")
def five_bar():
    return crossing.load_problem("five_bar_thesis")


def _path(problem):
    return LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))


def test_counterweight_for_thesis_eq_5_57(paminsa):
    # eq. 5.57: x_dd(ts) = -1.32583 m/s^2 on the line x = 0.3 s
    m = dz.value_for_acceleration(paminsa, "robot.m_cw", -1.32583 / 0.3)
    assert 2.85 < m < 2.95  # the "about 2.9 kg"
    p = paminsa.with_overrides({"robot.m_cw": m})
    ana = analyse_crossing(crossing.build_mechanism(p), _path(p), p.crossing_speed, n_scan=41)
    assert 0.3 * ana.s_dd == pytest.approx(-1.32583, rel=1e-8)


def test_static_balance_thesis_6_3_1(paminsa):
    m, rms = dz.static_balance(paminsa, "robot.m_cw", ["q1", "q2", "q3"])
    assert m == pytest.approx(2.783, abs=5e-4)  # thesis 6.3.1 (2.783 kg cancels C_v2)
    assert rms < 1e-9
    # statics independent of pose: rotary gravity torques vanish off the path too
    p = paminsa.with_overrides({"robot.m_cw": m})
    mech = crossing.build_mechanism(p)
    z = np.zeros(4)
    for x in ([0.05, 0.08, -0.5, 0.1], [-0.1, 0.02, -0.6, -0.2]):
        st = motion_state(mech, np.array(x), z, z)
        tau = efforts(mech, st).tau
        assert np.max(np.abs(tau[:3])) < 1e-9 * abs(tau[3])
    # and they do not without the counterweight (a real test)
    p0 = paminsa.with_overrides({"robot.m_cw": 0.0})
    mech0 = crossing.build_mechanism(p0)
    st = motion_state(mech0, np.array([0.05, 0.08, -0.5, 0.1]), z, z)
    assert np.max(np.abs(efforts(mech0, st).tau[:3])) > 1.0


def test_design_one_key_is_a_local_optimum_of_replanned_peaks(five_bar):
    res = dz.design(
        five_bar,
        {"robot.r3": (0.2, 0.8)},
        "peak",
        "polynomial",
        n_grid=3,
        max_plans=8,
        progress=False,
    )
    assert res.found and res.status == "ok"
    assert res.after <= res.before
    v = res.optimum["robot.r3"]

    # independent: re-planned peaks at the optimum and beside it
    def peak(val):
        sol = crossing.plan(five_bar.with_overrides({"robot.r3": val}), "polynomial")
        assert sol.found and sol.status == "ok"
        return float(np.max(np.abs(sol.trajectory.tau)))

    assert peak(v) == pytest.approx(res.after, rel=1e-12)
    for dv in (-0.03, 0.03):
        if 0.2 <= v + dv <= 0.8:
            assert peak(v + dv) >= res.after * (1 - 1e-9)
    data = res.to_json()
    assert data["varied"] == {"robot.r3": [0.2, 0.8]}
    assert set(data["objective"]) == {"name", "before", "after"}


def test_design_refuses_bad_input(five_bar, paminsa):
    with pytest.raises(ProblemError, match="robot.L1 is not a design parameter"):
        dz.design(five_bar, {"robot.L1": (0.2, 0.3)}, progress=False)
    with pytest.raises(ProblemError, match="LO <= HI"):
        dz.design(five_bar, {"robot.m2": (2.0, 1.0)}, progress=False)
    with pytest.raises(ProblemError, match="physical limits"):
        dz.design(five_bar, {"robot.m2": (-1.0, 1.0)}, progress=False)
    with pytest.raises(ProblemError, match="^objective: unknown design objective"):
        dz.design(five_bar, {"robot.m2": (1.0, 2.0)}, "fast", progress=False)
    with pytest.raises(ProblemError, match="limits.effort is required") as e:
        dz.design(paminsa, {"robot.m_cw": (0.0, 10.0)}, "peak", progress=False)
    assert e.value.data["key"] == "limits.effort"
    with pytest.raises(ProblemError, match="^actuators: q9 unknown"):
        dz.design(five_bar, {"robot.m2": (1.0, 2.0)}, "peak", actuators=["q9"])


def test_cli_design_misuse_names_flags(capsys):
    for argv, want in (
        (["--vary", "robot.m_cw=3"], "--vary 'robot.m_cw=3': expected KEY=LO:HI"),
        (["--vary", "robot.m_cw=0:1", "--objective", "fast"], "--objective: unknown design"),
        (["--vary", "robot.m_cw=0:1", "--actuators", "q9"], "--actuators: q9 unknown"),
        (["--vary", "robot.m_cw=2:1"], "--vary robot.m_cw=2:1: robot.m_cw: bounds 2:1"),
        (["--vary", "robot.m_cw=0:1", "--objective", "peak"], "limits.effort is required"),
    ):
        assert main(["design", "paminsa_thesis", *argv]) == 2
        err = capsys.readouterr().err
        assert want in err and "Traceback" not in err and "--set robot.m_cw" not in err
        assert len(err.strip().splitlines()) == 1


def test_design_infeasible_bounds_say_what_binds(paminsa):
    # below ~2.72 kg every piecewise law leaves the workspace
    res = dz.design(paminsa, {"robot.m_cw": (0.0, 1.0)}, "added_mass", n_grid=3, progress=False)
    assert not res.found and res.status == "infeasible"
    assert "upper bound" in res.message and "robot.m_cw" in res.message
    assert res.after is None


def test_cli_design_writes_json_and_csv(tmp_path, capsys):
    out, csv = tmp_path / "design.json", tmp_path / "d.csv"
    rc = main(
        [
            "design",
            "five_bar_thesis",
            "--vary",
            "robot.r2=0.5:0.5",
            "--out",
            str(out),
            "--csv",
            str(csv),
        ]
    )
    assert rc == 0
    data = json.loads(out.read_text())
    assert data["found"] is True and data["status"] == "ok"
    assert data["optimum"] == {"robot.r2": 0.5}
    assert data["objective"]["before"] == pytest.approx(data["objective"]["after"])
    assert csv.read_text().startswith("t,")
    assert "optimum        robot.r2 = 0.5" in capsys.readouterr().out
    rec = crossing.record.read_record(csv)  # the CSV's record, written with it
    assert rec["kind"] == "plan" and rec["found"] is True
    assert rec["problem"]["robot"]["r2"] == 0.5
    assert rec["design"]["optimum"] == {"robot.r2": 0.5}
    # the record beside the CSV and --out cannot be one file
    assert (
        main(
            [
                "design",
                "five_bar_thesis",
                "--vary",
                "robot.r2=0.5:0.5",
                "--out",
                str(tmp_path / "d.json"),
                "--csv",
                str(csv),
            ]
        )
        == 2
    )
    assert "is the record of --csv" in capsys.readouterr().err


def test_cli_design_outputs_all_or_none(tmp_path, monkeypatch, capsys):
    out, csv, png = tmp_path / "design.json", tmp_path / "d.csv", tmp_path / "d.png"
    out.write_text("old")

    def broken(*a, **k):
        raise RuntimeError("no renderer")

    monkeypatch.setattr(dz, "render_design", broken)
    argv = ["design", "five_bar_thesis", "--vary", "robot.r2=0.5:0.5"]
    rc = main([*argv, "--out", str(out), "--csv", str(csv), "--plot", str(png)])
    assert rc == 3 and "no renderer" in capsys.readouterr().err
    assert out.read_text() == "old" and not csv.exists() and not png.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design.json"]  # no temporaries


def test_cli_design_exit_codes(tmp_path, capsys):
    csv = tmp_path / "x.csv"
    rc = main(
        [
            "design",
            "paminsa_thesis",
            "--vary",
            "robot.m_cw=0:0",
            "--objective",
            "added_mass",
            "--csv",
            str(csv),
        ]
    )
    assert rc == 1 and not csv.exists()
    assert "infeasible" in capsys.readouterr().err
    assert main(["design", "five_bar_thesis", "--vary", "robot.a=0.1:0.2"]) == 2
    err = capsys.readouterr().err
    assert "robot.a is not a design parameter" in err and "Traceback" not in err


def test_check_prints_sensitivities(capsys):
    assert main(["check", "paminsa_thesis"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("robot.m_cw"))
    # about -10 m/s^2 of x_dd per kg of counterweight, s_dd = x_dd / 0.3
    assert float(line.split()[1]) == pytest.approx(-10 / 0.3, rel=0.3)


def test_five_bar_residual_independent_of_motion_only_without_distal_moments(five_bar):
    mi = dz.motion_independence(five_bar)
    assert mi.active == ["qB.mc_x", "qB.I_zz", "qD.mc_x", "qD.I_zz"]
    assert mi.rank == 3 and mi.null.shape == (1, 4)
    # the null direction is +m at C on link BC and -m at C on link DC (I_zz = L mc_x):
    # not physical (a negative inertia), so only mc_x = I_zz = 0 on both distal links
    L = five_bar.robot_params["L2"]
    assert np.allclose(mi.null[0], [1, L, -1, -L], atol=1e-6)
    # independent check with the core's crossing form: distal masses at B and D
    p = five_bar.with_overrides(
        {"robot.r2": 0.0, "robot.r3": 0.0, "robot.I2": 1e-12, "robot.I3": 1e-12}
    )
    for prob, small in ((p, True), (five_bar, False)):
        mech = crossing.build_mechanism(prob)
        kin = solve_pose(mech, analyse_crossing(mech, _path(prob), n_scan=41).point)
        big = max(abs(c) for _, c in crossing_form(mech, kin).terms())
        assert (big < 1e-9) is small


def _residual(problem, sol):
    from crossing.sampling import residual_of_law

    mech = crossing.build_mechanism(problem)
    k = sol.trajectory.crossing_index
    return residual_of_law(
        mech, _path(problem), sol.law, sol.crossing_time, sol.trajectory.q_full[k]
    )


def test_payload_robust_paminsa_holds_at_both_ends(paminsa):
    # at the thesis crossing t_s = (0, 0.0995, 0, 0.995) over (x, y, z, phi): the payload
    # on P moves the residual by nothing, so the ordinary law is robust
    sol = dz.plan_payload_robust(paminsa, 1.0, 4.0)
    assert sol.found and sol.status == "ok"
    info = sol.extra["payload"]
    assert info["exact"] and info["crossing_speed"] == paminsa.crossing_speed
    for m in (1.0, 4.0):
        r = _residual(paminsa.with_overrides({"robot.m_pl": m}), sol)
        assert abs(r) < 1e-9
    with pytest.raises(ProblemError, match="LO <= HI"):
        dz.plan_payload_robust(paminsa, 4.0, 1.0)


def test_payload_robust_five_bar_says_why_not(five_bar):
    # horizontal five-bar: c = 0, so a mass change moves a and b and only s_d = 0 works
    sol = dz.plan_payload_robust(five_bar, 1.0, 2.0, key="robot.m2", method="polynomial")
    info = sol.extra["payload"]
    assert not info["exact"] and "c = 0" in info["why"]
    assert any("payload-robust: no law" in w for w in sol.warnings)
    r_lo = _residual(five_bar.with_overrides({"robot.m2": 1.0}), sol)
    r_hi = _residual(five_bar.with_overrides({"robot.m2": 2.0}), sol)
    assert abs(r_lo) > 1e-4 and r_lo == pytest.approx(-r_hi, rel=1e-6)  # planned at mid


def test_eighth_order_law_window_and_why_no_counterweight_works(paminsa):
    win, seg = dz.law_acceleration_window(paminsa, "polynomial")
    assert win is not None and 5.0 < win[0] < win[1] < 6.0
    assert seg[0] < 0 < 1 < seg[1]

    # independent: plan() refuses just outside (unreachable) and inside (extra crossings)
    def refusal(s_dd):
        m = dz.value_for_acceleration(paminsa, "robot.m_cw", s_dd)
        sol = crossing.plan(paminsa.with_overrides({"robot.m_cw": m}), "polynomial")
        assert not sol.found and sol.status == "invalid_motion"
        return sol.message

    assert "the law reaches s = " in refusal(win[1] + 0.05)
    assert "meets the Type 2 locus" in refusal(0.5 * (win[0] + win[1]))


def test_cli_design_plot(tmp_path):
    png = tmp_path / "d.png"
    assert (
        main(["design", "five_bar_thesis", "--vary", "robot.r2=0.5:0.5", "--plot", str(png)]) == 0
    )
    assert png.stat().st_size > 1000


def test_residual_sensitivity_against_the_replanned_motion(paminsa):
    # d(n.RNEA)/d m_cw from the regressor vs the planned motion run on perturbed robots
    from crossing import regressor as rg
    from crossing.sampling import residual_of_law

    sol = crossing.plan(paminsa)
    assert sol.found
    ana, rows, _ = dz.crossing_rows_of(paminsa)
    pi0, J = rg.parameter_map(paminsa, ["robot.m_cw"])
    (s,) = rg.sensitivities(rows, pi0, paminsa.crossing_speed, ["robot.m_cw"], ["kg"], J)
    h, k = 1e-3, sol.trajectory.crossing_index
    r = []
    for dv in (h, -h):
        mech = crossing.build_mechanism(paminsa.with_overrides({"robot.m_cw": 2.8 + dv}))
        r.append(
            residual_of_law(
                mech, _path(paminsa), sol.law, sol.crossing_time, sol.trajectory.q_full[k]
            )
        )
    assert s.d_residual == pytest.approx((r[0] - r[1]) / (2 * h), rel=1e-6)
    assert abs(s.d_residual) > 0.1


def test_cli_design_default_objective_on_mixed_units(tmp_path, capsys):
    # one varied key: the default is margin, said in one line (one value here, to keep
    # the suite short: its window is that value, its margin 0); several keys on the
    # PAMINSA's mixed N m and N without limits.effort: added_mass
    out = tmp_path / "design.json"
    rc = main(["design", "paminsa_thesis", "--vary", "robot.m_cw=2.75:2.75", "--out", str(out)])
    assert rc == 0
    std = capsys.readouterr().out
    lines = [ln for ln in std.splitlines() if ln.startswith("objective      margin")]
    assert len(lines) == 2  # the default, then before/after
    assert "default: one varied key" in lines[0]
    assert "window         robot.m_cw in [2.75, 2.75]" in std
    data = json.loads(out.read_text())
    assert data["found"] is True and data["objective"]["name"] == "margin"
    assert data["optimum"] == {"robot.m_cw": 2.75} and data["window"] == {
        "robot.m_cw": [2.75, 2.75]
    }
    assert data["objective"]["after"] == pytest.approx(0.0, abs=1e-12)
    assert data["objective"]["before"] is None  # the problem's 2.8 kg is outside [2.75, 2.75]
    # an explicit peak keeps the rule: limits.effort is required
    argv = ["design", "paminsa_thesis", "--vary", "robot.m_cw=2.75:2.75", "--objective", "peak"]
    assert main(argv) == 2
    assert "limits.effort is required" in capsys.readouterr().err


def test_margin_design_keeps_away_from_the_window_edges(paminsa):
    """The margin objective: the window of clean laws (ok, forward, on the segment) is
    bracketed by its edges (checked by independent plans just inside and outside), the
    optimum is its centre, and its law is clean with lower peaks than at an edge."""
    res = dz.design(paminsa, {"robot.m_cw": (2.6, 2.9)}, "margin")
    assert res.found and res.status == "ok" and res.objective == "margin"
    lo, hi = res.window["robot.m_cw"]
    assert 2.70 < lo < 2.76 < 2.79 < hi < 2.85
    assert res.optimum["robot.m_cw"] == pytest.approx(0.5 * (lo + hi), abs=1e-9)
    assert res.after == pytest.approx(0.5 * (hi - lo), rel=1e-9)
    assert res.to_json()["window"] == {"robot.m_cw": [lo, hi]}

    def law(m):
        sol = crossing.plan(paminsa.with_overrides({"robot.m_cw": m}))
        return sol, [w for w in sol.warnings if w.startswith(dz.LAW_WARNINGS)]

    step = 1e-3 * (2.9 - 2.6)
    for inside, outside in ((lo + step, lo - step), (hi - step, hi + step)):
        assert law(inside)[0].status == "ok" and not law(inside)[1]
        assert law(outside)[1] or law(outside)[0].status != "ok"
    best = res.solution
    assert not [w for w in best.warnings if w.startswith(dz.LAW_WARNINGS)]
    assert np.all(best.trajectory.s_d >= -1e-9)
    edge_peak = law(lo + step)[0].trajectory.peak_effort[0]
    assert best.trajectory.peak_effort[0] < edge_peak * 1.5
    with pytest.raises(crossing.ProblemError, match="margin needs one varied key"):
        dz.design(paminsa, {"robot.m_cw": (2.6, 2.9), "robot.m_pl": (1, 3)}, "margin")
    assert dz.default_objective(paminsa, None, 1)[0] == "margin"
    assert dz.default_objective(paminsa, None, 2)[0] == "added_mass"


def test_default_objective_is_peak_when_it_is_defined(paminsa, five_bar):
    assert dz.default_objective(five_bar) == ("peak", "")  # one unit (N m)
    assert dz.default_objective(paminsa, ["q1", "q2", "q3"])[0] == "peak"
    limited = paminsa.with_overrides({"limits.effort": [50.0, 50.0, 50.0, 500.0]})
    assert dz.default_objective(limited)[0] == "peak"
    name, why = dz.default_objective(paminsa)
    assert name == "added_mass" and "N m" in why and "limits.effort" in why


@pytest.fixture(scope="module")
def three_rrr():
    return crossing.load_problem("three_rrr_line")


def test_model_file_body_keys_are_design_keys(three_rrr):
    keys = dz.design_parameters(three_rrr)
    for b in ("proximal1", "distal2", "platform"):
        assert f"robot.body.{b}.mass" in keys
        assert f"robot.body.{b}.com[2]" in keys and f"robot.body.{b}.inertia[5]" in keys
    assert "robot.gravity" not in keys
    dz.check_vary(three_rrr, {"robot.body.platform.inertia[2]": (0.001, 0.05)})


def test_model_file_body_keys_bad_input(three_rrr):
    bodies = "proximal1, distal1, platform, proximal2, distal2, proximal3, distal3"
    for vary, want in (
        ({"robot.body.nope.mass": (1.0, 2.0)}, f"no body 'nope' in the model; bodies: {bodies}"),
        ({"robot.body.platform.mass": (-1.0, 2.0)}, "bound -1 is outside the physical limits"),
        (
            {"robot.body.platform.com": (0.0, 1.0)},
            r"vary one component, robot.body.platform.com\[0\]",
        ),
        ({"robot.body.platform.size": (0.0, 1.0)}, "unknown body field 'size'"),
        ({"robot.body.platform.mass": (2.0, 1.0)}, "LO <= HI"),
        # Ixx Iyy = 9e-4 < Ixy^2: not positive definite although every entry is >= 0
        (
            {"robot.body.platform.inertia[3]": (0.0, 0.05)},
            r"inertia (of body platform )?is not positive (semi-)?definite",
        ),
    ):
        with pytest.raises(ProblemError, match=want) as e:
            dz.check_vary(three_rrr, vary)
        assert e.value.data["key"] == next(iter(vary))
    with pytest.raises(ProblemError, match="belong to model-file robots"):
        dz.check_vary(crossing.load_problem("five_bar_thesis"), {"robot.body.x.mass": (1, 2)})


def test_cli_design_model_file_body_mass(tmp_path, capsys):
    csv = tmp_path / "rrr.csv"
    argv = ["design", "three_rrr_line", "--vary", "robot.body.platform.mass=1.2:1.2"]
    assert main([*argv, "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "optimum        robot.body.platform.mass = 1.2" in out
    assert "objective      margin (default: one varied key" in out  # one key: margin
    argv_peak = [*argv, "--objective", "peak"]
    assert main(argv_peak) == 0
    assert "objective      peak" in capsys.readouterr().out  # one unit (N m): no weights
    rec = crossing.record.read_record(csv)
    assert rec["problem"]["robot"]["body.platform.mass"] == 1.2
    assert rec["design"]["optimum"] == {"robot.body.platform.mass": 1.2}
    # independent: the CSV's peak is the plan's at that mass
    sol = crossing.plan(
        crossing.load_problem("three_rrr_line").with_overrides({"robot.body.platform.mass": 1.2})
    )
    data = crossing.read_csv(csv)
    taus = [c for c in data if c.startswith("tau_")]
    peak = max(float(np.max(np.abs(data[c]))) for c in taus)
    assert peak == pytest.approx(float(np.max(np.abs(sol.trajectory.tau))), rel=1e-9)


def test_check_prints_sensitivities_on_a_model_file_robot(three_rrr, capsys):
    from crossing import regressor as rg

    assert main(["check", "three_rrr_line"]) == 0
    out = capsys.readouterr().out
    assert "Traceback" not in out and "nan" not in out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("robot.body.distal2.mass"))
    got = float(line.split()[1])
    # independent: re-analysed problems at +-1e-4 kg
    path = _path(three_rrr)
    sdd = []
    for dv in (1e-4, -1e-4):
        p = rg.with_key_values(three_rrr, {"robot.body.distal2.mass": 0.8 + dv})
        ana = analyse_crossing(crossing.build_mechanism(p), path, p.crossing_speed, n_scan=41)
        sdd.append(ana.s_dd)
    assert got == pytest.approx((sdd[0] - sdd[1]) / 2e-4, rel=1e-3)  # printed to 4 digits
    assert any("(platform)" in ln for ln in out.splitlines() if ln.strip().startswith("body "))
    # the proximal links do not move along n: their masses do not show
    assert "robot.body.proximal1.mass" not in out


def test_cli_design_unknown_body_lists_bodies(capsys):
    argv = ["design", "three_rrr_line", "--vary", "robot.body.nope.mass=1:2"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("crossing: error: --vary robot.body.nope.mass=1:2: ")
    assert "bodies: proximal1, distal1, platform" in err and "--set" not in err


def test_check_survives_sensitivities_that_cannot_be_computed(monkeypatch, capsys):
    from crossing import regressor as rg

    def refuse(*a, **k):
        raise ProblemError("robot.m_cw must be in [0, 10000] [kg], got -0.001", key="robot.m_cw")

    monkeypatch.setattr(rg, "parameter_map", refuse)
    assert main(["check", "five_bar_thesis"]) == 0
    out = capsys.readouterr().out
    assert "sensitivity    not available: robot.m_cw must be" in out
    assert "required       s_dd(ts)" in out  # the rest of the report is there
