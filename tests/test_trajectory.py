"""Trajectory CSV: the writer refuses bad objects and NaN, the reader refuses bad files cleanly."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crossing
from crossing.errors import CrossingError, TrajectoryFileError
from crossing.trajectory import MAX_TIME, csv_bytes, read_csv, write_csv

HEADER = "t,x,y\n"


def _write(tmp_path, content, name="c.csv"):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


def test_round_trip(thesis_solution, tmp_path):
    traj = thesis_solution.trajectory
    write_csv(traj, tmp_path / "t.csv")
    data = read_csv(tmp_path / "t.csv")
    cols, table = traj.table()
    assert list(data) == cols
    np.testing.assert_allclose(np.column_stack([data[c] for c in cols]), table, rtol=1e-11)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_byte_order_mark_is_accepted(tmp_path):
    data = read_csv(_write(tmp_path, "\ufeff" + HEADER + "0,1,2\n1,3,4\n"))
    assert list(data) == ["t", "x", "y"] and data["x"].tolist() == [1.0, 3.0]


@pytest.mark.parametrize(
    "content, words, line",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", ["not a text CSV", "byte"], None),
        (HEADER.encode() + b"0,1,2\n1,\x00,4\n", ["NUL"], None),
        ("", ["needs a header"], None),
        (HEADER, ["needs a header"], None),
        (HEADER + "0,1,2\n1,3\n", ["line 3", "2 values", "header has 3"], 3),
        (HEADER + "0,1,2\n1,3,4,5\n", ["line 3", "4 values"], 3),
        (HEADER + "0,1,2\n1e300,3,4\n", ["line 3", "1e+300", "beyond"], 3),
        (HEADER + "0,1,2\n0,3,4\n1,5,6\n", ["line 3", "not strictly increasing"], 3),
        (HEADER + "0,1,2\n1,abc,4\n", ["line 3", "non-numeric", "abc"], 3),
        (HEADER + "0,1,2\n1,nan,4\n", ["line 3", "non-finite", "'x'"], 3),
        ("a,b\n0,1\n1,2\n", ["no 't' column"], None),
        ("t,x,x\n0,1,2\n1,3,4\n", ["duplicate column names", "'x'"], None),
        ("t,,y\n0,1,2\n1,3,4\n", ["empty column name"], None),
    ],
)
def test_bad_files_are_refused_with_data(tmp_path, content, words, line):
    p = _write(tmp_path, content)
    with pytest.raises(TrajectoryFileError) as ei:
        read_csv(p)
    msg = str(ei.value)
    assert len(msg.splitlines()) == 1 and msg.startswith(str(p))
    for w in words:
        assert w in msg
    assert ei.value.data["path"] == str(p)
    if line is not None:
        assert ei.value.data["line"] == line


def test_non_files_are_refused(tmp_path, monkeypatch):
    import crossing.trajectory as tr

    with pytest.raises(TrajectoryFileError, match="cannot read"):
        read_csv(tmp_path / "missing.csv")
    with pytest.raises(TrajectoryFileError, match="not a regular file"):
        read_csv(tmp_path)
    with pytest.raises(TrajectoryFileError, match="not a regular file"):
        read_csv("/dev/zero")  # would never end
    with pytest.raises(TrajectoryFileError, match="str or path"):
        read_csv(None)
    monkeypatch.setattr(tr, "MAX_CSV_BYTES", 100)
    with pytest.raises(TrajectoryFileError, match="more than the 100"):
        read_csv(_write(tmp_path, HEADER + "".join(f"{i},0,0\n" for i in range(40))))


def test_write_csv_refuses_bad_objects_and_targets(thesis_solution, tmp_path):
    with pytest.raises(CrossingError, match="found no trajectory") as ei:
        write_csv(None, tmp_path / "x.csv")
    assert "value" in ei.value.data
    with pytest.raises(CrossingError, match="needs a Trajectory"):
        write_csv("t.csv", tmp_path / "x.csv")
    with pytest.raises(CrossingError, match="directory") as ei:
        write_csv(thesis_solution.trajectory, tmp_path)
    assert ei.value.data["path"] == str(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_nan_refusal_carries_the_columns(thesis_solution, tmp_path):
    import dataclasses

    traj = thesis_solution.trajectory
    tau = traj.tau.copy()
    tau[3, 1] = np.nan
    bad = dataclasses.replace(traj, tau=tau)
    with pytest.raises(CrossingError) as ei:
        write_csv(bad, tmp_path / "n.csv")
    assert ei.value.data["columns"] == ["tau_q2"] and ei.value.data["rows"] == [3]
    assert "tau_q2" in str(ei.value)
    assert not (tmp_path / "n.csv").exists()
    with pytest.raises(CrossingError):
        csv_bytes(bad)


_cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10, 10).map(str),
    st.text(alphabet='0123456789.e-+,x"\n\r \t\ufeff\x00', max_size=6),
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    header=st.lists(st.sampled_from(["t", "x", "y", "", "t "]), min_size=0, max_size=4),
    rows=st.lists(st.lists(_cell, max_size=5), max_size=6),
    prefix=st.sampled_from([b"", b"\xef\xbb\xbf", b"\xff\xfe", b"\x80"]),
)
def test_property_reader_raises_only_one_line_trajectory_errors(tmp_path, header, rows, prefix):
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows)
    p = tmp_path / "fuzz.csv"
    p.write_bytes(prefix + text.encode("utf-8", "surrogatepass"))
    try:
        data = read_csv(p)
    except TrajectoryFileError as e:
        assert len(str(e).splitlines()) == 1 and e.data["path"] == str(p)
        return
    t = data["t"]
    assert len(t) >= 2 and np.all(np.diff(t) > 0) and np.all(np.abs(t) <= MAX_TIME)
    assert all(np.all(np.isfinite(v)) for v in data.values())


def test_public_api_is_reachable():
    assert crossing.read_csv is read_csv and crossing.write_csv is write_csv


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    cells=st.lists(
        st.tuples(
            st.integers(0, 10**6), st.integers(0, 10**6), st.sampled_from([np.nan, np.inf, -np.inf])
        ),
        min_size=1,
        max_size=4,
    )
)
def test_property_no_nan_is_ever_written(thesis_solution, tmp_path, cells):
    """Non-finite values anywhere: refused with their columns, the old file untouched."""
    import dataclasses

    traj = thesis_solution.trajectory
    tau, x = traj.tau.copy(), traj.x.copy()
    expect = set()
    for i, j, v in cells:
        if j % 2:
            tau[i % len(tau), j % tau.shape[1]] = v
            expect.add(f"tau_{traj.actuator_names[j % tau.shape[1]]}")
        else:
            x[i % len(x), j % x.shape[1]] = v
            expect.add(traj.task_names[j % x.shape[1]])
    target = tmp_path / "keep.csv"
    target.write_text("old")
    with pytest.raises(CrossingError) as ei:
        write_csv(dataclasses.replace(traj, tau=tau, x=x), target)
    assert set(ei.value.data["columns"]) == expect and len(str(ei.value).splitlines()) == 1
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]
