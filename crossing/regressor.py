"""The inverse dynamics as a linear map of the inertial parameters: ``RNEA = Y pi``.

Pinocchio's joint torque regressor ``Y(q, qd, qdd)`` (nv, 10 nb) gives the tree inverse
dynamics as ``Y pi`` with ``pi`` (10 nb,) the inertial parameters of the nb bodies (10
each: mass, first moments, inertia about the joint origin; see :data:`PARAMETERS`). It is
built from RNEA passes, so unlike CRBA it is right on trees that are not numbered
depth-first (the PAMINSA's; the tests compare it with RNEA there).

Everything the crossing needs is then linear in ``pi`` for a fixed motion:

* the crossing residual ``n . RNEA = (n . Y) pi`` (:func:`crossing_row`);
* the coefficients ``a, b, c`` of the condition ``a s_dd + b s_d^2 + c = 0`` along a path
  (:func:`condition_rows`), so the required ``s_dd(ts) = -(b s_d^2 + c) / a`` is a ratio
  of two affine functions of ``pi`` and its sensitivities are exact
  (:func:`sensitivities`);
* the actuator efforts of a regular instant, ``tau = E pi`` (:func:`effort_rows`).

Problem keys (``robot.m_cw``, ``robot.r1``, ...; a component of a vector key is written
``robot.body.<b>.com[1]``, see :func:`key_value`) map to ``pi`` through the robot module
or model file that builds the model (the single source of truth): :func:`parameter_map`
differentiates that map by central differences, exact for the affine (masses, inertias)
and quadratic (centre of mass positions) dependencies.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from crossing import _pin
from crossing.errors import ProblemError
from crossing.kinematics import joint_acceleration, joint_velocity
from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.singularity import uncontrollable_motion

__all__ = [
    "PARAMETERS",
    "PARAMETER_UNITS",
    "parameters",
    "parameter_names",
    "parameter_units",
    "joint_labels",
    "regressor",
    "crossing_row",
    "ConditionRows",
    "condition_rows",
    "effort_rows",
    "form_rows",
    "parameter_map",
    "key_value",
    "with_key_values",
    "Sensitivity",
    "sensitivities",
]

#: The 10 inertial parameters of a body, in Pinocchio's order (joint frame).
PARAMETERS = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
#: Their units.
PARAMETER_UNITS = ("kg", "kg m", "kg m", "kg m") + ("kg m^2",) * 6


def parameters(mech: ClosedLoopMechanism) -> np.ndarray:
    """(10 nb,) inertial parameters ``pi`` of the mechanism's bodies [kg, kg m, kg m^2]."""
    return _pin.dynamic_parameters(mech.model)


def parameter_names(mech: ClosedLoopMechanism) -> list[str]:
    """Names ``<joint>.<parameter>`` of the entries of :func:`parameters` (10 nb)."""
    names = list(mech.model.names)[1:]
    return [f"{j}.{p}" for j in names for p in PARAMETERS]


def joint_labels(mech: ClosedLoopMechanism) -> list[str]:
    """One label per moving joint: ``joint`` or ``joint (body)`` when the body is named."""
    model = mech.model
    out = []
    for j in range(1, model.njoints):
        jname = model.names[j]
        body = next(
            (
                f.name
                for f in model.frames
                if f.type == pin.FrameType.BODY and f.parentJoint == j and f.name != jname
            ),
            None,
        )
        out.append(jname if body is None else f"{jname} ({body})")
    return out


def parameter_units(mech: ClosedLoopMechanism) -> list[str]:
    """Units of the entries of :func:`parameters` (10 nb)."""
    return list(PARAMETER_UNITS) * (mech.model.njoints - 1)


