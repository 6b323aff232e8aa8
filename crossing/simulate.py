"""Forward simulation of a planned trajectory through the closed-loop dynamics.

The thesis checks its laws in ADAMS and on the prototype (figs 5.4, 5.5, 5.7-5.10);
this module is the same check on the Pinocchio model: drive the robot with the planned
efforts (optionally with a tracking controller, saturated actuators, a perturbed model
and viscous friction) and see whether the motion follows the plan through the Type 2
singularity and ends in the planned assembly mode.

Dynamics. The tree (``q``, ``v`` of size nv) with the loop closures as constraints::

    M(q) a + h(q, v) + F v = S^T tau + Jc^T lam
    Jc a = -Jcdot v - 2 zeta omega Jc v - omega^2 phi(q)        (Baumgarte)

``M`` (crba, or RNEA columns when the tree is not numbered depth-first, see
:meth:`ClosedLoopDynamics.mass_matrix`) and ``h`` (nonLinearEffects) come from Pinocchio
through :mod:`crossing._pin`; ``Jc``, ``phi`` and ``Jcdot v`` from the mechanism. The KKT
matrix ``[M Jc^T; Jc 0]`` is regular wherever ``Jc`` has full row rank (M is positive
definite), so the forward dynamics is well posed *through* a Type 2 singularity: only
the actuator-locked system ``[Jc; S]`` is singular there. (Pinocchio 4's own
``constraintDynamics`` now goes through a reworked constraint-model API; the KKT system
above is solved here with numpy instead, with the same M and h.)

Integration: fixed-step RK4 with at most ``step`` seconds per step, subdividing every
interval of the plan's time grid, so each planned sample (and the crossing instant,
which is one of them for the crossing laws) is an integration node.

Controllers (``tau_ff`` is the planned effort, interpolated in time):
    feedforward:      ``tau = tau_ff``.
    pd:               ``tau = tau_ff + Kp (qa_plan - qa) + Kd (qda_plan - qda)`` on the
                      actuated joints; defaults ``Kp = 100 N m/rad``, ``Kd = 5 N m s/rad``
                      on every actuator (about 25 rad/s bandwidth for the five-bar's
                      0.15-0.22 kg m^2 actuated inertia, but 1.4 rad/s for the
                      PAMINSA's 54 kg vertical slider). Per-actuator gains, or
                      ``pd_bandwidth`` (:func:`bandwidth_gains`: ``Kp = w^2 Ma_ii``,
                      ``Kd = 2 w Ma_ii`` from the actuated inertia at the first pose),
                      size them for any robot.
    computed-torque:  task-space computed torque on the *nominal* model: the efforts
                      whose constrained accelerations give the task acceleration
                      ``xdd_plan + Kp ex + Kd exd`` (``Kp = 900 1/s^2``, ``Kd = 60 1/s``,
                      critically damped at 30 rad/s), solved by damped least squares
                      around ``tau_ff`` (weight ``0.02 |B|``, B the map from efforts to
                      task accelerations). At a Type 2 singularity B loses rank (the
                      actuators do no work along the uncontrollable motion) and the
                      damping keeps the efforts bounded, close to ``tau_ff`` there.

Saturation clips each ``|tau_i| <= limit`` after the controller; mismatch builds the
simulated robot with scaled parameters (``{"m1": 1.1}`` means m1 x 1.1) while the
controller keeps the nominal model; friction is viscous on every tree joint.

Output (``SIM.csv``, :meth:`SimulationResult.write_csv`): the plan's CSV columns on the
plan's time grid for the *simulated* motion (task and actuated-joint positions,
velocities, accelerations; applied efforts; the simulated Type 2 indicator; ``s``,
``s_d``, ``s_dd`` as the projection of the simulated task motion on the problem's line),
plus ``err_task``, the task-space distance to the planned motion [m].

Mass matrix: Pinocchio's CRBA needs the joints numbered depth-first; the PAMINSA tree
is not, so M comes from RNEA there (:meth:`ClosedLoopDynamics.mass_matrix`). With CRBA's
M the PAMINSA's planned efforts had driven it 0.12 m off the plan, at any step.

On the ideal rigid five-bar the unclipped quintic feedforward (the sampled plan, whose
effort spike near the pole is finite) still crosses and ends in the planned mode
(task error 2.3e-7 m with cubic, 6.0e-6 m with linear effort interpolation); the failure
shows with saturation (1.1e-3 m at twice the 8th-order law's peak, against 1.9e-10 m for
the 8th-order law, which that limit never clips).

PAMINSA-4D3L (``paminsa_thesis``, piecewise law, 241 samples, 1 ms; the same to two
digits at 5 ms, 3x faster): feedforward on the ideal model 1.5e-7 m (x, y, z) and
2.9e-7 rad (phi), closure 3e-12, one Type 2 crossing as planned, planned mode at the end;
that error is the cubic interpolation of the efforts between the 10 ms samples (2.0e-8 m
with 481 samples; step-independent). With ``robot.m_pl=1.2`` (platform 20 % heavier)
feedforward falls off the plan (0.64 m, 4 crossings, wrong mode), pd with the default
gains 0.42 m, pd at ``pd_bandwidth=30`` 8.8e-4 m, computed-torque 5.7e-3 m; all of these
three end in the planned mode after one crossing. Ideal model: pd 3.9e-8 m,
computed-torque 2.7e-8 m.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from crossing import _pin
from crossing.errors import ProblemError, TrajectoryFileError
from crossing.kinematics import joint_velocity, solve_pose
from crossing.mechanism import ClosedLoopMechanism
from crossing.singularity import type2_indicator
from crossing.trajectory import csv_columns, read_csv, write_csv

__all__ = [
    "CONTROLLERS",
    "Gains",
    "actuated_inertia",
    "bandwidth_gains",
    "ClosedLoopDynamics",
    "Integration",
    "integrate",
    "SimulationResult",
    "simulate",
    "parse_mismatch",
    "parse_gains",
    "cli_run",
]

CONTROLLERS: tuple[str, ...] = ("feedforward", "pd", "computed-torque")
"""Accepted controller names."""


@dataclass(frozen=True)
class Gains:
    """Controller gains (see the module docstring).

    Attributes:
        kp, kd: joint PD on the actuated joints [N m/rad or N/m, N m s/rad or N s/m]
            (``pd``): one number for every actuator, or one per actuator (na,).
            :func:`bandwidth_gains` sizes them from the actuated inertia.
        task_kp, task_kd: task-space gains [1/s^2, 1/s] (``computed-torque``).
        damping: relative damping of the computed-torque inversion [-].
    """

    kp: float | tuple[float, ...] = 100.0
    kd: float | tuple[float, ...] = 5.0
    task_kp: float = 900.0
    task_kd: float = 60.0
    damping: float = 0.02


def _gain_vector(value, name: str, na: int) -> np.ndarray:
    """(na,) gains from one number or na numbers; ProblemError if not finite and >= 0."""
    g = np.atleast_1d(np.asarray(value, dtype=float))
    if g.ndim != 1 or len(g) not in (1, na):
        raise ProblemError(
            f"{name}: give one gain or {na} (one per actuator), not {len(g)}", gain=name
        )
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ProblemError(f"{name}: gains must be finite and >= 0", gain=name)
    return np.broadcast_to(g, (na,)).copy()


def actuated_inertia(mech: ClosedLoopMechanism, kin) -> np.ndarray:
    """(na, na) inertia seen by the actuators at ``kin``: ``G^T M G`` [kg m^2 or kg].

    ``G`` (nv, na) maps actuated-joint velocities to all joint velocities through the
    closure (``[Jc; S] G = [0; I]``), so the kinetic energy is ``qda^T (G^T M G) qda / 2``.
    Measured at the thesis start poses: five-bar diag (0.153, 0.215) kg m^2; PAMINSA
    (0.438, 0.438, 0.438) kg m^2 for q1..q3 and 54.4 kg for the vertical slider qv.

    Raises:
        ProblemError: ``kin`` is a Type 2 singular pose (``[Jc; S]`` not invertible).
    """
    nc, na = kin.closure_jacobian.shape[0], mech.n_act
    A = np.vstack([kin.closure_jacobian, mech.S])
    rhs = np.vstack([np.zeros((nc, na)), np.eye(na)])
    try:
        G = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        raise ProblemError(
            f"{mech.name}: no actuated inertia at a Type 2 singular pose; give the gains"
        ) from None
    M = ClosedLoopDynamics(mech).mass_matrix(kin.q)
    return G.T @ M @ G


def bandwidth_gains(
    mech: ClosedLoopMechanism, kin, omega: float, zeta: float = 1.0, base: Gains | None = None
) -> Gains:
    """Joint PD gains for a closed-loop bandwidth ``omega`` [rad/s] on every actuator.

    ``kp_i = omega^2 Ma_ii``, ``kd_i = 2 zeta omega Ma_ii`` with ``Ma`` the actuated
    inertia at ``kin`` (:func:`actuated_inertia`); the other fields from ``base``.
    At 30 rad/s: five-bar kp (138, 194), PAMINSA kp (394, 394, 394, 48960).

    Raises:
        ProblemError: ``omega`` or ``zeta`` not finite and > 0, or a singular pose.
    """
    if not (math.isfinite(omega) and omega > 0 and math.isfinite(zeta) and zeta > 0):
        raise ProblemError(f"bandwidth {omega:g} rad/s, damping {zeta:g}: both must be > 0")
    ma = np.diag(actuated_inertia(mech, kin))
    return replace(
        base or Gains(),
        kp=tuple(float(v) for v in omega**2 * ma),
        kd=tuple(float(v) for v in 2 * zeta * omega * ma),
    )


# ------------------------------------------------------------------- dynamics


class ClosedLoopDynamics:
    """Constrained forward dynamics of a :class:`ClosedLoopMechanism`.

    Args:
        mech: the mechanism.
        friction: viscous coefficient on every tree joint [N m s/rad or N s/m], >= 0.
        baumgarte: (omega [rad/s], zeta [-]) of the closure stabilisation.
    """

    def __init__(
        self,
        mech: ClosedLoopMechanism,
        friction: float = 0.0,
        baumgarte: tuple[float, float] = (20.0, 1.0),
    ) -> None:
        self.mech = mech
        self.friction = float(friction)
        self.omega, self.zeta = (float(v) for v in baumgarte)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(nv, nv) tree mass matrix at ``q``, right for any joint order.

        :func:`crossing._pin.mass_matrix`: Pinocchio's CRBA is wrong on trees not numbered
        depth-first (the PAMINSA's), which made the planned efforts drive the simulated
        robot 0.12 m away from the plan; such trees get RNEA columns there.
        """
        m = self.mech
        return _pin.mass_matrix(m.model, m.data, q)

    def kkt(self, q: np.ndarray, v: np.ndarray):
        """(M, h + F v, Jc, phi, Jcdot v, kin) at (q, v)."""
        m = self.mech
        kin = m.evaluate(q)
        cdrift, _ = m.drifts(q, v)
        M = self.mass_matrix(q)
        h = _pin.nonlinear_effects(m.model, m.data, q, v) + self.friction * v
        return M, h, kin.closure_jacobian, kin.closure, cdrift, kin

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(nv,) joint accelerations under actuator efforts ``tau`` (na,)."""
        M, h, Jc, phi, cdrift, _ = self.kkt(q, v)
        nv, nc = M.shape[0], Jc.shape[0]
        K = np.zeros((nv + nc, nv + nc))
        K[:nv, :nv] = M
        K[:nv, nv:] = Jc.T
        K[nv:, :nv] = Jc
        gamma = -cdrift - 2 * self.zeta * self.omega * (Jc @ v) - self.omega**2 * phi
        rhs = np.concatenate([self.mech.S.T @ tau - h, gamma])
        return np.linalg.solve(K, rhs)[:nv]

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic + potential energy of the tree [J]."""
        k, p = _pin.energies(self.mech.model, self.mech.data, q, v)
        return k + p


