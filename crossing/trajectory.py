"""Sampled trajectories and their CSV form (a contract other people's scripts read).

CSV columns, in order: ``t`` [s]; each task coordinate (``x``, ``y`` ...) [m or rad];
their velocities ``<name>_d`` and accelerations ``<name>_dd``; for each actuated joint
``<q>``, ``<q>_d``, ``<q>_dd`` [rad or m, /s, /s^2]; each effort ``tau_<q>`` [N m or N];
``type2`` (signed, normalised Type 2 indicator, 0 on the locus); then ``s``, ``s_d``,
``s_dd`` (path parameter [-], [1/s], [1/s^2]); then, only for robots with ball
(spherical) joints, each ball joint's unit quaternion ``q_<joint>_qx``, ``q_<joint>_qy``,
``q_<joint>_qz``, ``q_<joint>_qw`` (Pinocchio's order: vector part then scalar; the
rotation of the joint's child frame in its parent frame), read back by
:func:`ball_joint_columns`. Robots of revolute and prismatic joints keep exactly the
columns above. One header row; values with 12 significant digits. Never a NaN: writing
refuses non-finite values.
"""

from __future__ import annotations

import csv
import io
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing.errors import CrossingError, TrajectoryFileError

__all__ = [
    "Trajectory",
    "write_csv",
    "read_csv",
    "csv_columns",
    "csv_bytes",
    "ball_joint_columns",
    "QUATERNION",
]

QUATERNION = ("qx", "qy", "qz", "qw")
"""Suffixes of a ball joint's quaternion columns (``q_<joint>_qx`` ...), in q order."""


@dataclass
class Trajectory:
    """A motion sampled on a time grid.

    Attributes:
        robot: robot name.
        task_names: (nt,) names; actuator_names: (na,) names; effort_units: (na,).
        t: (N,) time [s], increasing; contains the crossing instant when planned.
        s, s_d, s_dd: (N,) path parameter and its derivatives.
        x, xd, xdd: (N, nt) task motion.
        q, qd, qdd: (N, na) actuated joint motion [rad or m].
        tau: (N, na) actuator efforts [N m or N]; at the crossing instant, the limit.
        type2: (N,) Type 2 indicator.
        q_full: (N, nq) every joint of the tree (only ball joints written to CSV).
        crossing_index: index of the crossing instant in ``t`` (None if none).
        ball_joints: (name, index in q) of each ball joint, whose quaternion (4 entries
            of ``q_full`` from that index) the CSV writes after ``s_dd``.
    """

    robot: str
    task_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    effort_units: tuple[str, ...]
    t: np.ndarray
    s: np.ndarray
    s_d: np.ndarray
    s_dd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    type2: np.ndarray
    q_full: np.ndarray | None = None
    crossing_index: int | None = None
    meta: dict = field(default_factory=dict)
    ball_joints: tuple[tuple[str, int], ...] = ()

    @property
    def peak_effort(self) -> np.ndarray:
        """(na,) max |tau| per actuator over the samples."""
        return np.max(np.abs(self.tau), axis=0)

    @property
    def effort_integral(self) -> float:
        """Integral of sum tau^2 over time (trapezoid on the samples) [N^2 m^2 s]."""
        return float(np.trapezoid(np.sum(self.tau**2, axis=1), self.t))

    def table(self) -> tuple[list[str], np.ndarray]:
        """(column names, (N, ncols) values) in CSV order."""
        balls = tuple(self.ball_joints) if self.q_full is not None else ()
        cols = csv_columns(self.task_names, self.actuator_names, [b for b, _ in balls])
        parts = [self.t[:, None], self.x, self.xd, self.xdd]
        for j in range(len(self.actuator_names)):
            parts += [self.q[:, j : j + 1], self.qd[:, j : j + 1], self.qdd[:, j : j + 1]]
        parts += [self.tau, self.type2[:, None], self.s[:, None], self.s_d[:, None]]
        parts += [self.s_dd[:, None]]
        for _, iq in balls:
            parts.append(np.asarray(self.q_full)[:, iq : iq + 4])
        return cols, np.hstack(parts)


