"""The command line: outputs, exit codes and one-line errors (no traceback, no CSV)."""

import csv

import numpy as np
import pytest

from crossing.cli import main
from crossing.trajectory import read_csv

COLUMNS = "t,x,y,x_d,y_d,x_dd,y_dd,q1,q1_d,q1_dd,q2,q2_d,q2_dd,tau_q1,tau_q2,type2,s,s_d,s_dd"


def test_plan_writes_csv_and_plot(tmp_path, capsys):
    out, png = tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["plan", "five_bar_thesis", "--out", str(out), "--plot", str(png)]) == 0
    with open(out) as fh:
        header = next(csv.reader(fh))
    assert ",".join(header) == COLUMNS
    data = read_csv(out)
    assert np.max(np.abs(np.c_[data["tau_q1"], data["tau_q2"]])) == pytest.approx(0.344, abs=2e-3)
    assert 1.0 in data["t"]
    # at least 10 significant digits
    with open(out) as fh:
        next(fh)
        row = next(fh).split(",")
        row = next(fh).split(",")
    assert len(row[1].replace("-", "").replace(".", "").lstrip("0")) >= 10
    assert png.stat().st_size > 10_000


def test_quintic_reports_violation_on_stderr(tmp_path, capsys):
    out = tmp_path / "q.csv"
    assert main(["plan", "five_bar_thesis", "--method", "quintic", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "violated" in err and "unbounded" in err
    data = read_csv(out)  # finite values only (read_csv refuses NaN)
    assert np.max(np.abs(data["tau_q1"])) > 10


def test_check_prints_the_analysis(capsys):
    assert main(["check", "five_bar_thesis"]) == 0
    out = capsys.readouterr().out
    for word in ("s* = 0.50025", "t_s", "a = ", "b = ", "c = ", "s_dd(ts)"):
        assert word in out


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "timing.durration=2"], ["timing.durration", "timing.duration"]),
        (["--set", "timing.duration=abc"], ["timing.duration", "number"]),
        (["--set", "path.start=[0.0, 0.9]"], ["path.start", "reach"]),
        (["--set", "path.end=[0.0, 0.3]"], ["never meets", "path.start/path.end"]),
        (["--set", "robot.m1=heavy"], ["robot.m1"]),
        (["--method", "magic"], ["unknown method", "polynomial", "nlp"]),
        (["--set", "robot.L1=-0.25"], ["robot.L1 must be > 0"]),
        (["--set", "timing.crossing_speed=0"], ["timing.crossing_speed must be > 0"]),
    ],
)
def test_bad_input_is_one_line_exit_2_no_file(tmp_path, capsys, args, words):
    out = tmp_path / "bad.csv"
    code = main(["plan", "five_bar_thesis", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists()


def test_malformed_toml(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nname = 'five_bar'\n")
    assert main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "TOML" in err and "line" in err


def test_refused_law_exits_1_without_file(tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["plan", "five_bar_thesis", "--set", "timing.crossing_speed=6", "--out", str(out)])
    assert code == 1
    assert "no file written" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--out", "/nonexistent-folder/x.csv"], ["--out", "does not exist"]),
        (["--plot", "{tmp}/p.xyz"], ["--plot", "unsupported image format 'xyz'", "png"]),
    ],
)
def test_unwritable_outputs_are_refused_before_planning(tmp_path, capsys, extra, words):
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    out = tmp_path / "x.csv"
    args = ["plan", "five_bar_thesis", *extra]
    if "--out" not in extra:
        args += ["--out", str(out)]
    code = main(args)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists()  # nothing written, the plan never ran


@pytest.mark.parametrize(
    "target, words",
    [
        ("", ["--out", "empty output path"]),
        ("{tmp}", ["--out", "is a directory"]),
        ("/dev/null", ["--out", "not a regular file"]),
        ("{tmp}/link.csv", ["--out", "symbolic link"]),
        ("{tmp}/ro.csv", ["--out", "read-only"]),
        ("{tmp}/x.json", ["--out", ".csv"]),
    ],
)
def test_refused_out_targets(tmp_path, capsys, target, words):
    (tmp_path / "ro.csv").write_text("old")
    (tmp_path / "ro.csv").chmod(0o444)
    (tmp_path / "link.csv").symlink_to(tmp_path / "ro.csv")
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main(["plan", "five_bar_thesis", "--out", target.replace("{tmp}", str(tmp_path))])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "ro.csv").read_text() == "old"


def test_failing_plot_leaves_the_old_csv(tmp_path, capsys, monkeypatch):
    """The CSV, its record and the plot are written together or not at all."""
    import crossing.plotting

    out = tmp_path / "t.csv"
    out.write_text("old")

    def broken(*a, **k):
        raise RuntimeError("renderer exploded")

    monkeypatch.setattr(crossing.plotting, "render_solution", broken)
    code = main(["plan", "five_bar_thesis", "--out", str(out), "--plot", str(tmp_path / "p.png")])
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after the plan's warnings
    assert code == 3 and "Traceback" not in err
    assert "internal error" in err and "RuntimeError" in err and "CROSSING_DEBUG" in err
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


