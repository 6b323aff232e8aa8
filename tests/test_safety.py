"""Data and code safety (issue 22 section 1): inputs are never overwritten, stores never
shortened by a refusal, corrupted files and huge values are misuse (exit 2, one line),
sizes are bounded up front, files never name code to run, the public API raises only
library errors. Each test is one class of the fuzzing findings.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import crossing
from crossing.cli import main
from crossing.errors import CrossingError

ROOT = Path(__file__).resolve().parents[1]
SETS = ["plan.samples=41"]


def _one_line_exit_2(capsys, argv, *words):
    """``main(argv)`` exits 2 with one line on stderr holding ``words``; the stderr."""
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    return err


@pytest.fixture
def no_cluster(monkeypatch):
    import crossing.sweep.runner as runner

    def refuse(*a, **k):
        raise AssertionError("a cluster was started for a refused sweep")

    monkeypatch.setattr(runner, "dask_client", refuse)


# --- sweep stores: refused as they are, byte for byte --------------------------------


@pytest.fixture(scope="module")
def swept():
    """A prepared two-case sweep and the bytes of its results file and record."""
    from crossing.sweep import prepare

    return prepare("five_bar_thesis", ["robot.m2=1,2"], "polynomial", SETS)


def _store(sw, folder: Path) -> tuple[Path, Path]:
    out = folder / "s.csv"
    store = sw.store(out)
    row = ["1", "polynomial", "ok", "true"] + ["0.5"] * (len(sw.columns) - 5) + ["fine"]
    store.append([row])
    store.close()
    return out, out.with_suffix(".json")


def _sweep_argv(out):
    return (
        ["sweep", "five_bar_thesis", "--grid", "robot.m2=1,2", "--method", "polynomial"]
        + [a for s in SETS for a in ("--set", s)]
        + ["--out", str(out)]
    )


def _header_cut(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return csv.split(b"\n")[0], rec  # the header line, its newline lost


def _binary(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return bytes(range(256)) * 4, rec


def _latin1(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return csv.replace(b"fine", b"caf\xe9"), rec


def _not_a_number(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return csv.replace(b"0.5,", b"abc,", 1), rec


def _record(change):
    def corrupt(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
        data = json.loads(rec)
        change(data)
        return csv, json.dumps(data).encode()

    return corrupt


def _deep(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return csv, b"[" * 200_000 + b"]" * 200_000


def _huge_int(csv: bytes, rec: bytes) -> tuple[bytes, bytes]:
    return csv, rec.replace(b'"version": 1', b'"version": ' + b"9" * 5001)


@pytest.mark.parametrize(
    ("corrupt", "words"),
    [
        (_header_cut, ["header"]),
        (_binary, ["not UTF-8"]),
        (_latin1, ["line 2", "not UTF-8"]),
        (_not_a_number, ["line 2", "peak_tau_q1", "abc"]),
        (_deep, ["nested too deeply"]),
        (_huge_int, ["malformed JSON"]),
        (_record(lambda d: d.update(grid=[])), ["'grid'"]),
        (_record(lambda d: d.update(methods=5)), ["'methods'"]),
        (_record(lambda d: d.update(columns=5)), ["'columns'"]),
        (_record(lambda d: d.update(problem="x")), ["'problem' is not"]),
        (_record(lambda d: d["grid"].update({"robot.m2": [1, 2]})), ["'grid'"]),
    ],
)
def test_a_refused_resume_leaves_the_store_byte_for_byte(
    swept, tmp_path, capsys, no_cluster, corrupt, words
):
    out, ident = _store(swept, tmp_path)
    csv_bytes, rec_bytes = corrupt(out.read_bytes(), ident.read_bytes())
    out.write_bytes(csv_bytes)
    ident.write_bytes(rec_bytes)
    _one_line_exit_2(capsys, _sweep_argv(out), str(out), "delete it to start over", *words)
    assert out.read_bytes() == csv_bytes and ident.read_bytes() == rec_bytes


def test_a_torn_row_is_cut_only_when_the_resumed_run_writes(swept, tmp_path):
    out, _ = _store(swept, tmp_path)
    whole = out.read_bytes()
    out.write_bytes(whole + b"2,polyn")  # a row torn by an interruption
    store = swept.store(out)
    assert out.read_bytes() == whole + b"2,polyn"  # opened: nothing changed yet
    store.append([["2", "polynomial", "ok", "true"] + [""] * (len(swept.columns) - 4)])
    store.close()
    assert out.read_bytes().startswith(whole) and b"polyn\n" not in out.read_bytes()
    assert out.read_bytes().count(b"\n") == 3


def test_a_sweep_that_cannot_start_creates_nothing(tmp_path, capsys, monkeypatch):
    import socket

    import crossing.sweep.runner as runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", 1.0)
    with socket.socket() as s:  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "n.csv"
    _one_line_exit_2(
        capsys, _sweep_argv(out) + ["--scheduler", f"tcp://127.0.0.1:{port}"], "scheduler"
    )
    assert sorted(os.listdir(tmp_path)) == []


# --- grids and workers: bounded up front ----------------------------------------------


@pytest.mark.parametrize(
    ("grid", "words"),
    [
        ("timing.crossing_speed=0.5:1:inf", ["integer >= 1", "inf"]),
        ("timing.crossing_speed=0.5:1:nan", ["integer >= 1", "nan"]),
        ("timing.crossing_speed=0.5:1:1e9", ["1e+09", "1,000,000"]),
        ("timing.crossing_speed=0.5:1:" + "9" * 5001, ["integer >= 1"]),
        ("timing.crossing_speed=0:1e400:3", ["finite"]),
        ("timing.crossing_speed=" + ",".join(["0.5"] * 20_000), ["0.5", "20000 times"]),
        ("timing.crossing_speed=0.5:0.5:3", ["0.5", "3 times"]),
    ],
)
def test_bad_grid_ranges_exit_2_before_any_case(tmp_path, capsys, no_cluster, grid, words):
    out = tmp_path / "s.csv"
    argv = ["sweep", "five_bar_thesis", "--grid", grid, "--out", str(out)]
    _one_line_exit_2(capsys, argv, "timing.crossing_speed", *words)
    assert not out.exists()


def test_a_grid_product_beyond_the_bound_is_refused_up_front(capsys, no_cluster, tmp_path):
    grid = [f"{k}=1:2:1000" for k in ("robot.m2", "robot.m3", "robot.m4")]  # 10^9 cases
    argv = ["sweep", "five_bar_thesis", "--out", str(tmp_path / "s.csv")]
    argv += [a for g in grid for a in ("--grid", g)]
    _one_line_exit_2(capsys, argv, "1,000,000,000 cases", "1,000,000")
    with pytest.raises(CrossingError, match="more than a sweep holds"):
        crossing.sweep("five_bar_thesis", {"robot.m2": range(10**9)}, progress=False)


@pytest.mark.parametrize("workers", ["100000", "0", "-3"])
def test_workers_beyond_the_bound_are_refused(capsys, no_cluster, tmp_path, workers):
    argv = _sweep_argv(tmp_path / "s.csv") + ["--workers", workers]
    _one_line_exit_2(capsys, argv, "--workers", f"1 to {4 * (os.cpu_count() or 1)}")
    assert os.listdir(tmp_path) == []


# --- records: a schema, a checksum, no code -------------------------------------------


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A planned CSV with its record (41 samples), as bytes: (csv, record)."""
    out = tmp_path_factory.mktemp("planned") / "t.csv"
    assert main(["plan", "five_bar_thesis", "--set", "plan.samples=41", "--out", str(out)]) == 0
    return out.read_bytes(), out.with_suffix(".json").read_bytes()


