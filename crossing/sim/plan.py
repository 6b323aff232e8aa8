"""The planned motion as interpolants of time, read from a CSV, its columns or a Trajectory.

Positions and velocities are cubic Hermite interpolants (with the planned velocities and
accelerations as slopes); the planned efforts are cubic splines (or linear). The plan is
checked against the robot (its columns, exactly) and against the problem: it must start
at t = 0 on ``path.start`` and end at ``timing.duration`` on ``path.end``
(:meth:`PlannedMotion.check_covers`), so that a truncated file is refused.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from crossing.errors import ProblemError, TrajectoryFileError
from crossing.mechanism import ClosedLoopMechanism
from crossing.trajectory import csv_columns, read_csv

__all__ = ["INTERPOLATIONS", "PlannedMotion", "read_columns", "read_plan"]

INTERPOLATIONS = ("linear", "cubic")
"""Interpolations of the planned efforts between samples."""

TIME_TOLERANCE = 1e-9
"""Relative tolerance on the first and last times against 0 and the duration [-]."""

POSE_TOLERANCE = 1e-6
"""Tolerance on the first and last poses against path.start and path.end [m or rad]
(the CSV holds 12 significant digits; the closure is solved to ~1e-12)."""


def read_columns(trajectory: object) -> tuple[dict[str, np.ndarray], str]:
    """``({column: (N,) array}, source)`` from a CSV path, a column mapping or a Trajectory.

    Raises:
        TrajectoryFileError: unreadable or malformed CSV, columns not numbers.
    """
    if isinstance(trajectory, Mapping):
        try:
            cols = {str(k): np.asarray(v, float) for k, v in trajectory.items()}
        except (TypeError, ValueError):
            raise TrajectoryFileError(
                "trajectory: columns must be arrays of numbers", argument="trajectory"
            ) from None
        if "t" not in cols:
            raise TrajectoryFileError("trajectory: no 't' column", argument="trajectory")
        return cols, "trajectory"
    if hasattr(trajectory, "table"):
        names, data = trajectory.table()
        return {n: np.asarray(data[:, i], float) for i, n in enumerate(names)}, "trajectory"
    if isinstance(trajectory, str | os.PathLike):
        source = os.fspath(trajectory)
        if not source:
            raise TrajectoryFileError("trajectory: empty file name", argument="trajectory")
        try:
            return read_csv(source), source
        except (UnicodeDecodeError, csv.Error, ValueError, OverflowError) as e:
            raise TrajectoryFileError(
                f"{source}: not a CSV of numbers ({type(e).__name__}); give a CSV written by "
                "'crossing plan'",
                source=source,
            ) from None
    raise TrajectoryFileError(
        "trajectory: give a CSV path, a column mapping or a Trajectory, not "
        f"{type(trajectory).__name__}",
        argument="trajectory",
    )


class PlannedMotion:
    """The planned trajectory as interpolants of time (checked against the robot).

    Attributes:
        source: where it was read from; t: (N,) [s]; x, xd, xdd: (N, nt) task motion;
        qa, qad, qadd: (N, na) actuated joints; tau: (N, na) efforts; type2: (N,).

    Raises:
        TrajectoryFileError: columns missing or of another robot, times not increasing,
            non-finite values.
        ProblemError: unknown effort interpolation.
    """

    def __init__(
        self,
        cols: Mapping[str, np.ndarray],
        mech: ClosedLoopMechanism,
        source: str = "trajectory",
        interp: str = "cubic",
    ) -> None:
        if interp not in INTERPOLATIONS:
            raise ProblemError(
                f"interp {interp!r}: unknown effort interpolation; use linear or cubic",
                argument="interp",
                value=repr(interp),
            )
        need = csv_columns(mech.task_names, mech.actuator_names)
        missing = [c for c in need if c not in cols]
        if missing:
            extra = sorted(c[4:] for c in cols if c.startswith("tau_"))
            hint = (
                f" (it has actuators {', '.join(extra)}; the robot {mech.name} has "
                f"{', '.join(mech.actuator_names)})"
                if extra and set(extra) != set(mech.actuator_names)
                else ""
            )
            raise TrajectoryFileError(
                f"{source}: columns {', '.join(missing)} missing for robot {mech.name}"
                f"{hint}; give a CSV written by 'crossing plan' for this problem",
                missing=missing,
            )
        # columns of another robot (a PAMINSA plan has the five-bar's x, y, q1, q2 too)
        quats = set(csv_columns((), (), [b for b, _ in mech.ball_joints])) - set(need)
        foreign = [c for c in cols if c not in need and c not in quats and c != "err_task"]
        if foreign:
            raise TrajectoryFileError(
                f"{source}: columns {', '.join(foreign)} are not those of robot {mech.name} "
                f"(expected exactly: {', '.join(need)}); give a CSV written by 'crossing "
                "plan' for this problem",
                foreign=foreign,
            )
        self.source = source
        t = self.t = np.asarray(cols["t"], float)
        lengths = {len(np.atleast_1d(cols[c])) for c in need}
        if t.ndim != 1 or len(t) < 2 or lengths != {len(t)}:
            raise TrajectoryFileError(
                f"{source}: needs at least two samples, every column of the same length",
                source=source,
            )
        if not all(np.all(np.isfinite(cols[c])) for c in need):
            raise TrajectoryFileError(f"{source}: contains non-finite values", source=source)
        if np.any(np.diff(t) <= 0):
            raise TrajectoryFileError(
                f"{source}: times in column 't' are not strictly increasing", source=source
            )
        tn, an = mech.task_names, mech.actuator_names
        self.x = np.column_stack([cols[n] for n in tn])
        self.xd = np.column_stack([cols[f"{n}_d"] for n in tn])
        self.xdd = np.column_stack([cols[f"{n}_dd"] for n in tn])
        self.qa = np.column_stack([cols[n] for n in an])
        self.qad = np.column_stack([cols[f"{n}_d"] for n in an])
        self.qadd = np.column_stack([cols[f"{n}_dd"] for n in an])
        self.tau = np.column_stack([cols[f"tau_{n}"] for n in an])
        self.type2 = np.asarray(cols["type2"], float)
        self.interp = interp
        self.angular = [i for i, task in enumerate(mech.tasks) if task.kind == "rz"]
        self._splines: dict[str, object] | None = None

    def check_covers(
        self,
        duration: float | None,
        start: np.ndarray,
        end: np.ndarray,
        what: str = "the problem",
    ) -> None:
        """Refuse a plan that does not run from (0, ``start``) to (``duration``, ``end``).

        Args:
            duration: expected last time [s], or None (time-optimal plans: any).
            start: (nt,) expected first pose [m or rad].
            end: (nt,) expected last pose [m or rad].
            what: where the expectations come from, for the message.

        Raises:
            TrajectoryFileError: the gap (times, or poses) and the fix.
        """
        t0, t1 = float(self.t[0]), float(self.t[-1])
        scale = max(abs(t1), abs(duration or 0.0), 1.0)
        fix = "re-plan and give the complete CSV written by 'crossing plan'"
        if abs(t0) > TIME_TOLERANCE * scale:
            raise TrajectoryFileError(
                f"{self.source}: starts at t = {t0:.6g} s, not 0; {fix}",
                source=self.source,
                first_time=t0,
            )
        if duration is not None and abs(t1 - duration) > TIME_TOLERANCE * scale:
            gap = "missing" if t1 < duration else "beyond"
            raise TrajectoryFileError(
                f"{self.source}: ends at t = {t1:.6g} s but {what} lasts {duration:.6g} s "
                f"({abs(duration - t1):.6g} s {gap}); {fix}",
                source=self.source,
                last_time=t1,
                duration=duration,
            )
        for label, k, want in (("path.start", 0, start), ("path.end", -1, end)):
            d = self.x[k] - np.asarray(want, float)
            d[self.angular] = (d[self.angular] + np.pi) % (2 * np.pi) - np.pi
            gap = float(np.max(np.abs(d)))
            if not gap <= POSE_TOLERANCE:
                pose = ", ".join(f"{v:.6g}" for v in self.x[k])
                raise TrajectoryFileError(
                    f"{self.source}: {'first' if k == 0 else 'last'} pose ({pose}) is "
                    f"{gap:.3g} away from {label} of {what}; {fix}",
                    source=self.source,
                    key=label,
                    gap=gap,
                )

    def _build(self) -> dict[str, object]:
        if self._splines is None:
            t = self.t
            s: dict[str, object] = {
                "x": CubicHermiteSpline(t, self.x, self.xd, axis=0),
                "xd": CubicHermiteSpline(t, self.xd, self.xdd, axis=0),
                "qa": CubicHermiteSpline(t, self.qa, self.qad, axis=0),
                "qad": CubicHermiteSpline(t, self.qad, self.qadd, axis=0),
            }
            if self.interp == "cubic":
                s["xdd"] = CubicSpline(t, self.xdd, axis=0)
                s["tau"] = CubicSpline(t, self.tau, axis=0)
            self._splines = s
        return self._splines

    def _linear(self, values: np.ndarray, s: float) -> np.ndarray:
        return np.array([np.interp(s, self.t, c) for c in values.T])

    def tau_at(self, s: float) -> np.ndarray:
        """(na,) planned efforts at time ``s`` [N m or N]."""
        sp = self._build()
        return sp["tau"](s) if "tau" in sp else self._linear(self.tau, s)

    def xdd_at(self, s: float) -> np.ndarray:
        """(nt,) planned task accelerations at time ``s``."""
        sp = self._build()
        return sp["xdd"](s) if "xdd" in sp else self._linear(self.xdd, s)

    def x_at(self, s: float) -> np.ndarray:
        """(nt,) planned task pose at time ``s`` [m or rad]."""
        return self._build()["x"](s)

    def xd_at(self, s: float) -> np.ndarray:
        """(nt,) planned task velocity at time ``s``."""
        return self._build()["xd"](s)

    def qa_at(self, s: float) -> np.ndarray:
        """(na,) planned actuated joint positions at time ``s`` [rad or m]."""
        return self._build()["qa"](s)

    def qad_at(self, s: float) -> np.ndarray:
        """(na,) planned actuated joint velocities at time ``s``."""
        return self._build()["qad"](s)


def read_plan(
    trajectory: object, mech: ClosedLoopMechanism, interp: str = "cubic"
) -> PlannedMotion:
    """:class:`PlannedMotion` of ``trajectory`` (CSV path, column mapping or Trajectory)."""
    cols, source = read_columns(trajectory)
    return PlannedMotion(cols, mech, source, interp)
