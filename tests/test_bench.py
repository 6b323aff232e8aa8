"""The benchmark suite: thesis table, NLP scaling, report (figures, never wall-clock times)."""

import dataclasses
import json
import math
import re

import pytest

from benchmarks import plots, report, scaling, section, suite, thesis


@pytest.fixture(scope="module")
def paminsa_rows():
    return {r["quantity"]: r for r in suite.thesis_paminsa()}


def _check_consistent(rows):
    for r in rows:
        assert set(r) >= {"quantity", "thesis", "ours", "rel_diff", "note", "within_rounding"}
        assert r["ours"] is None or math.isfinite(r["ours"]), r
        if r["thesis"] in (None, 0) or r["ours"] is None:
            assert r["rel_diff"] is None
            continue
        rel = abs(r["ours"] - r["thesis"]) / abs(r["thesis"])
        assert r["rel_diff"] == pytest.approx(rel, rel=1e-12, abs=1e-300), r["quantity"]
        if r["rel_diff"] > thesis.REL_TOL:
            assert r["note"].strip(), f"{r['quantity']} differs without an explanation"
        if r["decimals"] is not None:
            half = 0.5 * 10.0 ** -r["decimals"] * (1 + thesis.TIE_SLACK)
            assert r["within_rounding"] == (abs(r["ours"] - r["thesis"]) <= half), r["quantity"]
            if r["within_rounding"] and r["rel_diff"] > thesis.REL_TOL:
                assert r["note"].startswith("rounding"), r["quantity"]


def test_thesis_rows_five_bar():
    rows = {r["quantity"]: r for r in suite.thesis_five_bar()}
    _check_consistent(rows.values())
    assert rows["5.28 ratio x_d^2 / y_d^2 coefficients"]["rel_diff"] < 1e-10
    assert rows["5.39 coefficient of t^4"]["rel_diff"] < 1e-10
    # eq. 5.38 was built with s_dd(ts) = -0.2521 instead of -0.25557: 5.3 % on t^3
    assert rows["5.38 coefficient of t^3"]["rel_diff"] == pytest.approx(0.0533, abs=2e-3)
    assert rows["5.37 s_dd(ts) for s_d = 1 [1/s^2]"]["ours"] == pytest.approx(-0.25557, abs=1e-5)


def test_paminsa_rows_exist_and_are_consistent(paminsa_rows):
    names = list(paminsa_rows)
    _check_consistent(paminsa_rows.values())
    for prefix in ("3.12", "4.4", "5.48", "5.51", "5.56", "5.57", "5.58", "5.59", "5.60"):
        assert any(n.startswith(prefix) for n in names), prefix
    for prefix in ("5.61", "5.62", "5.63", "6.3.1", "table 6.3"):
        assert any(n.startswith(prefix) for n in names), prefix
    assert sum(n.startswith("5.48 coefficient") for n in names) == 15
    assert sum(n.startswith("5.58 coefficient") for n in names) == 6
    assert sum(n.startswith("5.59 b") for n in names) == 4
    assert sum(n.startswith("5.61 coefficient") for n in names) == 4
    assert sum(n.startswith("5.63 coefficient") for n in names) == 3
    for case in ("case 1", "case 2", "reduction"):
        assert sum(n.startswith("table 6.3") and case in n for n in names) == 7


