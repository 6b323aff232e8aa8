"""Forward simulation of a planned trajectory through the closed-loop dynamics.

The thesis checks its laws in ADAMS and on the prototype (figs 5.4, 5.5, 5.7-5.10); this
package is the same check on the Pinocchio model: drive the robot with the planned
efforts (optionally with a tracking controller, saturated actuators, a perturbed model and
viscous friction) and say whether the motion followed the plan through the Type 2
singularity (:data:`crossing.sim.result.STATUSES`).

Modules, in the order data flows: :mod:`~crossing.sim.model` (the plan's robot from its
record, the mismatch), :mod:`~crossing.sim.plan` (the planned motion as interpolants),
:mod:`~crossing.sim.dynamics` (constrained dynamics), :mod:`~crossing.sim.control`
(controllers, gains), :mod:`~crossing.sim.integration` (RK4 and its guards),
:mod:`~crossing.sim.result` (statuses, CSV, summary), :mod:`~crossing.sim.plot`.
Measurements: docs/simulation.md.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from crossing.errors import ProblemError
from crossing.kinematics import joint_velocity, solve_pose
from crossing.record import record_path
from crossing.sim.arguments import number
from crossing.sim.control import (
    CONTROLLERS,
    MAX_BANDWIDTH_STEP,
    Gains,
    bandwidth_gains,
    gain_vector,
    make_controller,
    parse_gains,
)
from crossing.sim.dynamics import ClosedLoopDynamics, actuated_inertia
from crossing.sim.integration import (
    MAX_STEPS,
    Integration,
    Progress,
    check_step,
    count_steps,
    integrate,
    stderr_progress,
)
from crossing.sim.loop import CONTINUOUS, ControlLoop, control_loop, quantise
from crossing.sim.model import load_for_record, nominal_problem, parse_mismatch, record_of
from crossing.sim.plan import PlannedMotion, read_plan
from crossing.sim.result import (
    DEFAULT_TOLERANCE,
    STATUSES,
    SimulationResult,
    Tolerance,
    classify,
    sign_changes,
    tolerance_of,
)
from crossing.singularity import type2_indicator

__all__ = [
    "CONTINUOUS",
    "CONTROLLERS",
    "DEFAULT_TOLERANCE",
    "MAX_STEPS",
    "STATUSES",
    "ClosedLoopDynamics",
    "ControlLoop",
    "Gains",
    "Integration",
    "PlannedMotion",
    "SimulationResult",
    "Tolerance",
    "actuated_inertia",
    "bandwidth_gains",
    "control_loop",
    "integrate",
    "load_for_record",
    "parse_gains",
    "parse_mismatch",
    "quantise",
    "read_plan",
    "record_of",
    "simulate",
    "stderr_progress",
]


def _path_parameter(problem, X, XD, XDD):
    """Projection of the simulated motion on the problem's line (s, s_d, s_dd)."""
    p0 = np.asarray(problem.path_start, float)
    d = np.asarray(problem.path_end, float) - p0
    dd = float(d @ d) or 1.0
    return (X - p0) @ d / dd, XD @ d / dd, XDD @ d / dd