def _simulate_with(tmp_path, planned, change):
    csv, rec = planned
    out = tmp_path / "t.csv"
    out.write_bytes(csv)
    data = json.loads(rec)
    change(data)
    text = json.dumps(data)
    if "HUGE" in text:
        text = text.replace('"HUGE"', "9" * 5001)
    out.with_suffix(".json").write_text(text)
    return ["simulate", "five_bar_thesis", str(out)]


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda d: d.update(csv_sha256=None), ["csv_sha256 is not", "None"]),
        (lambda d: d.pop("csv_sha256"), ["csv_sha256", "plan's record"]),
        (lambda d: d.update(csv_sha256="abc"), ["csv_sha256 is not", "64 hex"]),
        (lambda d: d.update(duration="x"), ["duration is not", "'x'"]),
        (lambda d: d.update(columns=5), ["columns is not", "5"]),
        (lambda d: d.update(found="yes"), ["found is not"]),
        (lambda d: d.update(samples="HUGE"), ["not a readable crossing record", "digits"]),
        (lambda d: d.update(problem=[1]), ["problem is not"]),
    ],
)
def test_a_record_of_the_wrong_schema_is_refused(tmp_path, capsys, planned, change, words):
    argv = _simulate_with(tmp_path, planned, change)
    _one_line_exit_2(capsys, argv, "t.json", *words)
    assert not (tmp_path / "sim.csv").exists()