def test_paminsa_rows_values(paminsa_rows):
    r = paminsa_rows
    assert r["5.56 x_d(ts) of the planned piecewise law [m/s]"]["rel_diff"] < 1e-9
    assert r["5.51 instant the planned motion meets the locus [s]"]["ours"] == pytest.approx(2.0)
    # our model at 2.8 kg against the thesis's -1.32583 (different dynamic model)
    assert r["5.57 x_dd(ts) for x_d = 0.05, model m_cw = 2.8 kg [m/s^2]"]["ours"] == pytest.approx(
        -0.39518, abs=1e-4
    )
    assert r["5.57 x_dd(ts) from the printed 5.48 coefficients [m/s^2]"]["rel_diff"] < 1e-5
    assert 2.85 < r["6.3.1 counterweight that reproduces 5.57 [kg]"]["ours"] < 2.95
    # the laws: 5.58 and 5.59 to printed rounding, 5.60 solved for tf - ts = 0.3 s
    for k in range(3, 9):
        assert r[f"5.58 coefficient of t^{k} [m/s^{k}]"]["within_rounding"]
    for k in range(3, 7):
        assert r[f"5.59 b{k}"]["within_rounding"]
        assert r[f"5.61 coefficient of t^{k} [m/s^{k}]"]["within_rounding"]
    for k in (4, 5, 6):
        assert r[f"5.60 c{k} (stated tf = 2.4 s)"]["rel_diff"] > 0.5
        assert r[f"5.60 c{k} with tf = 2.3 s"]["rel_diff"] < 1e-6
    d_fit = r["5.60 tf - ts solved by the printed c4..c6 [s]"]["ours"]
    assert d_fit == pytest.approx(0.3, abs=1e-4)
    fit = r["5.57 x_dd(ts) fitted to the printed c2, c4..c6 (tf = 2.3 s) [m/s^2]"]
    assert -1.32582858821 < fit["ours"] < -1.32582858648
    c0_stated = r["5.62 coefficient of t^0 (stated tf = 2.4 s)"]["ours"]
    assert c0_stated == pytest.approx(17112.52, abs=0.01)
    # eq. 5.63: t^3, t^5 to rounding, t^4 misprinted
    assert r["5.63 coefficient of t^3 [m/s^3]"]["within_rounding"]
    assert r["5.63 coefficient of t^5 [m/s^5]"]["within_rounding"]
    assert not r["5.63 coefficient of t^4 [m/s^4]"]["within_rounding"]
    assert "misprint" in r["5.63 coefficient of t^4 [m/s^4]"]["note"]
    key = 'instant the quintic reaches Ps ("ts ~ 1.8 s") [s]'
    assert r[f"5.63 {key}"]["ours"] == pytest.approx(1.6735, abs=1e-4)
    # statics: 2.783 kg balances completely; 2.8 kg leaves a few 1e-2 N m
    assert r["6.3.1 counterweight for complete static balancing [kg]"]["ours"] == pytest.approx(
        2.783, abs=1e-3
    )
    for i in range(1, 8):
        assert 0.5 < r[f"table 6.3 pose {i} case 1 (m_cw = 0) [N m]"]["ours"] < 5.0
        assert r[f"table 6.3 pose {i} case 2 (m_cw = 2.8 kg) [N m]"]["ours"] < 0.05


