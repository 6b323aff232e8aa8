"""Parameter sweeps on Dask: local cluster, a scheduler started by hand, lost workers,
resume, failing cases, bad input. Cases: the five-bar polynomial law on 41 samples.
"""

import csv
import functools
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import crossing
from crossing.cli import main
from crossing.errors import CrossingError, ProblemError
from crossing.sweep import parse_grid, prepare, sweep
from crossing.sweep.grid import parse_grid_spec, split_values, value_text
from crossing.sweep.store import identity_path

ROOT = Path(__file__).resolve().parents[1]
SETS = ["plan.samples=41"]
SPEEDS = [0.6, 0.8, 1.0, 1.2]
COLUMNS = [
    "timing.crossing_speed",
    "method",
    "status",
    "found",
    "peak_tau_q1",
    "peak_tau_q2",
    "effort_integral",
    "duration",
    "crossing_time",
    "crossing_residual",
    "max_limit_violation",
    "solve_time",
    "message",
]

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    """A local cluster of 2 worker processes as ``crossing sweep`` starts it, shared by
    the tests of this file."""
    from crossing.sweep.runner import local_cluster

    with local_cluster(2) as c:
        yield c


@pytest.fixture(scope="module")
def reference():
    """The cases planned one by one in this process (crossing.plan, no sweep machinery)."""
    out = {}
    for v in SPEEDS:
        p = crossing.load_problem("five_bar_thesis", [*SETS, f"timing.crossing_speed={v}"])
        out[v] = crossing.plan(p, "polynomial")
    return out


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


# --- planners run on the workers (module-level: Dask pickles them by reference) ---


def _raising_plan(problem, method, bad=0.8):
    if problem.crossing_speed == bad:
        raise RuntimeError("boom in a worker")
    return crossing.plan(problem, method)


_CALLS = [0]


def _counting_plan(problem, method):
    """Tag the message with the worker's pid and how many cases this process planned."""
    _CALLS[0] += 1
    sol = crossing.plan(problem, method)
    sol.message = f"pid {os.getpid()} call {_CALLS[0]}"
    return sol


def _solver_tagging_plan(problem, method):
    """Tag the message with the worker's pid and whether the NLP solver was built anew."""
    sol = crossing.plan(problem, method)
    sol.message = f"pid {os.getpid()} cached {bool(sol.extra.get('nlp_cached'))}"
    return sol


def _always_killing_plan(problem, method, victim=0.8):
    if problem.crossing_speed == victim:
        os._exit(1)
    return crossing.plan(problem, method)


def _refusing_plan(problem, method, kept=()):
    if problem.crossing_speed in kept:
        raise RuntimeError("a case already in --out was planned again")
    return crossing.plan(problem, method)


# --- grids ----------------------------------------------------------------------


def test_grid_specs():
    key, vals = parse_grid_spec("timing.crossing_speed=0.5:1.5:5")
    assert key == "timing.crossing_speed"
    assert vals == list(np.linspace(0.5, 1.5, 5))
    tenths = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]  # no 0.15000000000000002
    assert parse_grid_spec("k=0.05:0.5:10")[1] == tenths
    assert parse_grid_spec("robot.m2=1,2.5, 3")[1] == [1, 2.5, 3]
    assert parse_grid_spec("path.end=[-0.1,0.145],[-0.1, 0.15]")[1] == [
        [-0.1, 0.145],
        [-0.1, 0.15],
    ]
    assert split_values('"a,b",[1,2],c') == ['"a,b"', "[1,2]", "c"]
    for v in (0.1 + 0.2, 1e-300, 3, True, [-0.1, 0.145], "effort"):
        assert parse_grid_spec(f"k={value_text(v)}")[1] == [v]  # the CSV text round-trips
    assert parse_grid({"timing.crossing_speed": np.array([0.5, 1.0])}) == {
        "timing.crossing_speed": [0.5, 1.0]
    }