@dataclass
class Integration:
    """Samples of an integration.

    Attributes:
        t: (N,) sample times [s]; q, v, a: (N, nv); tau: (N, na) applied efforts;
        demand: (N, na) efforts before saturation; completed: False if the state became
        non-finite (the arrays then stop at the last finite sample).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    demand: np.ndarray
    completed: bool = True
    saturated_steps: int = 0


def integrate(
    dyn: ClosedLoopDynamics,
    q0: np.ndarray,
    v0: np.ndarray,
    times: np.ndarray,
    control: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    step: float = 1e-3,
    saturate: float | None = None,
) -> Integration:
    """RK4 from (q0, v0) at ``times[0]``, sampled at ``times`` (increasing).

    Each interval of ``times`` is split into ``ceil(dt / step)`` equal RK4 steps; the
    effort ``control(t, q, v)`` (na,) is evaluated at every stage and clipped to
    ``|tau| <= saturate`` when given. The run stops (``completed=False``) at the last
    sample before the state became non-finite or the KKT matrix singular (``Jc`` losing
    rank, e.g. a leg folding flat in a collapse).
    """
    times = np.asarray(times, float)
    sat = {"n": 0}

    def effort(t, q, v):
        d = np.asarray(control(t, q, v), float)
        if saturate is None:
            return d, d
        u = np.clip(d, -saturate, saturate)
        if np.any(u != d):
            sat["n"] += 1
        return u, d

    def f(t, q, v):
        u, _ = effort(t, q, v)
        return v, dyn.acceleration(q, v, u)

    q, v = np.array(q0, float), np.array(v0, float)
    Q, V, A, U, D = [], [], [], [], []
    completed = True

    def record(t, q, v):
        u, d = effort(t, q, v)
        Q.append(q.copy())
        V.append(v.copy())
        A.append(dyn.acceleration(q, v, u))
        U.append(u)
        D.append(d)

    with np.errstate(all="ignore"):
        record(times[0], q, v)
        for k in range(len(times) - 1):
            t0, t1 = times[k], times[k + 1]
            n = max(1, math.ceil((t1 - t0) / step - 1e-9))
            h = (t1 - t0) / n
            try:
                for i in range(n):
                    t = t0 + i * h
                    k1q, k1v = f(t, q, v)
                    k2q, k2v = f(t + h / 2, q + h / 2 * k1q, v + h / 2 * k1v)
                    k3q, k3v = f(t + h / 2, q + h / 2 * k2q, v + h / 2 * k2v)
                    k4q, k4v = f(t + h, q + h * k3q, v + h * k3v)
                    q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                    v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            except np.linalg.LinAlgError:  # the KKT matrix became singular (Jc lost rank)
                completed = False
                break
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                completed = False
                break
            try:
                record(t1, q, v)
            except np.linalg.LinAlgError:
                completed = False
                break
            if not np.all(np.isfinite(A[-1])):
                for lst in (Q, V, A, U, D):
                    lst.pop()
                completed = False
                break
    m = len(Q)
    return Integration(
        t=times[:m],
        q=np.array(Q),
        v=np.array(V),
        a=np.array(A),
        tau=np.array(U),
        demand=np.array(D),
        completed=completed,
        saturated_steps=sat["n"],
    )


# ------------------------------------------------------------------- the plan


class _Plan:
    """The planned trajectory as interpolants of time (checked against the robot)."""

    def __init__(
        self, cols: Mapping[str, np.ndarray], mech: ClosedLoopMechanism, source: str, interp: str
    ) -> None:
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
        foreign = [c for c in cols if c not in need and c != "err_task"]
        if foreign:
            raise TrajectoryFileError(
                f"{source}: columns {', '.join(foreign)} are not those of robot {mech.name} "
                f"(expected exactly: {', '.join(need)}); give a CSV written by 'crossing "
                "plan' for this problem",
                foreign=foreign,
            )
        self.cols = cols
        t = self.t = np.asarray(cols["t"], float)
        if np.any(np.diff(t) <= 0):
            raise TrajectoryFileError(f"{source}: times in column 't' are not strictly increasing")
        tn, an = mech.task_names, mech.actuator_names
        self.x = np.column_stack([cols[n] for n in tn])
        self.xd = np.column_stack([cols[f"{n}_d"] for n in tn])
        self.xdd = np.column_stack([cols[f"{n}_dd"] for n in tn])
        self.qa = np.column_stack([cols[n] for n in an])
        self.qad = np.column_stack([cols[f"{n}_d"] for n in an])
        self.qadd = np.column_stack([cols[f"{n}_dd"] for n in an])
        self.tau = np.column_stack([cols[f"tau_{n}"] for n in an])
        self.type2 = np.asarray(cols["type2"], float)
        self._x = CubicHermiteSpline(t, self.x, self.xd, axis=0)
        self._xd = CubicHermiteSpline(t, self.xd, self.xdd, axis=0)
        self._qa = CubicHermiteSpline(t, self.qa, self.qad, axis=0)
        self._qad = CubicHermiteSpline(t, self.qad, self.qadd, axis=0)
        self._xdd = CubicSpline(t, self.xdd, axis=0) if interp == "cubic" else None
        if interp == "linear":
            self.tau_at = lambda s: np.array([np.interp(s, t, c) for c in self.tau.T])
        elif interp == "cubic":
            sp = CubicSpline(t, self.tau, axis=0)
            self.tau_at = lambda s: sp(s)
        else:
            raise ProblemError(f"unknown effort interpolation {interp!r}; use linear or cubic")

    def xdd_at(self, s: float) -> np.ndarray:
        if self._xdd is not None:
            return self._xdd(s)
        return np.array([np.interp(s, self.t, c) for c in self.xdd.T])

    def x_at(self, s):
        return self._x(s)

    def xd_at(self, s):
        return self._xd(s)

    def qa_at(self, s):
        return self._qa(s)

    def qad_at(self, s):
        return self._qad(s)


def _read_plan(trajectory, mech, interp: str) -> _Plan:
    if isinstance(trajectory, Mapping):
        cols = {k: np.asarray(v, float) for k, v in trajectory.items()}
        source = "trajectory"
        if "t" not in cols:
            raise TrajectoryFileError("trajectory: no 't' column")
    elif hasattr(trajectory, "table"):
        names, data = trajectory.table()
        cols = {n: data[:, i] for i, n in enumerate(names)}
        source = "trajectory"
    else:
        source = os.fspath(trajectory)
        cols = read_csv(source)
    return _Plan(cols, mech, source, interp)


# ------------------------------------------------------------------ options


def parse_mismatch(items: Sequence[str] | Mapping[str, float] | None, problem) -> dict[str, float]:
    """``["robot.m1=1.1", ...]`` (or a mapping ``{"m1": 1.1}``) -> ``{"m1": 1.1}``.

    Raises:
        ProblemError: malformed item, unknown or non-scalable key, factor not a finite
            positive number.
    """
    if not items:
        return {}
    params = problem.robot_params
    scalable = [k for k, v in params.items() if isinstance(v, float) and not isinstance(v, bool)]
    pairs: list[tuple[str, Any]] = []
    if isinstance(items, Mapping):
        pairs = [(k if k.startswith("robot.") else f"robot.{k}", v) for k, v in items.items()]
    else:
        for it in items:
            if "=" not in it:
                raise ProblemError(
                    f"--mismatch {it!r}: expected robot.KEY=FACTOR, e.g. robot.m1=1.1", item=it
                )
            k, v = it.split("=", 1)
            pairs.append((k.strip(), v.strip()))
    out: dict[str, float] = {}
    for k, v in pairs:
        key = k[len("robot.") :] if k.startswith("robot.") else None
        if key is None or key not in scalable:
            raise ProblemError(
                f"--mismatch {k}: not a scalable robot parameter of {problem.robot}; use one "
                "of: " + ", ".join(f"robot.{n}" for n in scalable),
                key=k,
            )
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ProblemError(f"--mismatch {k}={v}: the factor must be a number", key=k) from None
        if not math.isfinite(f) or f <= 0:
            raise ProblemError(f"--mismatch {k}={v}: the factor must be > 0", key=k)
        out[key] = out.get(key, 1.0) * f
    return out


# ------------------------------------------------------------------- results


@dataclass
class SimulationResult:
    """A simulated run of a planned trajectory.

    Attributes:
        status: "ok" or "diverged" (the state became non-finite; arrays stop there).
        controller: controller name; saturation: the limit or None; friction; mismatch.
        task_names, actuator_names: as in the plan.
        t: (N,) times [s] (the plan's grid); x, xd, xdd: (N, nt) simulated task motion;
        q_full, v_full, a_full: (N, nv) tree joints; tau: (N, na) applied efforts;
        demand: (N, na) efforts asked by the controller before saturation;
        type2: (N,) Type 2 indicator of the simulated motion;
        closure: (N,) max |closure residual| [m or rad];
        err_task: (N,) distance to the plan over the task's position coordinates [m]
            (x, y, and z for the PAMINSA); err_angle: (N,) largest |error| of its angular
            coordinates [rad] (the PAMINSA's phi; zeros for the five-bar);
        err_joint: (N, na) actuated joint errors sim - plan [rad or m].
        max_err_task, final_err_task [m]; max_err_angle [rad]; max_err_joint (na,);
        max_effort (na,) of the applied efforts; saturated: saturation was hit;
        closure_drift: max of closure; planned_mode / final_mode: sign of the Type 2
        indicator at the end of the plan and of the simulation; mode_ok: they agree;
        crossings_planned / crossings: sign changes of type2 along the plan and the
        simulation (samples with |type2| <= 1e-9 max |type2|, on the locus to rounding,
        are skipped; relative, so plans written with the former determinant scale of
        the indicator, ~1e-16 on the PAMINSA, count the same);
        angular_tasks: names of the angular task coordinates (in ``err_angle``).
    """

    status: str
    controller: str
    saturation: float | None
    friction: float
    mismatch: dict[str, float]
    task_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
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
    wall_time: float = 0.0
    angular_tasks: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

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
        return self.status == "ok" and self.final_mode == self.planned_mode

    def table(self) -> tuple[list[str], np.ndarray]:
        """(columns, values): the plan's CSV columns for the simulated motion + err_task."""
        cols = [*csv_columns(self.task_names, self.actuator_names), "err_task"]
        ai = self.actuated_indices
        parts = [self.t[:, None], self.x, self.xd, self.xdd]
        for j in range(len(self.actuator_names)):
            i = ai[j]
            parts += [
                self.q_full[:, i : i + 1],
                self.v_full[:, i : i + 1],
                self.a_full[:, i : i + 1],
            ]
        parts += [
            self.tau,
            self.type2[:, None],
            self.s[:, None],
            self.s_d[:, None],
            self.s_dd[:, None],
            self.err_task[:, None],
        ]
        return cols, np.hstack(parts)

    def write_csv(self, path: str | os.PathLike) -> None:
        """Write :meth:`table` like a plan (:func:`crossing.trajectory.write_csv`).

        Raises:
            CrossingError: a value is not finite (nothing is written).
        """
        write_csv(self, path)

    def summary(self) -> list[str]:
        """Lines for humans."""
        u = " ".join
        lines = [
            f"simulate: controller {self.controller}, "
            + (f"saturation {self.saturation:g}" if self.saturation else "no saturation")
            + (f", friction {self.friction:g}" if self.friction else "")
            + ("".join(f", robot.{k} x{v:g}" for k, v in self.mismatch.items())),
            f"status          {self.status} ({len(self.t)} samples to t = {self.t[-1]:.6g} s, "
            f"{self.wall_time:.2f} s wall)",
            f"task error      max {self.max_err_task:.3e} m, final {self.final_err_task:.3e} m"
            + (f", orientation max {self.max_err_angle:.3e} rad" if self.angular_tasks else ""),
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


def _sign_changes(v: np.ndarray) -> int:
    """Sign changes of an indicator series, skipping samples on the locus (to rounding)."""
    a = np.abs(v)
    if not a.size or not np.max(a) > 0:
        return 0
    s = np.sign(v[a > 1e-9 * np.max(a)])
    return int(np.sum(s[1:] != s[:-1]))


# --------------------------------------------------------------------- simulate


def simulate(
    problem,
    trajectory,
    controller: str = "feedforward",
    saturate: float | None = None,
    mismatch: Sequence[str] | Mapping[str, float] | None = None,
    friction: float = 0.0,
    *,
    step: float = 1e-3,
    gains: Gains | None = None,
    pd_bandwidth: float | None = None,
    interp: str = "cubic",
    baumgarte: tuple[float, float] = (20.0, 1.0),
) -> SimulationResult:
    """Simulate ``trajectory`` (CSV path, column dict or Trajectory) on ``problem``'s robot.

    Args:
        problem: a :class:`crossing.problem.Problem` (the robot and its parameters).
        trajectory: the plan: a CSV of ``crossing plan``, its columns, or a Trajectory.
        controller: ``feedforward``, ``pd`` or ``computed-torque``.
        saturate: actuator limit ``|tau| <= saturate`` [N m or N], > 0, or None.
        mismatch: scaled parameters of the simulated robot, ``["robot.m1=1.1"]`` or
            ``{"m1": 1.1}``.
        friction: viscous friction on every joint, >= 0.
        step: largest RK4 step [s] (the plan's samples are always integration nodes).
        gains: controller gains (:class:`Gains` defaults).
        pd_bandwidth: if given [rad/s], the joint PD gains ``kp``, ``kd`` are replaced by
            :func:`bandwidth_gains` of the nominal model at the plan's first pose
            (critically damped).
        interp: planned effort interpolation, ``linear`` or ``cubic``.
        baumgarte: (omega, zeta) of the closure stabilisation.

    Raises:
        ProblemError: unknown controller, non-positive saturation, bad mismatch, negative
            friction, non-positive step or bandwidth, gains negative or of the wrong length.
        TrajectoryFileError: the CSV does not match the robot.
    """
    from crossing.planning import build_mechanism

    t_wall = time.perf_counter()
    if controller not in CONTROLLERS:
        raise ProblemError(
            f"unknown controller {controller!r}; choose one of: {', '.join(CONTROLLERS)}",
            controller=controller,
        )
    if saturate is not None and (not math.isfinite(saturate) or saturate <= 0):
        raise ProblemError(f"--saturate {saturate:g}: the limit must be > 0", saturate=saturate)
    if not math.isfinite(friction) or friction < 0:
        raise ProblemError(f"--friction {friction:g}: must be >= 0", friction=friction)
    if not (math.isfinite(step) and step > 0):
        raise ProblemError(f"--step {step:g}: the integrator step must be > 0 [s]", step=step)
    gains = gains or Gains()
    factors = parse_mismatch(mismatch, problem)
    nominal = build_mechanism(problem)
    plan = _read_plan(trajectory, nominal, interp)
    if pd_bandwidth is not None:
        gains = bandwidth_gains(nominal, solve_pose(nominal, plan.x[0]), pd_bandwidth, base=gains)
    na = nominal.n_act
    gains = replace(
        gains,
        kp=_gain_vector(gains.kp, "kp (--kp)", na),
        kd=_gain_vector(gains.kd, "kd (--kd)", na),
    )
    if factors:
        params = dict(problem.robot_params)
        for k, f in factors.items():
            params[k] = params[k] * f
        sim_mech = problem.robot_spec().build(params)
    else:
        sim_mech = build_mechanism(problem)
    dyn = ClosedLoopDynamics(sim_mech, friction, baumgarte)
    kin0 = solve_pose(sim_mech, plan.x[0])
    q0 = kin0.q
    v0 = joint_velocity(kin0, plan.xd[0])
    ai = sim_mech.actuated_indices
    control = _controller(controller, gains, plan, nominal, ai)
    run = integrate(dyn, q0, v0, plan.t, control, step=step, saturate=saturate)
    n = len(run.t)
    X, XD, XDD, T2, CL = [], [], [], [], []
    for k in range(n):
        q, v, a = run.q[k], run.v[k], run.a[k]
        kin = sim_mech.evaluate(q)
        _, tdrift = sim_mech.drifts(q, v)
        X.append(kin.task)
        XD.append(kin.task_jacobian @ v)
        XDD.append(kin.task_jacobian @ a + tdrift)
        T2.append(type2_indicator(sim_mech, kin))
        CL.append(float(np.max(np.abs(kin.closure))) if kin.closure.size else 0.0)
    X, XD, XDD = np.array(X), np.array(XD), np.array(XDD)
    s, sd, sdd = _path_parameter(problem, X, XD, XDD)
    type2 = np.array(T2)
    kinds = [t.kind for t in nominal.tasks]
    lin = [i for i, k in enumerate(kinds) if k != "rz"]
    ang = [i for i, k in enumerate(kinds) if k == "rz"]
    dx = X - plan.x[:n]
    dx[:, ang] = (dx[:, ang] + np.pi) % (2 * np.pi) - np.pi  # angles: nearest turn
    res = SimulationResult(
        status="ok" if run.completed and n == len(plan.t) else "diverged",
        controller=controller,
        saturation=saturate,
        friction=float(friction),
        mismatch=factors,
        task_names=tuple(nominal.task_names),
        actuator_names=tuple(nominal.actuator_names),
        t=run.t,
        x=X,
        xd=XD,
        xdd=XDD,
        q_full=run.q,
        v_full=run.v,
        a_full=run.a,
        tau=run.tau,
        demand=run.demand,
        type2=type2,
        closure=np.array(CL),
        err_task=np.linalg.norm(dx[:, lin], axis=1),
        err_angle=np.max(np.abs(dx[:, ang]), axis=1) if ang else np.zeros(n),
        err_joint=run.q[:, ai] - plan.qa[:n],
        actuated_indices=list(ai),
        s=s,
        s_d=sd,
        s_dd=sdd,
        planned_mode=int(np.sign(plan.type2[-1])),
        final_mode=int(np.sign(type2[-1])) if n else 0,
        crossings_planned=_sign_changes(plan.type2),
        crossings=_sign_changes(type2),
        saturated_steps=run.saturated_steps,
        planned_peak=np.max(np.abs(plan.tau), axis=0),
        angular_tasks=tuple(nominal.task_names[i] for i in ang),
    )
    res.extra["gains"] = gains
    res.extra["plan"] = plan
    res.extra["mechanism"] = sim_mech
    res.wall_time = time.perf_counter() - t_wall
    return res


def _path_parameter(problem, X, XD, XDD):
    """Projection of the simulated motion on the problem's line (s, s_d, s_dd)."""
    p0 = np.asarray(problem.path_start, float)
    d = np.asarray(problem.path_end, float) - p0
    dd = float(d @ d) or 1.0
    return (X - p0) @ d / dd, XD @ d / dd, XDD @ d / dd


def _controller(name: str, g: Gains, plan: _Plan, nominal: ClosedLoopMechanism, ai):
    if name == "feedforward":
        return lambda t, q, v: plan.tau_at(t)
    if name == "pd":

        def pd(t, q, v):
            return plan.tau_at(t) + g.kp * (plan.qa_at(t) - q[ai]) + g.kd * (plan.qad_at(t) - v[ai])

        return pd
    ct = ClosedLoopDynamics(nominal, 0.0, (0.0, 0.0))
    S = nominal.S

    def computed_torque(t, q, v):
        # nominal model at the measured state; accelerations are affine in tau
        M, h, Jc, _phi, cdrift, kin = ct.kkt(q, v)
        _, tdrift = nominal.drifts(q, v)
        nv, nc = M.shape[0], Jc.shape[0]
        K = np.zeros((nv + nc, nv + nc))
        K[:nv, :nv], K[:nv, nv:], K[nv:, :nv] = M, Jc.T, Jc
        rhs = np.zeros((nv + nc, 1 + S.shape[0]))
        rhs[:nv, 0], rhs[nv:, 0] = -h, -cdrift
        rhs[:nv, 1:] = S.T
        sol = np.linalg.solve(K, rhs)[:nv]
        Jt = kin.task_jacobian
        c0 = Jt @ sol[:, 0] + tdrift
        B = Jt @ sol[:, 1:]
        x, xd = kin.task, Jt @ v
        want = plan.xdd_at(t) + g.task_kp * (plan.x_at(t) - x) + g.task_kd * (plan.xd_at(t) - xd)
        tff = plan.tau_at(t)
        mu2 = (g.damping * np.linalg.norm(B, 2)) ** 2
        r = want - c0 - B @ tff
        return tff + np.linalg.solve(B.T @ B + mu2 * np.eye(B.shape[1]), B.T @ r)

    return computed_torque


# ----------------------------------------------------------------------- CLI


def parse_gains(text: str | float | Sequence[float], flag: str = "--kp") -> tuple[float, ...]:
    """``"100"`` or ``"400,400,400,49000"`` (one gain, or one per actuator) -> floats.

    Raises:
        ProblemError: not numbers.
    """
    if isinstance(text, str):
        try:
            return tuple(float(v) for v in text.split(","))
        except ValueError:
            raise ProblemError(
                f"{flag} {text!r}: expected a number or comma-separated numbers, one per "
                "actuator (e.g. 400,400,400,49000)",
                flag=flag,
            ) from None
    return tuple(float(v) for v in np.atleast_1d(text))


def cli_run(args) -> int:
    """``crossing simulate``: exit 0 ok, 1 simulation diverged; misuse raises."""
    import sys

    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    given = [
        f"--{flag.replace('_', '-')}"
        for flag in ("kp", "kd", "pd_bandwidth")
        if getattr(args, flag, None) is not None
    ]
    if given and args.controller != "pd":
        raise ProblemError(
            f"{', '.join(given)} set the gains of --controller pd, not of {args.controller}: "
            "add --controller pd or drop them",
            flags=given,
        )
    gains = Gains()
    for flag in ("kp", "kd"):
        value = getattr(args, flag, None)
        if value is not None:
            gains = replace(gains, **{flag: parse_gains(value, f"--{flag}")})
    step = getattr(args, "step", None)
    res = simulate(
        problem,
        args.trajectory,
        controller=args.controller,
        saturate=args.saturate,
        mismatch=args.mismatch,
        friction=args.friction if args.friction is not None else 0.0,
        step=1e-3 if step is None else step,
        gains=gains,
        pd_bandwidth=getattr(args, "pd_bandwidth", None),
    )
    for line in res.summary():
        print(line)
    if res.status != "ok":
        print(
            f"crossing: simulation diverged at t = {res.t[-1]:.6g} s; no file written",
            file=sys.stderr,
        )
        return 1
    if args.out:
        res.write_csv(args.out)
        print(f"wrote {args.out} ({len(res.t)} samples)")
    if args.plot:
        from crossing.sim_plot import plot_simulation

        plot_simulation(res, args.plot, title=problem.name)
        print(f"wrote {args.plot}")
    return 0
