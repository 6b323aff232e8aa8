"""The JSON record beside every CSV: what produced it, enough to rebuild the problem."""

import hashlib
import json

import numpy as np
import pytest

import crossing
from crossing import record
from crossing.cli import main
from crossing.errors import CrossingError, TrajectoryFileError
from crossing.trajectory import read_csv

OVERRIDES = ["robot.m2=2.0", "timing.crossing_speed=0.8", "plan.samples=101"]


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rec")
    out = folder / "t.csv"
    args = ["plan", "five_bar_thesis", "--method", "polynomial", "--out", str(out)]
    for o in OVERRIDES:
        args += ["--set", o]
    assert main(args) == 0
    return out


def test_plan_writes_the_record_beside_the_csv(planned):
    rec = record.read_record(planned)
    assert rec is not None and rec == json.loads(planned.with_suffix(".json").read_text())
    assert rec["format"] == "crossing-record" and rec["version"] == 1 and rec["kind"] == "plan"
    assert rec["overrides"] == OVERRIDES
    assert rec["method"] == "polynomial" and rec["found"] is True and rec["status"] == "ok"
    data = read_csv(planned)
    assert rec["columns"] == list(data)
    assert rec["samples"] == len(data["t"])
    assert rec["duration"] == pytest.approx(data["t"][-1] - data["t"][0], abs=1e-11)
    assert rec["end_pose"]["x"] == pytest.approx(data["x"][-1], abs=1e-11)
    assert rec["end_pose"]["y"] == pytest.approx(data["y"][-1], abs=1e-11)
    assert rec["robot"] == "five_bar"
    for lib in ("python", "numpy", "pinocchio", "casadi", "crossing"):
        assert lib in rec["versions"]
    assert isinstance(rec["solver"], dict)
    import hashlib

    assert rec["csv_sha256"] == hashlib.sha256(planned.read_bytes()).hexdigest()


def test_record_rebuilds_the_problem_with_its_overrides(planned):
    rec = record.read_record(planned)
    rebuilt = crossing.load_problem(rec["problem"])
    assert rebuilt == crossing.load_problem("five_bar_thesis", OVERRIDES)
    assert rebuilt != crossing.load_problem("five_bar_thesis")
    assert rebuilt.robot_params["m2"] == 2.0 and rebuilt.samples == 101


def test_solution_record_is_plain_json(five_bar_problem, thesis_solution, tmp_path):
    rec = record.solution_record(five_bar_problem, thesis_solution, [])
    text = record.record_bytes(rec).decode()
    assert json.loads(text) == rec  # only JSON types: nothing lost on the way
    assert "NaN" not in text and "Infinity" not in text
    (tmp_path / "a.csv").write_bytes(b"t\n0\n")
    path = record.write_record(tmp_path / "a.csv", rec)
    sha = hashlib.sha256(b"t\n0\n").hexdigest()
    assert path == tmp_path / "a.json"
    assert record.read_record(tmp_path / "a.csv") == {**rec, "csv_sha256": sha}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.json"]


def test_jsonable_turns_numpy_and_nonfinite_into_json():
    v = record.jsonable({"a": np.array([1.0, np.nan]), "b": (np.int64(3), np.float64(np.inf))})
    assert v == {"a": [1.0, None], "b": [3, None]}


def test_write_csv_with_record_is_all_or_nothing(thesis_solution, five_bar_problem, tmp_path):
    target = tmp_path / "t.csv"
    (tmp_path / "t.json").mkdir()  # the record cannot be written: neither is the CSV
    rec = record.solution_record(five_bar_problem, thesis_solution)
    with pytest.raises(CrossingError, match="directory"):
        crossing.write_csv(thesis_solution.trajectory, target, record=rec)
    assert not target.exists()


def test_unreadable_record_is_refused(tmp_path):
    (tmp_path / "t.json").write_text("{not json")
    with pytest.raises(TrajectoryFileError, match="not a readable crossing record"):
        record.read_record(tmp_path / "t.csv")
    assert record.read_record(tmp_path / "none.csv") is None
