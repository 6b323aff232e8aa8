"""Controllers of a simulated run and their gains.

``tau_ff`` is the planned effort, interpolated in time (:mod:`crossing.sim.plan`):

- ``feedforward``: ``tau = tau_ff``.
- ``pd``: ``tau = tau_ff + Kp (qa_plan - qa) + Kd (qda_plan - qda)`` on the actuated
  joints; defaults ``Kp = 100 N m/rad``, ``Kd = 5 N m s/rad`` on every actuator (sized for
  the five-bar), per-actuator gains, or :func:`bandwidth_gains` (``Kp = w^2 Ma_ii``,
  ``Kd = 2 w Ma_ii`` from the actuated inertia at the first pose) for any robot.
- ``computed-torque``: task-space computed torque on the *nominal* model: the efforts
  whose constrained accelerations give the task acceleration ``xdd_plan + Kp ex + Kd exd``
  (``Kp = 900 1/s^2``, ``Kd = 60 1/s``, critically damped at 30 rad/s), solved by damped
  least squares around ``tau_ff`` (weight ``0.02 |B|``, B the map from efforts to task
  accelerations). At a Type 2 singularity B loses rank (the actuators do no work along the
  uncontrollable motion) and the damping keeps the efforts bounded, close to ``tau_ff``.
- ``crossing-aware``: ``tau = tau_ff + Ma_reg(t) (w^2 ea + 2 zeta w ead)``, ``ea =
  qa_plan - qa``, with ``Ma_reg(t)`` the actuated inertia of the nominal model along the
  *plan* (precomputed at the plan's samples, linear in between), regularised at the
  singularity (:func:`crossing.sim.dynamics.regularised_inertia`) and capped at
  ``Gains.inertia_cap`` (3) times its largest value at the best-conditioned pose, and the
  bandwidth
  ``w = Gains.bandwidth`` (30 rad/s, ``zeta = 1``). It reads only the actuated joints,
  solves no direct kinematics and inverts no model at the measured state: the computed
  torque on the actuated dynamics, ``Ma(q) (qadd + Kp ea + Kd ead) + ca(q, v)``, has a
  finite sum on the plan (``= tau_ff``, the plan meets the crossing condition) but terms
  that diverge at a Type 2 pose off the plan; this law keeps the finite part
  (``tau_ff``) and shapes the feedback with a bounded inertia. docs/control.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from crossing.errors import ProblemError
from crossing.mechanism import ClosedLoopMechanism
from crossing.sim.arguments import number
from crossing.sim.dynamics import (
    ClosedLoopDynamics,
    actuated_inertia,
    locked_sigma_min,
    regularised_inertia,
)
from crossing.sim.plan import PlannedMotion

__all__ = [
    "CONTROLLERS",
    "MAX_BANDWIDTH_STEP",
    "Gains",
    "bandwidth_gains",
    "gain_vector",
    "make_controller",
    "parse_gains",
    "plan_inertia",
]

CONTROLLERS: tuple[str, ...] = ("feedforward", "pd", "computed-torque", "crossing-aware")
"""Accepted controller names."""

MAX_BANDWIDTH_STEP = 2.0
"""Largest ``pd_bandwidth * step`` [-]: RK4 is stable for a real pole below 2.78/step, and
a critically damped PD of bandwidth w puts a double pole at -w."""

Control = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Gains:
    """Controller gains (see the module docstring).

    Attributes:
        kp, kd: joint PD on the actuated joints [N m/rad or N/m, N m s/rad or N s/m]
            (``pd``): one number for every actuator, or one per actuator (na,).
            :func:`bandwidth_gains` sizes them from the actuated inertia.
        task_kp, task_kd: task-space gains [1/s^2, 1/s] (``computed-torque``).
        damping: relative damping of the computed-torque inversion [-].
        bandwidth: closed-loop bandwidth of ``crossing-aware`` [rad/s] (critically damped).
        regularisation: relative damping of its actuated inertia at the singularity [-].
        inertia_cap: its inertia's eigenvalues are at most this many times the largest
            one at the plan's best-conditioned pose [-].
    """

    kp: float | tuple[float, ...] = 100.0
    kd: float | tuple[float, ...] = 5.0
    task_kp: float = 900.0
    task_kd: float = 60.0
    damping: float = 0.02
    bandwidth: float = 30.0
    regularisation: float = 0.1
    inertia_cap: float = 3.0


def gain_vector(value: object, name: str, na: int) -> np.ndarray:
    """(na,) gains from one number or na numbers.

    Raises:
        ProblemError: not numbers, wrong count, or not finite and >= 0.
    """
    try:
        g = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise ProblemError(
            f"{name} {value!r}: gains must be numbers", argument=name, value=repr(value)
        ) from None
    if g.ndim != 1 or len(g) not in (1, na):
        raise ProblemError(
            f"{name}: give one gain or {na} (one per actuator), not {g.size}",
            argument=name,
            gain=name,
        )
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ProblemError(f"{name}: gains must be finite and >= 0", argument=name, gain=name)
    return np.broadcast_to(g, (na,)).copy()


def bandwidth_gains(
    mech: ClosedLoopMechanism, kin, omega: float, zeta: float = 1.0, base: Gains | None = None
) -> Gains:
    """Joint PD gains for a closed-loop bandwidth ``omega`` [rad/s] on every actuator.

    ``kp_i = omega^2 Ma_ii``, ``kd_i = 2 zeta omega Ma_ii`` with ``Ma`` the actuated
    inertia at ``kin`` (:func:`crossing.sim.dynamics.actuated_inertia`); the other fields
    from ``base``. Values for the thesis robots: docs/simulation.md.

    Raises:
        ProblemError: ``omega`` or ``zeta`` not a finite number > 0 (or gains that
            overflow), or a singular pose.
    """
    omega = number("pd_bandwidth", omega, unit="rad/s", example="30")
    zeta = number("damping", zeta, example="1")
    ma = np.diag(actuated_inertia(mech, kin))
    with np.errstate(all="ignore"):
        kp = float(omega) ** 2 * ma if omega < 1e150 else np.full_like(ma, np.inf)
        kd = 2 * zeta * omega * ma
    if not (np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))):
        raise ProblemError(
            f"pd_bandwidth {omega:g} rad/s: the gains overflow; give a bandwidth below "
            "the step's limit (2 / step)",
            argument="pd_bandwidth",
            value=omega,
        )
    return replace(
        base or Gains(),
        kp=tuple(float(v) for v in kp),
        kd=tuple(float(v) for v in kd),
    )


def parse_gains(text: str | float | Sequence[float], flag: str = "kp") -> tuple[float, ...]:
    """``"100"`` or ``"400,400,400,49000"`` (one gain, or one per actuator) -> floats.

    Args:
        text: the gains.
        flag: the name to put in messages (``kp``, ``--kd`` ...).

    Raises:
        ProblemError: not numbers.
    """
    try:
        if isinstance(text, str):
            return tuple(float(v) for v in text.split(","))
        return tuple(float(v) for v in np.atleast_1d(np.asarray(text, dtype=float)))
    except (TypeError, ValueError, OverflowError):
        raise ProblemError(
            f"{flag} {text!r}: expected a number or comma-separated numbers, one per "
            "actuator (e.g. 400,400,400,49000)",
            argument=flag.lstrip("-"),
            flag=flag,
        ) from None


def make_controller(
    name: str, gains: Gains, plan: PlannedMotion, nominal: ClosedLoopMechanism
) -> Control:
    """``control(t, q, v) -> tau`` (na,) for controller ``name`` on the nominal model.

    ``gains.kp``/``kd`` must already be (na,) vectors (:func:`gain_vector`).

    Raises:
        ProblemError: unknown controller.
    """
    if name == "feedforward":
        return lambda t, q, v: plan.tau_at(t)
    ai = list(nominal.actuated_indices)
    pos = nominal.actuated_positions  # q (nq,) -> actuated positions (na,)
    if name == "pd":
        kp, kd = np.asarray(gains.kp, float), np.asarray(gains.kd, float)

        def pd(t, q, v):
            return plan.tau_at(t) + kp * (plan.qa_at(t) - pos(q)) + kd * (plan.qad_at(t) - v[ai])

        return pd
    if name == "crossing-aware":
        return _crossing_aware(gains, plan, nominal)
    if name != "computed-torque":
        raise ProblemError(
            f"unknown controller {name!r}; choose one of: {', '.join(CONTROLLERS)}",
            argument="controller",
            controller=name,
        )
    ct = ClosedLoopDynamics(nominal, 0.0, (0.0, 0.0))

    def computed_torque(t, q, v):
        # nominal model at the measured state; accelerations are affine in tau
        st = ct.state(q, v)
        _, tdrift = nominal.drifts(q, v)
        a0, A = st.affine_acceleration()
        Jt = st.kin.task_jacobian
        c0 = Jt @ a0 + tdrift
        B = Jt @ A
        x, xd = st.kin.task, Jt @ v
        g = gains
        want = plan.xdd_at(t) + g.task_kp * (plan.x_at(t) - x) + g.task_kd * (plan.xd_at(t) - xd)
        tff = plan.tau_at(t)
        mu2 = (g.damping * np.linalg.norm(B, 2)) ** 2
        r = want - c0 - B @ tff
        return tff + np.linalg.solve(B.T @ B + mu2 * np.eye(B.shape[1]), B.T @ r)

    return computed_torque


_INERTIA_CACHE: dict[tuple, np.ndarray] = {}
"""Regularised inertias along a plan, per (robot, parameters, plan, damping): a Monte
Carlo run (:mod:`crossing.sim.robust`) simulates one plan on one nominal model many
times. At most :data:`_INERTIA_CACHE_SIZE` entries (the oldest dropped)."""
_INERTIA_CACHE_SIZE = 8


def plan_inertia(
    plan: PlannedMotion, nominal: ClosedLoopMechanism, reg: float, cap: float = math.inf
) -> np.ndarray:
    """(N, na, na) regularised actuated inertia of ``nominal`` at the plan's samples.

    The poses solved along the plan by continuation from its first sample
    (:func:`crossing.kinematics.solve_pose`), then
    :func:`crossing.sim.dynamics.regularised_inertia` with ``mu = reg * s``, ``s`` the
    largest over the plan of the smallest singular value of ``[Jc; S]`` (the plan's
    best-conditioned pose: the inertia is the exact one to ``O(reg^2)`` there and bounded
    at the crossing), its eigenvalues clipped to ``cap`` times the largest one at that
    pose (the gains near the crossing at most ``cap`` times those elsewhere). Cached
    (:data:`_INERTIA_CACHE`).
    """
    import hashlib

    from crossing.kinematics import solve_pose

    key = (
        nominal.name,
        repr(sorted((str(k), repr(v)) for k, v in nominal.params.items())),
        hashlib.sha256(np.ascontiguousarray(plan.x).tobytes()).hexdigest(),
        float(reg),
        float(cap),
    )
    hit = _INERTIA_CACHE.get(key)
    if hit is not None:
        return hit
    kins, guess = [], None
    for x in plan.x:
        kins.append(solve_pose(nominal, x, guess, check_workspace=False))
        guess = kins[-1].q
    sig = [locked_sigma_min(nominal, kin) for kin in kins]
    best = int(np.argmax(sig))
    inertia = np.array([regularised_inertia(nominal, kin, reg * sig[best]) for kin in kins])
    if math.isfinite(cap):
        top = cap * float(np.max(np.linalg.eigvalsh(inertia[best])))
        w, V = np.linalg.eigh(inertia)
        inertia = np.einsum("kij,kj,klj->kil", V, np.minimum(w, top), V)
    if len(_INERTIA_CACHE) >= _INERTIA_CACHE_SIZE:
        _INERTIA_CACHE.pop(next(iter(_INERTIA_CACHE)))
    _INERTIA_CACHE[key] = inertia
    return inertia


def _crossing_aware(gains: Gains, plan: PlannedMotion, nominal: ClosedLoopMechanism) -> Control:
    """The ``crossing-aware`` law (module docstring): feedforward + inertia-shaped PD."""
    w = number("bandwidth", gains.bandwidth, unit="rad/s", example="30")
    reg = number("regularisation", gains.regularisation, example="0.1")
    cap = number("inertia_cap", gains.inertia_cap, example="3")
    na = nominal.n_act
    flat = plan_inertia(plan, nominal, reg, cap).reshape(len(plan.t), -1)
    t_plan = plan.t
    ai = list(nominal.actuated_indices)
    pos = nominal.actuated_positions
    kp, kd = w * w, 2.0 * w

    def law(t, q, v):
        Ma = np.array([np.interp(t, t_plan, c) for c in flat.T]).reshape(na, na)
        ea = plan.qa_at(t) - pos(q)
        ead = plan.qad_at(t) - v[ai]
        return plan.tau_at(t) + Ma @ (kp * ea + kd * ead)

    return law