@pytest.fixture
def no_system(monkeypatch):
    """os.system replaced by a recorder: a call would be code run on a file's say-so."""
    calls = []
    monkeypatch.setattr(os, "system", lambda *a: calls.append(a) or 0)
    return calls


def test_a_problem_never_calls_the_code_it_names(tmp_path, capsys, no_system):
    p = tmp_path / "p.toml"
    p.write_text('[robot]\nmodule = "os:system"\n')
    _one_line_exit_2(capsys, ["check", str(p)], "robot.module", "not a RobotSpec")
    with pytest.raises(CrossingError, match="not a RobotSpec"):
        crossing.load_problem({"robot": {"module": "os:system"}})
    assert no_system == []


def test_a_record_never_names_the_code_simulate_runs(tmp_path, capsys, planned, no_system):
    argv = _simulate_with(
        tmp_path, planned, lambda d: d["problem"].update(robot={"module": "os:system"})
    )
    _one_line_exit_2(capsys, argv, "robot.module", "'os:system'", "trust")
    _one_line_exit_2(capsys, ["simulate", argv[-1]], "robot.module")  # the record alone
    # a record's --set of robot.module applies only where the problem names that module
    thesis = (ROOT / "problems" / "five_bar_thesis.toml").read_text()
    mod = tmp_path / "mod.toml"
    mod.write_text(thesis.replace('name = "five_bar"', 'module = "robots.five_bar:SPEC"'))
    argv = _simulate_with(
        tmp_path, planned, lambda d: d.update(overrides=['robot.module="os:system"'])
    )
    main(["simulate", str(mod), argv[-1]])
    err = capsys.readouterr().err
    assert no_system == [] and "Traceback" not in err and "internal error" not in err, err


# --- outputs never overwrite inputs ---------------------------------------------------


@pytest.fixture
def inputs(tmp_path, planned):
    """A problem file naming a model file, and a planned CSV with its record."""
    import shutil

    model = tmp_path / "m.xml"
    shutil.copy(ROOT / "robots" / "models" / "three_rrr.xml", model)
    (tmp_path / "p.toml").write_text((ROOT / "problems" / "five_bar_thesis.toml").read_text())
    (tmp_path / "mp.toml").write_text(
        (ROOT / "problems" / "three_rrr_line.toml")
        .read_text()
        .replace("../robots/models/three_rrr.xml", "m.xml")
    )
    (tmp_path / "q.json").write_text((tmp_path / "p.toml").read_text())  # TOML, named .json
    (tmp_path / "t.csv").write_bytes(planned[0])
    (tmp_path / "t.json").write_bytes(planned[1])
    os.link(tmp_path / "p.toml", tmp_path / "hard.csv")  # another name of p.toml
    rec = json.loads(planned[1])
    rec["problem"]["robot"]["model"] = str(model)  # a record naming a model file
    (tmp_path / "r.csv").write_bytes(planned[0])
    (tmp_path / "r.json").write_text(json.dumps(rec))
    return tmp_path