@pytest.mark.parametrize(
    ("grid", "sets", "methods", "words"),
    [
        ([], [], None, ["empty grid"]),
        (["timing.speed=1,2"], [], None, ["timing.speed", "valid keys", "timing.crossing_speed"]),
        (["robot.m_cw=1,2"], [], None, ["robot.m_cw", "robot.m2"]),
        (["timing.crossing_speed=0.5,abc"], [], None, ["timing.crossing_speed", "abc"]),
        (["path.end=[1,2,3]"], [], None, ["path.end", "2 numbers"]),
        (["timing.crossing_speed=0:1:2.5"], [], None, ["LO:HI:N", "integer"]),
        (["timing.crossing_speed=1,"], [], None, ["empty value"]),
        (["timing.crossing_speed"], [], None, ["no '='"]),
        (["plan.method=polynomial,quintic"], [], None, ["--method"]),
        (
            ["timing.crossing_speed=1"],
            [],
            "polynomial,sideways",
            ["sideways", "--method", "polynomial, piecewise, quintic, nlp"],
        ),
        (["timing.crossing_speed=1", "timing.crossing_speed=2"], [], None, ["twice"]),
        (["timing.crossing_speed=1"], ["timing.crossing_speed=2"], None, ["both swept"]),
    ],
)
def test_bad_input_refused_before_any_case(grid, sets, methods, words):
    with pytest.raises(ProblemError) as e:
        prepare("five_bar_thesis", grid, methods, sets)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def _first_refused_case(base, grid):
    """The first case (grid order) that ``base.with_values`` refuses, checked one by
    one: the reference for the sweep's section-by-section validation."""
    import itertools

    for combo in itertools.product(*grid.values()):
        values = dict(zip(grid, combo, strict=True))
        try:
            base.with_values(values)
        except ProblemError as e:
            return values, e
    return None, None


@pytest.mark.parametrize(
    "grid",
    [
        # a relation inside [timing]: crossing_time in (0, duration)
        {"timing.duration": [1.0, 3.0], "timing.crossing_time": [1.4, 0.8]},
        {"timing.duration": [3.0, 2.0, 1.0], "timing.crossing_time": [0.8, 1.4]},
        {"timing.crossing_time": [0.8, 2.5], "timing.duration": [3.0, 2.0]},
        # across sections: each valid alone, valid together
        {"robot.m2": [1.0, 2.0], "timing.duration": [2.0, 3.0], "timing.crossing_time": [1.4]},
        # path.end equal to path.start for one combination only
        {"path.start": [[-0.1, 0.15], [-0.1, 0.145]], "path.end": [[-0.1, 0.145]]},
        # a bad value in one section behind a good one in another
        {"robot.m2": [1.0, -1.0], "timing.crossing_speed": [0.5, 1.0]},
        {"timing.crossing_speed": [0.5, 1.0], "limits.effort": [[1.0, 1.0], [1.0, -2.0]]},
    ],
)
def test_section_validation_is_case_by_case_validation(grid):
    """prepare() checks each section's values once; it refuses exactly the grids in which
    some case is refused one by one, at the same first case, with its message."""
    base = crossing.load_problem("five_bar_thesis", SETS)
    values, error = _first_refused_case(base, grid)
    if values is None:
        assert len(prepare(base, grid, "polynomial").cases) == np.prod(
            [len(v) for v in grid.values()]
        )
        return
    with pytest.raises(ProblemError) as e:
        prepare(base, grid, "polynomial")
    where = ", ".join(f"{k}={value_text(v)}" for k, v in values.items())
    assert str(e.value) == f"grid case {where}: {error}"


def test_the_module_is_callable():
    import crossing.sweep

    with pytest.raises(ProblemError, match="empty grid"):  # crossing.sweep(...) is sweep(...)
        crossing.sweep.__call__("five_bar_thesis", [])
    with pytest.raises(ProblemError, match="empty grid"):
        crossing.sweep("five_bar_thesis", {})


def test_cli_bad_input_exit_2_without_workers(monkeypatch, tmp_path, capsys):
    import crossing.sweep.runner as runner

    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for a refused sweep")

    monkeypatch.setattr(runner, "dask_client", no_cluster)
    out = str(tmp_path / "s.csv")
    base = ["sweep", "five_bar_thesis", "--out", out]
    for extra, word in (
        ([], "empty grid"),
        (["--grid", "timing.nope=1"], "timing.crossing_speed"),
        (["--grid", "timing.crossing_speed=1", "--out", str(tmp_path / "s.json")], ".csv"),
        (["--grid", "timing.crossing_speed=1", "--workers", "0"], "--workers"),
        (["--grid", "timing.crossing_speed=x,y"], "timing.crossing_speed"),
        (["--grid", "timing.crossing_speed=1", "--method", "nope"], "give --method"),
        (["--grid", "a.b=1", "--grid", "c.d=1", "--grid", "e.f=1"], "a.b"),
        (
            [f"--grid=timing.crossing_speed={v}" for v in (1,)]
            + ["--grid", "robot.m2=1", "--grid", "robot.m3=1", "--plot", str(tmp_path / "p.png")],
            "one or two grid keys",
        ),
    ):
        assert main(base + extra) == 2
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err
    assert not os.path.exists(out)


def test_unreachable_scheduler_is_a_clear_error(monkeypatch, capsys):
    import socket

    import crossing.sweep.runner as runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", 1.0)
    with socket.socket() as s:  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(CrossingError, match="no Dask scheduler answered within 1 s"):
        sweep(
            "five_bar_thesis",
            ["timing.crossing_speed=1"],
            overrides=SETS,
            scheduler=f"tcp://127.0.0.1:{port}",
            progress=False,
        )


