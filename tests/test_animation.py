"""crossing.animation / ``crossing animate``: every shipped problem, simulations, misuse.

The reference for what is drawn is numeric Pinocchio (``pin.forwardKinematics`` and
``pin.updateFramePlacements`` on a fresh ``Data``), independent of the animation's own
placements: every drawn segment joins two placements of the model, has the length of the
3-D segment between them, and the drawn configuration puts the task frame on the CSV's
pose with every closure closed. Frame counts are read back from the file with Pillow.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from PIL import Image

import crossing
from crossing import task_kinds
from crossing.animation import animate
from crossing.errors import CrossingError, TrajectoryFileError
from problems import REGISTRY

ROOT = Path(__file__).resolve().parent.parent
FRAMES = 5
DPI = 24


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """name -> (problem, mechanism, CSV path, columns) of a short plan of every problem."""
    folder = tmp_path_factory.mktemp("plans")
    out = {}
    for name in sorted(REGISTRY):
        problem = crossing.load_problem(name, ["plan.samples=41"])
        sol = crossing.plan(problem)
        assert sol.found, (name, sol.status, sol.message)
        path = folder / f"{name}.csv"
        crossing.write_csv(sol.trajectory, path)
        out[name] = (problem, crossing.build_mechanism(problem), path, crossing.read_csv(path))
    return out


def _reference(model, q):
    """(joint origins, frame origins, frame rotations) by numeric Pinocchio at ``q``."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    joints = np.array([M.translation.copy() for M in data.oMi])
    frames = np.array([f.translation.copy() for f in data.oMf])
    rots = [f.rotation.copy() for f in data.oMf]
    return joints, frames, rots


def _gif_frames(path) -> int:
    with Image.open(path) as im:
        return im.n_frames


def _check_drawn(mech, anim, cols, k):
    """The drawn segments of frame ``k`` against numeric Pinocchio at its configuration."""
    model = mech.model
    q = anim.q[k]
    joints, frames, rots = _reference(model, q)
    # the drawn configuration is the CSV's pose, assembled
    i = anim.indices[k]
    for task in mech.tasks:
        fid = model.getFrameId(task.frame)
        want = cols[task.name][i]
        if task_kinds.is_rotation(task.kind):
            got = task_kinds.rpy_angle(rots[fid], task_kinds.index(task.kind), np.arctan2, np.sqrt)
            assert abs((got - want + np.pi) % (2 * np.pi) - np.pi) < 1e-7, task.name
        else:
            got = frames[fid][task_kinds.index(task.kind)]
            assert abs(got - want) < 1e-7, task.name
    for c in mech.closures:
        a, b = model.getFrameId(c.frame_a), model.getFrameId(c.frame_b)
        for axis in c.axes:
            j = "xyz".index(axis)
            assert abs(frames[a][j] - frames[b][j]) < 1e-7, c.name
    points = np.vstack([joints, frames])
    drawn = anim.drawn[k]  # (S, 2, d)
    assert drawn.shape[0] == len(anim.scene.segments) > 0
    if anim.plane is not None:
        plane = anim.plane
        assert np.allclose(plane.T @ plane, np.eye(2), atol=1e-12)
        normal = np.cross(plane[:, 0], plane[:, 1])
        off = points @ normal  # every placement in one plane: the projection keeps lengths
        assert np.ptp(off) < 1e-7
        ref = points @ plane
    else:
        ref = points
    for seg in drawn:
        ends = []
        for end in seg:
            dist = np.linalg.norm(ref - end, axis=1)
            j = int(np.argmin(dist))
            assert dist[j] < 1e-9, (end, ref[j])
            ends.append(points[j])
        # the drawn length is that of the 3-D segment between the two placements
        assert abs(np.linalg.norm(seg[1] - seg[0]) - np.linalg.norm(ends[1] - ends[0])) < 1e-9
    drawn_pts = drawn.reshape(-1, drawn.shape[-1])
    # the bodies reach the closures and the platform: their frames end segments
    ends = [model.getFrameId(t.frame) for t in mech.tasks]
    ends += [model.getFrameId(f) for c in mech.closures for f in (c.frame_a, c.frame_b)]
    for fid in ends:
        p = frames[fid] @ anim.plane if anim.plane is not None else frames[fid]
        assert np.min(np.linalg.norm(drawn_pts - p, axis=1)) < 1e-9, model.frames[fid].name
    # every joint of a body with mass is an end of some segment
    for j in range(1, model.njoints):
        if model.inertias[j].mass > 0 and any(
            model.parents[c] == j for c in range(1, model.njoints)
        ):
            p = joints[j] @ anim.plane if anim.plane is not None else joints[j]
            assert np.min(np.linalg.norm(drawn_pts - p, axis=1)) < 1e-9, model.names[j]