def csv_columns(task_names, actuator_names, ball_joints=()) -> list[str]:
    """CSV column names for the given task, actuator and ball joint names (module doc)."""
    cols = ["t", *task_names]
    cols += [f"{n}_d" for n in task_names] + [f"{n}_dd" for n in task_names]
    for a in actuator_names:
        cols += [a, f"{a}_d", f"{a}_dd"]
    cols += [f"tau_{a}" for a in actuator_names]
    cols += ["type2", "s", "s_d", "s_dd"]
    return cols + [f"q_{b}_{c}" for b in ball_joints for c in QUATERNION]


def ball_joint_columns(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The ball joints' quaternions ``{joint: (N, 4) (x, y, z, w)}`` of CSV columns.

    ``columns``: :func:`read_csv`'s dict; the quaternion columns are those named
    ``q_<joint>_qx`` ... ``q_<joint>_qw``.

    Raises:
        TrajectoryFileError: a joint has some of its four columns but not all, or a
            quaternion is not of unit norm (to 1e-6: the CSV's 12 digits).
    """
    out: dict[str, np.ndarray] = {}
    names = {k[2 : -len("_qx")] for k in columns if k.startswith("q_") and k[-3:-2] == "_"}
    for b in sorted(names):
        keys = [f"q_{b}_{c}" for c in QUATERNION]
        have = [k in columns for k in keys]
        if not any(have):
            continue
        if not all(have):
            missing = [k for k, h in zip(keys, have, strict=True) if not h]
            raise TrajectoryFileError(
                f"ball joint {b}: quaternion columns {missing} missing (a ball joint has four: "
                + ", ".join(keys)
                + ")",
                columns=missing,
            )
        quat = np.stack([columns[k] for k in keys], axis=1)
        err = float(np.max(np.abs(np.linalg.norm(quat, axis=1) - 1.0)))
        if err > 1e-6:
            raise TrajectoryFileError(
                f"ball joint {b}: the quaternion columns are not of unit norm (off by "
                f"{err:.3g}); write q_{b}_qx..qw as a unit quaternion",
                joint=b,
            )
        out[b] = quat
    return out


MAX_CSV_BYTES = 256 * 2**20
"""Largest trajectory CSV :func:`read_csv` reads [bytes] (about 1.5 million samples)."""

MAX_TIME = 1.0e6
"""Largest |t| a trajectory CSV may hold [s] (about 11.6 days)."""


def csv_bytes(traj: Trajectory) -> bytes:
    """The CSV text of ``traj`` (see the module docstring), UTF-8 encoded.

    Raises:
        CrossingError: ``traj`` has no table, or a value is not finite (``data["columns"]``
            lists the columns, ``data["rows"]`` the first offending row indices).
    """
    if traj is None or not callable(getattr(traj, "table", None)):
        raise CrossingError(
            f"write_csv needs a Trajectory (e.g. Solution.trajectory), got {type(traj).__name__}"
            + ("; the plan found no trajectory (check Solution.found)" if traj is None else ""),
            value=traj,
        )
    cols, data = traj.table()
    data = np.asarray(data, dtype=float)
    bad = ~np.isfinite(data)
    if np.any(bad):
        rows, cj = np.where(bad)
        columns = sorted({cols[j] for j in cj})
        raise CrossingError(
            f"refusing to write non-finite values in columns {columns} "
            f"(first at sample {int(rows[0])})",
            columns=columns,
            rows=sorted({int(r) for r in rows})[:10],
        )
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in data:
        w.writerow([f"{v + 0.0:.12g}" for v in row])  # + 0.0: no "-0"
    return buf.getvalue().encode("utf-8")


def write_csv(
    traj: Trajectory, path: str | os.PathLike, record: dict[str, Any] | None = None
) -> None:
    """Write ``traj`` to ``path`` atomically (see the module docstring for the columns).

    Args:
        traj: the trajectory (anything with a :meth:`Trajectory.table`).
        path: the CSV file; written through a unique temporary (:mod:`crossing.files`).
        record: optional JSON record (:func:`crossing.record.solution_record`) written
            beside it, at ``<stem>.json``, together with the CSV or not at all, with the
            CSV's ``csv_sha256`` set.

    Raises:
        CrossingError: ``traj`` is not a trajectory, a value is not finite, ``record`` is
            not a crossing record (:func:`crossing.record.check_record`), or ``path`` is
            not a writable regular file path (a directory, a symlink, a device, read-only:
            ``data["path"]``). Nothing is written then.
    """
    from crossing import files

    content = csv_bytes(traj)
    outputs: dict[Any, files.Content] = {path: content}
    if record is not None:
        import hashlib

        from crossing.record import check_record, record_bytes, record_path

        if not isinstance(record, Mapping):
            raise TrajectoryFileError(
                f"record must be the dict of crossing.record.solution_record(problem, "
                f"solution), not {type(record).__name__}",
                argument="record",
            )
        files.check_target(path)
        record = check_record(
            {**record, "csv_sha256": hashlib.sha256(content).hexdigest()}, "record"
        )
        outputs[record_path(path)] = record_bytes(record)
    files.write_outputs(outputs)


def _fail(path, message: str, **data: Any) -> TrajectoryFileError:
    return TrajectoryFileError(f"{path}: {message}", path=str(path), **data)


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a trajectory CSV into ``{column: (N,) array}``.

    A UTF-8 byte-order mark at the start is accepted (spreadsheets write one).

    Raises:
        TrajectoryFileError: missing, non-regular, binary or too large file (over
            :data:`MAX_CSV_BYTES`), empty file, empty or duplicate column names, ragged
            rows (the line is named), non-numeric or non-finite values, times beyond
            :data:`MAX_TIME` or not strictly increasing (the line is named). One-line
            message; ``data`` has ``path`` and, where it applies, ``line``.
    """
    if not isinstance(path, str | os.PathLike):
        raise TrajectoryFileError(
            f"a trajectory path must be a str or path, got {type(path).__name__}", path=path
        )
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise _fail(path, "not a regular file; give a trajectory CSV")
        if st.st_size > MAX_CSV_BYTES:
            raise _fail(
                path,
                f"{st.st_size} bytes, more than the {MAX_CSV_BYTES} a trajectory CSV may have",
                size=st.st_size,
            )
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CSV_BYTES + 1)
    except OSError as e:
        raise TrajectoryFileError(
            f"cannot read trajectory {path}: {e.strerror or e}", path=str(path)
        ) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise _fail(path, f"not a text CSV (binary data at byte {e.start})", byte=e.start) from None
    if "\0" in text:
        raise _fail(path, f"not a text CSV (NUL byte at character {text.index(chr(0))})")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as e:
        raise _fail(path, f"malformed CSV ({e})") from None
    rows = [r for r in rows if r]  # blank lines
    if len(rows) < 3:
        raise _fail(path, "needs a header and at least two rows")
    header = [h.strip() for h in rows[0]]
    if any(not h for h in header):
        raise _fail(path, "empty column name in the header (line 1)", line=1)
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise _fail(path, f"duplicate column names {dup} in the header (line 1)", columns=dup)
    n = len(header)
    data = np.empty((len(rows) - 1, n))
    for i, r in enumerate(rows[1:]):
        if len(r) != n:
            raise _fail(
                path,
                f"line {i + 2} has {len(r)} values, the header has {n}",
                line=i + 2,
            )
        try:
            data[i] = [float(v) for v in r]
        except ValueError:
            bad = next(v for v in r if not _is_float(v))
            raise _fail(path, f"line {i + 2}: non-numeric value {bad[:40]!r}", line=i + 2) from None
    finite = np.isfinite(data)
    if not np.all(finite):
        i, j = np.argwhere(~finite)[0]
        raise _fail(
            path,
            f"line {i + 2}: non-finite value in column {header[j]!r}",
            line=int(i) + 2,
            column=header[j],
        )
    out = {h: data[:, i] for i, h in enumerate(header)}
    if "t" not in out:
        raise _fail(path, f"no 't' column (columns: {', '.join(header[:8])}...)")
    t = out["t"]
    big = np.abs(t) > MAX_TIME
    if np.any(big):
        i = int(np.argmax(big))
        raise _fail(
            path,
            f"line {i + 2}: t = {t[i]:.6g} s is beyond the {MAX_TIME:g} s a trajectory may last",
            line=i + 2,
        )
    step = np.diff(t) <= 0
    if np.any(step):
        i = int(np.argmax(step)) + 1
        raise _fail(
            path,
            f"line {i + 2}: times in column 't' are not strictly increasing "
            f"({t[i - 1]:.12g} then {t[i]:.12g})",
            line=i + 2,
        )
    return out


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True