# --- running ----------------------------------------------------------------------


def test_local_cluster_sweep_matches_serial_plans(client, reference, tmp_path):
    out = tmp_path / "s.csv"
    grid = {"timing.crossing_speed": SPEEDS}
    table = sweep("five_bar_thesis", grid, "polynomial", client=client, out=out, overrides=SETS)
    assert list(table.columns) == COLUMNS
    assert list(table["timing.crossing_speed"]) == SPEEDS
    for _, row in table.iterrows():
        ref = reference[row["timing.crossing_speed"]]
        assert row["status"] == ref.status == "ok" and row["found"]
        np.testing.assert_allclose(
            [row["peak_tau_q1"], row["peak_tau_q2"]], ref.trajectory.peak_effort, rtol=1e-12
        )
        assert row["effort_integral"] == pytest.approx(ref.trajectory.effort_integral, 1e-12)
        assert row["duration"] == 2.0 and row["crossing_time"] == 1.0
        assert abs(row["crossing_residual"]) < 1e-9
        assert row["max_limit_violation"] == 0.0
        assert row["message"].startswith(ref.message)
        assert all(f"warning: {w}" in row["message"] for w in ref.warnings)
    rows = _rows(out)
    assert rows[0] == COLUMNS and len(rows) == 1 + len(SPEEDS)
    assert all("nan" not in cell.lower() for r in rows for cell in r)
    record = json.loads(identity_path(out).read_text())
    assert record["format"] == "crossing-sweep"
    assert record["problem"]["plan"]["samples"] == 41
    assert record["grid"] == {"timing.crossing_speed": [repr(v) for v in SPEEDS]}


def test_local_clusters_run_quiet(client):
    """The workers of a sweep's own cluster run without Dask's statistical profiler
    (a thread sampling the planning thread every 10 ms) and with slow monitors."""
    import dask

    from crossing.sweep.runner import QUIET

    got = client.run(lambda: {k: dask.config.get(k) for k in QUIET})
    assert len(got) == 2
    for settings in got.values():
        assert settings == QUIET
        assert settings["distributed.worker.profile.enabled"] is False


def test_workers_are_long_lived_processes(client):
    """Module state (the planning caches) survives from case to case and task to task."""
    table = sweep(
        "five_bar_thesis",
        {"timing.crossing_speed": [0.6, 0.7, 0.8, 0.9, 1.0, 1.1]},
        "polynomial",
        client=client,
        overrides=SETS,
        plan_fn=_counting_plan,
        batch_size=1,  # 6 tasks
        progress=False,
    )
    calls: dict[str, list[int]] = {}
    for msg in table["message"]:
        _, pid, _, n = msg.split(";")[0].split()
        calls.setdefault(pid, []).append(int(n))
    assert str(os.getpid()) not in calls
    assert sum(len(v) for v in calls.values()) == 6
    for v in calls.values():  # one import per process: its counter only grows
        assert sorted(v) == list(range(min(v), min(v) + len(v)))
    assert max(len(v) for v in calls.values()) >= 2


def test_a_mass_sweep_builds_the_nlp_solver_once_per_worker(client):
    """Sweeping link masses and crossing speeds with the fixed-path NLP: the masses are
    NLP parameters, so each worker builds the solver at most once (its first case) and
    every later case, of any mass, reuses it."""
    table = sweep(
        "five_bar_thesis",
        {"robot.m2": [1.0, 1.5, 2.0], "timing.crossing_speed": [0.8, 1.0]},
        "nlp",
        client=client,
        overrides=SETS,
        plan_fn=_solver_tagging_plan,
        progress=False,
    )
    assert table["found"].all(), table["message"].tolist()
    by_pid: dict[str, list[bool]] = {}
    for msg in table["message"]:
        _, pid, _, cached = msg.split(";")[0].split()
        by_pid.setdefault(pid, []).append(cached == "True")
    assert sum(len(v) for v in by_pid.values()) == 6
    assert all(v.count(False) <= 1 for v in by_pid.values()), by_pid
    assert sum(v.count(True) for v in by_pid.values()) >= 6 - len(by_pid)