@pytest.mark.parametrize(
    "exc, code, words",
    [
        (OSError(28, "No space left on device"), 2, ["No space left", "file not named"]),
        (PermissionError(13, "Permission denied", "/x/y.csv"), 2, ["/x/y.csv", "Permission"]),
        (KeyboardInterrupt(), 130, ["interrupted"]),
        (ZeroDivisionError("float division by zero"), 3, ["internal error", "ZeroDivisionError"]),
        (RecursionError("maximum recursion depth"), 3, ["internal error", "RecursionError"]),
    ],
)
def test_no_traceback_ever(monkeypatch, capsys, exc, code, words):
    import crossing.cli as cli
    import crossing.cli.delegates

    def boom(args):
        raise exc

    monkeypatch.setattr(crossing.cli.delegates, "cmd_problems", boom)
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    assert main(["problems"]) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err


def test_debug_env_shows_the_traceback(monkeypatch, capsys):
    import crossing.cli as cli
    import crossing.cli.delegates

    def boom(args):
        raise ValueError("a bug")

    monkeypatch.setattr(crossing.cli.delegates, "cmd_problems", boom)
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    assert main(["problems"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("crossing: internal")


def test_flag_hint_only_for_keys_not_given_with_set():
    from crossing.cli.run import _with_flag
    from crossing.errors import ProblemError

    e = ProblemError("timing.duration must be > 0 [s], got -1.0", key="timing.duration")
    assert "--set timing.duration=" in _with_flag(e)
    assert "--set" not in _with_flag(e, ["timing.duration=-1"])


def test_an_unknown_model_body_field_names_the_valid_ones_without_a_wrong_hint(capsys):
    code = main(["plan", "five_bar_mjcf", "--set", "robot.body.link2.com[0]=0.1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "robot.body.link2.mass, .com, .inertia" in err
    assert "--set body." not in err  # the hint named the key without its section


def test_sigterm_exits_143_with_one_line(tmp_path):
    """SIGTERM to the command: one line, exit 143, no temporary left."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen(
        [sys.executable, "-m", "crossing", "bench", "--quick", "--out", str(tmp_path / "b")],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.monotonic()
    while not (tmp_path / "b").exists() and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143
    last = err.strip().splitlines()[-1].split("\r")[-1]
    assert "Traceback" not in err and "terminated" in last


def test_startup_imports_nothing_heavy():
    """`import crossing` and `crossing problems` pull neither numpy, pinocchio nor matplotlib."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = (
        "import sys, crossing, crossing.cli; crossing.cli.main(['problems']); "
        "assert crossing.record.read_record and crossing.files.write_outputs; "
        "print(sorted(m for m in ('numpy', 'pinocchio', 'matplotlib', 'casadi', 'scipy') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout
    assert "five_bar_thesis" in out and out.strip().splitlines()[-1] == "[]"


def test_simulate_refuses_to_overwrite_its_input(tmp_path, capsys):
    traj = tmp_path / "t.csv"
    traj.write_text("t,x\n0,1\n1,2\n")
    code = main(["simulate", "five_bar_thesis", str(traj), "--out", str(traj)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "also an input" in err
    assert traj.read_text() == "t,x\n0,1\n1,2\n"


def test_ctrl_c_during_startup_imports_exits_130():
    """A KeyboardInterrupt while `python -m crossing` imports its modules: one line, 130."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = (
        "import builtins, runpy, sys\n"
        "orig = builtins.__import__\n"
        "def imp(name, *a, **k):\n"
        "    if name == 'argparse':\n"
        "        raise KeyboardInterrupt\n"
        "    return orig(name, *a, **k)\n"
        "builtins.__import__ = imp\n"
        "sys.argv = ['crossing', 'problems']\n"
        "runpy.run_module('crossing', run_name='__main__')\n"
    )
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert p.returncode == 130
    assert p.stderr.strip() == "crossing: interrupted"


def test_version_prints_the_installed_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out == f"crossing {version('crossing')}\n"


def test_problems_lists_name_robot_and_description(capsys):
    import tomllib

    from problems import REGISTRY

    assert main(["problems"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == sorted(REGISTRY)
    rows = dict(zip(sorted(REGISTRY), lines, strict=True))
    assert rows["five_bar_thesis"].split()[1] == "five_bar"
    assert rows["paminsa_thesis"].split()[1] == "paminsa"
    assert rows["three_rrr_line"].split()[1] == "three_rrr.xml"
    for name, line in rows.items():
        description = tomllib.loads(REGISTRY[name].read_text())["description"]
        assert line.endswith(description), line
