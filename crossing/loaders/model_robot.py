"""A ``[robot]`` table naming a model file -> a :class:`RobotSpec` whose build gives the mechanism.

The table (keys of a problem's ``[robot]`` section)::

    model = "three_rrr.xml"             # MJCF or URDF, relative to base_dir
    actuated = ["a1", "a2", "a3"]       # MJCF default: the joints of its <actuator>s
    reference = { a1 = 1.2 }            # seed configuration [rad, m]; default qpos0 (MJCF ref)
    gravity = [0.0, -9.81, 0.0]         # default: MJCF <option gravity>, URDF (0, 0, -9.81)
    task = { x = { frame = "platform", kind = "x" }, ... }
    closures = [{ frame_a = ..., frame_b = ..., axes = [...], rot_axes = [...] }]  # URDF
    closures = "robot.yaml"             # or: a Gepetto closure file (name_mot: actuated)
    locked = ["wrist"]                  # joints held still at their reference values
    body = { link1 = { mass = 1.2, com = [...], inertia = [...] } }   # overrides

Every declared closure row goes to the mechanism, which keeps the rows independent at
the seed by rank (the z row of a planar ``connect``, the redundant rows of a 6-D closure)
and finds the idle motions there (rod spins, free rotations); the count rule is the
mobility's (:class:`~crossing.mechanism.ClosedLoopMechanism`). The seed is assembled by
:func:`crossing.assembly.assemble` from the start: ``reference`` set on the MJCF
keyframe, else on the file's qpos0 (MJCF ``ref``, URDF neutral); the passive joints
move first, then all, and a singular result is moved off. The start is kept as
``mech.assembly_start`` (nq,), the report as ``mech.assembly``. The seed picks
the assembly and working modes, which the mechanism then keeps: its ``ik_guess`` carries
the seed's pose to any pose by continuation (:func:`crossing.continuation.continue_to`)
and its ``workspace_check`` refuses joint-limit violations and working-mode changes; the
finite joint ranges of the file are its ``linear_limits`` (what the free-path NLP keeps).

The modules: :mod:`crossing.loaders.model_table` reads and checks the table into typed
pieces (tasks, declared closures, locked and actuated joints, reference); this module
builds the mechanism from them (:func:`_build`, with the seed's checks and callbacks)
and is the public entry (:func:`load_robot`).
"""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from crossing import _pin
from crossing._poses import kinematic_key
from crossing.assembly import assemble
from crossing.continuation import continue_to, leg_groups, leg_indicators, limit_violation
from crossing.errors import AssemblyError, ModelError
from crossing.loaders.files import WRAPPER, read_model_file
from crossing.loaders.model_table import (
    RESERVED_COLUMNS,
    TABLE_KEYS,
    _actuated,
    _body_overrides,
    _check_columns,
    _closures,
    _locked,
    _names_error,
    _reference,
    _tasks,
)
from crossing.mechanism import ClosedLoopMechanism, LinearLimit
from crossing.path import LinePath
from robots.base import RobotSpec

__all__ = ["load_robot", "TABLE_KEYS", "RESERVED_COLUMNS"]