def test_failing_cases_are_rows(client, tmp_path):
    """An exception in a worker and an unreachable end pose: rows, not the end."""
    out = tmp_path / "f.csv"
    table = sweep(
        "five_bar_thesis",
        ["timing.crossing_speed=0.6,0.8", "path.end=[-0.1,0.145],[0.9,0.9]"],
        "polynomial",
        client=client,
        out=out,
        overrides=SETS,
        plan_fn=_raising_plan,
        progress=False,
    )
    st = {(r["timing.crossing_speed"], tuple(r["path.end"])): r for _, r in table.iterrows()}
    assert len(st) == 4
    assert st[(0.6, (-0.1, 0.145))]["status"] == "ok"
    boom = st[(0.8, (-0.1, 0.145))]
    assert boom["status"] == "exception" and "RuntimeError: boom in a worker" in boom["message"]
    assert st[(0.8, (0.9, 0.9))]["status"] == "exception"
    far = st[(0.6, (0.9, 0.9))]
    assert far["status"] == "unreachable_pose" and not far["found"]
    assert "path.end" in far["message"] and np.isnan(far["peak_tau_q1"])
    rows = _rows(out)
    assert len(rows) == 5
    failed = [r for r in rows[1:] if r[3] == "false"]
    assert all(r[COLUMNS.index("peak_tau_q1") + 1] == "" for r in failed)  # empty, not NaN


def test_resume_after_interruption_and_other_sweeps_refused(client, tmp_path):
    out = tmp_path / "r.csv"
    grid = {"timing.crossing_speed": SPEEDS}
    first = sweep("five_bar_thesis", grid, "polynomial", client=client, out=out, overrides=SETS)
    lines = out.read_text().splitlines(keepends=True)
    kept = lines[:3]  # header + 2 rows; then a row torn by the interruption
    out.write_text("".join(kept) + lines[3][:20])
    kept_speeds = tuple(float(line.split(",")[0]) for line in kept[1:])
    again = sweep(
        "five_bar_thesis",
        grid,
        "polynomial",
        client=client,
        out=out,
        overrides=SETS,
        plan_fn=functools.partial(_refusing_plan, kept=kept_speeds),
        progress=False,
    )
    new = out.read_text().splitlines(keepends=True)
    assert new[:3] == kept and len(new) == 1 + len(SPEEDS)
    assert list(again["status"]) == ["ok"] * len(SPEEDS)
    np.testing.assert_allclose(again["peak_tau_q1"], first["peak_tau_q1"], rtol=1e-15)
    # nothing left to do: no case is planned (the planner would raise for every one)
    done = sweep(
        "five_bar_thesis",
        grid,
        "polynomial",
        out=out,
        overrides=SETS,
        plan_fn=functools.partial(_refusing_plan, kept=tuple(SPEEDS)),
        scheduler="tcp://127.0.0.1:9",  # never contacted
        progress=False,
    )
    assert len(done) == len(SPEEDS)
    with pytest.raises(CrossingError, match="another sweep"):  # other problem data
        sweep("five_bar_thesis", grid, out=out, overrides=["plan.samples=51"], client=client)
    with pytest.raises(CrossingError, match="another sweep"):  # other columns
        sweep("five_bar_thesis", {"robot.m2": [1.0]}, out=out, overrides=SETS, client=client)
    assert out.read_text().splitlines(keepends=True) == new


def test_plots_one_and_two_keys(client, tmp_path):
    from crossing.sweep.plot import plot_sweep

    table = sweep(
        "five_bar_thesis",
        ["timing.crossing_speed=0.6,1.0", "path.end=[-0.1,0.145],[0.9,0.9]"],
        "polynomial",
        client=client,
        overrides=SETS,
        progress=False,
    )
    assert len(table) == 4
    for keys, name in ((["timing.crossing_speed", "path.end"], "two.png"),):
        plot_sweep(table, keys, tmp_path / name)
        assert (tmp_path / name).stat().st_size > 10_000
    one = table[table["path.end"].map(tuple) == (-0.1, 0.145)]
    plot_sweep(one, ["timing.crossing_speed"], tmp_path / "one.png")
    assert (tmp_path / "one.png").stat().st_size > 10_000


# --- a scheduler and a worker started by hand ------------------------------------------


def test_cli_on_a_scheduler_started_by_hand(tmp_path, reference, capsys, monkeypatch):
    import crossing.sweep.runner as runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", 60.0)  # the worker may start slowly here
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    sched_file = tmp_path / "scheduler.json"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                ],
                env=env,
                cwd=tmp_path,  # not the repo: crossing comes from PYTHONPATH
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        out = tmp_path / "cli.csv"
        argv = ["sweep", "five_bar_thesis", "--set", SETS[0], "--method", "polynomial"]
        argv += ["--grid", "timing.crossing_speed=0.6:1.2:4", "--out", str(out)]
        argv += ["--scheduler", address]
        assert main(argv) == 0
        io = capsys.readouterr()
        assert f"results in {out}" in io.out and "4/4 cases" in io.err
        rows = _rows(out)
        assert rows[0] == COLUMNS and len(rows) == 5
        for r in rows[1:]:
            ref = reference[float(r[0])]
            assert r[2] == "ok"
            np.testing.assert_allclose(
                [float(r[4]), float(r[5])], ref.trajectory.peak_effort, rtol=1e-12
            )
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


