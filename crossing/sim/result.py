"""A simulated run: its samples, its status against the plan, its CSV and its summary.

Statuses (the first that applies, :func:`classify`):

- ``diverged``: the run stopped early (non-finite state, KKT matrix singular, step failure);
- ``wrong_assembly_mode``: it ends with the other sign of the Type 2 indicator than planned;
- ``extra_crossings``: it crosses the Type 2 locus more often than planned;
- ``off_plan``: the task error exceeds the tolerance (:data:`DEFAULT_TOLERANCE`);
- ``ok``: none of these.

The CSV is the plan's (:meth:`crossing.trajectory.Trajectory.table`) for the simulated
motion, plus ``err_task``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.sim.arguments import number
from crossing.sim.loop import CONTINUOUS, ControlLoop
from crossing.trajectory import Trajectory, write_csv

__all__ = [
    "DEFAULT_TOLERANCE",
    "STATUSES",
    "SimulationResult",
    "SimulatedTrajectory",
    "Tolerance",
    "classify",
    "sign_changes",
    "tolerance_of",
]

STATUSES: tuple[str, ...] = (
    "ok",
    "off_plan",
    "extra_crossings",
    "wrong_assembly_mode",
    "diverged",
)
"""Every status of a run, best first."""


@dataclass(frozen=True)
class Tolerance:
    """Largest task error still ``ok``: ``position`` [m], ``angle`` [rad]."""

    position: float = 1e-3
    angle: float = 1e-2


DEFAULT_TOLERANCE = Tolerance()
"""1 mm on the task positions, 10 mrad on the angles (1 mm at the PAMINSA platform's 0.1 m
radius). The ideal-model feedforward follows to 1e-7 m, and the intended feedback cases
stay inside (PAMINSA, platform 20 % heavier, pd at 30 rad/s: 8.8e-4 m, 3.5e-3 rad), while
the saturated quintic (1.1e-3 m) and feedforward on a mismatched model (1.3e-2 m) are
off the plan: docs/simulation.md."""


@dataclass
class SimulatedTrajectory(Trajectory):
    """A :class:`Trajectory` of a simulated motion: its table has ``err_task`` last.

    Attributes:
        err_task: (N,) distance to the plan over the task's position coordinates [m].
    """

    err_task: np.ndarray | None = None

    def table(self) -> tuple[list[str], np.ndarray]:
        """(column names, values): the plan's columns, then ``err_task``."""
        cols, data = super().table()
        err = np.zeros(len(self.t)) if self.err_task is None else self.err_task
        return [*cols, "err_task"], np.hstack([data, np.asarray(err, float)[:, None]])


def tolerance_of(value: object) -> Tolerance:
    """A :class:`Tolerance` from None (default), a number (m and rad), a pair or a Tolerance.

    Raises:
        ProblemError: not numbers, or not finite and > 0.
    """
    if value is None:
        return DEFAULT_TOLERANCE
    if isinstance(value, Tolerance):
        pair: Sequence[object] = (value.position, value.angle)
    elif isinstance(value, int | float | np.floating) and not isinstance(value, bool):
        pair = (value, value)
    elif isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        pair = value
    else:
        raise ProblemError(
            f"tolerance {value!r}: give a number (m and rad) or a pair (m, rad), e.g. 1e-3",
            argument="tolerance",
            value=repr(value),
        )
    out = [number("tolerance", v, unit="m or rad", example="1e-3") for v in pair]
    return Tolerance(*out)


def sign_changes(v: np.ndarray) -> int:
    """Sign changes of an indicator series, skipping samples on the locus (to rounding)."""
    a = np.abs(v)
    if not a.size or not np.max(a) > 0:
        return 0
    s = np.sign(v[a > 1e-9 * np.max(a)])
    return int(np.sum(s[1:] != s[:-1]))


def classify(
    completed: bool,
    final_mode: int,
    planned_mode: int,
    crossings: int,
    crossings_planned: int,
    err_position: float,
    err_angle: float,
    tolerance: Tolerance,
) -> list[str]:
    """Every failed check, worst first (``STATUSES`` order reversed); ``["ok"]`` if none."""
    found = []
    if not completed:
        found.append("diverged")
    if final_mode != planned_mode:
        found.append("wrong_assembly_mode")
    if crossings > crossings_planned:
        found.append("extra_crossings")
    if not (err_position <= tolerance.position and err_angle <= tolerance.angle):
        found.append("off_plan")
    return found or ["ok"]


