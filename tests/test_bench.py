"""The benchmark suite's thesis table (figures, not times: no wall-clock assertion)."""

import json

import pytest

from benchmarks import suite


def test_thesis_rows_five_bar():
    rows = {r["quantity"]: r for r in suite.thesis_five_bar()}
    assert rows["5.28 ratio x_d^2 / y_d^2 coefficients"]["rel_diff"] < 1e-10
    assert rows["5.39 coefficient of t^4"]["rel_diff"] < 1e-10
    # eq. 5.38 was built with s_dd(ts) = -0.2521 instead of -0.25557: 5.3 % on t^3
    assert rows["5.38 coefficient of t^3"]["rel_diff"] == pytest.approx(0.0533, abs=2e-3)
    assert rows["5.37 s_dd(ts) for s_d = 1 [1/s^2]"]["ours"] == pytest.approx(-0.25557, abs=1e-5)


def test_report_and_json_written(tmp_path, monkeypatch):
    monkeypatch.setattr(suite, "_problems", lambda: ["five_bar_thesis"])
    monkeypatch.setattr(suite, "_nlp_variants", lambda quick: [])
    res = suite.run(True, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["methods"]["five_bar_thesis"][1]["method"] == "polynomial"
    assert data["methods"]["five_bar_thesis"][1]["crossing_residual"] < 1e-8
    text = (tmp_path / "report.md").read_text()
    assert "Thesis reproduction" in text and "five_bar_thesis" in text
    assert res["timings"]["five_bar_thesis: RNEA [us]"] > 0
