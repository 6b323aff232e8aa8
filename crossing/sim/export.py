"""The plan resampled for a drive: one row per controller tick, per actuator q, q_d, q_dd, tau.

A drive runs its loop at a fixed rate and wants the reference at its ticks, not at the
planner's samples. :func:`export_plan` samples the plan at ``t_k = k / rate`` with the
interpolants the simulator's controllers use (:class:`crossing.sim.plan.PlannedMotion`:
cubic Hermite positions with the planned velocities as slopes, cubic Hermite velocities
with the planned accelerations as slopes, whose derivative is the acceleration column;
cubic-spline efforts), from ``t = 0`` to the first tick at or after the plan's end;
ticks after the end hold the end (the plan's values at its last time). The CSV columns
are ``t``, then per actuator ``NAME``, ``NAME_d``, ``NAME_dd``, ``tau_NAME``; the record
beside it says the rate, the unit of every column and where the plan came from.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.sim.arguments import number
from crossing.sim.plan import PlannedMotion

__all__ = ["DriveReference", "export_plan", "MAX_ROWS"]

MAX_ROWS = 10_000_000
"""Most rows of an export (10 s at 1 MHz)."""


@dataclass
class DriveReference:
    """The plan at a drive's ticks.

    Attributes:
        rate: ticks per second [Hz]; t: (K,) tick times [s]; actuator_names; units:
        (na,) position units (``rad`` or ``m``); q, qd, qdd: (K, na) positions,
        velocities, accelerations; tau: (K, na) feedforward efforts [N m or N];
        duration: the plan's last time [s]; source: the plan.
    """

    rate: float
    t: np.ndarray
    actuator_names: tuple[str, ...]
    units: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    duration: float
    source: str = ""

    def columns(self) -> dict[str, str]:
        """``{column: unit}`` in CSV order."""
        out = {"t": "s"}
        for n, u in zip(self.actuator_names, self.units, strict=True):
            eff = "N" if u == "m" else "N m"
            out.update({n: u, f"{n}_d": f"{u}/s", f"{n}_dd": f"{u}/s^2", f"tau_{n}": eff})
        return out

    def csv_bytes(self) -> bytes:
        """The CSV text (12 significant digits, like a plan's)."""
        cols = [self.t[:, None]]
        for i in range(len(self.actuator_names)):
            cols += [self.q[:, [i]], self.qd[:, [i]], self.qdd[:, [i]], self.tau[:, [i]]]
        data = np.hstack(cols)
        lines = [",".join(self.columns())]
        lines += [",".join(f"{v + 0.0:.12g}" for v in row) for row in data]
        return ("\n".join(lines) + "\n").encode("utf-8")

    def record(self, csv: bytes) -> dict[str, Any]:
        """The JSON record beside the CSV (rate, units, source, hash)."""
        from crossing.record import FORMAT, VERSION, versions

        return {
            "format": FORMAT,
            "version": VERSION,
            "kind": "drive_reference",
            "rate": self.rate,
            "rate_unit": "Hz",
            "period": 1.0 / self.rate,
            "rows": len(self.t),
            "duration": self.duration,
            "units": self.columns(),
            "interpolation": (
                "positions: cubic Hermite (planned velocities as slopes); velocities: cubic "
                "Hermite (planned accelerations as slopes); accelerations: its derivative; "
                "efforts: cubic spline; ticks after the plan's end hold its last values"
            ),
            "source": self.source,
            "csv_sha256": hashlib.sha256(csv).hexdigest(),
            "versions": versions(),
        }


def export_plan(plan: PlannedMotion, mech, rate: float) -> DriveReference:
    """Sample ``plan`` (of robot ``mech``) at ``rate`` [Hz] for a drive.

    Raises:
        ProblemError: ``rate`` not a finite number > 0, or more than :data:`MAX_ROWS` rows.
    """
    rate = number("rate", rate, unit="Hz", example="1000")
    duration = float(plan.t[-1])
    n = math.ceil(duration * rate - 1e-9) + 1
    if n > MAX_ROWS:
        raise ProblemError(
            f"rate {rate:g} Hz: {n:,} rows over {duration:.6g} s, at most {MAX_ROWS:,}; "
            "lower the rate",
            argument="rate",
            value=rate,
        )
    t = np.arange(n) / rate
    s = np.minimum(t, duration)
    units = tuple("m" if u == "N" else "rad" for u in mech.effort_units)
    return DriveReference(
        rate=rate,
        t=t,
        actuator_names=tuple(mech.actuator_names),
        units=units,
        q=np.asarray(plan.qa_at(s)),
        qd=np.asarray(plan.qad_at(s)),
        qdd=np.asarray(plan.qadd_at(s)),
        tau=np.asarray(plan.tau_at(s)),
        duration=duration,
        source=os.fspath(plan.source),
    )