def test_nlp_scaling_rows_and_plot(tmp_path):
    res = scaling.run((20,), 1)
    (row,) = res["rows"]
    assert row["nodes"] == 20 and row["repeats"] == 1
    assert row["found"] and row["statuses"] == ["ok"]
    assert row["iterations_median"] > 0
    assert isinstance(row["solve_s_median"], float)
    assert row["n_variables"] > 20
    assert row["crossing_residual"] < 1e-8
    assert res["exponent"] is None  # one point: no slope
    scaling.plot(res, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0
    fake = [{"nodes": n, "found": True, "solve_s_median": 0.01 * n**2} for n in (10, 20, 40)]
    assert scaling.exponent(fake) == pytest.approx(2.0)


def test_report_and_json_written(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(suite, "_problems", lambda: ["five_bar_thesis"])
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    monkeypatch.setattr(scaling, "nodes_for", lambda quick: (20,))
    monkeypatch.setattr(scaling, "repeats_for", lambda quick: 1)
    monkeypatch.setattr(suite, "EXTRA_SECTIONS", [])  # tested on their own below
    res = suite.run(True, tmp_path, update_readme=False)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["methods"]["five_bar_thesis"][1]["method"] == "polynomial"
    assert data["methods"]["five_bar_thesis"][1]["crossing_residual"] < 1e-8
    assert data["nlp_scaling"]["rows"][0]["nodes"] == 20
    assert "nlp_scaling.png" in data["plots"] and (tmp_path / "nlp_scaling.png").exists()
    text = (tmp_path / "report.md").read_text()
    assert "Thesis reproduction" in text and "five_bar_thesis" in text
    assert "NLP solve time against nodes" in text
    table = [ln for ln in text.splitlines() if ln.startswith("| 5.")]
    assert table and all(len(re.findall(r"(?<!\\)\|", ln)) == 6 for ln in table)
    assert report.cell("a | b") == "a \\| b"
    assert res["timings"]["five_bar_thesis: RNEA [us]"] > 0
    for op in (
        "IK from a nearby guess",
        "closure Jacobian",
        "crossing residual",
        "efforts per sample",
        "finite effort limit at the crossing",
    ):
        assert f"five_bar_thesis: {op} / RNEA" in res["timings"]
    # the progress bar reaches its total
    err = capsys.readouterr().err
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    done, total = last.split("] ")[1].split()[0].split("/")
    assert done == total
    block = report.readme_block(res, suite.EXTRA_SECTIONS)
    assert block.startswith(report.README_START) and block.endswith(report.README_END)
    assert "thesis reproduction" in block and "20 nodes" in block


def test_nlp_targets_compare_the_medians_with_the_issue_targets():
    from benchmarks import nlp_bench

    out = {
        "robots": {
            "five_bar_thesis": {
                "nlp_effort": {"solve_time_median": 0.05, "found": True},
                "nlp_free_effort": {"solve_time_median": 1.5, "found": True},
            },
            "paminsa_thesis": {"nlp_effort": {"solve_time_median": 0.2, "found": False}},
        }
    }
    rows = {r["target"]: r for r in nlp_bench.targets(out)}
    assert rows["five-bar fixed path, min effort"]["met"]
    assert not rows["five-bar free path, min effort"]["met"]  # 1.5 s > 1 s
    assert not rows["PAMINSA fixed path, min effort"]["met"]  # no trajectory: not met
    assert [r["target_s"] for r in nlp_bench.targets(out)] == [0.1, 1.0, 1.0]


def _fake_results():
    def row(method, status, peak):
        return {
            "method": method,
            "status": status,
            "found": True,
            "solve_s": 0.1,
            "actuators": ["q1", "q2", "qv"],
            "effort_units": ["N m", "N m", "N"],
            "peak": peak,
            "rms": peak,
            "duration": 2.0,
            "crossing_speed": 1.0,
            "effort_rel_error": 0.0,
            "crossing_residual": 0.0,
        }

    return {
        "when": "today",
        "quick": True,
        "thesis": [],
        "methods": {
            "robot": [
                row("quintic", "crossing_violated", [900.0, 800.0, 5000.0]),
                row("piecewise", "ok", [3.0, 0.5, 310.0]),
            ]
        },
        "timings": {"robot: RNEA [us]": 3.0},
        "nlp_scaling": None,
        "nlp": {
            "repeats": 1,
            "robots": {
                "robot": {
                    "baseline": {"method": "piecewise", "plan_time_median": 0.2},
                    "nlp_effort": {"status": "ok", "iterations_median": 9, "tf": 2.0},
                }
            },
            "targets": [],
        },
        "sections": {"extra": {"value": 42}, "broken": {"error": "ValueError: no"}},
    }


def test_report_is_readable_and_has_extra_sections(tmp_path, monkeypatch):
    sections = [
        section.Section("extra", "Extra things", lambda q: {}, lambda d: [f"value {d['value']}"]),
        section.Section("broken", "Broken things", lambda q: {}, lambda d: ["never"]),
    ]
    monkeypatch.setattr(suite, "EXTRA_SECTIONS", sections)
    text = report.report(_fake_results(), suite.EXTRA_SECTIONS)
    assert "```" not in text and "{" not in text  # no raw JSON dump
    assert not re.search(r"\bissue\b|README", text)  # no internal references
    assert "## NLP objectives" in text and "| robot | effort | ok | 9 |" in text
    assert "## Extra things" in text and "value 42" in text
    assert "## Broken things" in text and "Not measured: ValueError: no" in text


def test_method_plot_per_actuator_and_unit(tmp_path):
    name = plots.plot_methods("robot", _fake_results()["methods"]["robot"], tmp_path)
    assert name == "robot_methods.png" and (tmp_path / name).stat().st_size > 10_000


def test_extra_sections_run_and_survive_failures(tmp_path, monkeypatch):
    def boom(quick):
        raise RuntimeError("section failed")

    monkeypatch.setattr(suite, "_problems", lambda: [])
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    monkeypatch.setattr(scaling, "nodes_for", lambda quick: ())
    monkeypatch.setattr(suite, "core_timings", lambda repeats: {})
    monkeypatch.setattr(
        suite,
        "EXTRA_SECTIONS",
        [
            section.Section(
                "a", "Section A", lambda q: {"quick": q}, lambda d: [f"quick={d['quick']}"]
            ),
            section.Section("b", "Section B", boom, lambda d: []),
        ],
    )
    res = suite.run(True, tmp_path)
    assert res["sections"]["a"] == {"quick": True}
    assert "RuntimeError: section failed" in res["sections"]["b"]["error"]
    text = (tmp_path / "report.md").read_text()
    assert "quick=True" in text and "Not measured" in text


def test_a_full_only_section_is_skipped_in_a_quick_run_with_its_reason(tmp_path, monkeypatch):
    """A quick run skips the sections marked full-only (the Dask sweep), says why in the
    report and leaves them out of the README block; a full run runs them; every step's
    wall and CPU seconds and the run's totals are in results.json."""
    ran = []
    monkeypatch.setattr(suite, "_problems", lambda: [])
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    monkeypatch.setattr(scaling, "nodes_for", lambda quick: ())
    monkeypatch.setattr(suite, "core_timings", lambda repeats: {})
    heavy = section.Section(
        "h",
        "Heavy",
        lambda q: ran.append(q) or {"n": 1},
        lambda d: [f"n={d['n']}"],
        lambda d: [f"- heavy {d['n']}"],
        full_only="three clusters",
    )
    monkeypatch.setattr(suite, "EXTRA_SECTIONS", [heavy])
    res = suite.run(True, tmp_path)
    assert ran == [] and res["sections"]["h"] == {"skipped": "full run only: three clusters"}
    assert "Not run: full run only: three clusters." in (tmp_path / "report.md").read_text()
    block = report.readme_block(res, [heavy])
    assert "- heavy" not in block
    assert "Generated by `crossing bench --quick`" in block and "s CPU, load average" in block
    assert set(res["step_s"]) == set(res["step_cpu_s"]) and res["cpu_s"] > 0
    res = suite.run(False, tmp_path)
    assert ran == [False] and res["sections"]["h"] == {"n": 1}
    assert "- heavy 1" in report.readme_block(res, [heavy])


def test_startup_section_measures_ratios(monkeypatch):
    from benchmarks import startup

    calls = []

    def fake_wall(cmd, repeats):
        calls.append(cmd[1:])
        return 1.0 if cmd[1] == "-c" else 1.5

    monkeypatch.setattr(startup, "_wall", fake_wall)
    monkeypatch.setattr(
        startup,
        "_plot_cost",
        lambda *a: {
            "problem": a[0],
            "method": a[1],
            "plan_s": 0.1,
            "figure_s_median": 0.5,
            "locus_s": 0.1,
            "locus_points": 9,
            "met": True,
        },
    )
    monkeypatch.setattr(
        startup,
        "_plot_added",
        lambda r: {"added_s": 0.8, "min_s": 0.7, "max_s": 1.2, "added_cpu_s": 0.6, "met": True},
    )
    data = startup.run(True)
    assert [r["ratio"] for r in data["rows"]] == [1.5, 1.5]
    assert [r["met"] for r in data["rows"]] == [True, True]
    assert data["import_crossing_loads"] == "[]"  # import crossing pulls nothing heavy
    text = "\n".join(startup.report(data))
    assert "| `crossing problems` | 1.5 | 1.5 | <= 2 | yes |" in text
    assert "`--plot` adds 0.8 s" in text and "0.7-1.2; CPU 0.6 s; target <= 1 s: met" in text
    assert "- --plot adds 0.8 s (CPU 0.6 s) to a five-bar plan" in "\n".join(startup.readme(data))


# ------------------------------------------------------------------ the extra sections


def _plan_speed_rows():
    return [
        {
            "target": "sampling five_bar_thesis (polynomial): RNEA calls per sample",
            "measured": 60.0,
            "limit": 30.0,
            "unit": "RNEA calls",
            "met": False,
        },
        {
            "target": "warm plan five_bar_thesis polynomial",
            "measured": 0.02,
            "measured_wall": 0.03,
            "limit": 0.05,
            "unit": "s (process CPU time)",
            "met": True,
        },
        {
            "target": "poses five_bar_thesis (201 samples): follow_path / analytic guess",
            "measured": 1.82,
            "measured_wall": 0.05,
            "limit": 1.0,
            "unit": "ratio of process CPU times -- informative: above 1 the built-in robots "
            "keep their analytic guesses",
            "informative": True,
            "met": False,
        },
    ]


def test_every_section_is_wired_in_report_order():
    keys = [s.key for s in suite.EXTRA_SECTIONS]
    assert keys == [
        "startup",
        "plan_speed",
        "topp",
        "design",
        "sweep",
        "free_path",
        "robust",
        "map",
        "cycles",
        "delta",
    ]
    assert [s.key for s in suite.EXTRA_SECTIONS if s.thesis_rows] == ["design"]
    assert all(s.readme is not None for s in suite.EXTRA_SECTIONS)


def test_plan_speed_section_ratio_and_reason_only_when_not_met(monkeypatch):
    from benchmarks import plan_speed, sections

    monkeypatch.setattr(plan_speed, "rows", _plan_speed_rows)
    asked = []
    monkeypatch.setattr(sections, "_why", lambda r: asked.append(r["target"]) or "slow IK")
    data = sections.run_plan_speed(True)
    assert [r["ratio"] for r in data["rows"]][:2] == [2.0, pytest.approx(0.4)]
    # the met target and the informative ratio are not profiled
    assert asked == [_plan_speed_rows()[0]["target"]]
    text = "\n".join(sections.report_plan_speed(data))
    assert "| not met: 2.00x the target | slow IK |" in text
    assert "| warm plan five_bar_thesis polynomial | 0.02 | 0.03 | <= 0.05 s | met | - |" in text
    readme = sections.readme_plan_speed(data)
    assert readme[0].endswith("60 RNEA calls (target <= 30, not met, 2.00x)")
    assert readme[1].endswith("0.02 s CPU (target <= 0.05, met)")
    # a ratio between two ways of doing it: no unit of seconds, no "not met"
    assert readme[2] == (
        "- plan speed, poses five_bar_thesis (201 samples): follow_path / analytic guess: "
        "1.82x in CPU time (informative: above 1 the built-in robots keep their analytic "
        "guesses)"
    )
    assert "| informative | - |" in text


def test_profile_names_where_the_time_goes():
    import time

    from benchmarks import sections

    def work():
        time.sleep(0.05)
        sum(range(10))

    text = sections._profile_top(work, n=1)
    assert text.startswith("own time in ") and "sleep" in text and "(1 calls)" in text


def test_topp_section_quick_inputs_and_targets(monkeypatch):
    from benchmarks import sections, topp_bench

    seen = []

    def fake_rows(**kw):
        seen.append(kw)
        ref = [
            {"n": 500, "tf": 1.6, "solve_time": 0.02},
            {"n": 1000, "tf": 1.599, "solve_time": 0.03},
        ]
        return [
            {
                "problem": "five_bar_thesis",
                "tf": 1.5977,
                "tf_reference": 1.5971,
                "time_ratio": 1.0004,
                "within_target": True,
                "solve_time": 0.007,
                "solve_time_reference": 0.03,
                "solve_ratio": 0.23,
                "grid_stages": 1000,
                "max_violation_rel": 1e-15,
                "crossing_residual": 1e-11,
                "reference": ref,
            },
            {
                "problem": "paminsa_thesis",
                "tf": 0.96,
                "tf_reference": 0.95,
                "time_ratio": 1.0105,
                "within_target": False,
                "solve_time": 0.05,
                "solve_time_reference": 0.04,
                "solve_ratio": 1.25,
                "grid_stages": 1000,
                "max_violation_rel": 1e-15,
                "crossing_residual": 1e-11,
                "reference": ref,
            },
        ]

    monkeypatch.setattr(topp_bench, "rows", fake_rows)
    data = sections.run_topp(True)
    sections.run_topp(False)
    assert seen == [sections.TOPP_QUICK, {}] and "n_grid" not in sections.TOPP_QUICK
    text = "\n".join(sections.report_topp(data))
    assert "| five_bar_thesis | 1.597700 | 1.597100 | 1.00040 |" in text
    assert "- five_bar_thesis: time ratio 1.0004 (met), solve ratio 0.23 (met)" in text
    assert "- paminsa_thesis: time ratio 1.0105 (not met), solve ratio 1.25 (not met)" in text
    readme = sections.readme_topp(data)
    assert "within 0.1 %" in readme[0] and "outside 0.1 %" in readme[1]


def test_design_rows_join_the_thesis_table(tmp_path, monkeypatch):
    from benchmarks import sections

    design_rows = [
        thesis.row("6.3.1 static balancing counterweight m_cw [kg]", 2.783, 2.783, decimals=3),
        thesis.row("6.3.2 m_cw minimising the peak rotary torque [kg]", 1.3, 2.72, "other motion"),
        thesis.row("5.58 smallest m_cw with a valid 8th-order law [kg]", None, None, "none"),
    ]
    sec = sections.design_section()
    stub = dataclasses.replace(sec, run=lambda q: {"rows": design_rows})
    monkeypatch.setattr(suite, "EXTRA_SECTIONS", [stub])
    monkeypatch.setattr(suite, "_problems", lambda: [])
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    monkeypatch.setattr(scaling, "nodes_for", lambda quick: ())
    monkeypatch.setattr(suite, "core_timings", lambda repeats: {})
    monkeypatch.setattr(suite, "thesis_five_bar", lambda: [])
    res = suite.run(True, tmp_path)
    assert [r["quantity"] for r in res["thesis"]] == [r["quantity"] for r in design_rows]
    sm = report.thesis_summary(res["thesis"])
    assert (sm["within_rounding"] + sm["agree"], sm["explained_differences"], sm["unpaired"]) == (
        1,
        1,
        1,
    )
    text = (tmp_path / "report.md").read_text()
    assert "| 6.3.2 m_cw minimising the peak rotary torque [kg] | 1.3 | 2.72 | 109 % |" in text
    assert "3 rows of the dynamic-parameter design" in text
    block = report.readme_block(res, suite.EXTRA_SECTIONS)
    assert "- design, 6.3.2 m_cw minimising the peak rotary torque [kg]: 2.72 (thesis 1.3)" in block
    assert "- design, 5.58 smallest m_cw with a valid 8th-order law [kg]: none found" in block


def _sweep_rows():
    return [
        {
            "name": "serial, one process",
            "cases": 40,
            "wall_s": 4.0,
            "cases_per_s": 10.0,
            "ratio": 1.0,
            "cpu_s": 4.0,
        },
        {
            "name": "2 plain processes, half the cases each (no Dask: what the machine allows)",
            "cases": 40,
            "wall_s": 2.0,
            "cases_per_s": 20.0,
            "ratio": 2.0,
            "steal_s": 0.05,
            "stalled_pairs": 1,
            "unstalled_ratio": 2.05,
            "pairs": [{"ratio": 1.9}, {"ratio": 2.0}, {"ratio": 2.1}],
        },
        {
            "name": "crossing sweep, local cluster of 1 worker",
            "cases": 40,
            "wall_s": 4.4,
            "cases_per_s": 40 / 4.4,
            "ratio": 4.0 / 4.4,
            "cpu_s": 4.5,
        },
        {
            "name": "crossing sweep, local cluster of 2 workers",
            "cases": 40,
            "wall_s": 2.5,
            "cases_per_s": 16.0,
            "ratio": 1.6,
            "cpu_s": 4.6,
            "target": ">= 1.7x serial",
            "met": False,
            "steal_s": 0.1,
            "stalled_pairs": 2,
            "unstalled_ratio": 1.75,
            "cpu_bound_ratio": 1.8,
            "pairs": [{"ratio": 1.5}, {"ratio": 1.6}, {"ratio": 1.75}],
        },
        {
            "name": "sweep machinery overhead per case (1 worker - serial)",
            "cases": 40,
            "overhead_s": 0.01,
            "plan_s": 0.1,
            "overhead_fraction": 0.1,
            "cpu_overhead_s": 0.0125,
            "cpu_overhead_fraction": 0.125,
            "background_cpu_s": 0.005,
            "net_cpu_overhead_fraction": 0.075,
            "target": "<= 10 % of a plan",
            "met": False,
        },
    ]


def test_sweep_section_quick_grid_targets_and_load(monkeypatch):
    from benchmarks import sections, sweep_bench

    calls = []

    def rows(workers=(1, 2), grid=sweep_bench.GRID, repeats=sweep_bench.REPEATS):
        calls.append((grid, repeats))
        return _sweep_rows()

    monkeypatch.setattr(sweep_bench, "rows", rows)
    data = sections.run_sweep(True)
    assert calls == [(sweep_bench.GRID, 1)]  # the issue's 200 cases, one pair, when quick
    assert len(sweep_bench.GRID) == 2 and sweep_bench.GRID[0].endswith(":20")
    assert sweep_bench.GRID[1].endswith(":10")
    assert "on" in data["load_before"] and "cores" in data["load_after"]
    text = "\n".join(sections.report_sweep(data))
    row2 = "| crossing sweep, local cluster of 2 workers | 40 | 2.5 | 16 | 1.6 | >= 1.7x serial |"
    assert row2 + " not met |" in text
    assert "1.60x serial, 0.94 of the 1.7x target" in text
    assert (
        "local cluster of 2 workers: the host took 100 ms of the cores (median of the "
        "parallel runs); host stall in 2 of 3 pairs, the other 1: 1.75x; on cores nothing "
        "else takes (CPU-time bound): 1.80x"
    ) in text
    assert "| 0.01 | 0.1 | 0.1 | 0.125 | 0.075 | <= 10 % of a plan | not met |" in text
    readme = sections.readme_sweep(data)
    assert readme[0] == (
        "- sweep, 2 plain processes without Dask (what the machine allows): 2.00x serial "
        "(median of 3 pairs, 1.90-2.10; host stall in 1 of 3 pairs, the other 2: 2.05x)"
    )
    assert readme[1] == "- sweep, 1 worker: 9.09 cases/s, 0.91x serial"
    assert readme[2] == (
        "- sweep, 2 workers: 16 cases/s, 1.60x serial (target 1.7x, not met; median of 3 "
        "pairs, 1.50-1.75; host stall in 2 of 3 pairs, the other 1: 1.75x; 80% of 2 plain "
        "processes)"
    )
    assert readme[3].startswith("- sweep overhead per case: 10.0 % of a plan (wall), 12.5 % (CPU)")


def test_free_path_section_optional_module(tmp_path, monkeypatch):
    from benchmarks import sections

    monkeypatch.setattr(sections, "FREE_MODULE", "benchmarks.no_such_free_bench")
    data = sections.run_free(True)
    assert data == {
        "available": False,
        "message": "benchmarks.no_such_free_bench is not in this tree",
    }
    assert sections.report_free(data) == [
        "Not available: benchmarks.no_such_free_bench is not in this tree."
    ]
    assert sections.readme_free(data) == []
    (tmp_path / "fake_free_bench.py").write_text(
        "def rows(quick=False):\n"
        "    return [{'case': 'five-bar', 'quick': quick, 'tf': 1.5, 'grid': {'n': 8}},\n"
        "            {'case': 'paminsa', 'peak': [1.0, 2.0]}]\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sections, "FREE_MODULE", "fake_free_bench")
    data = sections.run_free(True)
    assert data["available"] and data["rows"][0]["quick"] is True
    text = sections.report_free(data)
    assert text[0] == "| case | quick | tf | grid | peak |"
    assert text[2] == "| five-bar | True | 1.5 | n=8 | - |"
    assert text[3] == "| paminsa | - | - | - | 1, 2 |"
    assert sections.readme_free(data)[0] == "- free path, five-bar: quick True, tf 1.5"


def test_three_rrr_model_file_robot_in_the_method_comparison(monkeypatch):
    """Issue 11: bench works on the 3-RRR model-file robot (nlp rows run in the bench)."""
    assert "three_rrr_line" in suite._problems()
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    rows = {r["method"]: r for r in suite.compare_methods("three_rrr_line", True, None)}
    assert rows["quintic"]["status"] == "crossing_violated"
    for m in ("polynomial", "piecewise"):
        assert rows[m]["status"] == "ok", rows[m]
        assert rows[m]["crossing_residual"] < 1e-8 and rows[m]["effort_rel_error"] < 1e-8
        assert len(rows[m]["peak"]) == 3


def test_readme_block_is_compact():
    res = _fake_results()
    res["methods"]["robot"].append({"method": "nlp free time", "status": "skipped"})
    res["timings"] = {"robot: RNEA [us]": 3.0, "robot: closure Jacobian / RNEA": 19.4}
    block = report.readme_block(res, suite.EXTRA_SECTIONS)
    assert "- robot timings in RNEA calls: one RNEA 3 us, closure Jacobian 19.4" in block
    assert "nlp free time" not in block  # skipped rows stay in report.md
    assert "- robot, piecewise: peak |tau| 3, 0.5, 310, status ok" in block


def test_free_path_plot_of_ipopt_time_against_intervals(tmp_path):
    from benchmarks import sections

    assert (
        sections.plot_free({"rows": [{"robot": "r", "objective": "time"}]}, tmp_path / "a.png")
        is False
    )
    assert not (tmp_path / "a.png").exists()
    rows = [
        {
            "robot": "r",
            "intervals_total": n,
            "ipopt_s": 0.01 * n,
            "iterations": 5,
            "converged": n < 32,
        }
        for n in (8, 16, 32)
    ]
    assert sections.plot_free({"rows": rows}, tmp_path / "b.png") is True
    assert (tmp_path / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_bench_steal_fields_split_stalled_pairs():
    from benchmarks import sweep_bench

    pairs = [
        {"ratio": 1.2, "steal_s": 0.3, "serial_steal_s": 0.0},  # stalled in the sweep
        {"ratio": 1.9, "steal_s": 0.0, "serial_steal_s": 0.1},  # stalled in the serial run
        {"ratio": 1.8, "steal_s": 0.0, "serial_steal_s": 0.0},
        {"ratio": 2.0, "steal_s": 0.0, "serial_steal_s": 0.0},
    ]
    f = sweep_bench._steal_fields(pairs)
    assert f == {"steal_s": 0.0, "stalled_pairs": 2, "unstalled_ratio": 1.9}
    assert sweep_bench._steal_fields([{"ratio": 1.5, "steal_s": None}])["stalled_pairs"] is None
    stolen = sweep_bench._steal()
    assert stolen is None or stolen >= 0.0


def test_cycle_bench_area_without_crossing_is_the_seed_component():
    """The area without crossing: reached cells of the seed's sign connected to it."""
    import numpy as np

    from benchmarks.cycle_bench import connected_same_mode

    status = np.zeros((4, 5), int)
    status[3, 4] = 2  # unreachable
    type2 = np.array(
        [
            [0.3, 0.2, -0.1, 0.2, 0.3],
            [0.3, 0.2, -0.1, 0.2, 0.3],
            [0.3, 0.2, -0.1, 0.2, 0.3],
            [0.3, 0.2, -0.1, 0.2, np.nan],
        ]
    )
    # the right-hand positive cells are cut off by the negative column
    assert connected_same_mode(status, type2, (0, 0)) == 8
    assert connected_same_mode(status, type2, (0, 2)) == 4
    assert connected_same_mode(status, type2, (0, 4)) == 7
