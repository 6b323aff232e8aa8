"""Simulation outputs that tell the truth: statuses, the JSON record, the plan's coverage.

Reference numbers (five_bar_thesis, 1 ms step; docs/simulation.md): the 8th-order law
followed to 1.9e-10 m; the quintic saturated at 0.687 N m (twice the 8th-order peak)
1.1e-3 m; a plan made for robot.m2 = 2.0 simulated on the default m2 = 1.41 falls off it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from crossing.cli import main
from crossing.errors import CrossingError, ProblemError, TrajectoryFileError
from crossing.planning import plan
from crossing.problem import load_problem
from crossing.record import FORMAT, VERSION, jsonable
from crossing.sim import DEFAULT_TOLERANCE, STATUSES, Gains, simulate
from crossing.trajectory import read_csv, write_csv

SAT = 0.687  # twice the 8th-order law's peak [N m]


def _write_record(csv_path, problem, overrides, method="polynomial"):
    """The record beside ``csv_path`` as crossing.record describes it (format 1)."""
    cols = read_csv(csv_path)
    rec = {
        "format": FORMAT,
        "version": VERSION,
        "kind": "plan",
        "problem": jsonable(problem.data),
        "overrides": list(overrides),
        "method": method,
        "status": "ok",
        "found": True,
        "message": "",
        "robot": problem.robot,
        "columns": list(cols),
        "samples": len(cols["t"]),
        "duration": float(cols["t"][-1]),
        "end_pose": [float(cols[n][-1]) for n in ("x", "y")],
        "solver": {},
        "versions": {},
        "csv_sha256": hashlib.sha256(Path(csv_path).read_bytes()).hexdigest(),
    }
    csv_path.with_suffix(".json").write_text(json.dumps(rec))
    return rec


def _rewrite(src, dst, fn):
    cols = fn(dict(read_csv(src)))
    names = list(cols)
    rows = np.column_stack([cols[n] for n in names])
    with open(dst, "w") as fh:
        fh.write(",".join(names) + "\n")
        for row in rows:
            fh.write(",".join(f"{v:.12g}" for v in row) + "\n")
    return dst


@pytest.fixture(scope="module")
def files(tmp_path_factory, thesis_solution, quintic_solution):
    d = tmp_path_factory.mktemp("simstatus")
    out = {"dir": d}
    for name, sol in (("polynomial", thesis_solution), ("quintic", quintic_solution)):
        write_csv(sol.trajectory, d / f"{name}.csv")
        out[name] = d / f"{name}.csv"
    heavy = load_problem("five_bar_thesis", ["robot.m2=2.0"])
    sol = plan(heavy, "polynomial")
    assert sol.found
    write_csv(sol.trajectory, d / "heavy.csv")
    _write_record(d / "heavy.csv", heavy, ["robot.m2=2.0"])
    shutil.copy(d / "heavy.csv", d / "heavy_bare.csv")  # the same CSV without its record
    out["heavy"], out["heavy_bare"] = d / "heavy.csv", d / "heavy_bare.csv"
    return out


def test_statuses_are_the_documented_ones():
    assert STATUSES == ("ok", "off_plan", "extra_crossings", "wrong_assembly_mode", "diverged")
    assert (DEFAULT_TOLERANCE.position, DEFAULT_TOLERANCE.angle) == (1e-3, 1e-2)


def test_saturated_quintic_is_off_plan(five_bar_problem, files):
    r = simulate(five_bar_problem, files["quintic"], saturate=SAT, step=1e-2)
    assert r.max_err_task > 1e-3  # measured 1.16e-3 m (1.13e-3 at a 1 ms step)
    assert r.status == "off_plan" and r.findings == ["off_plan"] and not r.ok
    assert r.mode_ok and r.crossings == r.crossings_planned == 1
    assert any("no record" in w for w in r.warnings)  # written by write_csv alone
    # (test_simulate's CLI run of the same case with --tolerance 5e-3 exits 0)
    assert "status          off_plan" in r.summary()[1]


def test_extra_crossings(five_bar_problem, files, tmp_path):
    # a plan that says it stays on the negative side of the locus all along; the robot
    # driven by its efforts crosses once (and ends on the negative side, as that plan says)
    src = files["polynomial"]
    p = _rewrite(src, tmp_path / "no_cross.csv", lambda c: {**c, "type2": -np.abs(c["type2"])})
    r = simulate(five_bar_problem, p, step=1e-2)
    assert r.crossings_planned == 0 and r.crossings == 1 and r.final_mode == r.planned_mode
    assert r.status == "extra_crossings" and r.findings == ["extra_crossings"]


def test_diverged_run_reports_where_it_stopped(five_bar_problem, files, tmp_path, capsys):
    # pd at ~8e4 rad/s on a 10 ms step: RK4 is unstable, the state blows up
    r = simulate(five_bar_problem, files["polynomial"], "pd", step=1e-2, gains=Gains(kp=1e9))
    assert r.status == "diverged" and r.findings[0] == "diverged"
    assert len(r.t) < r.planned_samples and "non-finite" in r.failure
    assert np.all(np.isfinite(r.table()[1]))
    out = tmp_path / "div.csv"
    rc = main(
        ["simulate", "five_bar_thesis", str(files["polynomial"]), "--controller", "pd"]
        + ["--kp", "1e9", "--step", "1e-2", "--out", str(out)]
    )
    cap = capsys.readouterr()
    assert rc == 1 and "status diverged" in cap.err and "Traceback" not in cap.err
    assert len(read_csv(out)["t"]) == len(r.t)  # the evidence is written


def test_cli_not_ok_exits_1_and_still_writes(files, tmp_path, capsys):
    out = tmp_path / "q.csv"
    rc = main(
        ["simulate", "five_bar_thesis", str(files["quintic"]), "--saturate", str(SAT)]
        + ["--step", "1e-2", "--out", str(out)]
    )
    cap = capsys.readouterr()
    assert rc == 1 and out.exists() and read_csv(out)["err_task"].max() > 1e-3
    assert "status          off_plan" in cap.out
    assert "crossing: simulation status off_plan" in cap.err and "task error max" in cap.err
    assert "crossing: warning: no record" in cap.err


# ------------------------------------------------------------------- the record


def test_record_gives_the_planned_robot_without_repeating_set(files, tmp_path, capsys):
    out_rec, out_bare = tmp_path / "rec.csv", tmp_path / "bare.csv"
    rc = main(
        [
            "simulate",
            "five_bar_thesis",
            str(files["heavy"]),
            "--step",
            "1e-2",
            "--out",
            str(out_rec),
        ]
    )
    cap = capsys.readouterr()
    assert rc == 0 and "status          ok" in cap.out and "warning" not in cap.err
    assert read_csv(out_rec)["err_task"].max() < 1e-8  # the plan's own robot: as planned
    rc = main(
        ["simulate", "five_bar_thesis", str(files["heavy_bare"]), "--step", "1e-2"]
        + ["--out", str(out_bare)]
    )
    cap = capsys.readouterr()
    assert "no record" in cap.err  # without the record: warned, and simulated on m2 = 1.41
    assert rc == 1 and read_csv(out_bare)["err_task"].max() > 1e-3


def test_robot_differing_from_the_record_is_refused(files, capsys):
    heavy = files["heavy"]
    with pytest.raises(ProblemError, match=r"robot\.m2 = 1\.41 \(planned 2\.0\)") as e:
        simulate(load_problem("five_bar_thesis"), heavy)
    assert "robot.m2=0.705" in str(e.value) and e.value.data["keys"] == ["robot.m2"]
    assert "\n" not in str(e.value)
    rc = main(["simulate", "five_bar_thesis", str(heavy), "--set", "robot.m2=1.5"])
    err = capsys.readouterr().err
    assert rc == 2 and "robot.m2 = 1.5 (planned 2.0)" in err and err.count("\n") == 1
    assert "mismatch (robot.m2=0.75)" in err


def test_difference_declared_as_mismatch_is_simulated(files, capsys):
    given = load_problem("five_bar_thesis", ["robot.m2=2.4"])
    r = simulate(given, files["heavy"], mismatch=["robot.m2=1.2"], step=1e-2)
    assert r.mismatch == {"m2": 1.2}
    assert r.extra["mechanism"].model.inertias[2].mass == pytest.approx(2.4)
    assert r.extra["problem"].robot_params["m2"] == 2.0  # the controller's nominal model
    assert r.max_err_task > 1e-3  # feedforward with the wrong mass
    with pytest.raises(ProblemError, match="robot.m2"):  # a factor that does not give 2.4
        simulate(given, files["heavy"], mismatch=["robot.m2=1.5"])
    rc = main(
        ["simulate", "five_bar_thesis", str(files["heavy"]), "--set", "robot.m2=2.4"]
        + ["--mismatch", "robot.m2=1.2", "--step", "1e-2"]
    )
    assert rc == 1 and "robot.m2 x1.2" in capsys.readouterr().out  # off_plan, not refused


def test_record_of_another_robot_or_malformed(files, tmp_path):
    p = tmp_path / "other.csv"
    shutil.copy(files["polynomial"], p)
    _write_record(p, load_problem("paminsa_thesis"), [])
    with pytest.raises(ProblemError, match="robot.name|planned for robot paminsa"):
        simulate(load_problem("five_bar_thesis"), p)
    p.with_suffix(".json").write_text("{not json")
    with pytest.raises(TrajectoryFileError, match="not a readable crossing record"):
        simulate(load_problem("five_bar_thesis"), p)


# ------------------------------------------------------------------- coverage


def test_truncated_csv_is_refused(five_bar_problem, files, tmp_path, capsys):
    def cut(c):
        keep = c["t"] <= 0.84
        return {k: v[keep] for k, v in c.items()}

    p = _rewrite(files["polynomial"], tmp_path / "cut.csv", cut)
    with pytest.raises(TrajectoryFileError, match=r"ends at t = 0\.84 s .* lasts 2 s") as e:
        simulate(five_bar_problem, p)
    assert e.value.data["last_time"] == pytest.approx(0.84)
    rc = main(["simulate", "five_bar_thesis", str(p)])
    err = capsys.readouterr().err
    assert rc == 2 and "1.16 s missing" in err and err.count("\n") == 1
    # with a record, its duration is the reference
    heavy = files["heavy"]
    q = tmp_path / "heavy_cut.csv"
    _rewrite(heavy, q, cut)
    rec = json.loads(heavy.with_suffix(".json").read_text())  # its checksum is q's
    rec["csv_sha256"] = hashlib.sha256(q.read_bytes()).hexdigest()
    q.with_suffix(".json").write_text(json.dumps(rec))
    with pytest.raises(TrajectoryFileError, match="the record .*heavy_cut.json lasts 2 s"):
        simulate(load_problem("five_bar_thesis", ["robot.m2=2.0"]), q)


def test_plan_not_ending_on_path_end_is_refused(five_bar_problem, files, tmp_path):
    def shift(c):
        c["x"] = c["x"] + 1e-3 * c["t"] / c["t"][-1]  # ends 1 mm off path.end
        return c

    p = _rewrite(files["polynomial"], tmp_path / "off.csv", shift)
    with pytest.raises(TrajectoryFileError, match="path.end") as e:
        simulate(five_bar_problem, p)
    assert e.value.data["key"] == "path.end" and e.value.data["gap"] == pytest.approx(1e-3)
    assert isinstance(e.value, CrossingError)


def test_simulated_csv_gets_its_record(files, tmp_path, capsys):
    from crossing.record import read_record

    out = tmp_path / "sim.csv"
    rc = main(
        ["simulate", "five_bar_thesis", str(files["heavy"]), "--step", "1e-2", "--out", str(out)]
    )
    assert rc == 0 and "sim.json" in capsys.readouterr().out
    rec = read_record(out)
    assert rec["kind"] == "simulation" and rec["status"] == "ok" and rec["found"] is True
    assert rec["problem"]["robot"]["m2"] == 2.0  # the planned robot, from the plan's record
    assert rec["columns"] == list(read_csv(out)) and rec["samples"] == len(read_csv(out)["t"])
    assert rec["duration"] == pytest.approx(2.0) and rec["solver"]["crossings"] == 1


# ------------------------------------------------- outputs: all or none, the CSV's hash


@pytest.fixture(scope="module")
def run(five_bar_problem, files):
    r = simulate(five_bar_problem, files["polynomial"], step=1e-2)
    assert r.ok
    return r


def test_sim_outputs_are_written_all_or_none(run, tmp_path, monkeypatch):
    import hashlib
    import os

    from crossing.record import read_record

    out, png = tmp_path / "sim.csv", tmp_path / "sim.png"
    rec = run.write(out, ["robot.m2=1.41"], plot=png)
    assert rec == tmp_path / "sim.json" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    record = read_record(out)
    assert record["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    assert record["overrides"] == ["robot.m2=1.41"]
    assert sorted(os.listdir(tmp_path)) == ["sim.csv", "sim.json", "sim.png"]  # no temporary
    before = {p: p.read_bytes() for p in (out, rec, png)}

    # the record's target is a symbolic link: refused, the CSV is not replaced
    rec.unlink()
    (tmp_path / "elsewhere.json").write_text("{}")
    rec.symlink_to(tmp_path / "elsewhere.json")
    out.write_bytes(b"older")
    with pytest.raises(CrossingError, match="symbolic link") as e:
        run.write(out)
    assert e.value.data["path"] == str(rec)
    assert out.read_bytes() == b"older" and png.read_bytes() == before[png]
    assert (tmp_path / "elsewhere.json").read_text() == "{}"
    rec.unlink()

    # the plot cannot be drawn: neither the CSV nor its record is written
    import crossing.sim.plot as sim_plot

    def broken(*a, **k):
        raise RuntimeError("no figure")

    monkeypatch.setattr(sim_plot, "render_simulation", broken)
    fresh = tmp_path / "fresh.csv"
    with pytest.raises(RuntimeError):
        run.write(fresh, plot=tmp_path / "fresh.png")
    assert not fresh.exists() and not fresh.with_suffix(".json").exists()

    # an input of the command is refused as a target
    with pytest.raises(CrossingError, match="also an input"):
        run.write(out, inputs=[out])


def test_cli_plot_failure_writes_no_csv(files, tmp_path, capsys, monkeypatch):
    import crossing.sim.plot as sim_plot

    def broken(*a, **k):
        raise CrossingError("plot: cannot draw", argument="plot")

    monkeypatch.setattr(sim_plot, "render_simulation", broken)
    out, png = tmp_path / "s.csv", tmp_path / "s.png"
    argv = ["simulate", "five_bar_thesis", str(files["polynomial"]), "--step", "1e-2"]
    rc = main([*argv, "--out", str(out), "--plot", str(png)])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot draw" in err and "Traceback" not in err
    assert not out.exists() and not out.with_suffix(".json").exists() and not png.exists()


def test_csv_edited_after_planning_is_refused(five_bar_problem, tmp_path, capsys):
    import hashlib

    planned = tmp_path / "p.csv"
    assert main(["plan", "five_bar_thesis", "--method", "polynomial", "--out", str(planned)]) == 0
    capsys.readouterr()
    rec = json.loads(planned.with_suffix(".json").read_text())
    assert rec["csv_sha256"] == hashlib.sha256(planned.read_bytes()).hexdigest()
    r = simulate(five_bar_problem, planned, step=1e-2)  # as planned: the hash matches
    assert r.ok and not r.warnings

    # the same numbers and a blank line appended: other bytes, no longer the record's CSV
    edited = tmp_path / "e.csv"
    _rewrite(planned, edited, lambda c: c)
    edited.write_text(edited.read_text() + "\n")
    shutil.copy(planned.with_suffix(".json"), edited.with_suffix(".json"))
    with pytest.raises(TrajectoryFileError, match="changed after planning") as e:
        simulate(five_bar_problem, edited, step=1e-2)
    assert e.value.data["key"] == "csv_sha256" and e.value.data["expected"] == rec["csv_sha256"]
    assert "re-plan, or delete" in str(e.value) and str(edited.with_suffix(".json")) in str(e.value)
    out = tmp_path / "sim.csv"
    rc = main(["simulate", "five_bar_thesis", str(edited), "--step", "1e-2", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "changed after planning" in err
    assert not out.exists()

    # the fix the message gives: without the record it is simulated (with a warning)
    edited.with_suffix(".json").unlink()
    r = simulate(five_bar_problem, edited, step=1e-2)
    assert r.ok and any("no record" in w for w in r.warnings)

    # a record whose csv_sha256 is not a string is refused too
    bad = dict(rec, csv_sha256=12)
    shutil.copy(planned, tmp_path / "b.csv")
    (tmp_path / "b.json").write_text(json.dumps(bad))
    with pytest.raises(TrajectoryFileError, match="csv_sha256 is not"):
        simulate(five_bar_problem, tmp_path / "b.csv", step=1e-2)


def test_model_file_robot_plans_and_simulates_from_a_relative_toml(tmp_path, capsys, monkeypatch):
    """A problem given by a relative TOML path (the model file relative to it): the record
    names the model file absolutely, so the simulated robot is the planned one."""
    from pathlib import Path

    from crossing.record import read_record

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)
    toml = "problems/three_rrr_line.toml"
    out = tmp_path / "r.csv"
    assert main(["plan", toml, "--out", str(out)]) == 0
    model = read_record(out)["problem"]["robot"]["model"]
    assert Path(model).is_absolute() and Path(model).samefile(root / "robots/models/three_rrr.xml")
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)  # and from another folder, with the TOML given absolutely
    argv = ["simulate", str(root / toml), str(out), "--controller", "computed-torque"]
    rc = main([*argv, "--step", "1e-2"])
    text = capsys.readouterr().out
    assert rc == 0 and "status          ok" in text
    assert "as planned (Type 2 crossings: 1, planned 1)" in text


def test_status_line_says_what_the_plan_was(five_bar_problem, tmp_path, capsys):
    """A crossing_violated plan (the quintic) that the robot follows: the status line says
    the run follows the plan AND that the plan's own status is crossing_violated."""
    q = tmp_path / "quintic.csv"
    assert main(["plan", "five_bar_thesis", "--method", "quintic", "--out", str(q)]) in (0, 1)
    capsys.readouterr()
    r = simulate(five_bar_problem, q, step=1e-2)
    assert r.plan_status == ("quintic", "crossing_violated")
    line = r.summary()[1]
    assert line.startswith("status          ok: follows the plan")
    assert "plan: quintic, status crossing_violated (the plan itself is not ok" in line
    rc = main(["simulate", "five_bar_thesis", str(q), "--step", "1e-2"])
    assert rc == 0 and "plan: quintic, status crossing_violated" in capsys.readouterr().out
    bare = simulate(five_bar_problem, write_csv_copy(q, tmp_path / "bare.csv"), step=1e-2)
    assert bare.plan_status == (None, None)
    assert "plan status unknown (no record beside the CSV)" in bare.summary()[1]