def _planned_duration(problem, record) -> float | None:
    """The plan's expected last time [s]: the record's, else the problem's.

    None when the duration is the NLP's decision variable and no record says what it chose.
    """
    if record is not None:
        d = record.get("duration")
        if isinstance(d, int | float) and not isinstance(d, bool) and math.isfinite(d):
            return float(d)
    if problem.method == "nlp" and problem.nlp_objective == "time":
        return None
    return float(problem.duration)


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
    tolerance: float | tuple[float, float] | Tolerance | None = None,
    progress: Progress | None = None,
    rate: float | None = None,
    delay: float | None = None,
    encoder: float | None = None,
    noise: float | None = None,
    seed: int | None = None,
    velocity_filter: float | None = None,
) -> SimulationResult:
    """Simulate ``trajectory`` on ``problem``'s robot and say whether it followed the plan.

    When ``trajectory`` is a CSV path with a JSON record beside it (:mod:`crossing.record`),
    the record's problem is the nominal model (the one the plan was made for); ``problem``
    must describe the same robot, except for the keys declared in ``mismatch``. Without a
    record ``problem`` is used as given and ``warnings`` of the result says so.

    Args:
        problem: a :class:`crossing.problem.Problem` (the robot and its parameters).
        trajectory: the plan: a CSV of ``crossing plan``, its columns, or a Trajectory.
            It must run from t = 0 on ``path.start`` to the planned duration on
            ``path.end``.
        controller: ``feedforward``, ``pd`` or ``computed-torque``.
        saturate: actuator limit ``|tau| <= saturate`` [N m or N], > 0, or None.
        mismatch: scaled parameters of the simulated robot, ``["robot.m1=1.1"]`` or
            ``{"m1": 1.1}`` (the controller keeps the nominal model).
        friction: viscous friction on every joint [N m s/rad or N s/m], >= 0.
        step: largest RK4 step [s], > 0 (the plan's samples are always integration
            nodes); at most :data:`MAX_STEPS` steps per run.
        gains: controller gains (:class:`Gains` defaults).
        pd_bandwidth: if given [rad/s], > 0 and at most 2 / step, the joint PD gains
            ``kp``, ``kd`` are :func:`bandwidth_gains` of the nominal model at the plan's
            first pose (critically damped).
        interp: planned effort interpolation, ``linear`` or ``cubic``.
        baumgarte: (omega [rad/s], zeta [-]) of the closure stabilisation.
        tolerance: largest task error of status ``ok``: a number [m and rad], a pair
            (m, rad) or a :class:`Tolerance`; default :data:`DEFAULT_TOLERANCE`.
        progress: ``progress(t, fraction)`` called about once a second (None: quiet).
        rate: controller rate [Hz] (zero-order hold of the effort between ticks), or
            None: the continuous ideal loop (:mod:`crossing.sim.loop`).
        delay: measurement delay [s], >= 0 (needs ``rate``).
        encoder: counts per turn (per metre for a slider) of the actuated joints'
            encoders; their velocities are then estimated (needs ``rate``).
        noise: effort noise standard deviation per tick [N m or N] (needs ``rate``).
        seed: seed of the noise (default 0).
        velocity_filter: cutoff [Hz] of a first-order low-pass on the encoder velocity
            estimate (needs ``encoder``), or None.

    Returns:
        The :class:`SimulationResult`; its ``status`` is ``ok``, ``off_plan``,
        ``extra_crossings``, ``wrong_assembly_mode`` or ``diverged`` (numerical failure
        is a status, not an exception).

    Raises:
        ProblemError: an argument of the wrong type or out of range (unknown controller,
            saturation <= 0, bad mismatch, negative friction, step <= 0 or too small for
            :data:`MAX_STEPS`, bad gains or bandwidth, bad tolerance), or a robot that
            differs from the record's without a declared mismatch.
        TrajectoryFileError: the plan does not match the robot, does not cover the
            problem's duration or does not end on ``path.end``.
    """
    from crossing.problem import Problem

    t_wall = time.perf_counter()
    if not isinstance(problem, Problem):
        raise ProblemError(
            f"problem: expected a Problem (crossing.load_problem), got {type(problem).__name__}",
            argument="problem",
        )
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise ProblemError(
            f"controller {controller!r}: unknown controller; choose one of: "
            + ", ".join(CONTROLLERS),
            argument="controller",
            controller=repr(controller),
        )
    saturate = number("saturate", saturate, optional=True)
    friction = number("friction", friction, positive=False)
    step = check_step(step)
    pd_bandwidth = number("pd_bandwidth", pd_bandwidth, optional=True, unit="rad/s")
    if pd_bandwidth is not None and pd_bandwidth * step > MAX_BANDWIDTH_STEP:
        raise ProblemError(
            f"pd_bandwidth {pd_bandwidth:g} rad/s: RK4 at step {step:g} s follows at most "
            f"{MAX_BANDWIDTH_STEP / step:g} rad/s (2 / step); lower the bandwidth or the step",
            argument="pd_bandwidth",
            value=pd_bandwidth,
            bound=MAX_BANDWIDTH_STEP / step,
        )
    if gains is None:
        gains = Gains()
    elif not isinstance(gains, Gains):
        raise ProblemError(f"gains: expected a Gains, got {type(gains).__name__}", argument="gains")
    for name in ("task_kp", "task_kd", "damping"):
        number(name, getattr(gains, name), positive=False)
    tol = tolerance_of(tolerance)
    loop = control_loop(rate, delay, encoder, noise, seed, velocity_filter)
    factors = parse_mismatch(mismatch, problem)
    nominal_pb, record, warnings = nominal_problem(problem, trajectory, factors)
    if record is not None and record.get("kind") == "cycle":
        raise ProblemError(
            f"{trajectory}: a cycle's CSV (its record's kind is 'cycle'): its segments are "
            "simulated one by one, each with its payload, by crossing cycle PROBLEM --simulate "
            "(crossing.cycle_simulation.simulate_cycle)",
            argument="trajectory",
        )
    nominal = nominal_pb.robot_spec().build(nominal_pb.robot_params)
    plan = read_plan(trajectory, nominal, interp)
    plan.check_covers(
        _planned_duration(nominal_pb, record),
        nominal_pb.path_start,
        nominal_pb.path_end,
        what=f"the record {record_path(trajectory)}" if record else "the problem",
    )
    count_steps(plan.t, step)
    if pd_bandwidth is not None:
        gains = bandwidth_gains(nominal, solve_pose(nominal, plan.x[0]), pd_bandwidth, base=gains)
    na = nominal.n_act
    gains = replace(gains, kp=gain_vector(gains.kp, "kp", na), kd=gain_vector(gains.kd, "kd", na))
    if factors:
        params = dict(nominal_pb.robot_params)
        for k, f in factors.items():
            params[k] = params[k] * f
        try:
            sim_mech = nominal_pb.robot_spec().build(params)
        except (OverflowError, ZeroDivisionError, ValueError) as e:
            raise ProblemError(
                f"mismatch {factors}: the scaled robot cannot be built ({e}); use factors nearer 1",
                argument="mismatch",
            ) from None
    else:
        sim_mech = nominal_pb.robot_spec().build(nominal_pb.robot_params)
    dyn = ClosedLoopDynamics(sim_mech, friction, baumgarte)
    kin0 = solve_pose(sim_mech, plan.x[0])
    q0 = kin0.q
    v0 = joint_velocity(kin0, plan.xd[0])
    ai = list(sim_mech.actuated_indices)
    control = make_controller(controller, gains, plan, nominal)
    run = integrate(
        dyn, q0, v0, plan.t, control, step=step, saturate=saturate, progress=progress, loop=loop
    )
    n = len(run.t)
    X, XD, XDD, T2, CL = [], [], [], [], []
    with np.errstate(all="ignore"):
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
    s, sd, sdd = _path_parameter(nominal_pb, X, XD, XDD)
    type2 = np.array(T2)
    kinds = [t.kind for t in nominal.tasks]
    lin = [i for i, k in enumerate(kinds) if k != "rz"]
    ang = [i for i, k in enumerate(kinds) if k == "rz"]
    dx = X - plan.x[:n]
    dx[:, ang] = (dx[:, ang] + np.pi) % (2 * np.pi) - np.pi  # angles: nearest turn
    err_task = np.linalg.norm(dx[:, lin], axis=1)
    err_angle = np.max(np.abs(dx[:, ang]), axis=1) if ang else np.zeros(n)
    completed = run.completed and n == len(plan.t)
    planned_mode = int(np.sign(plan.type2[-1]))
    final_mode = int(np.sign(type2[-1])) if n else 0
    crossings_planned, crossings = sign_changes(plan.type2), sign_changes(type2)
    findings = classify(
        completed,
        final_mode,
        planned_mode,
        crossings,
        crossings_planned,
        float(np.max(err_task)),
        float(np.max(err_angle)) if err_angle.size else 0.0,
        tol,
    )
    res = SimulationResult(
        status=findings[0],
        controller=controller,
        saturation=saturate,
        friction=friction,
        mismatch=factors,
        robot=nominal.name,
        task_names=tuple(nominal.task_names),
        actuator_names=tuple(nominal.actuator_names),
        effort_units=tuple(getattr(nominal, "effort_units", ())) or ("N m or N",) * na,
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
        err_task=err_task,
        err_angle=err_angle,
        err_joint=sim_mech.actuated_positions(run.q) - plan.qa[:n],
        qa_full=sim_mech.actuated_positions(run.q),
        actuated_indices=ai,
        s=s,
        s_d=sd,
        s_dd=sdd,
        planned_mode=planned_mode,
        final_mode=final_mode,
        crossings_planned=crossings_planned,
        crossings=crossings,
        saturated_steps=run.saturated_steps,
        planned_peak=np.max(np.abs(plan.tau), axis=0),
        tolerance=tol,
        findings=findings,
        failure=run.failure,
        planned_samples=len(plan.t),
        angular_tasks=tuple(nominal.task_names[i] for i in ang),
        warnings=warnings,
        loop=loop,
    )
    res.extra["gains"] = gains
    res.extra["plan"] = plan
    res.extra["mechanism"] = sim_mech
    res.extra["problem"] = nominal_pb
    res.extra["record"] = record
    res.wall_time = time.perf_counter() - t_wall
    return res
