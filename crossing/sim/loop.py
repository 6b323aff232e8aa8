"""The control loop of a simulated run: rate, measurement delay, encoders, effort noise.

A real drive does not apply ``control(t, q, v)`` continuously on exact state. With a
:class:`ControlLoop` of ``rate`` f [Hz] the controller runs at the ticks ``t_k = k / f``
and its effort is held constant until the next tick (zero-order hold); what it reads at
``t_k`` is the measurement taken at ``t_k - delay`` (before ``t = 0`` the robot holds its
initial state), on which:

- ``encoder`` N [counts per turn, or per metre for a prismatic actuator] quantises every
  actuated joint: the count is ``floor(q / d)`` with ``d = 2 pi / N`` (``1 / N`` for a
  slider) and the reading the centre of its cell, ``(count + 1/2) d``
  (:func:`quantise`); the actuated velocities are then estimated
  (:data:`VELOCITY_ESTIMATOR`): the backward difference of two successive readings over
  the tick period, ``(r_k - r_(k-1)) f``, the first tick reading the initial velocity
  (the start state is known); with ``velocity_filter`` fc [Hz] that difference goes
  through a first-order low-pass, ``v_k = v_(k-1) + a (d_k - v_(k-1))``,
  ``a = 1 - exp(-2 pi fc / f)`` (the exact discretisation of ``1 / (1 + s / (2 pi fc))``
  for a held input). The passive joints of the measured state (the full-state
  controllers read them) are the simulated ones at the measurement instant, exact: a real
  robot estimates them (direct kinematics, ill-conditioned at the singularity), which is
  not modelled;
- ``noise`` sigma [N m or N] adds white Gaussian effort noise (torque ripple), drawn once
  per tick from ``numpy.random.default_rng(seed)``, to the controller's effort before the
  saturation.

The defaults (``rate`` None) are the continuous ideal loop: the effort evaluated at every
RK4 stage on the exact state (:func:`crossing.sim.integration.integrate`), bit for bit the
runs made before this loop existed. Delay, encoder and noise need a rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.sim.arguments import number

__all__ = [
    "CONTINUOUS",
    "VELOCITY_ESTIMATOR",
    "ControlLoop",
    "Sensor",
    "control_loop",
    "quantise",
    "tick_times",
]

VELOCITY_ESTIMATOR = (
    "backward difference of successive quantised readings over the tick period "
    "((r_k - r_(k-1)) * rate); the first tick reads the initial velocity"
)
"""How the actuated velocities are estimated from encoder readings (in the record)."""

EVENT_TOLERANCE = 1e-9
"""Relative tolerance [-] under which a tick or measurement instant is one of the plan's
sample times (merged onto it, so that the grid keeps its samples exactly)."""


@dataclass(frozen=True)
class ControlLoop:
    """How the controller meets the robot (see the module docstring).

    Attributes:
        rate: controller rate [Hz], or None (continuous, the ideal loop).
        delay: measurement delay [s], >= 0.
        encoder: counts per turn (revolute) or per metre (prismatic) of the actuated
            joints' encoders, or None (exact positions and velocities).
        noise: standard deviation of the effort noise [N m or N], >= 0.
        seed: seed of the noise generator (0 if None).
        velocity_filter: cutoff [Hz] of the low-pass on the encoder velocity estimate,
            or None (the raw backward difference).
    """

    rate: float | None = None
    delay: float = 0.0
    encoder: float | None = None
    noise: float = 0.0
    seed: int | None = None
    velocity_filter: float | None = None

    @property
    def continuous(self) -> bool:
        """The ideal loop: the effort at every integration stage on the exact state."""
        return self.rate is None

    @property
    def period(self) -> float:
        """Tick period [s] (0 for the continuous loop)."""
        return 0.0 if self.rate is None else 1.0 / self.rate

    def record(self) -> dict[str, Any]:
        """The loop as written in a simulation record (units in the key names' doc)."""
        return {
            "rate": self.rate,
            "rate_unit": "Hz",
            "hold": "continuous" if self.continuous else "zero-order hold between ticks",
            "delay": self.delay,
            "delay_unit": "s",
            "encoder": self.encoder,
            "encoder_unit": "counts per turn (revolute) or per metre (prismatic)",
            "velocity_estimator": VELOCITY_ESTIMATOR if self.encoder else "exact",
            "velocity_filter": self.velocity_filter,
            "velocity_filter_unit": "Hz (first-order low-pass cutoff)",
            "quantisation": "reading = (floor(q / d) + 1/2) d" if self.encoder else "none",
            "noise": self.noise,
            "noise_unit": "N m or N (standard deviation per tick)",
            "seed": self.seed,
        }


CONTINUOUS = ControlLoop()
"""The continuous ideal loop (the default)."""


def control_loop(
    rate: float | None = None,
    delay: float | None = None,
    encoder: float | None = None,
    noise: float | None = None,
    seed: int | None = None,
    velocity_filter: float | None = None,
) -> ControlLoop:
    """A checked :class:`ControlLoop`.

    Raises:
        ProblemError: a value not a finite number of the right sign, or a delay, encoder
            or noise without a rate (they act at the ticks).
    """
    rate = number("rate", rate, optional=True, unit="Hz", example="1000")
    delay = number("delay", 0.0 if delay is None else delay, positive=False, unit="s")
    encoder = number("encoder", encoder, optional=True, unit="counts per turn", example="131072")
    noise = number("noise", 0.0 if noise is None else noise, positive=False, unit="N m or N")
    velocity_filter = number("velocity_filter", velocity_filter, optional=True, unit="Hz")
    if velocity_filter is not None and encoder is None:
        raise ProblemError(
            "velocity_filter filters the encoder velocity estimate: give encoder too",
            argument="velocity_filter",
        )
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        raise ProblemError(f"seed {seed!r}: must be an integer", argument="seed")
    if rate is None:
        given = [n for n, v in (("delay", delay), ("encoder", encoder), ("noise", noise)) if v]
        if given:
            raise ProblemError(
                f"{given[0]} acts at the controller's ticks: give rate too (e.g. rate 1000 Hz)",
                argument=given[0],
            )
    elif rate * 1e-9 > 1:
        raise ProblemError(f"rate {rate:g} Hz: at most 1e9 Hz", argument="rate", value=rate)
    return ControlLoop(
        rate, delay, encoder, noise, None if seed is None else int(seed), velocity_filter
    )


def quantise(values: np.ndarray, counts: float, prismatic: np.ndarray | None = None) -> np.ndarray:
    """Encoder readings of joint positions: ``(floor(q / d) + 1/2) d``.

    Args:
        values: (..., n) positions [rad or m].
        counts: counts per turn (revolute) or per metre (prismatic), > 0.
        prismatic: (n,) bools, True where the joint is a slider (``d = 1 / counts``);
            None: all revolute (``d = 2 pi / counts``).

    Returns:
        (..., n) readings [rad or m], the centres of the counts' cells.
    """
    q = np.asarray(values, float)
    d = np.full(q.shape[-1], 2 * math.pi / counts)
    if prismatic is not None:
        d[np.asarray(prismatic, bool)] = 1.0 / counts
    return (np.floor(q / d) + 0.5) * d


def tick_times(loop: ControlLoop, t0: float, t1: float) -> np.ndarray:
    """(K,) tick instants ``k / rate`` in [t0, t1) [s] (t0 = 0 for a plan)."""
    T = loop.period
    k0 = math.ceil(t0 / T - EVENT_TOLERANCE)
    k1 = math.ceil(t1 / T - EVENT_TOLERANCE)
    return np.arange(k0, k1) * T


class Sensor:
    """What the controller reads: delayed, quantised actuated joints, estimated velocities.

    Args:
        loop: the loop (rate, encoder).
        q_act: (na,) indices in q of the actuated joints.
        v_act: (na,) indices in v of the actuated joints.
        prismatic: (na,) True for sliders.
        v0: (nv,) initial velocity (the first tick's velocity estimate).
    """

    def __init__(self, loop: ControlLoop, q_act, v_act, prismatic, v0: np.ndarray) -> None:
        self.loop = loop
        self.q_act, self.v_act = list(q_act), list(v_act)
        self.prismatic = np.asarray(prismatic, bool)
        self._last: np.ndarray | None = None
        self._v0 = np.asarray(v0, float)[self.v_act]
        self._v = self._v0.copy()
        fc = loop.velocity_filter
        self._alpha = 1.0 if not fc else 1.0 - math.exp(-2 * math.pi * fc / loop.rate)

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured ``(q, v)`` of the true state (q (nq,), v (nv,)); one call a tick."""
        if not self.loop.encoder:
            return q.copy(), v.copy()
        qm, vm = q.copy(), v.copy()
        r = quantise(q[self.q_act], self.loop.encoder, self.prismatic)
        qm[self.q_act] = r
        if self._last is not None:
            raw = (r - self._last) * self.loop.rate
            self._v = self._v + self._alpha * (raw - self._v)
        vm[self.v_act] = self._v
        self._last = r
        return qm, vm