@pytest.mark.parametrize(
    ("argv", "target"),
    [
        (["plan", "p.toml", "--out", "p.toml"], "p.toml"),
        (["plan", "p.toml", "--out", "./sub/../p.toml"], "p.toml"),
        (["plan", "p.toml", "--out", "hard.csv"], "p.toml"),  # a hard link: same inode
        (["plan", "q.json", "--out", "q.csv"], "q.json"),  # its record is the problem
        (["plan", "mp.toml", "--out", "m.xml"], "m.xml"),
        (["plan", "p.toml", "--set", 'robot.model="m.xml"', "--out", "m.xml"], "m.xml"),
        (["simulate", "p.toml", "t.csv", "--out", "t.csv"], "t.csv"),
        (["simulate", "p.toml", "t.csv", "--out", "./t.csv"], "t.csv"),
        (["simulate", "t.json", "t.csv", "--out", "t.csv"], "t.csv"),
        (["design", "q.json", "--vary", "robot.m2=1:2", "--out", "q.json"], "q.json"),
        (["design", "q.json", "--vary", "robot.m2=1:2", "--csv", "q.csv"], "q.json"),
        (["sweep", "q.json", "--grid", "robot.m2=1,2", "--out", "q.csv"], "q.json"),
        (["map", "q.json", "--over", "robot.m2=1:2:3", "--out", "q.csv"], "q.json"),
        (["animate", "p.toml", "t.csv", "--out", "t.csv"], "t.csv"),
        (["simulate", "r.csv", "--out", "m.xml"], "m.xml"),  # the model its record names
    ],
)
def test_no_verb_writes_over_one_of_its_inputs(
    inputs, capsys, monkeypatch, no_cluster, argv, target
):
    (inputs / "sub").mkdir()
    monkeypatch.chdir(inputs)
    before = {p.name: p.read_bytes() for p in inputs.iterdir() if p.is_file()}
    _one_line_exit_2(capsys, argv, "also an input", target)
    assert {p.name: p.read_bytes() for p in inputs.iterdir() if p.is_file()} == before


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--csv", "x.json"], ["--csv x.json", ".csv"]),
        (["--out", "x.csv"], ["--out x.csv", "JSON", ".json"]),
        (["--actuators", ""], ["--actuators", "empty"]),
        (["--actuators", " , "], ["--actuators", "empty"]),
    ],
)
def test_design_refuses_bad_outputs_and_actuators_before_planning(
    tmp_path, capsys, monkeypatch, argv, words
):
    import crossing.design

    def no_plans(*a, **k):
        raise AssertionError("design ran before its arguments were checked")

    monkeypatch.setattr(crossing.design, "design", no_plans)
    monkeypatch.chdir(tmp_path)
    _one_line_exit_2(
        capsys, ["design", "five_bar_thesis", "--vary", "robot.m_cw=0:10", *argv], *words
    )
    assert os.listdir(tmp_path) == []


# --- Ctrl-C while the command starts up -----------------------------------------------

CTRL_C_AT = """
import os, signal, sys

class CtrlC:  # a real SIGINT, sent when the module named below is first looked up
    def find_spec(self, name, path=None, target=None):
        if name == os.environ["CTRL_C_AT"]:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, CtrlC())
"""

PIP_SCRIPT = """import re
import sys
from crossing.cli import main
if __name__ == '__main__':
    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])
    sys.exit(main())
"""