# --- lost workers (last: the cluster restarts its workers after this) ---


def test_killed_worker_mid_sweep_loses_nothing(client, reference, tmp_path, monkeypatch):
    """A case kills its worker each time: its batch-mates are re-run, it is worker_lost."""
    import crossing.sweep.runner as runner

    monkeypatch.setattr(runner, "LOST_RETRIES", 0)  # one death alone is enough here
    scheduler = client.cluster.scheduler  # in this process: give up at the first death
    allowed, scheduler.allowed_failures = scheduler.allowed_failures, 0
    speeds = [0.6, 0.8, 1.0]
    try:
        table = sweep(
            "five_bar_thesis",
            {"timing.crossing_speed": speeds},
            "polynomial",
            client=client,
            out=tmp_path / "w.csv",
            overrides=SETS,
            plan_fn=_always_killing_plan,
            batch_size=3,  # one task: it dies, then each case runs alone
            progress=False,
        )
    finally:
        scheduler.allowed_failures = allowed
    assert list(table["status"]) == ["ok", "worker_lost", "ok"]
    assert "died" in table["message"][1] and not table["found"][1]
    for k in (0, 2):
        np.testing.assert_allclose(
            table[["peak_tau_q1", "peak_tau_q2"]].to_numpy()[k],
            reference[speeds[k]].trajectory.peak_effort,
            rtol=1e-12,
        )
    assert len(_rows(tmp_path / "w.csv")) == 1 + len(speeds)


def _grid_cases(grid: dict) -> list:
    import itertools

    from crossing.sweep.grid import Case

    combos = itertools.product(*grid.values())
    return [Case(i, dict(zip(grid, c, strict=True)), "polynomial") for i, c in enumerate(combos)]


def _ten_robots() -> list:
    """200 cases: 20 crossing speeds x 10 link masses (10 robot models)."""
    speeds = [0.5 + 0.05 * k for k in range(20)]
    masses = [1.0 + 0.1 * k for k in range(10)]
    return _grid_cases({"timing.crossing_speed": speeds, "robot.m2": masses})


@pytest.mark.parametrize("n_workers", [1, 2, 3])
def test_shares_keep_one_robot_on_one_slot(n_workers):
    """Every case in one share; a robot's cases all in one share; shares within one
    robot (20 cases) of each other; each share in grid order."""
    from crossing.sweep.schedule import shares

    out = shares(_ten_robots(), n_workers)
    assert len(out) == n_workers
    assert sorted(c.index for s in out for c in s) == list(range(200))
    slot_of: dict[float, set] = {}
    for slot, share in enumerate(out):
        assert [c.index for c in share] == sorted(c.index for c in share)
        for c in share:
            slot_of.setdefault(c.values["robot.m2"], set()).add(slot)
    assert all(len(s) == 1 for s in slot_of.values()) and len(slot_of) == 10
    assert max(map(len, out)) - min(map(len, out)) <= 20


def _drain(feeder, order, case_s=0.007):
    """Ask ``feeder`` for tasks as run_cases does: AHEAD per slot of ``order`` first, then
    one per finished task, slot by slot in ``order`` (repeated), each task taking
    ``case_s`` a case, until no case is left; ``[(slot, task), ...]``."""
    from crossing.sweep.schedule import AHEAD

    got = [(slot, feeder.next(slot)) for slot in order for _ in range(AHEAD)]
    for _, task in got:
        feeder.record(len(task), case_s * len(task))
    while True:
        for slot in order:
            task = feeder.next(slot)
            if not task:
                return got
            got.append((slot, task))
            feeder.record(len(task), case_s * len(task))


def test_feeder_equal_workers_keep_their_share_in_shrinking_tasks():
    """Two workers at the same pace: each runs its own share only (its robots), in AHEAD
    probes of MIN_BATCH then tasks that shrink, a few tasks in all."""
    from crossing.sweep.schedule import MIN_BATCH, Feeder, shares

    cases = _ten_robots()
    feeder = Feeder(cases, 2)
    got = _drain(feeder, [0, 1])
    assert sorted(c.index for _, t in got for c in t) == list(range(200))
    for slot, share in enumerate(shares(cases, 2)):
        mine = [t for s, t in got if s == slot]
        assert [c.index for t in mine for c in t] == [c.index for c in share]  # in order
        sizes = [len(t) for t in mine]
        assert sizes[:2] == [MIN_BATCH] * 2  # probes: the time per case is not known yet
        assert sizes[2:] == sorted(sizes[2:], reverse=True) and sizes[2] >= 8 * MIN_BATCH
        assert min(sizes) >= MIN_BATCH and len(sizes) <= 8  # no tiny remainder task


