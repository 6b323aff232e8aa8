"""Sampled trajectories and their CSV form (a contract other people's scripts read).

CSV columns, in order: ``t`` [s]; each task coordinate (``x``, ``y`` ...) [m or rad];
their velocities ``<name>_d`` and accelerations ``<name>_dd``; for each actuated joint
``<q>``, ``<q>_d``, ``<q>_dd`` [rad or m, /s, /s^2]; each effort ``tau_<q>`` [N m or N];
``type2`` (signed, normalised Type 2 indicator, 0 on the locus); then ``s``, ``s_d``,
``s_dd`` (path parameter [-], [1/s], [1/s^2]). One header row; values with 12
significant digits. Never a NaN: writing refuses non-finite values.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field

import numpy as np

from crossing.errors import CrossingError, TrajectoryFileError

__all__ = ["Trajectory", "write_csv", "read_csv", "csv_columns"]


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
        q_full: (N, nv) every joint of the tree (not written to CSV).
        crossing_index: index of the crossing instant in ``t`` (None if none).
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
        cols = csv_columns(self.task_names, self.actuator_names)
        parts = [self.t[:, None], self.x, self.xd, self.xdd]
        for j in range(len(self.actuator_names)):
            parts += [self.q[:, j : j + 1], self.qd[:, j : j + 1], self.qdd[:, j : j + 1]]
        parts += [self.tau, self.type2[:, None], self.s[:, None], self.s_d[:, None]]
        parts += [self.s_dd[:, None]]
        return cols, np.hstack(parts)


def csv_columns(task_names, actuator_names) -> list[str]:
    """CSV column names for the given task and actuator names (see module docstring)."""
    cols = ["t", *task_names]
    cols += [f"{n}_d" for n in task_names] + [f"{n}_dd" for n in task_names]
    for a in actuator_names:
        cols += [a, f"{a}_d", f"{a}_dd"]
    cols += [f"tau_{a}" for a in actuator_names]
    return [*cols, "type2", "s", "s_d", "s_dd"]


def write_csv(traj: Trajectory, path: str | os.PathLike) -> None:
    """Write ``traj`` to ``path`` (see the module docstring for the columns).

    Raises:
        CrossingError: if any value is not finite (nothing is written).
    """
    cols, data = traj.table()
    if not np.all(np.isfinite(data)):
        bad = sorted({cols[j] for j in np.where(~np.isfinite(data))[1]})
        raise CrossingError(f"refusing to write non-finite values in columns {bad}")
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in data:
            w.writerow([f"{v + 0.0:.12g}" for v in row])  # + 0.0: no "-0"
    os.replace(tmp, path)


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a trajectory CSV into ``{column: (N,) array}``.

    Raises:
        TrajectoryFileError: missing file, empty file, ragged rows, non-numeric or
            non-finite values, times not increasing.
    """
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as e:
        raise TrajectoryFileError(f"cannot read trajectory {path}: {e.strerror}") from None
    if len(rows) < 3:
        raise TrajectoryFileError(f"{path}: needs a header and at least two rows")
    header = rows[0]
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]])
    except ValueError as e:
        raise TrajectoryFileError(f"{path}: non-numeric value ({e})") from None
    if data.ndim != 2 or data.shape[1] != len(header):
        raise TrajectoryFileError(f"{path}: rows do not all have {len(header)} values")
    if not np.all(np.isfinite(data)):
        raise TrajectoryFileError(f"{path}: contains non-finite values")
    out = {h: data[:, i] for i, h in enumerate(header)}
    if "t" not in out:
        raise TrajectoryFileError(f"{path}: no 't' column")
    if np.any(np.diff(out["t"]) <= 0):
        raise TrajectoryFileError(f"{path}: times in column 't' are not strictly increasing")
    return out