@pytest.mark.parametrize("form", ["python -m crossing", "console script"])
@pytest.mark.parametrize("at", ["crossing.errors", "crossing.cli.run", "argparse"])
def test_ctrl_c_while_the_command_starts_prints_one_line(tmp_path, form, at):
    import subprocess
    import sys

    (tmp_path / "sitecustomize.py").write_text(CTRL_C_AT)
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "crossing").write_text(PIP_SCRIPT)
    path = os.pathsep.join([str(tmp_path), str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path, CTRL_C_AT=at)
    cmd = ["-m", "crossing"] if form.startswith("python") else [str(tmp_path / "bin" / "crossing")]
    p = subprocess.run(
        [sys.executable, *cmd, "problems"], env=env, capture_output=True, text=True, timeout=120
    )
    assert p.stderr.strip() == "crossing: interrupted", p.stderr
    assert p.returncode in (130, -2) and p.stdout == ""


def test_a_program_importing_crossing_keeps_its_own_ctrl_c():
    import subprocess
    import sys

    from crossing.command_start import is_the_command

    code = "import sys, crossing; print(sys.excepthook is sys.__excepthook__)"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "True"
    assert is_the_command(["python", "-X", "importtime", "-m", "crossing", "plan"])
    assert is_the_command(["python", "-mcrossing.cli"])
    assert not is_the_command(["python", "-m", "pytest", "-m", "crossing"])
    assert not is_the_command(["python", "script.py", "-m", "crossing"])
    assert not is_the_command(["python", "-c", "import crossing", "-m", "crossing"])


# --- the Python API: misuse raises a CrossingError naming the fix ---------------------


@pytest.fixture(scope="module")
def api():
    """The problem, and a trajectory read back from the planned CSV."""
    from crossing.trajectory import Trajectory

    p = crossing.load_problem("five_bar_thesis", SETS)
    sol = crossing.plan(p)
    assert isinstance(sol.trajectory, Trajectory)
    return p, sol.trajectory


def _replace(p, **change):
    import dataclasses

    return crossing.plan(dataclasses.replace(p, **change))


M2 = {"robot.m2": (0.5, 2.0)}
MISUSE = {
    "sweep(P, None)": (lambda p, t: crossing.sweep(p, None, progress=False), "grid"),
    "sweep grid 0.5:1:inf": (
        lambda p, t: crossing.sweep(p, {"timing.crossing_speed": "0.5:1:inf"}, progress=False),
        "integer >= 1",
    ),
    "sweep(None, grid)": (
        lambda p, t: crossing.sweep(None, ["robot.m2=1,2"], progress=False),
        "problem",
    ),
    "sweep workers 1.5": (
        lambda p, t: crossing.sweep(p, ["robot.m2=1,2"], workers=1.5, progress=False),
        "workers",
    ),
    "design(None, ...)": (lambda p, t: crossing.design.design(None, M2), "needs a Problem"),
    "design vary None": (lambda p, t: crossing.design.design(p, None), "mapping"),
    "design vary 10**400": (
        lambda p, t: crossing.design.design(p, {"robot.m2": (0, 10**400)}),
        "not a finite number",
    ),
    "design vary 'x'": (lambda p, t: crossing.design.design(p, {"robot.m2": "x"}), "pair"),
    "design vary (1,)": (lambda p, t: crossing.design.design(p, {"robot.m2": (1,)}), "pair"),
    "design actuators 5": (
        lambda p, t: crossing.design.design(p, M2, actuators=5),
        "actuator names",
    ),
    "design actuators []": (
        lambda p, t: crossing.design.design(p, M2, actuators=[]),
        "non-empty",
    ),
    "design n_grid 10**9": (lambda p, t: crossing.design.design(p, M2, n_grid=10**9), "n_grid"),
    "design n_grid 0": (lambda p, t: crossing.design.design(p, M2, n_grid=0), "n_grid"),
    "design max_plans 'x'": (
        lambda p, t: crossing.design.design(p, M2, max_plans="x"),
        "max_plans",
    ),
    "design progress 5": (lambda p, t: crossing.design.design(p, M2, progress=5), "progress"),
    "read_record(None)": (lambda p, t: crossing.record.read_record(None), "path"),
    "write_outputs(None)": (lambda p, t: crossing.files.write_outputs(None), "mapping"),
    "write_outputs inputs 5": (
        lambda p, t: crossing.files.write_outputs({"o.txt": b""}, inputs=5),
        "inputs",
    ),
    "replace(P, samples=0)": (lambda p, t: _replace(p, samples=0), "with_overrides"),
    "replace(P, duration=-1)": (lambda p, t: _replace(p, duration=-1.0), "timing.duration"),
    "replace(P, path_start)": (lambda p, t: _replace(p, path_start=np.zeros(1)), "path.start"),
    "replace(P, robot_params)": (
        lambda p, t: _replace(p, robot_params={**p.robot_params, "m2": -1.0}),
        "robot.m2",
    ),
    "build_mechanism(None)": (lambda p, t: crossing.build_mechanism(None), "needs a Problem"),
    "write_csv record 'x'": (lambda p, t: crossing.write_csv(t, "w.csv", record="x"), "record"),
}


@pytest.mark.parametrize("name", list(MISUSE))
def test_api_misuse_raises_a_library_error_naming_the_fix(
    api, tmp_path, monkeypatch, no_cluster, name
):
    call, words = MISUSE[name]
    monkeypatch.chdir(tmp_path)
    with pytest.raises(CrossingError, match=words):
        call(*api)
    assert os.listdir(tmp_path) == []  # nothing written


# --- model files: bounded for every verb, read from a record too; no stray lines ------

DRIVER = """
import io, json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))  # a model read whole: MemoryError
from crossing.cli import main
out = []
for argv in json.loads(sys.argv[1]):
    sys.stderr = io.StringIO()
    code = main(argv)
    out.append([code, sys.stderr.getvalue()])
sys.stderr = sys.__stderr__
print(json.dumps(out))
"""


def _run_capped(argv_list, cwd):
    """``main(argv)`` for each argv in one subprocess capped at 4 GiB: [(code, stderr)]."""
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(argv_list)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,  # a FIFO read would block: the test fails instead of hanging
    )
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_model_files_are_bounded_for_every_verb_and_for_a_record(tmp_path, planned):
    os.mkfifo(tmp_path / "fifo.xml")
    (tmp_path / "rnd.xml").symlink_to("/dev/urandom")
    with open(tmp_path / "huge.xml", "wb") as fh:  # sparse: no disk used
        fh.truncate(60 * 2**20)
    three = (ROOT / "problems" / "three_rrr_line.toml").read_text()
    (tmp_path / "p.toml").write_text(three.replace("../robots/models/three_rrr.xml", "x.xml"))
    cases = []
    for verb, target in [
        (["plan", "p.toml"], "/dev/zero"),
        (["check", "p.toml"], "fifo.xml"),
        (
            ["sweep", "p.toml", "--grid", "timing.crossing_speed=0.4,0.5", "--out", "s.csv"],
            "rnd.xml",
        ),
        (["design", "p.toml", "--vary", "robot.body.platform.mass=1:2"], "huge.xml"),
        (["map", "p.toml", "--over", "timing.crossing_speed=0.4:0.5:2"], "fifo.xml"),
    ]:
        cases.append(verb + ["--set", f'robot.model="{target}"'])
    for i, target in enumerate(["fifo.xml", "rnd.xml", "huge.xml"]):  # named by a record
        rec = json.loads(planned[1])
        rec["problem"]["robot"] = {"model": str(tmp_path / target)}
        (tmp_path / f"r{i}.csv").write_bytes(planned[0])
        (tmp_path / f"r{i}.json").write_text(json.dumps(rec))
        cases.append(["simulate", f"r{i}.csv"])
    before = sorted(os.listdir(tmp_path))
    results = _run_capped(cases, tmp_path)
    for argv, (code, err) in zip(cases, results, strict=True):
        assert code == 2 and len(err.strip().splitlines()) == 1, (argv, err)
        assert "robot.model" in err and "Traceback" not in err, (argv, err)
        assert any(w in err for w in ("a FIFO", "a device", "50 MiB", "zero")), (argv, err)
    assert sorted(os.listdir(tmp_path)) == before  # nothing created (no s.csv, no s.json)


def test_no_warning_line_before_the_one_line_error(tmp_path):
    three = (ROOT / "robots" / "models" / "three_rrr.xml").read_text()
    (tmp_path / "pos.xml").write_text(three.replace('pos="0.35 0.0 0"', 'pos="1e300 0.0 0"', 1))
    (tmp_path / "mass.xml").write_text(three.replace('mass="1.0"', 'mass="1e300"', 1))
    prob = (ROOT / "problems" / "three_rrr_line.toml").read_text()
    cases = []
    for name in ("pos", "mass"):  # numpy's overflow RuntimeWarnings; a ModelWarning
        (tmp_path / f"{name}.toml").write_text(
            prob.replace("../robots/models/three_rrr.xml", f"{name}.xml")
        )
        cases.append(["check", f"{name}.toml"])
    for argv, (code, err) in zip(cases, _run_capped(cases, tmp_path), strict=True):
        assert code == 2, (argv, err)
        assert len(err.strip().splitlines()) == 1 and "Warning" not in err, (argv, err)
