"""Animations of a planned or simulated motion, the mechanism drawn from its Pinocchio model.

:func:`animate` writes a GIF (matplotlib's ``PillowWriter``) or an MP4 (``FFMpegWriter``,
when ffmpeg is installed) of a trajectory CSV:

- the mechanism at each frame, drawn from the model and nothing robot-specific: every
  body is a set of segments from its joint's origin to the origins of its child joints
  and of its frames (closure ends, task frames, a URDF's links under fixed joints, each
  from the frame it hangs from on the same body), placed by numeric
  Pinocchio forward kinematics at the joint positions solved on the closure at the
  CSV's task poses (:func:`crossing._poses.path_poses`); bodies of zero mass hanging
  from the world through massless bodies only (the coordinates of a floating
  platform) are not drawn; base joints are triangles; the two frames of each closure
  are drawn as the coincident points they are (circle and cross); the frame of the
  first task coordinate (the platform or end-effector) is highlighted;
- the Type 2 locus through the crossing (:func:`crossing.plotting.locus_curve`, the
  other task coordinates held at the crossing), where the first two task coordinates
  are positions of one frame (the platform's path plane);
- the uncontrollable platform motion at the crossing instant: the velocity of the
  platform frame's origin along the joint motion ``n`` of
  :func:`crossing.singularity.uncontrollable_motion` (an arrow, unit length in the
  picture);
- a bar per actuator of its effort (scaled by its peak over the motion) and the Type 2
  indicator against time with the current instant.

Planar mechanisms (every drawn point in one plane, found by principal components of
the points over the frames) are drawn in their plane; others in a 3-D view
(``mpl_toolkits.mplot3d``). A simulation CSV (``crossing simulate``) is drawn over its
plan (``plan=``), the plan as a grey ghost, so that a run that leaves the plan or ends
in the other assembly mode is seen at once. Matplotlib is imported when an animation
is made, never on ``import crossing``.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crossing.errors import CrossingError

__all__ = [
    "Animation",
    "DEFAULT_DPI",
    "DEFAULT_FPS",
    "DEFAULT_FRAMES",
    "FORMATS",
    "Scene",
    "animate",
    "animation_format",
    "scene_of",
]

FORMATS = ("gif", "mp4")
"""Animation formats (the output file's extension): GIF (Pillow, always there), MP4
(needs the ``ffmpeg`` program on the PATH)."""

DEFAULT_FRAMES = 60
"""Frames of an animation unless told [-]."""
DEFAULT_FPS = 20.0
"""Frames per second unless told [1/s] (60 frames: a 3 s loop)."""
DEFAULT_DPI = 80
"""Resolution of the frames [dots per inch] (a 9 x 4.5 in figure: 720 x 360 pixels)."""

PLANAR_TOLERANCE = 1e-6
"""Largest spread of the drawn points off their best plane, relative to their extent,
for a mechanism to be drawn in its plane [-]."""


@dataclass(frozen=True)
class Scene:
    """What is drawn of a model, independent of the configuration.

    Attributes:
        segments: pairs of points, each ``("joint", joint id)`` or ``("frame", frame id)``.
        bodies: (len(segments),) the joint id of the body each segment belongs to.
        base: joint ids of the joints whose parent is the world (drawn as triangles).
        closures: ``(frame id a, frame id b)`` of each closure.
        platform: frame id of the first task coordinate's frame.
        actuated_bodies: joint ids of the actuated joints.
    """

    segments: tuple[tuple[tuple[str, int], tuple[str, int]], ...]
    bodies: tuple[int, ...]
    base: tuple[int, ...]
    closures: tuple[tuple[int, int], ...]
    platform: int
    actuated_bodies: tuple[int, ...]


@dataclass
class Animation:
    """An animation as made by :func:`animate` (what was drawn, for checks and reports).

    Attributes:
        path: the file written, or None.
        format: ``"gif"`` or ``"mp4"``.
        fps: frames per second [1/s].
        times: (F,) time of each frame [s] (samples of the CSV).
        indices: (F,) sample index of each frame in the CSV.
        q: (F, nq) joint positions drawn at each frame [rad or m].
        plan_q: (F, nq) joint positions of the ghost plan at each frame, or None.
        plane: (3, 2) orthonormal world vectors of the drawing plane (a point p is drawn
            at ``p @ plane``), or None for a 3-D view.
        drawn: per frame, (S, 2, d) the segment end points read back from the drawn
            artists (d = 2 in the plane, 3 in 3-D) [m].
        scene: what is drawn (:class:`Scene`).
        crossing_time: time of the frame at the crossing [s], or None (no crossing).
        twist: (6,) world velocity [linear [m]; angular [rad]] of the platform frame
            along the uncontrollable joint motion ``n`` at the crossing (scaled as ``n``:
            ``|t_s| = 1``), or None.
        t_s: (nt,) the uncontrollable platform twist in task coordinates, or None.
        locus: (M, 3) world points of the Type 2 locus drawn (may be empty).
        warnings: lines for the caller.
        seconds: wall time of the drawing and encoding [s].
    """

    path: Path | None
    format: str
    fps: float
    times: np.ndarray
    indices: np.ndarray
    q: np.ndarray
    plan_q: np.ndarray | None
    plane: np.ndarray | None
    drawn: list[np.ndarray]
    scene: Scene
    crossing_time: float | None
    twist: np.ndarray | None
    t_s: np.ndarray | None
    locus: np.ndarray
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def frames(self) -> int:
        """Number of frames [-]."""
        return len(self.times)


def animation_format(path: str | os.PathLike[str]) -> str:
    """The format of an animation file from its extension (``gif`` or ``mp4``).

    Raises:
        CrossingError: another extension, or ``mp4`` without ffmpeg (the message says
            how to install it).
    """
    text = os.fspath(path)
    fmt = os.path.splitext(text)[1].lower().lstrip(".")
    if fmt not in FORMATS:
        raise CrossingError(
            f"{text}: unsupported animation format {fmt or '(no extension)'!r}; give a .gif "
            "(or an .mp4 where ffmpeg is installed)",
            path=text,
        )
    if fmt == "mp4":
        import shutil

        if shutil.which("ffmpeg") is None:
            raise CrossingError(
                f"{text}: writing .mp4 needs the ffmpeg program, not found on the PATH; "
                "install it (apt-get install ffmpeg, brew install ffmpeg or conda install "
                "ffmpeg) or write a .gif",
                path=text,
            )
    return fmt


def scene_of(mech) -> Scene:
    """The segments, base joints, closures and platform frame of ``mech``'s model."""
    from crossing import _pin

    m = mech.model
    parents = list(m.parents)
    virtual = {0}
    for j in range(1, m.njoints):  # massless bodies hanging from the world: coordinates
        if parents[j] in virtual and m.inertias[j].mass == 0.0:
            virtual.add(j)
    segments, bodies = [], []
    for j in range(1, m.njoints):
        if j in virtual:
            continue
        for c in range(1, m.njoints):
            if parents[c] == j:
                segments.append((("joint", j), ("joint", c)))
                bodies.append(j)
        for fid, frame in enumerate(m.frames):
            if frame.parentJoint != j or str(frame.type).endswith(".JOINT"):
                continue
            # from the frame it hangs from on the same body (a URDF link under its fixed
            # joint), else from the joint's origin; no segment of zero length
            start, origin = ("joint", j), np.zeros(3)
            up = frame.parentFrame
            if 0 < up < len(m.frames) and up != fid:
                parent = m.frames[up]
                if parent.parentJoint == j and not str(parent.type).endswith(".JOINT"):
                    start, origin = ("frame", up), np.asarray(parent.placement.translation)
            if np.linalg.norm(np.asarray(frame.placement.translation) - origin) > 1e-12:
                segments.append((start, ("frame", fid)))
                bodies.append(j)
    base = tuple(j for j in range(1, m.njoints) if parents[j] == 0 and j not in virtual)
    closures = tuple(
        (_pin.frame_id(m, c.frame_a), _pin.frame_id(m, c.frame_b)) for c in mech.closures
    )
    return Scene(
        segments=tuple(segments),
        bodies=tuple(bodies),
        base=base,
        closures=closures,
        platform=_pin.frame_id(m, mech.tasks[0].frame),
        actuated_bodies=tuple(_pin.joint_id(m, a) for a in mech.actuated),
    )


def _placements(mech, data, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(joint origins (njoints, 3), frame origins (nframes, 3)) [m] at ``q`` (numeric)."""
    from crossing import _pin

    _pin.kinematics(mech.model, data, q)
    joints = np.array([M.translation for M in data.oMi])
    frames = np.array([_pin.frame_pose(data, f)[0] for f in range(len(mech.model.frames))])
    return joints, frames


def _point(ref: tuple[str, int], joints: np.ndarray, frames: np.ndarray) -> np.ndarray:
    return joints[ref[1]] if ref[0] == "joint" else frames[ref[1]]


def _plane(points: np.ndarray, gravity: np.ndarray) -> np.ndarray | None:
    """(3, 2) basis of the plane of ``points`` (N, 3), or None when they are not planar.

    Principal components; the picture's up is against gravity where gravity lies in the
    plane, else world y, else z; its right makes (right, up, normal) right-handed with the
    normal pointing to the world's +z (+x, +y) side.
    """
    P = points - points.mean(axis=0)
    _, sv, Vt = np.linalg.svd(P, full_matrices=False)
    if sv[0] == 0.0 or sv[-1] > PLANAR_TOLERANCE * sv[0]:
        return None
    normal = Vt[2]
    k = int(np.argmax(np.abs(normal)))
    if normal[k] < 0:
        normal = -normal
    up = None
    for cand in (-np.asarray(gravity, float), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])):
        u = cand - (cand @ normal) * normal
        if np.linalg.norm(u) > 0.1 * max(np.linalg.norm(cand), 1e-300):
            up = u / np.linalg.norm(u)
            break
    if up is None:  # pragma: no cover - three candidates cannot all be normal to a plane
        up = Vt[1]
    right = np.cross(up, normal)
    return np.column_stack([right, up])


@dataclass
class _Motion:
    """A CSV's motion solved on the closure at every sample."""

    t: np.ndarray
    x: np.ndarray
    tau: np.ndarray
    type2: np.ndarray
    q: np.ndarray
    source: str
    simulation: bool


def _columns(mech, trajectory) -> tuple[dict[str, np.ndarray], str]:
    """``({column: (N,) array}, source)`` of a CSV path, column mapping or Trajectory.

    Raises:
        TrajectoryFileError: unreadable or malformed CSV, columns missing for ``mech`` or
            of another robot (the message names them and the robot).
    """
    from collections.abc import Mapping

    from crossing.errors import TrajectoryFileError
    from crossing.trajectory import csv_columns, read_csv

    if isinstance(trajectory, str | os.PathLike):
        source = os.fspath(trajectory)
        cols = read_csv(source)
    elif isinstance(trajectory, Mapping):
        source = "trajectory"
        cols = {str(k): np.asarray(v, float) for k, v in trajectory.items()}
    elif callable(getattr(trajectory, "table", None)):
        source = "trajectory"
        names, values = trajectory.table()
        cols = {n: np.asarray(values[:, i], float) for i, n in enumerate(names)}
    else:
        raise TrajectoryFileError(
            "trajectory: give a CSV path, a column mapping or a Trajectory, not "
            f"{type(trajectory).__name__}",
            argument="trajectory",
        )
    need = csv_columns(mech.task_names, mech.actuator_names)
    missing = [c for c in need if c not in cols]
    # ball joints' quaternion columns (written by plan and simulate, read back here)
    quats = set(csv_columns((), (), [b for b, _ in mech.ball_joints])) - set(need)
    foreign = [c for c in cols if c not in need and c not in quats and c != "err_task"]
    if missing or foreign:
        what = f"columns {', '.join(missing)} missing" if missing else ""
        if foreign:
            what += ("; " if what else "") + f"columns {', '.join(foreign)} not of this robot"
        raise TrajectoryFileError(
            f"{source}: {what} for robot {mech.name} (expected: {', '.join(need)}); give a "
            "CSV written by 'crossing plan' or 'crossing simulate' for this problem",
            missing=missing,
            foreign=foreign,
            path=source,
        )
    n = len(cols["t"])
    if n < 2 or any(len(np.atleast_1d(cols[c])) != n for c in need):
        raise TrajectoryFileError(
            f"{source}: needs at least two samples, every column of the same length",
            path=source,
        )
    if not all(np.all(np.isfinite(cols[c])) for c in need) or np.any(np.diff(cols["t"]) <= 0):
        raise TrajectoryFileError(
            f"{source}: values must be finite and times strictly increasing", path=source
        )
    return cols, source


def _motion(mech, trajectory) -> _Motion:
    """Read ``trajectory`` (CSV path, columns or Trajectory) and solve every sample's pose."""
    from crossing._poses import path_poses

    cols, source = _columns(mech, trajectory)
    t = np.asarray(cols["t"], float)
    x = np.column_stack([cols[n] for n in mech.task_names])
    kins = path_poses(
        mech, x, check_workspace=False, labels=lambda k: f"{source}: at t = {t[k]:.6g} s"
    )
    return _Motion(
        t=t,
        x=x,
        tau=np.column_stack([cols[f"tau_{a}"] for a in mech.actuator_names]),
        type2=np.asarray(cols["type2"], float),
        q=np.array([k.q for k in kins]),
        source=source,
        simulation="err_task" in cols,
    )


def _problem_of(source, trajectory, overrides: Sequence[str] = ()):
    """The problem ``source`` with the overrides of ``trajectory``'s record, then ``overrides``.

    As ``crossing simulate`` does (:func:`crossing.sim.model.load_for_record`, not imported
    here: the simulator's package costs a second of start-up): the record's ``--set``
    overrides first, the caller's after; if the record's do not apply to ``source``
    (another problem), the caller's alone.
    """
    from crossing.problem import load_problem
    from crossing.record import read_record

    record = read_record(trajectory) if isinstance(trajectory, str | os.PathLike) else None
    planned = record.get("overrides") if record else None
    if isinstance(planned, list) and planned and all(isinstance(o, str) for o in planned):
        try:
            return load_problem(source, [*planned, *overrides])
        except CrossingError:
            pass
    return load_problem(source, list(overrides))


def _crossing(mech, motion: _Motion):
    """(sample index, pose (nt,), KinematicState) at the first sign change of type2, or None."""
    from crossing.kinematics import solve_pose

    z = motion.type2
    ks = np.where(np.sign(z[:-1]) * np.sign(z[1:]) <= 0)[0]
    ks = [k for k in ks if z[k] != 0 or z[k + 1] != 0]
    if not ks:
        return None
    k = int(ks[0])
    lam = 0.0 if z[k] == z[k + 1] else float(z[k] / (z[k] - z[k + 1]))
    pose = motion.x[k] + lam * (motion.x[k + 1] - motion.x[k])
    idx = k if lam <= 0.5 else k + 1
    kin = solve_pose(mech, pose, motion.q[idx], check_workspace=False)
    return idx, pose, kin


def _frame_indices(n: int, frames: int, crossing: int | None) -> np.ndarray:
    """``frames`` increasing sample indices spread over ``n`` samples, the crossing's in."""
    idx = np.round(np.linspace(0, n - 1, frames)).astype(int)
    if crossing is not None and crossing not in idx:
        idx[int(np.argmin(np.abs(idx - crossing)))] = crossing
    return idx


def _check_count(name: str, value: object, kind: type, low: float) -> Any:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and kind is int:
        ok = float(value).is_integer()
    if not ok or not np.isfinite(value) or value < low:
        raise CrossingError(
            f"{name} {value!r}: give a {'whole ' if kind is int else ''}number >= {low:g}",
            argument=name,
        )
    return kind(value)


def animate(
    problem,
    trajectory,
    out: str | os.PathLike[str],
    *,
    plan=None,
    overrides: Sequence[str] = (),
    frames: int | None = None,
    fps: float = DEFAULT_FPS,
    dpi: int = DEFAULT_DPI,
    progress: Callable[[int, int], None] | None = None,
) -> Animation:
    """Write an animation of ``trajectory`` on ``problem``'s robot to ``out``.

    Args:
        problem: a :class:`crossing.problem.Problem`, a registered name or TOML file
            (loaded with the overrides of the CSV's record, when it has one), or a
            :class:`crossing.mechanism.ClosedLoopMechanism` built in Python.
        trajectory: a trajectory CSV (``crossing plan`` or ``crossing simulate``), its
            columns, or a :class:`crossing.trajectory.Trajectory`.
        out: the file to write, ``.gif`` or ``.mp4`` (written atomically, all or
            nothing: :func:`crossing.files.write_outputs`).
        plan: the plan of a simulated ``trajectory`` (same forms), drawn as a ghost.
        overrides: ``KEY=VALUE`` strings applied to a ``problem`` given by name, after
            the record's.
        frames: number of frames (at most the CSV's samples; None: :data:`DEFAULT_FRAMES`
            or every sample of a shorter CSV) [-].
        fps: frames per second [1/s].
        dpi: resolution of the frames [dots per inch].
        progress: ``progress(done, total)`` after each frame (e.g. a line on stderr).

    Returns:
        The :class:`Animation` (what was drawn).

    Raises:
        CrossingError: unsupported format, ffmpeg missing for ``.mp4``, an output that
            cannot be written or that is an input, ``frames``/``fps``/``dpi`` not
            positive, more frames than samples.
        TrajectoryFileError: a CSV missing, malformed, or of another robot.
        UnreachablePoseError: a sample of the CSV has no assembly on this robot.
    """
    from crossing import files
    from crossing.planning import build_mechanism

    inputs = [p for p in (trajectory, plan) if isinstance(p, str | os.PathLike)]
    files.check_target(out, inputs)
    fmt = animation_format(out)
    if frames is not None:
        frames = _check_count("frames", frames, int, 2)
    fps = _check_count("fps", fps, float, 1e-3)
    dpi = _check_count("dpi", dpi, int, 10)
    from crossing.mechanism import ClosedLoopMechanism

    if isinstance(problem, ClosedLoopMechanism):
        mech, title = problem, problem.name
    else:
        if isinstance(problem, str | os.PathLike):
            problem = _problem_of(problem, trajectory, overrides)
        mech, title = build_mechanism(problem), problem.name
    motion = _motion(mech, trajectory)
    ghost = _motion(mech, plan) if plan is not None else None
    warnings = []
    if motion.simulation and ghost is None:
        warnings.append(
            f"{motion.source} is a simulation drawn without its plan; give the planned CSV "
            "(--plan) to see the plan as a ghost"
        )
    n = len(motion.t)
    if frames is None:
        frames = min(DEFAULT_FRAMES, n)
    if frames > n:
        raise CrossingError(
            f"frames {frames}: {motion.source} has {n} samples; give at most {n} frames",
            argument="frames",
        )
    ref = ghost if ghost is not None else motion
    cross = _crossing(mech, ref)
    cross_idx = None
    if cross is not None:
        t_cross = ref.t[cross[0]]
        cross_idx = int(np.argmin(np.abs(motion.t - t_cross)))
    idx = _frame_indices(n, frames, cross_idx)
    plan_q = None
    plan_idx = None
    if ghost is not None:
        plan_idx = np.array([int(np.argmin(np.abs(ghost.t - motion.t[i]))) for i in idx], dtype=int)
        plan_q = ghost.q[plan_idx]
    t0 = time.perf_counter()
    from crossing import _pin

    scene = scene_of(mech)
    data = mech.model.createData()
    twist = t_s = cross_point = None
    if cross is not None:
        from crossing.singularity import uncontrollable_motion

        um = uncontrollable_motion(mech, cross[2])
        _pin.kinematics(mech.model, data, cross[2].q)
        twist = _pin.frame_jacobian(mech.model, data, scene.platform) @ um.n
        cross_point = _pin.frame_pose(data, scene.platform)[0]
        t_s = um.t_s
    locus = _locus_points(mech, ref, cross)
    with tempfile.TemporaryDirectory(prefix="crossing-animate-") as tmp:
        target = Path(tmp) / f"animation.{fmt}"
        drawn = _render(
            mech,
            scene,
            title,
            motion,
            idx,
            ghost,
            plan_idx,
            cross,
            cross_idx,
            cross_point,
            twist,
            t_s,
            locus,
            data,
            target,
            fmt,
            fps,
            dpi,
            progress,
        )
        content = target.read_bytes()
    written = files.write_outputs({out: content}, inputs)[0]
    return Animation(
        path=written,
        format=fmt,
        fps=fps,
        times=motion.t[idx],
        indices=idx,
        q=motion.q[idx],
        plan_q=plan_q,
        plane=drawn.plane,
        drawn=drawn.segments,
        scene=scene,
        crossing_time=None if cross_idx is None else float(motion.t[cross_idx]),
        twist=twist,
        t_s=t_s,
        locus=locus,
        warnings=warnings,
        seconds=time.perf_counter() - t0,
    )


def _locus_points(mech, motion: _Motion, cross) -> np.ndarray:
    """(M, 3) world points of the Type 2 locus through the crossing (may be empty).

    Traced by :func:`crossing.plotting.locus_curve` in the first two task coordinates;
    drawn where those are positions (kinds x, y, z) of one frame: the platform frame's
    origin at the crossing with those two world components replaced.
    """
    tasks = mech.tasks
    if cross is None or len(tasks) < 2:
        return np.zeros((0, 3))
    a, b = tasks[0], tasks[1]
    axes = {"x": 0, "y": 1, "z": 2}
    if a.frame != b.frame or a.kind not in axes or b.kind not in axes:
        return np.zeros((0, 3))
    from crossing.plotting import locus_curve

    x, y = motion.x[:, 0], motion.x[:, 1]
    pad = 0.6 * max(float(np.ptp(x)), float(np.ptp(y)), 0.05)
    _, pose, kin = cross
    try:
        curve = locus_curve(
            mech, pose, kin.q, (x.min() - pad, x.max() + pad), (y.min() - pad, y.max() + pad)
        )
    except (CrossingError, ValueError, ArithmeticError):
        return np.zeros((0, 3))
    from crossing import _pin

    data = mech.model.createData()
    _pin.kinematics(mech.model, data, kin.q)
    p0 = _pin.frame_pose(data, _pin.frame_id(mech.model, a.frame))[0]
    pts = np.tile(p0, (len(curve), 1))
    pts[:, axes[a.kind]] = curve[:, 0]
    pts[:, axes[b.kind]] = curve[:, 1]
    return pts


@dataclass
class _Drawn:
    plane: np.ndarray | None
    segments: list[np.ndarray]


def _render(
    mech,
    scene: Scene,
    title: str,
    motion: _Motion,
    idx: np.ndarray,
    ghost: _Motion | None,
    plan_idx: np.ndarray | None,
    cross,
    cross_idx: int | None,
    cross_point: np.ndarray | None,
    twist: np.ndarray | None,
    t_s: np.ndarray | None,
    locus: np.ndarray,
    data,
    target: Path,
    fmt: str,
    fps: float,
    dpi: int,
    progress: Callable[[int, int], None] | None,
) -> _Drawn:
    """Draw every frame and encode them to ``target``; what was drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation as mpl_animation

    poses = [_placements(mech, data, motion.q[i]) for i in idx]
    ghost_poses = (
        [_placements(mech, data, ghost.q[i]) for i in plan_idx] if ghost is not None else []
    )
    pts = [_point(r, J, F) for J, F in poses + ghost_poses for seg in scene.segments for r in seg]
    pts += [J[j] for J, _ in poses for j in scene.base]
    cloud = np.array(pts) if pts else np.zeros((1, 3))
    gravity = np.asarray(mech.model.gravity.linear, float)
    plane = _plane(cloud, gravity)

    def project(p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        return p @ plane if plane is not None else p

    fig = plt.figure(figsize=(9.0, 4.5), dpi=dpi)
    try:
        gs = fig.add_gridspec(2, 2, width_ratios=(1.35, 1.0), height_ratios=(1.0, 1.0))
        if plane is None:
            ax = fig.add_subplot(gs[:, 0], projection="3d")
        else:
            ax = fig.add_subplot(gs[:, 0])
        axb = fig.add_subplot(gs[0, 1])
        axt = fig.add_subplot(gs[1, 1])
        lines = _draw_static(ax, axb, axt, mech, scene, motion, ghost, cloud, project, plane)
        turning = any(t.kind == "rz" for t in mech.tasks)
        _draw_crossing(
            ax, axt, motion, cross_idx, cross_point, twist, t_s, locus, project, plane, turning
        )
        fig.suptitle(title, fontsize=10)
        fig.subplots_adjust(left=0.04, right=0.97, bottom=0.1, top=0.9, hspace=0.55, wspace=0.3)
        if fmt == "gif":
            writer = _blit_writer(mpl_animation.PillowWriter)(fps=fps)
        else:
            writer = _blit_writer(mpl_animation.FFMpegWriter)(fps=fps)
        segments = []
        dynamic = _dynamic(lines)
        writer.setup(fig, str(target), dpi)  # may round the size for the codec
        done = False
        try:
            background = _background(fig, dynamic)
            for f, i in enumerate(idx):
                segments.append(
                    _update(
                        lines, scene, poses[f], ghost_poses[f] if ghost_poses else None, project
                    )
                )
                _update_panels(lines, motion, ghost, i, plan_idx[f] if ghost else None, cross_idx)
                fig.canvas.restore_region(background)
                for a in dynamic:
                    fig.draw_artist(a)
                writer.grab_frame()
                if progress is not None:
                    progress(f + 1, len(idx))
            done = True
        finally:
            if done:
                writer.finish()
            else:  # interrupted or failed: no encoding, no ffmpeg left running
                writer.abort()
        return _Drawn(plane=plane, segments=segments)
    finally:
        plt.close(fig)


def _blit_writer(base: type) -> type:
    """A matplotlib movie writer that grabs the canvas as drawn (blitted), not redrawn.

    ``PillowWriter`` and ``FFMpegWriter`` grab a frame by saving the whole figure again
    (ticks, labels and legends laid out at each frame); here the still parts are drawn
    once (:func:`_background`) and each frame restores them and draws the moving artists
    only, then hands the canvas's pixels to the writer. A GIF's frames share one
    fast-octree palette (Pillow otherwise quantises each frame by median cut, most of
    the encoding time): flat colours, no flicker, a smaller file.
    """

    class BlitWriter(base):
        def grab_frame(self, **savefig_kwargs) -> None:
            from PIL import Image

            canvas = self.fig.canvas
            w, h = canvas.get_width_height()
            rgba = bytes(canvas.buffer_rgba())
            if hasattr(self, "_frames"):  # PillowWriter: its list of frames
                self._frames.append(Image.frombytes("RGB", (w, h), rgba, "raw", "RGBX"))
            else:  # FFMpegWriter: raw RGBA frames on ffmpeg's standard input
                self._proc.stdin.write(rgba)

        def abort(self) -> None:
            """Drop the frames; stop ffmpeg if it runs (nothing is encoded)."""
            self._frames = []
            proc = getattr(self, "_proc", None)
            if proc is not None:
                proc.kill()
                proc.communicate()

        def finish(self) -> None:
            frames = getattr(self, "_frames", None)
            if frames:
                from PIL import Image

                picks = [frames[0], frames[len(frames) // 2], frames[-1]]
                w, h = picks[0].size
                sheet = Image.new("RGB", (w, h * len(picks)))
                for k, f in enumerate(picks):
                    sheet.paste(f, (0, k * h))
                palette = sheet.quantize(colors=128, method=Image.Quantize.FASTOCTREE)
                self._frames = [
                    f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
                ]
            super().finish()

    return BlitWriter


def _dynamic(lines: dict) -> list:
    """The artists that change from frame to frame."""
    out = [*lines["body"], *lines["ghost"], *lines["bar_text"], *lines["bars"]]
    out += list(lines.get("ghost_bars", ()))
    out += [lines[k] for k in ("base", "ca", "cb", "platform", "trail", "text", "cursor")]
    if lines["ghost_platform"] is not None:
        out.append(lines["ghost_platform"])
    return out


def _background(fig, dynamic: list):
    """Draw the figure without the moving artists once; the saved canvas region."""
    for a in dynamic:
        a.set_visible(False)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    for a in dynamic:
        a.set_visible(True)
        a.set_animated(True)  # drawn by draw_artist only
    return background


def _draw_static(ax, axb, axt, mech, scene, motion, ghost, cloud, project, plane) -> dict:
    """The axes, the artists updated per frame, and what does not move."""
    three_d = plane is None
    P = project(cloud)
    lo, hi = P.min(axis=0), P.max(axis=0)
    span = float(np.max(hi - lo)) or 0.1
    centre = 0.5 * (lo + hi)
    half = 0.5 * span * 1.12
    empty = [[], [], []] if three_d else [[], []]
    lines: dict[str, Any] = {"three_d": three_d, "ghost": [], "body": []}
    for _ in scene.segments:
        if ghost is not None:
            lines["ghost"].append(ax.plot(*empty, color="0.6", lw=2.5, alpha=0.45)[0])
    for j in scene.bodies:
        color = "C0" if j in scene.actuated_bodies else "0.15"
        lines["body"].append(ax.plot(*empty, color=color, lw=2.2, solid_capstyle="round")[0])
    lines["base"] = ax.plot(*empty, ls="none", marker="^", ms=8, color="0.4")[0]
    lines["ca"] = ax.plot(*empty, ls="none", marker="o", ms=7, mfc="none", color="C2")[0]
    lines["cb"] = ax.plot(*empty, ls="none", marker="x", ms=6, color="C2")[0]
    lines["platform"] = ax.plot(*empty, ls="none", marker="*", ms=13, color="C3", zorder=5)[0]
    lines["trail"] = ax.plot(*empty, color="0.3", lw=0.8, ls=":")[0]
    lines["ghost_platform"] = (
        ax.plot(*empty, ls="none", marker="*", ms=11, color="0.6", alpha=0.6)[0]
        if ghost is not None
        else None
    )
    if three_d:
        for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
            setter(centre[k] - half, centre[k] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
        ax.set_zlabel("z [m]", fontsize=7)
        ax.tick_params(labelsize=6)
    else:
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.25)
        ax.set_xlabel(_axis_label(plane[:, 0]), fontsize=8)
        ax.set_ylabel(_axis_label(plane[:, 1]), fontsize=8)
    lines["text"] = (
        ax.text2D(0.0, 1.0, "", transform=ax.transAxes, fontsize=8)
        if three_d
        else (ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, va="bottom"))
    )
    # effort bars: each actuator scaled by its peak over the motion (plan included)
    na = motion.tau.shape[1]
    peaks = np.max(np.abs(motion.tau), axis=0)
    if ghost is not None:
        peaks = np.maximum(peaks, np.max(np.abs(ghost.tau), axis=0))
    peaks[peaks == 0] = 1.0
    lines["peaks"] = peaks
    ypos = np.arange(na)[::-1]
    if ghost is not None:
        lines["ghost_bars"] = axb.barh(
            ypos, np.zeros(na), height=0.7, color="none", edgecolor="0.5", ls="--", lw=1
        )
    lines["bars"] = axb.barh(ypos, np.zeros(na), height=0.5, color=[f"C{j}" for j in range(na)])
    units = mech.effort_units
    lines["bar_text"] = [
        axb.text(
            0.01,
            y + 0.42,
            "",
            va="center",
            ha="left",
            fontsize=7,
            transform=axb.get_yaxis_transform(),
        )
        for y in ypos
    ]
    lines["units"] = units
    axb.set_yticks(ypos, [f"tau_{a}" for a in mech.actuator_names], fontsize=7)
    axb.set_xlim(-1.05, 1.05)
    axb.set_ylim(-0.5, na - 0.2)
    axb.axvline(0.0, color="k", lw=0.6)
    axb.set_xlabel("effort / its peak over the motion [-]", fontsize=7)
    axb.tick_params(labelsize=6)
    axb.set_title("actuator efforts", fontsize=8)
    # type2 against time
    if ghost is not None:
        axt.plot(ghost.t, ghost.type2, color="0.6", ls="--", lw=1, label="plan")
    axt.plot(motion.t, motion.type2, color="C0", lw=1.2, label="simulated" if ghost else None)
    axt.axhline(0.0, color="r", lw=0.6)
    lines["cursor"] = axt.axvline(motion.t[0], color="k", lw=0.8)
    axt.set_xlabel("t [s]", fontsize=7)
    axt.set_ylabel("Type 2 indicator [-]", fontsize=7)
    axt.tick_params(labelsize=6)
    axt.grid(True, alpha=0.25)
    if ghost is not None:
        axt.legend(fontsize=6, loc="best")
    if ghost is not None:  # the planned path of the platform, still
        planned = project(_platform_positions(mech, ghost.q))
        ax.plot(*planned.T, color="0.6", lw=1.0, ls="--", label="plan (ghost)")
    lines["trail_pts"] = project(_platform_positions(mech, motion.q))
    return lines


def _platform_positions(mech, qs: np.ndarray) -> np.ndarray:
    """(N, 3) world origin of the first task frame at each of the (N, nq) ``qs`` [m]."""
    from crossing import _pin

    data = mech.model.createData()
    fid = _pin.frame_id(mech.model, mech.tasks[0].frame)
    out = []
    for q in qs:
        _pin.kinematics(mech.model, data, q)
        out.append(_pin.frame_pose(data, fid)[0])
    return np.array(out)


def _axis_label(v: np.ndarray) -> str:
    """``x [m]`` for a world axis, else the direction's components."""
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1.0) < 1e-9:
        return f"{'-' if v[k] < 0 else ''}{'xyz'[k]} [m]"
    return "(" + ", ".join(f"{c:.2f}" for c in v) + ") [m]"


def _draw_crossing(
    ax, axt, motion, cross_idx, cross_point, twist, t_s, locus, project, plane, turning
) -> None:
    """The locus, the crossing point and the uncontrollable motion's arrow."""
    three_d = plane is None
    if len(locus):
        ax.plot(*project(locus).T, color="r", lw=1.0, alpha=0.8, label="Type 2 locus")
    if cross_idx is not None:
        axt.axvline(motion.t[cross_idx], color="k", ls="--", lw=0.6)
    if twist is None or cross_point is None:
        if len(locus):
            ax.legend(fontsize=6, loc="upper right", framealpha=0.7)
        return
    p = cross_point
    span = float(np.diff(ax.get_xlim())[0])
    base = project(p[None, :])[0]
    # the platform origin's velocity [m] against that of a point 0.1 span away on the
    # platform turning with it: the arrow and the arc share the picture's scale
    v = project(twist[None, :3])[0]
    radius = 0.1 * span
    # the platform's rotation when the task has an angle (a point's frame turns with its
    # link: no part of the task)
    w = float(twist[3:] @ _normal(plane)) if not three_d and turning else 0.0
    ref = max(float(np.linalg.norm(v)), abs(w) * radius, 1e-300)
    label = "uncontrollable motion"
    if t_s is not None:
        label += " t_s = [" + ", ".join(f"{c:+.2f}" for c in t_s) + "]"
    d = 0.25 * span * v / ref
    if np.linalg.norm(d) > 0.02 * span:
        if three_d:
            ax.quiver(*base, *d, color="m", lw=2, arrow_length_ratio=0.25)
        else:
            ax.annotate(
                "",
                xy=base + d,
                xytext=base,
                arrowprops={"arrowstyle": "-|>", "color": "m", "lw": 2},
                zorder=6,
            )
    turn = 0.5 * np.pi * abs(w) * radius / ref  # a quarter turn for a pure rotation
    if not three_d and turn > 0.05:
        a = np.linspace(0.0, turn, 30) * np.sign(w)
        arc = base + radius * np.column_stack([np.cos(a), np.sin(a)])
        ax.plot(arc[:-1, 0], arc[:-1, 1], color="m", lw=2)
        ax.annotate(
            "",
            xy=arc[-1],
            xytext=arc[-4],
            arrowprops={"arrowstyle": "-|>", "color": "m", "lw": 2},
        )
    ax.plot([], [], color="m", lw=2, label=label)
    ax.plot(*base[:, None], ls="none", marker="o", ms=5, color="m")
    ax.legend(fontsize=6, loc="upper right", framealpha=0.7)


def _normal(plane: np.ndarray | None) -> np.ndarray:
    """The unit normal of the drawing plane (right x up), or z in 3-D."""
    if plane is None:
        return np.array([0.0, 0.0, 1.0])
    return np.cross(plane[:, 0], plane[:, 1])


def _set(line, pts: np.ndarray, three_d: bool) -> None:
    if three_d:
        line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
    else:
        line.set_data(pts[:, 0], pts[:, 1])


def _update(lines, scene, pose, ghost_pose, project) -> np.ndarray:
    """Move the mechanism's artists to ``pose``; the drawn (S, 2, d) segment end points."""
    three_d = lines["three_d"]
    J, F = pose
    for k, seg in enumerate(scene.segments):
        _set(lines["body"][k], project(np.array([_point(r, J, F) for r in seg])), three_d)
        if ghost_pose is not None:
            G = np.array([_point(r, *ghost_pose) for r in seg])
            _set(lines["ghost"][k], project(G), three_d)
    _set(lines["base"], project(J[list(scene.base)]), three_d)
    _set(lines["ca"], project(F[[a for a, _ in scene.closures]]), three_d)
    _set(lines["cb"], project(F[[b for _, b in scene.closures]]), three_d)
    _set(lines["platform"], project(F[[scene.platform]]), three_d)
    if ghost_pose is not None and lines["ghost_platform"] is not None:
        _set(lines["ghost_platform"], project(ghost_pose[1][[scene.platform]]), three_d)
    out = []
    for line in lines["body"]:
        if three_d:
            xs, ys, zs = line.get_data_3d()
            out.append(np.column_stack([xs, ys, zs]))
        else:
            out.append(np.asarray(line.get_xydata(), float))
    return np.array(out)


def _update_panels(lines, motion, ghost, i, j, cross_idx) -> None:
    """Effort bars, the cursor, the platform's trail and the text at sample ``i``."""
    tau = motion.tau[i]
    peaks = lines["peaks"]
    for bar, v, p in zip(lines["bars"], tau, peaks, strict=True):
        bar.set_width(v / p)
    if ghost is not None and j is not None:
        for bar, v, p in zip(lines["ghost_bars"], ghost.tau[j], peaks, strict=True):
            bar.set_width(v / p)
    for txt, v, u in zip(lines["bar_text"], tau, lines["units"], strict=True):
        txt.set_text(f"{v:+.3g} {u}")
    lines["cursor"].set_xdata([motion.t[i], motion.t[i]])
    _set(lines["trail"], lines["trail_pts"][: i + 1], lines["three_d"])
    text = f"t = {motion.t[i]:.3f} s, Type 2 indicator {motion.type2[i]:+.3f}"
    if cross_idx is not None and i == cross_idx:
        text += "  (crossing)"
    lines["text"].set_text(text)