def write_csv_copy(src, dst):
    shutil.copy(src, dst)  # the CSV without its record
    return dst


def test_simulate_takes_the_problem_from_the_record(files, tmp_path, capsys):
    """``crossing simulate TRAJ.csv``: PROBLEM left out when the record beside the CSV
    names it (the old form ``simulate PROBLEM TRAJ.csv`` still works, same result)."""
    rc = main(["simulate", str(files["heavy"]), "--step", "1e-2"])
    alone = capsys.readouterr()
    assert rc == 0, alone.err
    rc_old = main(["simulate", "five_bar_thesis", str(files["heavy"]), "--step", "1e-2"])
    both = capsys.readouterr()
    assert rc_old == 0
    pick = [line for line in alone.out.splitlines() if line.startswith("task error")]
    assert pick and pick == [x for x in both.out.splitlines() if x.startswith("task error")]
    assert main(["simulate", str(files["heavy_bare"])]) == 2
    err = capsys.readouterr().err
    assert "no PROBLEM given and no record naming one" in err
    assert f"crossing simulate PROBLEM {files['heavy_bare']}" in err
    rec = json.loads(files["heavy"].with_suffix(".json").read_text())
    rec["problem"]["robot"]["module"] = "os:system"
    code = tmp_path / "code.csv"
    shutil.copy(files["heavy"], code)
    code.with_suffix(".json").write_text(json.dumps(rec))
    assert main(["simulate", str(code)]) == 2
    assert "a record alone never runs code" in capsys.readouterr().err