SPATIAL = ("paminsa", "delta", "three_rps")  # problem-name prefixes of the spatial robots


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_problem_animates_from_the_model(plans, tmp_path, name):
    problem, mech, csv, cols = plans[name]
    out = tmp_path / "a.gif"
    seen = []
    anim = animate(
        problem, csv, out, frames=FRAMES, dpi=DPI, progress=lambda d, n: seen.append((d, n))
    )
    assert out.is_file() and anim.path == out
    assert _gif_frames(out) == FRAMES == anim.frames
    assert seen[-1] == (FRAMES, FRAMES) and len(seen) == FRAMES
    assert np.all(np.diff(anim.indices) > 0)
    for k in (0, FRAMES // 2, FRAMES - 1):
        _check_drawn(mech, anim, cols, k)
    # planar robots in their plane, the spatial ones (PAMINSA, Delta, 3-RPS) in 3-D
    assert (anim.plane is not None) == _planar(mech, anim)
    assert (anim.plane is None) == name.startswith(SPATIAL)


def _planar(mech, anim) -> bool:
    pts = np.vstack([np.vstack(_reference(mech.model, q)[:2]) for q in anim.q])
    pts = pts - pts.mean(axis=0)
    sv = np.linalg.svd(pts, compute_uv=False)
    return sv[-1] < 1e-6 * sv[0]


def test_crossing_frame_and_uncontrollable_motion(plans, tmp_path):
    """A frame at the crossing; the twist is the platform's velocity along [Jc; S]'s null."""
    problem, mech, csv, cols = plans["five_bar_thesis"]
    anim = animate(problem, csv, tmp_path / "a.gif", frames=FRAMES, dpi=DPI)
    z = cols["type2"]
    k = int(np.argmin(np.abs(z)))
    assert abs(anim.crossing_time - cols["t"][k]) < 1e-12
    assert cols["t"][k] in anim.times
    # independent: the closure Jacobian with the actuators locked, by finite differences
    i = anim.indices[list(anim.times).index(cols["t"][k])]
    q = anim.q[list(anim.indices).index(i)]
    model = mech.model
    a, b = model.getFrameId("C_left"), model.getFrameId("C_right")

    def closure(qq):
        _, frames, _ = _reference(model, qq)
        return (frames[a] - frames[b])[:2]

    h = 1e-7
    J = np.column_stack(
        [(closure(q + h * e) - closure(q - h * e)) / (2 * h) for e in np.eye(model.nv)]
    )
    S = np.zeros((2, model.nv))
    for r, name in enumerate(mech.actuated):
        S[r, model.joints[model.getJointId(name)].idx_v] = 1.0
    n = np.linalg.svd(np.vstack([J, S]))[2][-1]
    _, f0, _ = _reference(model, q)
    _, f1, _ = _reference(model, q + 1e-6 * n)
    v = (f1[a] - f0[a]) / 1e-6
    lin = anim.twist[:3]
    cos = abs(v @ lin) / (np.linalg.norm(v) * np.linalg.norm(lin))
    assert cos > 1 - 1e-4
    assert len(anim.locus) > 10  # the locus traced by crossing.plotting.locus_curve


@pytest.fixture(scope="module")
def simulation(plans, tmp_path_factory):
    from crossing.sim import simulate

    problem, mech, csv, cols = plans["five_bar_thesis"]
    res = simulate(problem, csv, step=2e-3)
    path = tmp_path_factory.mktemp("sim") / "sim.csv"
    res.write(path)
    return path


def test_simulation_over_its_plan(plans, simulation, tmp_path):
    problem, mech, csv, cols = plans["five_bar_thesis"]
    sim_cols = crossing.read_csv(simulation)
    anim = animate(problem, simulation, tmp_path / "s.gif", plan=csv, frames=FRAMES, dpi=DPI)
    assert _gif_frames(tmp_path / "s.gif") == FRAMES
    assert anim.plan_q is not None and not anim.warnings
    for k in (0, FRAMES - 1):
        _check_drawn(mech, anim, sim_cols, k)
        # the ghost is the plan's pose nearest in time, by numeric Pinocchio
        j = int(np.argmin(np.abs(cols["t"] - anim.times[k])))
        _, frames, _ = _reference(mech.model, anim.plan_q[k])
        fid = mech.model.getFrameId("C_left")
        assert np.allclose(frames[fid][:2], [cols["x"][j], cols["y"][j]], atol=1e-7)
    alone = animate(problem, simulation, tmp_path / "s2.gif", frames=FRAMES, dpi=DPI)
    assert alone.plan_q is None and "--plan" in alone.warnings[0]


def test_misuse(plans, tmp_path):
    problem, mech, csv, cols = plans["five_bar_thesis"]
    with pytest.raises(CrossingError, match="unsupported animation format 'png'"):
        animate(problem, csv, tmp_path / "a.png")
    with pytest.raises(TrajectoryFileError, match="cannot read trajectory"):
        animate(problem, tmp_path / "missing.csv", tmp_path / "a.gif")
    other = plans["paminsa_thesis"][2]
    with pytest.raises(TrajectoryFileError, match="not of this robot"):
        animate(problem, other, tmp_path / "a.gif")
    with pytest.raises(CrossingError, match="is a directory"):
        animate(problem, csv, tmp_path)
    (tmp_path / "d.gif").mkdir()
    with pytest.raises(CrossingError, match="is a directory"):
        animate(problem, csv, tmp_path / "d.gif")
    with pytest.raises(CrossingError, match="has 41 samples; give at most 41"):
        animate(problem, csv, tmp_path / "a.gif", frames=42)
    short = animate(problem, csv, tmp_path / "all.gif", dpi=DPI)  # default: every sample
    assert short.frames == 41 == _gif_frames(tmp_path / "all.gif")
    (tmp_path / "all.gif").unlink()
    with pytest.raises(CrossingError, match="frames 1"):
        animate(problem, csv, tmp_path / "a.gif", frames=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.gif"]  # nothing written


def test_mp4_without_ffmpeg_names_the_fix(plans, tmp_path, monkeypatch):
    import shutil

    problem, _, csv, _ = plans["five_bar_thesis"]
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(CrossingError, match="needs the ffmpeg program.*install it"):
        animate(problem, csv, tmp_path / "a.mp4")


def test_interrupt_leaves_no_file(plans, tmp_path):
    problem, _, csv, _ = plans["five_bar_thesis"]

    def stop(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animate(problem, csv, tmp_path / "a.gif", frames=FRAMES, dpi=DPI, progress=stop)
    assert list(tmp_path.iterdir()) == []


def _cli(capsys, *argv):
    from crossing.cli import main

    code = main(list(argv))
    got = capsys.readouterr()
    return code, got.out, got.err


def test_cli(plans, tmp_path, capsys):
    _, _, csv, _ = plans["five_bar_thesis"]
    out = tmp_path / "c.gif"
    code, stdout, err = _cli(
        capsys, "animate", "five_bar_thesis", str(csv), "--out", str(out), "--frames", "4"
    )
    assert code == 0, err
    assert _gif_frames(out) == 4
    assert "crossing: animate 4/4 frames" in err and "wrote" in stdout
    code, _, err = _cli(
        capsys, "animate", "five_bar_thesis", str(csv), "--out", str(tmp_path / "c.txt")
    )
    assert code == 2 and "unsupported animation format" in err
    assert len(err.strip().splitlines()) == 1
    code, _, err = _cli(capsys, "animate", "five_bar_thesis", str(csv), "--out", str(csv))
    assert code == 2 and "also an input" in err
    code, _, err = _cli(
        capsys, "animate", "five_bar_thesis", str(csv), "--out", str(out), "--frames", "0"
    )
    assert code == 2 and "--frames 0" in err


def test_other_verbs_do_not_import_matplotlib():
    code = (
        "import sys; from crossing.cli import main; main(['problems']); "
        "print('MPL', 'matplotlib' in sys.modules)"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )
    assert "MPL False" in r.stdout, r.stdout + r.stderr


def test_spatial_mechanism_with_a_ball_joint(tmp_path):
    """A hand-built RSSR (ball joints: nq != nv, one roll task): 3-D view, segments from
    numeric Pinocchio, no locus or crossing (one task coordinate, no sign change)."""
    from mechanism_models import rssr

    from crossing.trajectory import csv_columns

    mech, q0 = rssr()
    t = np.linspace(0.0, 1.0, 21)
    roll0 = float(mech.evaluate(q0).task[0])
    cols = {c: np.zeros_like(t) for c in csv_columns(mech.task_names, mech.actuator_names)}
    cols["t"] = t
    cols["roll"] = roll0 + 0.2 * t
    cols["type2"] = np.ones_like(t)
    anim = animate(mech, cols, tmp_path / "r.gif", frames=FRAMES, dpi=DPI)
    assert _gif_frames(tmp_path / "r.gif") == FRAMES
    assert anim.plane is None and anim.crossing_time is None and len(anim.locus) == 0
    for k in (0, FRAMES - 1):
        _check_drawn(mech, anim, cols, k)
