"""Designs that are linear in the inertial parameters: no search, no plan.

The crossing pose and its uncontrollable motion do not depend on ``pi``, and the
condition ``a s_dd + b s_d^2 + c = 0`` is linear in it (:mod:`crossing.regressor`):

* :func:`crossing_rows_of`: the analysis and the rows of ``a, b, c`` at the crossing;
* :func:`value_for_acceleration`: the value of one key for which the crossing needs a
  given ``s_dd(ts)`` (one linear equation);
* :func:`static_balance`: the value of one key cancelling chosen gravity efforts (least
  squares over poses of the path);
* :func:`motion_independence`: the parameter directions that make the residual vanish
  for every task velocity and acceleration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crossing import regressor as rg
from crossing.errors import ProblemError

__all__ = [
    "crossing_rows_of",
    "value_for_acceleration",
    "static_balance",
    "MotionIndependence",
    "motion_independence",
    "path_of",
    "mech_of",
]


def path_of(problem):
    """The problem's straight path (``path.start`` to ``path.end``)."""
    from crossing.path import LinePath

    return LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))


def mech_of(problem):
    """The problem's mechanism (built by the robot module or model file)."""
    from crossing.planning import build_mechanism

    return build_mechanism(problem)


def crossing_rows_of(problem):
    """(analysis, ConditionRows, pi) at the crossing of ``problem``'s path.

    The crossing pose and its uncontrollable motion do not depend on the inertial
    parameters, so the rows serve every design of the same path.
    """
    from crossing.analysis import analyse_crossing
    from crossing.planning import build_mechanism

    mech = build_mechanism(problem)
    path = path_of(problem)
    ana = analyse_crossing(mech, path, problem.crossing_speed)
    rows = rg.condition_rows(mech, ana.kin, path.tangent(ana.s_star), path.curvature(ana.s_star))
    return ana, rows, rg.parameters(mech)


def value_for_acceleration(problem, key: str, s_dd: float) -> float:
    """Value of ``key`` for which the crossing requires ``s_dd(ts) = s_dd`` [1/s^2].

    ``a s_dd + b s_d^2 + c`` is affine in ``pi`` and ``pi`` in a mass key, so the
    condition is one linear equation in the key (solved, then checked on a re-analysed
    problem: a key that enters ``pi`` non-linearly raises).

    Raises:
        ProblemError: ``timing.crossing_speed`` unset, no value gives this ``s_dd``, or the
            key is not affine.
    """
    if problem.crossing_speed is None:
        raise ProblemError("timing.crossing_speed is needed; set it", key="timing.crossing_speed")
    _, rows, _ = crossing_rows_of(problem)
    pi0, J = rg.parameter_map(problem, [key])
    r = rows.row(problem.crossing_speed, s_dd)
    v0 = rg.key_value(problem, key)
    slope = float(r @ J[:, 0])
    if abs(slope) < 1e-14 * max(1.0, float(np.max(np.abs(r)))):
        raise ProblemError(f"{key} does not change the crossing condition", key=key)
    v = v0 - float(r @ pi0) / slope
    _, rows2, pi2 = crossing_rows_of(rg.with_key_values(problem, {key: v}))
    got = rows2.required_acceleration(pi2, problem.crossing_speed)
    if abs(got - s_dd) > 1e-8 * max(1.0, abs(s_dd)):
        raise ProblemError(f"{key} enters the crossing condition non-linearly", key=key)
    return v


def static_balance(problem, key: str, actuators: Sequence[str], n_poses: int = 7):
    """Value of ``key`` minimising the gravity efforts of ``actuators`` along the path.

    The gravity efforts at a pose are ``E(q) pi`` (:func:`crossing.regressor.effort_rows`
    at zero velocity and acceleration), affine in the key: a least-squares problem over
    ``n_poses`` regular poses of the path.

    Returns:
        (value, rms residual gravity effort at that value [N m or N]): a residual near 0
        means static balance for every pose sampled.
    """
    from crossing.kinematics import solve_pose
    from crossing.planning import build_mechanism
    from crossing.singularity import type2_indicator

    mech = build_mechanism(problem)
    idx = [mech.actuator_names.index(a) for a in actuators]
    pi0, J = rg.parameter_map(problem, [key])
    path = path_of(problem)
    z = np.zeros(mech.nv)
    A, b = [], []
    for s in np.linspace(0.05, 0.95, n_poses):
        kin = solve_pose(mech, path(s))
        if abs(type2_indicator(mech, kin)) < 1e-3:
            continue
        E = rg.effort_rows(mech, kin, z, z)[idx]
        A.append(E @ J[:, 0])
        b.append(-(E @ pi0))
    A, b = np.concatenate(A), np.concatenate(b)
    dv = float(A @ b / (A @ A))
    res = float(np.sqrt(np.mean((A * dv - b) ** 2)))
    return rg.key_value(problem, key) + dv, res


@dataclass(frozen=True)
class MotionIndependence:
    """Which inertial parameters make the crossing residual vanish for every motion.

    At the crossing pose the residual is ``sum_k coef_k(xd, xdd) (R[k] @ pi)``
    (:func:`crossing.regressor.form_rows`). It vanishes for every task velocity and
    acceleration iff ``R pi = 0``.

    Attributes:
        active: names of the parameters that enter the residual (non-zero columns of R
            among those the robot's design keys can change).
        rank: rank of R restricted to ``active``.
        null: (k, len(active)) basis of the directions of ``active`` with ``R pi = 0``
            (rows scaled to a largest entry of 1).
        coefficients: the form's coefficients ``R @ pi`` at the problem's parameters.
    """

    active: list[str]
    rank: int
    null: np.ndarray
    coefficients: np.ndarray


def motion_independence(problem) -> MotionIndependence:
    """Null space of the crossing form's parameter rows at ``problem``'s crossing pose.

    Only parameter entries that some design key of the robot moves are considered (a
    planar robot's first moments normal to its links stay 0, for instance).
    """
    ana, _, pi = crossing_rows_of(problem)
    mech = mech_of(problem)
    _, R = rg.form_rows(mech, ana.kin)
    from crossing.design.parameters import design_parameters

    keys = design_parameters(problem)
    _, J = rg.parameter_map(problem, keys)
    names = rg.parameter_names(mech)
    scale = float(np.max(np.abs(R)))
    movable = np.max(np.abs(J), axis=1) > 1e-12
    cols = [k for k in range(R.shape[1]) if movable[k] and np.max(np.abs(R[:, k])) > 1e-9 * scale]
    Ra = R[:, cols]
    _, sv, vt = np.linalg.svd(Ra)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0
    null = vt[rank:]
    null = np.array([v / v[np.argmax(np.abs(v))] for v in null]).reshape(-1, len(cols))
    return MotionIndependence(
        active=[names[k] for k in cols], rank=rank, null=null, coefficients=R @ pi
    )
