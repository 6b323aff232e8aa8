"""Which problem keys a design may vary, and the bounds it may vary them in.

A design key changes the inertial parameters ``pi`` only (masses, first moments,
inertias), never the kinematics: a built-in robot's mass, inertia and centre of mass
keys (``robot.m_cw``, ``robot.r1``, found by perturbing them), and for a model-file robot
(:mod:`crossing.loaders`) ``robot.body.<b>.mass`` and the components
``robot.body.<b>.com[i]`` (x, y, z [m], i = 0..2) and ``robot.body.<b>.inertia[i]``
(Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2] about the centre of mass, i = 0..5).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from crossing import regressor as rg
from crossing.errors import ProblemError

__all__ = ["BODY_FIELDS", "design_parameters", "check_vary", "body_names", "vary_bounds"]

BODY_FIELDS = {"mass": 0, "com": 3, "inertia": 6}
"""The inertial fields of a model-file body and their number of components (0: scalar)."""
_PD_TOL = 1e-12


def body_names(problem) -> list[str]:
    """Bodies of a model-file robot that carry an inertial (``robot.body.<b>.*`` keys)."""
    out = []
    for k in problem.robot_params:
        if k.startswith("body.") and k.endswith(".mass"):
            out.append(k[len("body.") : -len(".mass")])
    return out


def _body_of(key: str) -> tuple[str, str] | None:
    """``robot.body.<b>.<field>[i]`` -> (b, field); None for other keys."""
    if not key.startswith("robot.body."):
        return None
    rest = key[len("robot.body.") :].split("[")[0]
    b, _, f = rest.rpartition(".")
    return (b, f) if b else (rest, "")


# ------------------------------------------------------------------ parameters


def design_parameters(problem) -> list[str]:
    """The ``robot.*`` keys of ``problem`` that change the inertial parameters only.

    A key qualifies when a small change of it changes ``pi`` (the bodies' masses, first
    moments, inertias) but not the kinematics (closure and task values and Jacobians at a
    reference configuration): masses, inertias, centre of mass positions. For a model-file
    robot: ``robot.body.<b>.mass`` of every body that moves, and its components
    ``robot.body.<b>.com[0..2]`` and ``robot.body.<b>.inertia[0..5]``.
    """
    from crossing.planning import build_mechanism

    base = build_mechanism(problem)
    pi0 = rg.parameters(base)
    q0 = np.zeros(base.nq) + 0.1
    k0 = base.evaluate(q0)
    out = []
    for k, v in problem.robot_params.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            continue
        h = 1e-3 * max(1.0, abs(float(v)))
        try:
            mech = build_mechanism(problem.with_overrides({f"robot.{k}": float(v) + h}))
        except ProblemError:
            try:
                mech = build_mechanism(problem.with_overrides({f"robot.{k}": float(v) - h}))
            except ProblemError:
                continue
        if np.allclose(rg.parameters(mech), pi0, rtol=0, atol=1e-15):
            continue
        kk = mech.evaluate(q0)
        same = all(
            np.allclose(getattr(kk, f), getattr(k0, f), rtol=0, atol=1e-14)
            for f in ("closure", "closure_jacobian", "task", "task_jacobian")
        )
        if same:
            out.append(f"robot.{k}")
            if k.startswith("body.") and k.endswith(".mass"):
                b = k[: -len(".mass")]
                out += [f"robot.{b}.com[{i}]" for i in range(3)]
                out += [f"robot.{b}.inertia[{i}]" for i in range(6)]
    return out


def _allowed_text(problem, allowed: list[str]) -> str:
    bodies = body_names(problem)
    if not bodies:
        return ", ".join(allowed)
    movable = [b for b in bodies if f"robot.body.{b}.mass" in allowed]
    rest = [k for k in allowed if not k.startswith("robot.body.")]
    return ", ".join(
        [
            *rest,
            "robot.body.<b>.mass, robot.body.<b>.com[0..2] (x, y, z), "
            "robot.body.<b>.inertia[0..5] (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) with <b> one of: "
            + ", ".join(movable),
        ]
    )


def _check_body_key(problem, key: str, allowed: list[str]) -> None:
    bf = _body_of(key)
    if bf is None or key in allowed:
        return
    b, f = bf
    bodies = body_names(problem)
    if not bodies:
        raise ProblemError(
            f"{key}: robot.body.* keys belong to model-file robots; robot {problem.robot!r} "
            f"is built in: vary one of: {', '.join(allowed)}",
            key=key,
        )
    if b not in bodies:
        raise ProblemError(
            f"robot.body.{b}: no body {b!r} in the model; bodies: {', '.join(bodies)}", key=key
        )
    if f not in BODY_FIELDS:
        raise ProblemError(
            f"{key}: unknown body field {f!r}; vary robot.body.{b}.mass, "
            f"robot.body.{b}.com[i] or robot.body.{b}.inertia[i]",
            key=key,
        )
    if BODY_FIELDS[f] and "[" not in key:
        names = "x, y, z [m]" if f == "com" else "Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m^2]"
        raise ProblemError(
            f"{key} is a vector ({names}); vary one component, robot.body.{b}.{f}[0] ... "
            f"robot.body.{b}.{f}[{BODY_FIELDS[f] - 1}]",
            key=key,
        )
    if f"robot.body.{b}.mass" not in allowed:
        raise ProblemError(
            f"{key}: body {b} does not move in the model (its inertia is on a fixed body); "
            "vary the bodies of moving links",
            key=key,
        )


def _check_body_inertias(problem, vary: Mapping[str, tuple[float, float]]) -> None:
    """Every corner of the varied box of a body's inertia components is positive definite.

    The positive-definite matrices form a convex set, so the corners suffice.
    """
    groups: dict[str, list[str]] = {}
    for key in vary:
        bf = _body_of(key)
        if bf and bf[1] == "inertia":
            groups.setdefault(bf[0], []).append(key)
    for b, keys in groups.items():
        base = [float(c) for c in problem.robot_params[f"body.{b}.inertia"]]
        for corner in itertools.product(*(vary[k] for k in keys)):
            v = list(base)
            for k, x in zip(keys, corner, strict=True):
                v[int(k.split("[")[1].rstrip("]"))] = x
            ixx, iyy, izz, ixy, ixz, iyz = v
            eig = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
            if eig[0] <= _PD_TOL * max(1.0, float(np.max(np.abs(eig)))):
                at = ", ".join(f"{k}={x:g}" for k, x in zip(keys, corner, strict=True))
                raise ProblemError(
                    f"{keys[0]}: at {at} the inertia of body {b} is not positive definite "
                    f"(smallest eigenvalue {eig[0]:.3g} kg m^2); narrow the bounds",
                    key=keys[0],
                    value=vary[keys[0]],
                )


def vary_bounds(vary: Any) -> dict[str, tuple[float, float]]:
    """``vary`` as given to :func:`crossing.design.design`, as key -> (lo, hi) floats.

    Args:
        vary: a mapping dot key -> ``(lo, hi)``, two real numbers in the key's unit.

    Raises:
        ProblemError: not a mapping, a key that is not a string, a value that is not a
            pair of numbers, or a bound that is not a finite float (``10**400``, NaN).
    """
    if not isinstance(vary, Mapping):
        raise ProblemError(
            f"vary: give a mapping key -> (lo, hi), e.g. {{'robot.m_cw': (0.0, 10.0)}}, not "
            f"{type(vary).__name__}",
            argument="vary",
        )
    out: dict[str, tuple[float, float]] = {}
    for key, bounds in vary.items():
        if not isinstance(key, str) or not key:
            raise ProblemError(
                f"vary: the key {key!r} is not a problem dot key (e.g. 'robot.m_cw')",
                argument="vary",
            )
        pair = (
            list(bounds) if isinstance(bounds, Sequence) and not isinstance(bounds, str) else None
        )
        if pair is None or len(pair) != 2:
            raise ProblemError(
                f"vary: {key} -> {_text(bounds)}; give its bounds as a pair (lo, hi)",
                key=key,
                argument="vary",
            )
        vals = []
        for b in pair:
            try:
                if isinstance(b, bool) or not isinstance(b, int | float | np.integer | np.floating):
                    raise TypeError
                v = float(b)
            except (TypeError, ValueError, OverflowError):
                v = None
            if v is None or not math.isfinite(v):
                raise ProblemError(
                    f"vary: {key} bound {_text(b)} is not a finite number; give (lo, hi) as "
                    "numbers in the key's unit",
                    key=key,
                    argument="vary",
                )
            vals.append(v)
        out[key] = (vals[0], vals[1])
    return out


def _text(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_vary(problem, vary: Mapping[str, tuple[float, float]]) -> None:
    """Refuse keys that are not design parameters and unphysical or reversed bounds.

    Raises:
        ProblemError: naming the key (``data["key"]``): not a design key (with the valid
            ones; an unknown body with the list of bodies), bounds reversed or not finite,
            a bound the robot refuses (a negative mass), a bound that makes a body's mass
            negative or its inertia not positive (semi-)definite.
    """
    from crossing.planning import build_mechanism

    if not vary:
        raise ProblemError(
            "vary: give at least one varied key and its bounds", argument="vary", vary=vary
        )
    allowed = design_parameters(problem)
    for key, (lo, hi) in vary.items():
        _check_body_key(problem, key, allowed)
        if key not in allowed:
            raise ProblemError(
                f"{key} is not a design parameter of robot {problem.robot!r} (one that changes "
                "masses or inertias only); vary one of: " + _allowed_text(problem, allowed),
                key=key,
            )
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise ProblemError(
                f"{key}: bounds {lo:g}:{hi:g} must be finite with LO <= HI; swap them",
                key=key,
                value=(lo, hi),
            )
    _check_body_inertias(problem, vary)
    for key, (lo, hi) in vary.items():
        for b in (lo, hi):
            try:
                mech = build_mechanism(rg.with_key_values(problem, {key: b}))
            except ProblemError as e:
                raise ProblemError(
                    f"{key}: bound {b:g} is outside the physical limits ({e}); narrow the bounds",
                    key=key,
                    value=b,
                ) from None
            bad = _unphysical_body(mech)
            if bad:
                raise ProblemError(
                    f"{key}: bound {b:g} makes {bad}; narrow the bounds", key=key, value=b
                )


def _unphysical_body(mech) -> str | None:
    pi = rg.parameters(mech).reshape(-1, 10)
    names = rg.joint_labels(mech)
    for name, p in zip(names, pi, strict=True):
        m = p[0]
        if m < 0:
            return f"the mass of body {name} negative ({m:g} kg)"
        c = p[1:4] / m if m > 0 else np.zeros(3)
        Io = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
        Ic = Io - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        if np.min(np.linalg.eigvalsh(Ic)) < -1e-12 * max(1.0, np.max(np.abs(Ic))):
            return f"the inertia of body {name} not positive semi-definite"
    return None
