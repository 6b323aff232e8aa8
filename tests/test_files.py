"""Atomic outputs (crossing.files): whole files or none, refused targets, no temporaries left."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from crossing import files
from crossing.errors import CrossingError

ROOT = Path(__file__).resolve().parent.parent


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _leftovers(folder: Path, keep=()):
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


def test_writes_all_outputs_with_default_permissions(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    files.write_outputs({a: "t,x\n0,1\n", b: b"\x89PNG"})
    assert a.read_text() == "t,x\n0,1\n" and b.read_bytes() == b"\x89PNG"
    mask = os.umask(0)
    os.umask(mask)
    assert a.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600
    assert _leftovers(tmp_path) == ["a.csv", "b.png"]


def test_two_concurrent_writers_never_interleave(tmp_path):
    """Two writers and a reader on one target: the reader only ever sees a whole file."""
    target = tmp_path / "t.csv"
    contents = [("".join(f"{w},{i}\n" for i in range(20000))).encode() for w in "AB"]
    seen, stop = [], threading.Event()

    def writer(c):
        for _ in range(15):
            files.write_outputs({target: c})

    def reader():
        while not stop.is_set():
            try:
                seen.append(target.read_bytes())
            except FileNotFoundError:
                pass

    r = threading.Thread(target=reader)
    r.start()
    ws = [threading.Thread(target=writer, args=(c,)) for c in contents]
    for w in ws:
        w.start()
    for w in ws:
        w.join()
    stop.set()
    r.join()
    assert target.read_bytes() in contents
    assert seen and all(s in contents for s in seen)
    assert _leftovers(tmp_path) == ["t.csv"]


def test_two_concurrent_processes(tmp_path):
    target = tmp_path / "t.csv"
    script = textwrap.dedent(
        f"""
        import sys
        from crossing import files
        c = ("".join(sys.argv[1] + ",%d\\n" % i for i in range(50000))).encode()
        for _ in range(10):
            files.write_outputs({{{str(target)!r}: c}})
        """
    )
    procs = [
        subprocess.Popen([sys.executable, "-c", script, w], env=_env(), cwd=tmp_path) for w in "AB"
    ]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    text = target.read_text().splitlines()
    assert len(text) == 50000 and len({line[0] for line in text}) == 1
    assert _leftovers(tmp_path) == ["t.csv"]


@pytest.mark.parametrize("kind", ["symlink", "directory", "device", "readonly", "empty"])
def test_refused_targets_are_left_alone(tmp_path, kind):
    real = tmp_path / "real.csv"
    real.write_text("old")
    if kind == "symlink":
        target = tmp_path / "link.csv"
        target.symlink_to(real)
        words = ["symbolic link"]
    elif kind == "directory":
        target = tmp_path / "sub"
        target.mkdir()
        words = ["directory"]
    elif kind == "device":
        target = Path("/dev/null")
        words = ["not a regular file"]
    elif kind == "readonly":
        target = real
        real.chmod(0o444)
        words = ["read-only"]
    else:
        target = ""
        words = ["empty output path"]
    other = tmp_path / "other.csv"
    with pytest.raises(CrossingError) as ei:
        files.write_outputs({other: "new", target: "new"})
    msg = str(ei.value)
    assert len(msg.splitlines()) == 1 and all(w in msg for w in words)
    assert ei.value.data["path"] == str(target)
    assert real.read_text() == "old" and not other.exists()
    if kind == "symlink":
        assert target.is_symlink()
    if kind == "directory":
        assert list(target.iterdir()) == []
    assert _leftovers(tmp_path, keep={"link.csv", "sub"}) == ["real.csv"]


def test_missing_folder_and_input_target_are_refused(tmp_path):
    with pytest.raises(CrossingError, match="does not exist"):
        files.write_outputs({tmp_path / "no" / "x.csv": "x"})
    src = tmp_path / "in.csv"
    src.write_text("input")
    with pytest.raises(CrossingError, match="also an input"):
        files.write_outputs({src: "x"}, inputs=[src])
    assert src.read_text() == "input"
    with pytest.raises(CrossingError, match="path separator"):
        files.write_outputs({f"{tmp_path}/newdir/": "x"})
    with pytest.raises(CrossingError, match="given twice"):
        files.write_outputs({tmp_path / "a": "1", str(tmp_path / "a"): "2"})


def test_failing_content_leaves_every_target_intact(tmp_path):
    """A plot that fails to render: the CSV beside it is not replaced, no temporary left."""
    csv = tmp_path / "t.csv"
    csv.write_text("old")

    def broken_plot(fh):
        fh.write(b"half an image")
        raise RuntimeError("renderer failed")

    with pytest.raises(RuntimeError):
        files.write_outputs({csv: "new", tmp_path / "t.png": broken_plot})
    assert csv.read_text() == "old"
    assert _leftovers(tmp_path) == ["t.csv"]


def test_os_error_names_the_file(tmp_path, monkeypatch):
    target = tmp_path / "t.csv"

    def full(fh):
        raise OSError(28, "No space left on device")

    with pytest.raises(CrossingError) as ei:
        files.write_outputs({target: full})
    assert str(target) in str(ei.value) and "No space left" in str(ei.value)
    assert ei.value.data["path"] == str(target)
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_write_leaves_no_temporary(tmp_path, sig, code):
    """SIGTERM (through the CLI's handler) or SIGINT mid-write: old file kept, no .tmp."""
    target, ready = tmp_path / "t.csv", tmp_path / "ready"
    target.write_text("old")
    script = textwrap.dedent(
        f"""
        import signal, sys, time
        from crossing import files
        from crossing.cli import run as cli
        signal.signal(signal.SIGTERM, cli._on_sigterm)
        signal.signal(signal.SIGINT, signal.default_int_handler)  # even if inherited ignored
        def slow(fh):
            fh.write(b"partial"); fh.flush()
            open({str(ready)!r}, "w").close()
            time.sleep(60)
        try:
            files.write_outputs({{{str(target)!r}: slow}})
        except cli.Terminated:
            sys.exit(143)
        except KeyboardInterrupt:
            sys.exit(130)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], env=_env())
    t0 = time.monotonic()
    while not ready.exists():
        assert p.poll() is None and time.monotonic() - t0 < 60
        time.sleep(0.02)
    p.send_signal(sig)
    assert p.wait(timeout=30) == code
    assert target.read_text() == "old"
    assert _leftovers(tmp_path, keep={"ready"}) == ["t.csv"]


def test_concurrent_writers_of_a_pair_leave_a_matching_pair(tmp_path):
    """Two processes write a CSV and its record: both files end from the same writer."""
    a, b = tmp_path / "t.csv", tmp_path / "t.json"
    script = textwrap.dedent(
        f"""
        import sys
        from crossing import files
        w = sys.argv[1]
        for i in range(25):
            files.write_outputs({{{str(a)!r}: (w * 200000), {str(b)!r}: w}})
        """
    )
    procs = [subprocess.Popen([sys.executable, "-c", script, w], env=_env()) for w in "AB"]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    assert a.read_text() == b.read_text() * 200000
    assert _leftovers(tmp_path) == ["t.csv", "t.json"]
