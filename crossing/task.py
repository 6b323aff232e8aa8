"""A task of several segments: the waypoints of a problem's ``[[task.waypoints]]``.

A pick-and-place cycle is a list of task poses (waypoints) joined by straight segments
(:class:`~crossing.path.LinePath`), each waypoint a rest (zero velocity) with an optional
dwell time, and a payload that may change at a waypoint (picked, placed). This module is
the statement only: it reads the task of a :class:`~crossing.problem.Problem`, checks it
against the robot (every waypoint reachable, none on the Type 2 locus: a robot cannot
stop there, the efforts are unbounded) and locates every crossing of every segment by
root finding of the Type 2 indicator (:func:`crossing.analysis.scan_path`). Planning the
cycle is :mod:`crossing.cycle`.

Schema (docs/tasks.md)::

    [[task.waypoints]]
    name = "A"               # optional (default "W<i>")
    pose = [0.1, 0.345]      # task pose [m or rad], required
    rest = true              # at rest there (only rest = true is planned so far)
    dwell = 0.2              # time at rest there before leaving [s] (default 0)
    payload = 0.5            # the value of task.payload_key from here on [kg] (default:
                             # unchanged; the robot's own before the first one)
    duration = 1.0           # the segment leaving this waypoint: its timing.duration [s]
    crossing_time = 0.5      # ... its timing.crossing_time [s]
    crossing_speed = 1.0     # ... its timing.crossing_speed [1/s]

The first two waypoints are ``path.start`` and ``path.end``: the problem's one-segment
path is the cycle's first segment, so every one-segment verb (plan, simulate, sweep)
keeps its meaning on a task problem.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from crossing._poses import kinematic_key
from crossing.analysis import PathScan, scan_path
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.mechanism import ClosedLoopMechanism
from crossing.path import LinePath
from crossing.singularity import type2_indicator

__all__ = [
    "LOCUS_TOL",
    "ROOT_MARGIN",
    "SCAN_CACHE_SIZE",
    "RestOnLocusError",
    "Segment",
    "Task",
    "Waypoint",
    "locate_crossings",
    "segment_problem",
    "task_of",
]

LOCUS_TOL = 1e-4
"""|Type 2 indicator| below which a waypoint counts as on the locus (the indicator is a
dimensionless inverse condition number in [-1, 1], :mod:`crossing.singularity`)."""
ROOT_MARGIN = 1e-4
"""A crossing nearer than this (in the segment's s in [0, 1]) to a waypoint puts the
waypoint on the locus."""
SCAN_CACHE_SIZE = 32
"""Segment scans kept for the process, keyed by :func:`crossing._poses.kinematic_key`
(the locus is kinematic: a payload change reuses them)."""
_SCANS: OrderedDict[tuple, PathScan] = OrderedDict()


class RestOnLocusError(ProblemError):
    """A waypoint (a rest) lies on the Type 2 locus, where a robot cannot stop."""


@dataclass(frozen=True)
class Waypoint:
    """One ``[[task.waypoints]]`` table.

    Attributes:
        index: position in the task (0-based).
        name: its name (``"W<index>"`` when not given).
        pose: (nt,) task pose [m or rad].
        rest: at rest there (zero velocity).
        dwell: time at rest there before leaving [s], >= 0.
        payload: the value of the task's payload key from here on [kg], or None
            (unchanged).
        duration: ``timing.duration`` of the segment leaving it [s], or None (the
            problem's).
        crossing_time: ``timing.crossing_time`` of that segment [s], or None (the
            problem's, scaled by the segment's duration).
        crossing_speed: ``timing.crossing_speed`` of that segment [1/s], or None.
    """

    index: int
    name: str
    pose: np.ndarray
    rest: bool
    dwell: float
    payload: float | None
    duration: float | None
    crossing_time: float | None
    crossing_speed: float | None

    @property
    def label(self) -> str:
        """``task.waypoints[1] ("B")`` for messages."""
        return f'task.waypoints[{self.index}] ("{self.name}")'


@dataclass(frozen=True)
class Segment:
    """A straight segment between two consecutive waypoints.

    Attributes:
        index: position in the cycle (0-based).
        start, end: its waypoints.
        path: the line from ``start.pose`` to ``end.pose``.
        payload: the value of the payload key on this segment [kg], or None (the
            robot's own).
    """

    index: int
    start: Waypoint
    end: Waypoint
    path: LinePath
    payload: float | None


@dataclass(frozen=True)
class Task:
    """The task of a problem: its waypoints, segments and payload key.

    Attributes:
        waypoints: in order.
        segments: ``len(waypoints) - 1`` straight segments.
        payload_key: the robot key a payload sets (``robot.m_pl``).
    """

    waypoints: tuple[Waypoint, ...]
    segments: tuple[Segment, ...]
    payload_key: str


def task_of(problem) -> Task | None:
    """The :class:`Task` of ``problem`` (None: a one-segment problem, no task).

    Raises:
        ProblemError: fewer than two waypoints; the first two not ``path.start`` and
            ``path.end``; two consecutive equal poses; ``rest = false`` (not planned
            yet); a payload on a robot without the payload key.
    """
    section = problem.data.get("task") or {}
    rows = section.get("waypoints")
    if rows is None:
        return None
    key = section.get("payload_key") or "robot.m_pl"
    if len(rows) < 2:
        raise ProblemError(
            f"task.waypoints has {len(rows)} waypoint(s); a task needs at least two (or set "
            "task.waypoints = none for a one-segment problem)",
            key="task.waypoints",
        )
    wps = []
    for i, r in enumerate(rows):
        wp = Waypoint(
            index=i,
            name=r["name"] if r.get("name") else f"W{i}",
            pose=np.asarray(r["pose"], float),
            rest=bool(r["rest"]),
            dwell=float(r["dwell"]),
            payload=r["payload"],
            duration=r["duration"],
            crossing_time=r["crossing_time"],
            crossing_speed=r["crossing_speed"],
        )
        if not wp.rest:
            raise ProblemError(
                f"{wp.label}.rest = false: only rest-to-rest segments are planned so far; "
                "set rest = true (or leave it out)",
                key=f"task.waypoints[{i}].rest",
            )
        wps.append(wp)
    for label, wp, x in (
        ("path.start", wps[0], problem.path_start),
        ("path.end", wps[1], problem.path_end),
    ):
        if not np.allclose(wp.pose, x, rtol=0.0, atol=1e-12):
            raise ProblemError(
                f"{wp.label}.pose = {wp.pose.tolist()} differs from {label} = "
                f"{np.asarray(x).tolist()}: the first segment of the task is the problem's "
                f"path; set {label} to that pose",
                key=f"task.waypoints[{wp.index}].pose",
            )
    if any(w.payload is not None for w in wps):
        name = key.split(".", 1)[1] if key.startswith("robot.") else None
        if name is None or name not in problem.robot_params:
            raise ProblemError(
                f"task.payload_key = {key!r} is not a parameter of robot {problem.robot!r}, "
                "but a waypoint sets a payload; set task.payload_key to one of robot."
                + ", robot.".join(sorted(problem.robot_params))[:200],
                key="task.payload_key",
            )
    segs, carried = [], None
    for i in range(len(wps) - 1):
        a, b = wps[i], wps[i + 1]
        if a.payload is not None:
            carried = a.payload
        if np.array_equal(a.pose, b.pose):
            raise ProblemError(
                f"{b.label}.pose equals {a.label}.pose: a segment needs two distinct poses "
                "(a pause is a dwell)",
                key=f"task.waypoints[{b.index}].pose",
            )
        segs.append(Segment(i, a, b, LinePath(a.pose.copy(), b.pose.copy()), carried))
    return Task(waypoints=tuple(wps), segments=tuple(segs), payload_key=key)


def segment_problem(problem, task: Task, seg: Segment):
    """The one-segment :class:`~crossing.problem.Problem` of ``seg``.

    ``path.start``/``path.end`` the segment's waypoints, the payload key set to the
    segment's payload, the timing of the waypoint it leaves (``timing.crossing_time``
    scaled with the duration when the waypoint does not give one), no task.
    """
    w = seg.start
    tf = w.duration if w.duration is not None else problem.duration
    ts = w.crossing_time
    if ts is None and problem.crossing_time is not None:
        ts = problem.crossing_time / problem.duration * tf
    sd = w.crossing_speed if w.crossing_speed is not None else problem.crossing_speed
    over = {
        "path.start": [float(v) for v in seg.path.start],
        "path.end": [float(v) for v in seg.path.end],
        "timing.duration": float(tf),
        "timing.crossing_time": None if ts is None else float(ts),
        "timing.crossing_speed": None if sd is None else float(sd),
        "task.waypoints": None,
    }
    if seg.payload is not None:
        over[task.payload_key] = float(seg.payload)
    try:
        return problem.with_overrides(over)
    except ProblemError as e:
        raise ProblemError(f"segment {seg.index} ({w.label} -> {seg.end.label}): {e}") from None


def locate_crossings(mech: ClosedLoopMechanism, task: Task, n_scan: int = 201) -> list[list[float]]:
    """Per segment, the path parameters s in (0, 1) where it crosses the Type 2 locus.

    Each crossing is a sign change of the Type 2 indicator along the segment, refined by
    root finding (:func:`crossing.analysis.scan_path`). ``mech`` is the robot without the
    segments' payloads: the locus is kinematic (it does not depend on masses).

    Raises:
        UnreachablePoseError: a waypoint or a point of a segment is out of reach (the
            message names it).
        RestOnLocusError: a waypoint is on the locus (|indicator| < :data:`LOCUS_TOL`, or
            a crossing within :data:`ROOT_MARGIN` of it): a robot cannot stop there; the
            message names the waypoint.
    """
    for w in task.waypoints:
        try:
            kin = solve_pose(mech, w.pose)
        except UnreachablePoseError as e:
            raise UnreachablePoseError(
                f"{w.label}: {e}", key=f"task.waypoints[{w.index}].pose"
            ) from None
        ind = type2_indicator(mech, kin)
        if abs(ind) < LOCUS_TOL:
            raise RestOnLocusError(_on_locus(w, f"its Type 2 indicator is {ind:.2g}"), **_data(w))
    out = []
    for seg in task.segments:
        try:
            scan = _scan(mech, seg.path, n_scan)
        except UnreachablePoseError as e:
            raise UnreachablePoseError(
                f"segment {seg.index} ({seg.start.label} -> {seg.end.label}): {e}",
                key=f"task.waypoints[{seg.end.index}].pose",
            ) from None
        roots = [float(r) for r in scan.crossings]
        for r in roots:
            for w, d in ((seg.start, r), (seg.end, 1.0 - r)):
                if d < ROOT_MARGIN:
                    raise RestOnLocusError(
                        _on_locus(w, f"segment {seg.index} meets the locus at s = {r:.6g}"),
                        **_data(w),
                    )
        out.append(roots)
    return out


def _scan(mech: ClosedLoopMechanism, path: LinePath, n_scan: int) -> PathScan:
    """:func:`crossing.analysis.scan_path`, cached (:data:`SCAN_CACHE_SIZE`)."""
    k = kinematic_key(mech, path)
    key = None if k is None else (k, int(n_scan))
    if key is not None and key in _SCANS:
        _SCANS.move_to_end(key)
        return _SCANS[key]
    scan = scan_path(mech, path, n_scan)
    if key is not None:
        _SCANS[key] = scan
        while len(_SCANS) > SCAN_CACHE_SIZE:
            _SCANS.popitem(last=False)
    return scan


def _on_locus(w: Waypoint, why: str) -> str:
    return (
        f"{w.label} at {w.pose.tolist()} is on the Type 2 locus ({why}): a robot cannot rest "
        "on it (the efforts are unbounded there); move the waypoint off the locus, to either "
        "side"
    )


def _data(w: Waypoint) -> dict:
    return {"key": f"task.waypoints[{w.index}].pose", "waypoint": w.name, "index": w.index}
