"""The benchmark suite: thesis table, NLP scaling, report (figures, never wall-clock times)."""

import json
import math
import re

import pytest

from benchmarks import scaling, suite, thesis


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
    assert suite._cell("a | b") == "a \\| b"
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
    block = suite._readme_block(res)
    assert block.startswith(suite.README_START) and block.endswith(suite.README_END)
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
        suite.Section("extra", "Extra things", lambda q: {}, lambda d: [f"value {d['value']}"]),
        suite.Section("broken", "Broken things", lambda q: {}, lambda d: ["never"]),
    ]
    monkeypatch.setattr(suite, "EXTRA_SECTIONS", sections)
    text = suite._report(_fake_results())
    assert "```" not in text and "{" not in text  # no raw JSON dump
    assert not re.search(r"\bissue\b|README", text)  # no internal references
    assert "## NLP objectives" in text and "| robot | effort | ok | 9 |" in text
    assert "## Extra things" in text and "value 42" in text
    assert "## Broken things" in text and "Not measured: ValueError: no" in text


def test_method_plot_per_actuator_and_unit(tmp_path):
    name = suite._plot_methods("robot", _fake_results()["methods"]["robot"], tmp_path)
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
            suite.Section(
                "a", "Section A", lambda q: {"quick": q}, lambda d: [f"quick={d['quick']}"]
            ),
            suite.Section("b", "Section B", boom, lambda d: []),
        ],
    )
    res = suite.run(True, tmp_path)
    assert res["sections"]["a"] == {"quick": True}
    assert "RuntimeError: section failed" in res["sections"]["b"]["error"]
    text = (tmp_path / "report.md").read_text()
    assert "quick=True" in text and "Not measured" in text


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
    data = startup.run(True)
    assert [r["ratio"] for r in data["rows"]] == [1.5, 1.5]
    assert [r["met"] for r in data["rows"]] == [True, True]
    assert data["import_crossing_loads"] == "[]"  # import crossing pulls nothing heavy
    text = "\n".join(startup.report(data))
    assert "| `crossing problems` | 1.5 | 1.5 | <= 2 | yes |" in text