def regressor(
    mech: ClosedLoopMechanism, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """(nv, 10 nb) ``Y`` with ``mech.rnea(q, qd, qdd) == Y @ parameters(mech)``.

    Args:
        mech: the mechanism.
        q: (nq,) joint positions [rad or m].
        qd: (nv,) joint velocities [rad/s or m/s].
        qdd: (nv,) joint accelerations [rad/s^2 or m/s^2].
    """
    return _pin.joint_torque_regressor(mech.model, mech.data, q, qd, qdd)


def crossing_row(
    mech: ClosedLoopMechanism, kin: KinematicState, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """(10 nb,) ``n . Y``: the crossing residual ``n . RNEA`` is ``crossing_row @ pi``.

    ``n`` is the uncontrollable motion at ``kin`` scaled to a unit platform twist, as in
    :func:`crossing.dynamics.crossing_residual` [N or N m per unit of each parameter].
    """
    n = uncontrollable_motion(mech, kin).n
    return n @ regressor(mech, kin.q, qd, qdd)


@dataclass(frozen=True)
class ConditionRows:
    """The crossing condition along a path, linear in ``pi``.

    ``a = a_row @ pi``, ``b = b_row @ pi``, ``c = c_row @ pi`` are the coefficients of
    :class:`crossing.dynamics.PathCondition` (``a s_dd + b s_d^2 + c = 0``).

    Attributes:
        a_row, b_row, c_row: (10 nb,) rows [N s^2, N s^2, N per unit of each parameter;
            N m for rotary t_s].
    """

    a_row: np.ndarray
    b_row: np.ndarray
    c_row: np.ndarray

    def coefficients(self, pi: np.ndarray) -> tuple[float, float, float]:
        """(a, b, c) for the parameters ``pi`` (10 nb,)."""
        return float(self.a_row @ pi), float(self.b_row @ pi), float(self.c_row @ pi)

    def required_acceleration(self, pi: np.ndarray, s_d: float) -> float:
        """s_dd(ts) [1/s^2] that meets the condition at rate ``s_d`` [1/s] for ``pi``."""
        a, b, c = self.coefficients(pi)
        return -(b * s_d**2 + c) / a

    def row(self, s_d: float, s_dd: float) -> np.ndarray:
        """(10 nb,) ``n . Y`` of the path motion with rate ``s_d`` and acceleration ``s_dd``."""
        return self.a_row * s_dd + self.b_row * s_d**2 + self.c_row


def condition_rows(
    mech: ClosedLoopMechanism, kin: KinematicState, dx_ds: np.ndarray, d2x_ds2: np.ndarray
) -> ConditionRows:
    """Rows of ``a, b, c`` at the crossing pose ``kin`` of a path with tangent ``dx_ds``.

    Exact from three regressor evaluations: ``n . Y`` is affine in qdd and quadratic in
    qd, and along the path ``xd = x' s_d``, ``xdd = x' s_dd + x'' s_d^2``.

    Args:
        mech: the mechanism.
        kin: kinematic state at the crossing.
        dx_ds: (nt,) path tangent at the crossing.
        d2x_ds2: (nt,) path curvature at the crossing.
    """
    n = uncontrollable_motion(mech, kin).n
    z = np.zeros(mech.nv)
    dx = np.asarray(dx_ds, float)

    def row(s_d: float, s_dd: float) -> np.ndarray:
        qd = joint_velocity(kin, dx * s_d)
        qdd = joint_acceleration(mech, kin, qd, dx * s_dd + np.asarray(d2x_ds2) * s_d**2)
        return n @ regressor(mech, kin.q, qd, qdd)

    c = n @ regressor(mech, kin.q, z, z)
    return ConditionRows(a_row=row(0.0, 1.0) - c, b_row=row(1.0, 0.0) - c, c_row=c)


def form_rows(mech: ClosedLoopMechanism, kin: KinematicState) -> tuple[list[str], np.ndarray]:
    """Rows of the crossing form's coefficients (:class:`crossing.dynamics.CrossingForm`).

    The residual at ``kin`` is ``sum_k coef_k(xd, xdd) (R[k] @ pi)`` with the terms named
    as :meth:`CrossingForm.terms` (accelerations, constant, squares, products): ``R @ pi``
    are the form's coefficients, and ``R @ pi = 0`` means the residual vanishes for every
    task velocity and acceleration.

    Returns:
        (term names, R (n_terms, 10 nb)).
    """
    n = uncontrollable_motion(mech, kin).n
    nt = mech.n_task
    names = mech.task_names

    def row(xd, xdd):
        qd = joint_velocity(kin, xd)
        qdd = joint_acceleration(mech, kin, qd, xdd)
        return n @ regressor(mech, kin.q, qd, qdd)

    z, E = np.zeros(nt), np.eye(nt)
    c = row(z, z)
    out = [(f"{a}_dd", row(z, E[i]) - c) for i, a in enumerate(names)]
    out.append(("1", c))
    diag = [row(E[i], z) - c for i in range(nt)]
    out += [(f"{a}_d^2", diag[i]) for i, a in enumerate(names)]
    for i in range(nt):
        for j in range(i + 1, nt):
            out.append((f"{names[i]}_d*{names[j]}_d", row(E[i] + E[j], z) - c - diag[i] - diag[j]))
    return [k for k, _ in out], np.array([r for _, r in out])


def effort_rows(
    mech: ClosedLoopMechanism, kin: KinematicState, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """(na, 10 nb) ``E`` with actuator efforts ``tau = E @ pi`` at a regular instant.

    The balance ``[S; Jc]^T [tau; lam] = Y pi`` (see :mod:`crossing.dynamics`) solved for
    each column of ``Y``; singular at a Type 2 singularity (use away from it).
    """
    M = np.vstack([mech.S, kin.closure_jacobian]).T
    Y = regressor(mech, kin.q, qd, qdd)
    return np.linalg.solve(M, Y)[: mech.n_act]


_COMPONENT = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<i>\d+)\]$")


def _split(key: str) -> tuple[str, int | None]:
    m = _COMPONENT.match(key)
    return (m["base"], int(m["i"])) if m else (key, None)


def key_value(problem, key: str) -> float:
    """The value of a numeric ``robot.*`` key of ``problem``, or of one vector component.

    Args:
        problem: a :class:`crossing.problem.Problem`.
        key: ``robot.<parameter>`` (a number), or ``robot.<parameter>[i]`` for the
            component ``i`` (from 0) of a vector parameter such as
            ``robot.body.<b>.com`` (x, y, z [m]) or ``robot.body.<b>.inertia``
            (Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2]).

    Raises:
        ProblemError: not a parameter of the robot, a vector without a component, or a
            component out of range (``data["key"]``).
    """
    base, i = _split(key)
    name = base.removeprefix("robot.")
    if not base.startswith("robot.") or name not in problem.robot_params:
        raise ProblemError(f"{key} is not a parameter of robot {problem.robot!r}", key=key)
    v = problem.robot_params[name]
    if i is None:
        if isinstance(v, bool) or not isinstance(v, int | float):
            n = len(v) if isinstance(v, Sequence) and not isinstance(v, str) else 0
            hint = f"; give one component, {base}[0] ... {base}[{n - 1}]" if n else ""
            raise ProblemError(f"{key} is not a number{hint}", key=key)
        return float(v)
    if not isinstance(v, Sequence) or isinstance(v, str) or not 0 <= i < len(v):
        n = len(v) if isinstance(v, Sequence) and not isinstance(v, str) else 0
        raise ProblemError(
            f"{key}: {base} has no component {i}"
            + (f" (components 0 ... {n - 1})" if n else " (it is not a vector)"),
            key=key,
        )
    return float(v[i])


def with_key_values(problem, values: Mapping[str, float]):
    """``problem`` with the ``robot.*`` keys or vector components (:func:`key_value`) set.

    Raises:
        ProblemError: a key :func:`key_value` refuses, or a value the robot refuses.
    """
    over: dict[str, object] = {}
    for key, x in values.items():
        key_value(problem, key)
        base, i = _split(key)
        if i is None:
            over[base] = float(x)
        else:
            vec = over.get(base)
            if vec is None:
                vec = [float(c) for c in problem.robot_params[base.removeprefix("robot.")]]
            vec[i] = float(x)
            over[base] = vec
    return problem.with_overrides(over)


def parameter_map(problem, keys: Sequence[str], steps: Sequence[float] | None = None):
    """``pi`` of ``problem``'s robot and its derivatives with respect to problem keys.

    Args:
        problem: a :class:`crossing.problem.Problem`.
        keys: ``robot.<parameter>`` keys (numbers) or vector components
            (:func:`key_value`), e.g. ``["robot.m_cw"]``, ``["robot.body.platform.com[1]"]``.
        steps: central-difference steps per key (default ``1e-3 max(1, |value|)``, in the
            key's unit). Exact for dependencies of degree <= 2 (masses, inertias, centre
            of mass positions); one-sided at a physical bound (a zero mass or inertia).

    Returns:
        (pi (10 nb,), J (10 nb, len(keys))): ``pi(v + dv) ~= pi + J dv``.
    """
    from crossing.planning import build_mechanism

    pi0 = parameters(build_mechanism(problem))
    J = np.zeros((pi0.size, len(keys)))
    for j, key in enumerate(keys):
        v = key_value(problem, key)
        h = 1e-3 * max(1.0, abs(v)) if steps is None else float(steps[j])
        if steps is None and "inertia[" in key:
            h = 1e-3 * max(abs(v), 1e-6)  # inertias are small numbers [kg m^2]

        def pi_at(x: float, key: str = key) -> np.ndarray:
            return parameters(build_mechanism(with_key_values(problem, {key: x})))

        try:
            minus = pi_at(v - h)
        except ProblemError:  # at a physical bound (a zero mass): one-sided, 2nd order
            J[:, j] = (-3 * pi0 + 4 * pi_at(v + h) - pi_at(v + 2 * h)) / (2 * h)
            continue
        J[:, j] = (pi_at(v + h) - minus) / (2 * h)
    return pi0, J


@dataclass(frozen=True)
class Sensitivity:
    """How the crossing depends on one inertial parameter (or one problem key).

    Attributes:
        name: ``<joint>.<parameter>`` or a problem key.
        unit: unit of the parameter.
        value: its current value.
        d_s_dd: d s_dd(ts) / d parameter [1/s^2 per unit]: the change of the required
            path acceleration at the crossing.
        d_residual: d (n . RNEA) / d parameter at the planned crossing motion [N or N m
            per unit]: how far a parameter error takes the motion off the condition.
    """

    name: str
    unit: str
    value: float
    d_s_dd: float
    d_residual: float


def sensitivities(rows: ConditionRows, pi: np.ndarray, s_d: float, names, units, J=None):
    """Exact sensitivities of s_dd(ts) and of the residual, one per column.

    With ``r(pi) = a s_dd + b s_d^2 + c`` (zero at the planned ``s_dd``),
    ``d r / d pi = n . Y`` of the planned motion and ``d s_dd / d pi = -(n . Y) / a``.

    Args:
        rows: condition rows at the crossing.
        pi: (10 nb,) current parameters.
        s_d: crossing rate [1/s].
        names: one per column.
        units: one per column.
        J: optional (10 nb, k) map from k problem keys to ``pi`` (:func:`parameter_map`);
            without it the columns are the 10 nb inertial parameters themselves.

    Returns:
        list of :class:`Sensitivity` (values are pi entries, or NaN for keys).
    """
    a, _, _ = rows.coefficients(pi)
    s_dd = rows.required_acceleration(pi, s_d)
    r = rows.row(s_d, s_dd)
    if J is not None:
        r = r @ J
        values = [float("nan")] * len(names)
    else:
        values = [float(v) for v in pi]
    return [
        Sensitivity(name=n, unit=u, value=v, d_s_dd=float(-ri / a), d_residual=float(ri))
        for n, u, v, ri in zip(names, units, values, r, strict=True)
    ]