def _build(
    path: Path,
    table: Mapping[str, Any],
    params: Mapping[str, Any],
    units: Mapping[str, str] | None = None,
) -> ClosedLoopMechanism:
    """The mechanism of the model file ``path`` for the structural ``table`` and ``params``.

    Reads the file with the ``body.<b>.*`` params applied, checks the table
    (:mod:`~crossing.loaders.model_table`), locks the ``robot.locked`` joints, builds the
    mechanism on every declared closure row and assembles it from the start
    (:func:`crossing.assembly.assemble`: passive joints first, then all, moved off a
    singular result), whose rank decisions (rows kept, idle motions, the count rule)
    :meth:`~crossing.mechanism.ClosedLoopMechanism.set_seed` redoes at the seed; refuses
    a seed outside the joint ranges, then gives the mechanism the seed-keeping callbacks
    (:func:`_keep_seed`).
    """
    overrides = {}
    for k, v in params.items():
        if k.startswith("body."):
            _, b, f = k.split(".")
            overrides.setdefault(b, {})[f] = v
    mf = read_model_file(path, overrides)
    model = mf.model
    g = np.asarray(params.get("gravity", mf.gravity), dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ModelError(
            f"robot.gravity must be 3 finite numbers [m/s^2], got {g.tolist()}", key="robot.gravity"
        )
    _pin.set_gravity(model, g)
    joints = [n for n, *_ in _pin.joint_table(model)]
    frames = [f for f in _pin.frame_names(model) if not f.startswith(WRAPPER)]
    closures, yaml_actuated = _closures(table, mf, frames)  # adds the MJCF closure frames
    locked = _locked(table, joints, table.get("actuated", mf.actuated or list(yaml_actuated)))
    q0 = _reference(table, mf, joints)
    if locked:
        model, q0 = _lock(model, locked, q0)
        joints = [n for n, *_ in _pin.joint_table(model)]
    tasks = _tasks(table, frames)
    actuated = _actuated(table, mf, joints, yaml_actuated)
    _check_columns([t.name for t in tasks], list(actuated))
    mech = ClosedLoopMechanism(
        name=path.stem,
        model=model,
        closures=closures,  # every declared row: the mechanism keeps them by rank
        actuated=list(actuated),
        tasks=tasks,
        params=dict(params),
        param_units=dict(units or {}),
    )
    try:
        q_seed, report = assemble(mech, q0)
    except AssemblyError as e:
        start = (
            "robot.reference"
            if table.get("reference")
            else f"the keyframe {mf.keyframe_name!r}"
            if mf.keyframe is not None
            else "the file's reference configuration (MJCF ref, URDF q = 0)"
        )
        raise AssemblyError(f"robot.reference: {e} (start: {start})", **e.data) from None
    mech.set_seed(q_seed)
    mech.assembly = report  # residual, joints moved, working and assembly modes, idle
    mech.assembly_start = q0  # (nq,) where the assembly started: keyframe, qpos0, reference
    kin = mech.evaluate(q_seed)
    lim = limit_violation(mech, q_seed)
    if lim:
        raise ModelError(
            f"robot.reference: the seed has {lim}; move it inside", key="robot.reference"
        )
    _keep_seed(mech, model, kin, q_seed)
    return mech


def _lock(model, locked: list[str], q0: np.ndarray):
    """(model with ``locked`` joints fixed at their ``q0`` values, the reduced q0)."""
    ids = [_pin.joint_id(model, j) for j in locked]
    keep = [(n, iq, nq) for n, iq, nq in _pin.joint_coordinates(model) if n not in locked]
    reduced = _pin.reduced_model(model, ids, q0)
    q = np.concatenate([q0[iq : iq + nq] for _, iq, nq in keep]) if keep else np.zeros(0)
    return reduced, q


GUESSES_SIZE = 256
"""Continuations from the seed kept for the process (:func:`_keep_seed`'s ``ik_guess``):
each plan checks its path's end poses from no guess, ~2 ms each by continuation."""
_GUESSES: OrderedDict[tuple, np.ndarray] = OrderedDict()


def _keep_seed(mech: ClosedLoopMechanism, model, kin, q_seed: np.ndarray) -> None:
    """Give ``mech`` the callbacks that keep the seed's working modes and joint ranges.

    ``workspace_check(_states)`` refuses joint-limit violations and a sign change of any
    leg's Type 1 indicator (or of the whole ``[Jc; Jt]``'s) from the seed ``q_seed``
    (kin: its evaluation); ``ik_guess`` continues from the seed; ``linear_limits`` are
    the file's finite joint ranges (None if there are none).
    """
    groups = leg_groups(mech)
    signs = np.sign(leg_indicators(mech, kin, groups))
    if np.any(signs == 0):
        raise ModelError(
            "robot.reference: a leg of the seed is on a Type 1 singularity; "
            "move robot.reference off it",
            key="robot.reference",
        )

    leg_rows = [(np.array(g.rows)[:, None], np.array(g.cols)[None, :]) for g in groups]

    def workspace_check_states(kins, X):
        """workspace_check's messages for states evaluated at their own q (N, batched).

        The limit test vectorised over the samples (the message of a failing one is
        limit_violation's); the leg indicators from the states' own ``[Jc; Jt]`` (no
        second model evaluation), each ``det / prod(row norms)`` in one batched call.
        """
        n = len(kins)
        if n == 0:
            return []
        Q = np.array([k.q for k in kins])
        table = _pin.joint_table(model)
        iq = [t[1] for t in table]
        lo, up = np.array([t[2] for t in table]), np.array([t[3] for t in table])
        V = Q[:, iq]
        over = ((lo - 1e-12 > V) | (up + 1e-12 < V)).any(axis=1)
        A = np.array(
            [
                k.jacobian
                if k.jacobian is not None
                else np.vstack([k.closure_jacobian, k.task_jacobian])
                for k in kins
            ]
        )
        ind = np.stack([_normdet_batch(A[:, r, c]) for r, c in leg_rows] + [_normdet_batch(A)], 1)
        bad = np.sign(ind) != signs
        out: list[str | None] = [None] * n
        for k in np.flatnonzero(over | bad.any(axis=1)).tolist():
            msg = limit_violation(mech, Q[k]) if over[k] else None
            if msg is None:
                i = int(np.flatnonzero(bad[k])[0])
                what = groups[i].label if i < len(groups) else "[Jc; Jt]"
                msg = f"the working mode of the seed (Type 1 indicator of {what} changed sign)"
            out[k] = msg
        return out

    def workspace_check(q, x):
        msg = limit_violation(mech, q)
        if msg:
            return msg
        return workspace_check_states([mech.evaluate(q)], [x])[0]

    def ik_guess(x):
        x = np.asarray(x, float)
        key = kinematic_key(mech, LinePath(x, x))  # the kinematics, the seed and x
        q = _GUESSES.get(key)
        if q is None:
            q = _GUESSES[key] = continue_to(mech, x, q_seed).q
            while len(_GUESSES) > GUESSES_SIZE:
                _GUESSES.popitem(last=False)
        else:
            _GUESSES.move_to_end(key)
        return q.copy()

    ranges = [
        LinearLimit(f"range of joint {name}", np.eye(model.nq)[iq], lo, up)
        for name, iq, lo, up in _pin.joint_table(model)
        if np.isfinite(lo) or np.isfinite(up)
    ]

    def linear_limits(q_ref):
        return ranges  # joint coordinates of the model: no angle branch to pick

    mech.workspace_check = workspace_check
    mech.workspace_check_states = workspace_check_states  # batched; read by _poses
    mech.ik_guess = ik_guess
    mech.linear_limits = linear_limits if ranges else None


def _normdet_batch(B: np.ndarray) -> np.ndarray:
    """(N,) ``det / prod(row norms)`` of the (N, r, r) blocks (continuation's _normdet)."""
    n = np.linalg.norm(B, axis=2)
    n[n == 0] = 1.0
    return np.linalg.det(B / n[:, :, None])


def load_robot(table: Mapping[str, Any], base_dir: Path | str = ".") -> RobotSpec:
    """A :class:`RobotSpec` for a ``[robot]`` table with ``model = <file>``.

    The file is read and the mechanism built once here, so every bad input is refused
    now (:class:`ProblemError` naming the key and the fix). The spec's ``defaults`` are
    ``gravity`` and ``body.<b>.mass|com|inertia`` for every body with an inertial (file
    values, then the table's); ``build(params)`` rebuilds with them.

    Args:
        table: the ``[robot]`` table (see the module docstring).
        base_dir: directory a relative ``model`` path is taken from (the TOML's).

    Raises:
        ModelError: a bad table or model file (message names the key and the fix).
    """
    table = {k: v for k, v in table.items() if v is not None}  # unset optional keys
    if "name" in table:
        raise ModelError(
            "robot: give robot.name (a registered robot) or robot.model (a model file), not both",
            key="robot.name",
        )
    unknown = [k for k in table if k not in TABLE_KEYS and not k.startswith("body.")]
    if unknown:
        raise ModelError(
            f"robot.{unknown[0]}: unknown key for a model-file robot; valid: "
            + ", ".join(f"robot.{k}" for k in TABLE_KEYS),
            key=f"robot.{unknown[0]}",
        )
    if not isinstance(table.get("model"), str):
        raise ModelError(
            'robot.model must be a file name, e.g. model = "my_robot.xml"', key="robot.model"
        )
    base_dir = Path(base_dir)
    path = Path(table["model"])
    if not path.is_absolute():  # absolute and normalised: a record holds the same file name
        path = Path(os.path.abspath(Path(base_dir) / path))  # from any folder
    mf = read_model_file(path)
    defaults: dict[str, Any] = {"gravity": [float(v) for v in mf.gravity]}
    units: dict[str, str] = {"gravity": "m/s^2"}
    for b, vals in mf.bodies.items():
        for k, unit in (("mass", "kg"), ("com", "m"), ("inertia", "kg m^2")):
            defaults[f"body.{b}.{k}"] = vals[k]
            units[f"body.{b}.{k}"] = unit
    given = dict(defaults)
    if "gravity" in table:
        given["gravity"] = list(table["gravity"])
    for b, vals in _body_overrides(table).items():
        if b not in mf.bodies:
            raise _names_error(f"robot.body.{b}", "body", b, list(mf.bodies))
        for k, v in vals.items():
            key = f"body.{b}.{k}"
            if key not in defaults:
                raise ModelError(
                    f"robot.{key}: unknown; valid: robot.body.{b}.mass, .com, .inertia",
                    key=f"robot.{key}",
                )
            given[key] = v
    structural = {
        k: table[k]
        for k in ("model", "actuated", "reference", "task", "closures", "locked")
        if k in table
    }
    if isinstance(structural.get("closures"), str):  # a robot.yaml beside the problem
        c = Path(structural["closures"])
        structural["closures"] = str(c if c.is_absolute() else Path(os.path.abspath(base_dir / c)))
    mech = _build(path, structural, given, units)

    def build(params: Mapping[str, Any]) -> ClosedLoopMechanism:
        return _build(path, structural, params, units)

    return RobotSpec(
        name=path.stem,
        description=f"model file {path.name}",
        task_names=tuple(mech.task_names),
        actuator_names=tuple(mech.actuator_names),
        defaults=given,
        units=units,
        build=build,
        notes={
            "model": str(path),
            **(
                {"closures": structural["closures"]}
                if isinstance(structural.get("closures"), str)
                else {}
            ),
        },
    )