def test_feeder_idle_worker_takes_the_tail_of_a_slow_one():
    """Slot 1 holds its first task and never asks again (a slow or stuck worker): slot 0
    runs the rest, taking slot 1's cases from the end of its share, at most half of what
    is left each time."""
    from crossing.sweep.schedule import Feeder, shares

    cases = _ten_robots()
    feeder = Feeder(cases, 2)
    held = feeder.next(1)
    share1 = [c.index for c in shares(cases, 2)[1]]
    before = len(feeder.left[1])
    got = _drain(feeder, [0])
    assert sorted([c.index for c in held] + [c.index for _, t in got for c in t]) == list(
        range(200)
    )
    stolen = [t for _, t in got if t[0].index in share1]
    assert stolen, "slot 0 took nothing of slot 1's share"
    left = before
    for t in stolen:  # from the end of slot 1's share, backwards, in grid order
        assert len(t) <= -(-left // 2)
        assert [c.index for c in t] == share1[len(held) :][left - len(t) : left]
        left -= len(t)
    assert left == 0


def test_feeder_sizes_tasks_by_measured_time():
    """Cases of 2 s (a free-path NLP): after the probe, one case per task (TASK_S);
    cases of 1 ms: tasks up to MAX_BATCH."""
    from crossing.sweep.schedule import MAX_BATCH, TASK_S, Feeder

    cases = _grid_cases({"timing.crossing_speed": [0.5 + 0.001 * k for k in range(400)]})
    slow = Feeder(cases, 2)
    slow.record(4, 4 * 2.0)
    assert TASK_S < 2.0 and len(slow.next(0)) == 1
    fast = Feeder(cases, 2)
    fast.record(4, 4 * 1e-3)
    assert len(fast.next(0)) == MAX_BATCH


def test_feeder_with_a_known_case_time_skips_the_probes(client):
    """A sweep remembers its time per case for the same problem and methods: run again,
    its first tasks are full size (fewer tasks), with the same rows."""
    import crossing.sweep.runner as runner
    from crossing.sweep.schedule import MIN_BATCH, TASK_S, Feeder

    grid = {"timing.crossing_speed": [0.6 + 0.02 * k for k in range(24)]}
    runner.CASE_TIMES.clear()
    first = sweep(
        "five_bar_thesis", grid, "polynomial", client=client, overrides=SETS, progress=False
    )
    assert len(runner.CASE_TIMES) == 1
    (case_s,) = runner.CASE_TIMES.values()
    assert 1e-4 < case_s < 1.0  # a five-bar polynomial plan: milliseconds
    again = sweep(
        "five_bar_thesis", grid, "polynomial", client=client, overrides=SETS, progress=False
    )
    assert first.drop(columns=["solve_time"]).equals(again.drop(columns=["solve_time"]))
    # the remembered time sizes the first task (no probe of MIN_BATCH cases): half of the
    # 12 a slot holds, unless a loaded machine made a case so slow that TASK_S caps it
    feeder = Feeder(_grid_cases(grid), 2, case_s)
    assert len(feeder.next(0)) == min(6, max(1, math.floor(TASK_S / case_s)))
    assert len(Feeder(_grid_cases(grid), 2, 1e-3).next(0)) == 6 > MIN_BATCH
    assert len(Feeder(_grid_cases(grid), 2).next(0)) == MIN_BATCH  # unknown: a probe


def test_chunks_for_any_worker():
    """One worker or an explicit size: tasks for any worker, submitted at once."""
    from crossing.sweep.schedule import MAX_BATCH, chunks

    cases = _ten_robots()
    sized = chunks(cases, 7)
    assert [[c.index for c in b] for b in sized][0] == list(range(7))
    assert [c.index for b in sized for c in b] == list(range(200))
    default = chunks(cases)
    assert len(default) == -(-200 // MAX_BATCH) and max(map(len, default)) <= MAX_BATCH
    assert max(map(len, default)) - min(map(len, default)) <= 1
    assert [c.index for b in default for c in b] == list(range(200))


def test_shares_without_robot_keys_deal_the_grid():
    """One robot, two workers: each slot gets every other case (a sample of the whole
    grid, so their costs match)."""
    from crossing.sweep.schedule import shares

    cases = _grid_cases({"timing.crossing_speed": [0.5 + 0.01 * k for k in range(40)]})
    for slot, share in enumerate(shares(cases, 2)):
        assert [c.index for c in share] == list(range(slot, 40, 2))


def test_plot_labels_efforts_in_each_actuators_unit():
    """The PAMINSA-4D3L (thesis 5.3.2) has three rotary actuators (N m) and the linear
    vertical one qv (N): one effort panel per unit on a 1-key plot, the unit on each
    colour bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas

    from crossing.sweep import plot as sp

    units = sp.effort_units(crossing.load_problem("paminsa_thesis"))
    assert units == {"q1": "N m", "q2": "N m", "q3": "N m", "qv": "N"}
    assert set(sp.effort_units(crossing.load_problem("five_bar_thesis")).values()) == {"N m"}
    peaks = [f"peak_tau_{a}" for a in units]
    table = pandas.DataFrame(
        {
            "timing.crossing_speed": [0.1, 0.2, 0.3],
            "method": ["piecewise"] * 3,
            "status": ["ok", "ok", "invalid_motion"],
            "found": [True, True, False],
            **{c: [1.0, 2.0, float("nan")] for c in peaks},
        }
    )
    fig = sp._plot_1d(
        plt, table, "timing.crossing_speed", peaks, ["piecewise"], ["ok", "invalid_motion"], units
    )
    labels = [ax.get_ylabel() for ax in fig.axes]
    plt.close(fig)
    assert labels == ["peak |effort| [N m]", "peak |effort| [N]", ""]
    assert sp._unit("peak_tau_qv", units) == "[N]"
    assert sp._unit("peak_tau_q1", units) == "[N m]"
    assert sp._unit("peak_tau_q1") == "[N m or N]"  # no units given: both named


def test_a_sweep_csv_given_as_a_trajectory_says_what_it_is(tmp_path):
    from crossing.errors import TrajectoryFileError
    from crossing.record import read_record
    from crossing.sweep.store import FORMAT

    (tmp_path / "s.csv").write_text("timing.crossing_speed,method\n1.0,polynomial\n")
    (tmp_path / "s.json").write_text(json.dumps({"format": FORMAT, "version": 1}))
    with pytest.raises(TrajectoryFileError) as e:
        read_record(tmp_path / "s.csv")
    assert "holds a sweep's results" in str(e.value) and "crossing plan" in str(e.value)


def test_sweeps_of_model_file_robots_take_their_own_keys():
    """The 3-RRR (an MJCF file, not a registered robot) and the five-bar's MJCF model:
    their bodies' masses are grid keys; a registered robot's key is refused naming them."""
    sw = prepare("three_rrr_line", ["robot.body.distal1.mass=0.8,1.0", "timing.crossing_speed=1"])
    assert len(sw.cases) == 2 and sw.columns[:2] == [
        "robot.body.distal1.mass",
        "timing.crossing_speed",
    ]
    assert sw.problem.with_values(sw.cases[1].values).robot_params["body.distal1.mass"] == 1.0
    with pytest.raises(ProblemError) as e:
        prepare("five_bar_mjcf", ["robot.m2=1,2"])
    assert "robot.m2" in str(e.value) and "robot.body.link2.mass" in str(e.value)


def test_an_out_that_cannot_be_written_is_a_clear_error(tmp_path, monkeypatch):
    import crossing.files

    sw = prepare("five_bar_thesis", ["robot.m2=1,2"], "polynomial", SETS)

    def no_temp(*a, **k):
        raise PermissionError(13, "Permission denied")

    row = ["1", "polynomial", "ok", "true"] + [""] * (len(sw.columns) - 4)
    with monkeypatch.context() as m:
        m.setattr(crossing.files.tempfile, "mkstemp", no_temp)
        store = sw.store(tmp_path / "s.csv")  # the record is written with the first rows
        with pytest.raises(CrossingError) as e:
            store.append([row])
        store.close()
    assert "cannot write" in str(e.value) and "Permission denied" in str(e.value)
    assert "choose a folder you can write to" in str(e.value)
    assert not (tmp_path / "s.json").exists() and not (tmp_path / "s.csv").exists()
    # rows that cannot be appended (a full disk): named, and the rows on disk stay
    store = sw.store(tmp_path / "s.csv")
    store.append([["1", "polynomial", "ok", "true"] + [""] * (len(sw.columns) - 4)])
    kept = (tmp_path / "s.csv").read_text()

    def full(fd):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr("crossing.sweep.store.os.fsync", full)
        with pytest.raises(CrossingError) as e:
            store.append([["2", "polynomial", "ok", "true"] + [""] * (len(sw.columns) - 4)])
    store.close()
    assert "No space left on device" in str(e.value) and "resume" in str(e.value)
    assert (tmp_path / "s.csv").read_text().startswith(kept)
    assert ("2", "polynomial") not in store


def test_a_results_file_is_written_by_one_running_sweep_at_a_time(tmp_path):
    """Two runs of one sweep on one --out at the same time would append the same cases
    twice: the second is refused while the first holds the file, and resumes after."""
    sw = prepare("five_bar_thesis", ["robot.m2=1,2"], "polynomial", SETS)
    first = sw.store(tmp_path / "s.csv")
    with pytest.raises(CrossingError) as e:
        sw.store(tmp_path / "s.csv")
    assert "another running sweep is writing it" in str(e.value)
    first.append([["1", "polynomial", "ok", "true"] + [""] * (len(sw.columns) - 4)])
    first.close()
    again = sw.store(tmp_path / "s.csv")  # the lock went with the first run
    assert ("1", "polynomial") in again
    again.close()
    # another sweep, refused, leaves the file as it was
    other = prepare("five_bar_thesis", ["robot.m3=1,2"], "polynomial", SETS)
    with pytest.raises(CrossingError):
        other.store(tmp_path / "s.csv")
    assert (tmp_path / "s.csv").read_text().count("\n") == 2
    with pytest.raises(CrossingError):
        sw.store(tmp_path / "no_such_folder" / "s.csv")
    assert not (tmp_path / "no_such_folder").exists()


def test_cli_sweep_refuses_an_out_another_run_is_writing(tmp_path, capsys):
    sw = prepare("five_bar_thesis", ["robot.m2=1,2"], "polynomial", SETS)
    held = sw.store(tmp_path / "s.csv")
    try:
        code = main(
            ["sweep", "five_bar_thesis", "--grid", "robot.m2=1,2", "--method", "polynomial"]
            + [a for s in SETS for a in ("--set", s)]
            + ["--out", str(tmp_path / "s.csv")]
        )
    finally:
        held.close()
    assert code == 2 and "another running sweep is writing it" in capsys.readouterr().err


def test_plots_without_any_trajectory_draw_no_effort_scale():
    """All cases failed: the effort panels say so, with no ticks or colour bar whose range
    (matplotlib's default -0.05..0.05 or -0.1..0.1) would read as efforts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas

    from crossing.sweep import plot as sp

    table = pandas.DataFrame(
        {
            "timing.crossing_speed": [0.1, 0.2, 0.1, 0.2],
            "robot.m_cw": [2.0, 2.0, 3.0, 3.0],
            "method": ["polynomial"] * 4,
            "status": ["invalid_motion"] * 4,
            "found": [False] * 4,
            "peak_tau_q1": [float("nan")] * 4,
        }
    )
    statuses = ["invalid_motion"]
    one = sp._plot_1d(
        plt,
        table.iloc[:2],
        "timing.crossing_speed",
        ["peak_tau_q1"],
        ["polynomial"],
        statuses,
        {"q1": "N m"},
    )
    assert list(one.axes[0].get_yticks()) == []
    assert any("no case with a trajectory" in t.get_text() for t in one.axes[0].texts)
    two = sp._plot_2d(
        plt,
        table,
        ["timing.crossing_speed", "robot.m_cw"],
        ["peak_tau_q1"],
        ["polynomial"],
        statuses,
        {"q1": "N m"},
    )
    assert len(two.axes) == 2  # the status map and the effort map, no colour bar axis
    assert any("no case with a trajectory" in t.get_text() for t in two.axes[1].texts)
    plt.close(one)
    plt.close(two)


def test_a_plain_script_without_main_guard_sweeps(tmp_path):
    """A script calling ``crossing.sweep`` at top level (no ``if __name__ == "__main__":``)
    runs once: the workers do not run it again; a planner defined in the script reaches
    them; ``__file__`` is the script's again after the sweep."""
    script = tmp_path / "plain_sweep.py"
    script.write_text(
        "import os\n"
        "import crossing\n"
        "print('script body ran', os.getpid())\n"
        "def tagged(problem, method):\n"
        "    sol = crossing.plan(problem, method)\n"
        "    sol.message = f'planned by {os.getpid()}'\n"
        "    return sol\n"
        "t = crossing.sweep('five_bar_thesis', {'timing.crossing_speed': '0.8,1.2'},\n"
        "                   'polynomial', overrides=['plan.samples=41'], workers=2,\n"
        "                   progress=False, plan_fn=tagged)\n"
        "print('statuses', ' '.join(t['status']))\n"
        "print('messages', ' '.join(m.split(';')[0] for m in t['message']))\n"
        "print('file', __file__)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert [line.split()[:3] for line in lines if line.startswith("script")] == [
        ["script", "body", "ran"]
    ], run.stdout
    assert "statuses ok ok" in lines
    parent = lines[0].split()[-1]
    workers = next(x for x in lines if x.startswith("messages")).split()[1:]
    assert workers.count("planned") == 2 and parent not in workers
    assert f"file {script}" in lines
    assert "Nanny failed" not in run.stderr