@dataclass
class SimulationResult:
    """A simulated run of a planned trajectory.

    Attributes:
        status: one of :data:`STATUSES` (the worst check failed); findings: every check
            failed, worst first (``["ok"]`` if none); failure: why a diverged run stopped.
        controller: controller name; saturation: the limit or None; friction; mismatch.
        task_names, actuator_names: as in the plan; effort_units: (na,).
        t: (N,) times [s] (the plan's grid); x, xd, xdd: (N, nt) simulated task motion;
        q_full, v_full, a_full: (N, nv) tree joints; tau: (N, na) applied efforts;
        demand: (N, na) efforts asked by the controller before saturation;
        type2: (N,) Type 2 indicator of the simulated motion;
        closure: (N,) max |closure residual| [m or rad];
        err_task: (N,) distance to the plan over the task's position coordinates [m]
            (x, y, and z for the PAMINSA); err_angle: (N,) largest |error| of its angular
            coordinates [rad] (the PAMINSA's phi; zeros for the five-bar);
        err_joint: (N, na) actuated joint errors sim - plan [rad or m].
        planned_mode / final_mode: sign of the Type 2 indicator at the end of the plan and
        of the simulation; crossings_planned / crossings: sign changes of type2 along the
        plan and the simulation (samples with |type2| <= 1e-9 max |type2|, on the locus to
        rounding, are skipped; relative, so plans written with the former determinant
        scale of the indicator, ~1e-16 on the PAMINSA, count the same);
        tolerance: the :class:`Tolerance` of ``off_plan``; planned_samples: rows of the
        plan; angular_tasks: names of the angular task coordinates (in ``err_angle``);
        warnings: what the caller should be told (no record beside the CSV, ...).
        loop: the :class:`~crossing.sim.loop.ControlLoop` (rate, delay, encoder, noise).
    """

    status: str
    controller: str
    saturation: float | None
    friction: float
    mismatch: dict[str, float]
    robot: str
    task_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    effort_units: tuple[str, ...]
    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q_full: np.ndarray
    v_full: np.ndarray
    a_full: np.ndarray
    tau: np.ndarray
    demand: np.ndarray
    type2: np.ndarray
    closure: np.ndarray
    err_task: np.ndarray
    err_angle: np.ndarray
    err_joint: np.ndarray
    actuated_indices: list[int]
    s: np.ndarray
    s_d: np.ndarray
    s_dd: np.ndarray
    planned_mode: int
    final_mode: int
    crossings_planned: int
    crossings: int
    saturated_steps: int
    planned_peak: np.ndarray
    tolerance: Tolerance = DEFAULT_TOLERANCE
    qa_full: np.ndarray | None = None
    findings: list[str] = field(default_factory=lambda: ["ok"])
    failure: str = ""
    planned_samples: int = 0
    wall_time: float = 0.0
    angular_tasks: tuple[str, ...] = ()
    warnings: list[str] = field(default_factory=list)
    loop: ControlLoop = CONTINUOUS
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """The run followed the plan (status ``ok``)."""
        return self.status == "ok"

    @property
    def plan_status(self) -> tuple[str | None, str | None]:
        """``(method, status)`` of the plan, from the record beside its CSV.

        ``(None, None)`` without a record.
        """
        record = self.extra.get("record") or {}
        method, status = record.get("method"), record.get("status")
        return (
            method if isinstance(method, str) else None,
            status if isinstance(status, str) else None,
        )

    def plan_text(self) -> str:
        """What the plan was, for the status line.

        ``plan: quintic, status crossing_violated (the plan itself is not ok: ...)``.
        """
        method, status = self.plan_status
        if status is None:
            return "plan status unknown (no record beside the CSV)"
        text = f"plan: {method or 'unknown method'}, status {status}"
        if status != "ok":
            text += " (the plan itself is not ok: following it is no valid motion)"
        return text

    @property
    def max_err_task(self) -> float:
        """Largest task distance to the plan [m]."""
        return float(np.max(self.err_task))

    @property
    def final_err_task(self) -> float:
        """Task distance to the plan at the last sample [m]."""
        return float(self.err_task[-1])

    @property
    def max_err_angle(self) -> float:
        """Largest orientation error of the angular task coordinates [rad] (0 if none)."""
        return float(np.max(self.err_angle)) if self.err_angle.size else 0.0

    @property
    def max_err_joint(self) -> np.ndarray:
        """(na,) largest |actuated joint error| [rad or m]."""
        return np.max(np.abs(self.err_joint), axis=0)

    @property
    def max_effort(self) -> np.ndarray:
        """(na,) largest |applied effort| [N m or N]."""
        return np.max(np.abs(self.tau), axis=0)

    @property
    def saturated(self) -> bool:
        """Whether saturation clipped any effort evaluation."""
        return self.saturated_steps > 0

    @property
    def closure_drift(self) -> float:
        """Largest closure residual over the samples [m or rad]."""
        return float(np.max(self.closure))

    @property
    def mode_ok(self) -> bool:
        """The run completed and ended in the planned assembly mode (sign of type2)."""
        return self.status != "diverged" and self.final_mode == self.planned_mode

    @property
    def trajectory(self) -> SimulatedTrajectory:
        """The simulated motion as a :class:`crossing.trajectory.Trajectory` (+ err_task)."""
        ai = self.actuated_indices
        return SimulatedTrajectory(
            robot=self.robot,
            task_names=self.task_names,
            actuator_names=self.actuator_names,
            effort_units=self.effort_units,
            t=self.t,
            s=self.s,
            s_d=self.s_d,
            s_dd=self.s_dd,
            x=self.x,
            xd=self.xd,
            xdd=self.xdd,
            q=self.q_full[:, ai] if self.qa_full is None else self.qa_full,
            qd=self.v_full[:, ai],
            qdd=self.a_full[:, ai],
            tau=self.tau,
            type2=self.type2,
            q_full=self.q_full,
            err_task=self.err_task,
        )

    def table(self) -> tuple[list[str], np.ndarray]:
        """(columns, values): the plan's CSV table for the simulated motion + err_task."""
        return self.trajectory.table()

    def write_csv(self, path: str | os.PathLike) -> None:
        """Write :meth:`table` like a plan (:func:`crossing.trajectory.write_csv`).

        Raises:
            CrossingError: a value is not finite (nothing is written).
        """
        write_csv(self.trajectory, path)

    def outputs(
        self,
        path: str | os.PathLike | None,
        overrides: Sequence[str] = (),
        plot: str | os.PathLike | None = None,
        title: str | None = None,
    ) -> dict[str | os.PathLike, bytes]:
        """The files of this run, ``{target: bytes}``, for :func:`crossing.files.write_outputs`.

        Args:
            path: the CSV (``SIM.csv``; its record ``SIM.json`` goes beside it), or None.
            overrides: the ``--set`` strings as given (in the record).
            plot: the figure's file (format from its suffix), or None.
            title: the figure's title.

        Raises:
            CrossingError: a value is not finite (no CSV then).
        """
        import hashlib

        from crossing.record import record_bytes, record_path
        from crossing.trajectory import csv_bytes

        out: dict[str | os.PathLike, bytes] = {}
        if path is not None:
            csv = csv_bytes(self.trajectory)
            rec = self.record(overrides)
            rec["csv_sha256"] = hashlib.sha256(csv).hexdigest()
            out[path] = csv
            out[record_path(path)] = record_bytes(rec)
        if plot is not None:
            from crossing.sim.plot import render_simulation

            fmt = os.path.splitext(os.fspath(plot))[1].lower().lstrip(".") or "png"
            out[plot] = render_simulation(self, fmt, title)
        return out

    def write(
        self,
        path: str | os.PathLike,
        overrides: Sequence[str] = (),
        *,
        plot: str | os.PathLike | None = None,
        title: str | None = None,
        inputs: Sequence[str | os.PathLike] = (),
    ) -> Path:
        """Write the CSV, its JSON record beside it and the plot: all of them or none.

        Through :func:`crossing.files.write_outputs` (:meth:`outputs`): unique temporaries
        then atomic replacement; a target that is a symbolic link, a directory, a device,
        read-only or one of ``inputs`` is refused before anything is written.

        Args:
            path: the CSV (``SIM.csv``).
            overrides: the ``--set`` strings as given (in the record).
            plot: also write the figure there (:func:`crossing.sim.plot.render_simulation`).
            title: the figure's title.
            inputs: files the caller read (the planned CSV); none may be a target.

        Returns:
            The record's path (``SIM.json``).

        Raises:
            CrossingError: a value is not finite, a refused target, or an OS error while
                writing (nothing is written or replaced then).
        """
        from crossing import files
        from crossing.record import record_path

        files.write_outputs(self.outputs(path, overrides, plot, title), inputs)
        return record_path(path)

    def record(self, overrides: Sequence[str] = ()) -> dict[str, Any]:
        """The JSON record of this run (:mod:`crossing.record`, ``kind = "simulation"``).

        Args:
            overrides: the ``--set`` strings as given.
        """
        from crossing.record import FORMAT, VERSION, jsonable, versions

        problem = self.extra.get("problem")
        cols, _ = self.table()
        return jsonable(
            {
                "format": FORMAT,
                "version": VERSION,
                "kind": "simulation",
                "problem": problem.data if problem is not None else None,
                "overrides": list(overrides),
                "method": self.controller,
                "status": self.status,
                "found": self.ok,
                "message": self.summary()[1],
                "robot": self.robot,
                "columns": cols,
                "samples": len(self.t),
                "duration": float(self.t[-1]),
                "end_pose": self.x[-1],
                "solver": {
                    "findings": self.findings,
                    "failure": self.failure,
                    "max_err_task": self.max_err_task,
                    "max_err_angle": self.max_err_angle,
                    "tolerance": [self.tolerance.position, self.tolerance.angle],
                    "crossings": self.crossings,
                    "crossings_planned": self.crossings_planned,
                    "final_mode": self.final_mode,
                    "planned_mode": self.planned_mode,
                    "saturation": self.saturation,
                    "friction": self.friction,
                    "mismatch": self.mismatch,
                    "wall_time": self.wall_time,
                    "loop": self.loop.record(),
                },
                "versions": versions(),
            }
        )

    def _loop_text(self) -> str:
        lp = self.loop
        if lp.continuous:
            return ""
        text = f", rate {lp.rate:g} Hz"
        text += f", delay {lp.delay:g} s" if lp.delay else ""
        text += f", encoder {lp.encoder:g} counts" if lp.encoder else ""
        text += f", velocity filter {lp.velocity_filter:g} Hz" if lp.velocity_filter else ""
        text += f", noise {lp.noise:g}" if lp.noise else ""
        return text

    def summary(self) -> list[str]:
        """Lines for humans: the status first, then the numbers it was decided on."""
        u = " ".join
        tol = self.tolerance
        why = {
            "ok": "follows the plan",
            "off_plan": "task error beyond the tolerance",
            "extra_crossings": "more Type 2 crossings than planned",
            "wrong_assembly_mode": "ends in another assembly mode than planned",
            "diverged": self.failure or "the run stopped early",
        }
        lines = [
            f"simulate: controller {self.controller}, "
            + (f"saturation {self.saturation:g}" if self.saturation else "no saturation")
            + (f", friction {self.friction:g}" if self.friction else "")
            + ("".join(f", robot.{k} x{v:g}" for k, v in self.mismatch.items()))
            + self._loop_text(),
            f"status          {self.status}: {why[self.status]}"
            + (" (also " + ", ".join(self.findings[1:]) + ")" if len(self.findings) > 1 else "")
            + f"; {self.plan_text()}"
            + f"; {len(self.t)} of {self.planned_samples or len(self.t)} samples to "
            f"t = {self.t[-1]:.6g} s, {self.wall_time:.2f} s wall",
            f"task error      max {self.max_err_task:.3e} m, final {self.final_err_task:.3e} m"
            + (f", orientation max {self.max_err_angle:.3e} rad" if self.angular_tasks else "")
            + f" (tolerance {tol.position:g} m"
            + (f", {tol.angle:g} rad)" if self.angular_tasks else ")"),
            "joint error     max "
            + u(
                f"{n} {e:.3e}" for n, e in zip(self.actuator_names, self.max_err_joint, strict=True)
            ),
            "max effort      "
            + u(f"{n} {e:.4g}" for n, e in zip(self.actuator_names, self.max_effort, strict=True))
            + " (plan peak "
            + u(f"{e:.4g}" for e in self.planned_peak)
            + ")",
            f"saturation      {'hit' if self.saturated else 'not hit'}"
            + (f" ({self.saturated_steps} effort evaluations clipped)" if self.saturated else ""),
            f"closure drift   {self.closure_drift:.3e} (max residual)",
            f"assembly mode   end sign {self.final_mode:+d}, planned {self.planned_mode:+d}: "
            + ("as planned" if self.mode_ok else "NOT the planned mode")
            + f" (Type 2 crossings: {self.crossings}, planned {self.crossings_planned})",
        ]
        return lines
