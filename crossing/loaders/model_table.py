"""Reading and checking a model-file ``[robot]`` table into typed pieces.

The helpers :func:`crossing.loaders.model_robot._build` calls, each refusing bad input with
a :class:`ModelError` that names the key and the fix: the body overrides
(``robot.body.<b>.mass|com|inertia``), the task coordinates (``[robot.task]``), the
declared loop closures (an MJCF file's ``<connect>``/``<weld>`` as frames added to the
model, a URDF's ``[[robot.closures]]`` or Gepetto ``robot.yaml``), the joints held still
(``robot.locked``), the actuated joints, the seed's reference
configuration and the CSV columns they make. The numeric side of the closures (assembly
at the seed, dropping redundant rows, idle motions) is the mechanism's
(:mod:`crossing.assembly`, :class:`crossing.mechanism.ClosedLoopMechanism`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from crossing import _pin, task_kinds
from crossing.errors import ModelError
from crossing.loaders.closure_yaml import read_closure_yaml
from crossing.mechanism import _AXES, Closure, TaskCoordinate

__all__ = ["TABLE_KEYS", "RESERVED_COLUMNS"]

TABLE_KEYS = ("model", "actuated", "reference", "gravity", "task", "closures", "locked", "body")
RESERVED_COLUMNS = ("t", "s", "s_d", "s_dd", "type2")


def _body_overrides(table: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Map body -> {mass|com|inertia: value} from nested ``body`` or flat ``body.<b>.<k>`` keys."""
    out: dict[str, dict[str, Any]] = {}
    nested = table.get("body", {})
    if not isinstance(nested, Mapping):
        raise ModelError(
            "robot.body must be a table: [robot.body.<body>] mass = ...", key="robot.body"
        )
    for b, vals in nested.items():
        if not isinstance(vals, Mapping):
            raise ModelError(
                f"robot.body.{b} must be a table (mass, com, inertia)", key=f"robot.body.{b}"
            )
        out.setdefault(b, {}).update(vals)
    for k, v in table.items():
        if k.startswith("body."):
            parts = k.split(".")
            if len(parts) != 3:
                raise ModelError(
                    f"robot.{k}: write robot.body.<body>.mass|com|inertia", key=f"robot.{k}"
                )
            out.setdefault(parts[1], {})[parts[2]] = v
    return out


_PLURAL = {"body": "bodies"}


def _names_error(key: str, what: str, name: Any, valid) -> ModelError:
    return ModelError(
        f"{key}: no {what} {name!r} in the model; {_PLURAL.get(what, what + 's')}: "
        f"{', '.join(valid)}",
        key=key,
        value=name,
    )


def _tasks(table: Mapping[str, Any], frames: list[str]) -> list[TaskCoordinate]:
    task = table.get("task")
    if not isinstance(task, Mapping) or not task:
        raise ModelError(
            "robot.task: missing; add [robot.task] with name = { frame = ..., kind = "
            '"x"|"y"|"z"|"rx"|"ry"|"rz" } per task coordinate',
            key="robot.task",
        )
    out = []
    for name, spec in task.items():
        key = f"robot.task.{name}"
        if not isinstance(spec, Mapping) or set(spec) != {"frame", "kind"}:
            raise ModelError(f'{key} must be {{ frame = "<frame>", kind = "x" }}', key=key)
        if spec["kind"] not in task_kinds.KINDS:
            raise ModelError(
                f"{key}.kind must be one of {', '.join(task_kinds.KINDS)}, got {spec['kind']!r}",
                key=key,
            )
        if spec["frame"] not in frames:
            raise _names_error(f"{key}.frame", "frame", spec["frame"], frames)
        out.append(TaskCoordinate(str(name), str(spec["frame"]), str(spec["kind"])))
    return out


def _axes(key: str, v: Any, default: tuple[str, ...]) -> tuple[str, ...]:
    if v is None:
        return default
    if not isinstance(v, list | tuple) or any(a not in _AXES for a in v) or len(set(v)) != len(v):
        raise ModelError(f"{key} must be a list of distinct axes among x, y, z, got {v!r}", key=key)
    return tuple(v)


def _closures(table, mf, frames) -> tuple[list[Closure], tuple[str, ...]]:
    """The declared closures and the actuated joints they name (Gepetto ``name_mot``)."""
    given = table.get("closures")
    model = mf.model
    if mf.kind == "mjcf":
        if given:
            raise ModelError(
                "robot.closures: an MJCF file brings its own loop closures (<equality>"
                "<connect>); remove robot.closures or add <connect> to the file",
                key="robot.closures",
            )
        if not mf.closures:
            raise ModelError(
                f"robot.model: {Path(mf.path).name} has no loop closure (<equality> with "
                "<connect> or <weld>); add one per loop, e.g. <equality><connect "
                'site1="..." site2="..."/></equality>',
                key="robot.model",
            )
        out = []
        for name, kind, j1, M1, j2, M2 in mf.closures:
            fa = _unique(model, f"{name}_a")
            fb = _unique(model, f"{name}_b")
            _pin.add_frame(model, fa, j1, M1)
            _pin.add_frame(model, fb, j2, M2)
            rot = ("x", "y", "z") if kind == "weld" else ()
            out.append(Closure(name, fa, fb, ("x", "y", "z"), rot))
        return out, ()
    if not given:
        raise ModelError(
            "robot.closures: a URDF describes the open tree only; add [[robot.closures]] "
            'frame_a = "...", frame_b = "..." for each pair of frames that coincide, or '
            'closures = "robot.yaml" (Gepetto\'s closed_loop file)',
            key="robot.closures",
        )
    if isinstance(given, str):
        cf = read_closure_yaml(given)
        out = []
        for i, (a, b, kind) in enumerate(cf.pairs):
            for side in (a, b):
                if side not in frames:
                    raise _names_error(
                        f"robot.closures ({given}) closed_loop[{i}]", "frame", side, frames
                    )
            rot = ("x", "y", "z") if kind == "6d" else ()
            out.append(Closure(f"{a}C{b}", a, b, ("x", "y", "z"), rot))
        return out, cf.actuated
    if not isinstance(given, list | tuple):
        raise ModelError(
            "robot.closures must be [[robot.closures]] tables or the name of a robot.yaml",
            key="robot.closures",
        )
    out = []
    for i, c in enumerate(given):
        key = f"robot.closures[{i}]"
        if not isinstance(c, Mapping) or not {"frame_a", "frame_b"} <= set(c):
            raise ModelError(f"{key} needs frame_a and frame_b", key=key)
        extra = set(c) - {"frame_a", "frame_b", "axes", "rot_axes", "name"}
        if extra:
            raise ModelError(
                f"{key}: unknown key(s) {', '.join(sorted(extra))}; valid: frame_a, frame_b, "
                "axes, rot_axes, name",
                key=key,
            )
        for side in ("frame_a", "frame_b"):
            if c[side] not in frames:
                raise _names_error(f"{key}.{side}", "frame", c[side], frames)
        ax = _axes(f"{key}.axes", c.get("axes"), ("x", "y", "z"))
        rx = _axes(f"{key}.rot_axes", c.get("rot_axes"), ())
        if not ax and not rx:
            raise ModelError(
                f"{key}: axes and rot_axes are both empty, so the closure has no row; give "
                'axes = ["x", "y", "z"] (origins coincide) and/or rot_axes (6-D: frames '
                "coincide), or remove the closure",
                key=f"{key}.axes",
            )
        out.append(
            Closure(str(c.get("name", f"closure{i + 1}")), c["frame_a"], c["frame_b"], ax, rx)
        )
    return out, ()


def _unique(model, name: str) -> str:
    n, k = name, 1
    while model.existFrame(n):
        k += 1
        n = f"{name}{k}"
    return n


def _actuated(
    table: Mapping[str, Any], mf, joints: list[str], default: tuple[str, ...] = ()
) -> list[str]:
    """The actuated joints: ``robot.actuated``, else the MJCF <actuator>s' or ``default``."""
    actuated = table.get("actuated", mf.actuated or list(default) or None)
    if not actuated:
        raise ModelError(
            "robot.actuated: missing; list the actuated joints, e.g. actuated = "
            f'["{joints[0]}", ...] (joints: {", ".join(joints)})',
            key="robot.actuated",
        )
    for j in actuated:
        if j not in joints:
            raise _names_error("robot.actuated", "joint", j, joints)
    if len(set(actuated)) != len(actuated):
        raise ModelError(f"robot.actuated lists a joint twice: {actuated}", key="robot.actuated")
    return list(actuated)


def _reference(table: Mapping[str, Any], mf, joints: list[str]) -> np.ndarray:
    """(nq,) the start of the assembly [rad or m].

    The ``robot.reference`` joint values set on the file's first keyframe (MJCF), else on
    its qpos0 (MJCF ``ref``, URDF ``pin.neutral``).
    """
    model = mf.model
    ref = table.get("reference", {}) or {}
    if not isinstance(ref, Mapping):
        raise ModelError(
            "robot.reference must be a table { joint = value } [rad or m]", key="robot.reference"
        )
    q0 = (mf.keyframe if mf.keyframe is not None else mf.qpos0).copy()
    for j, v in ref.items():
        if j not in joints:
            raise _names_error("robot.reference", "joint", j, joints)
        jm = model.joints[_pin.joint_id(model, j)]
        if jm.nq != 1:
            raise ModelError(
                f"robot.reference.{j}: joint {j} has {jm.nq} position coordinates; give "
                "a value for 1-dof joints only (the assembly finds the others)",
                key="robot.reference",
            )
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = float("nan")
        if not np.isfinite(x):
            raise ModelError(
                f"robot.reference.{j} must be a finite number [rad or m], got {v!r}",
                key="robot.reference",
                value=v,
            )
        q0[jm.idx_q] = x
    return q0


def _locked(table: Mapping[str, Any], joints: list[str], actuated: Any) -> list[str]:
    """The ``robot.locked`` joints (held still at the assembly start), checked."""
    locked = table.get("locked", []) or []
    if not isinstance(locked, list | tuple) or not all(isinstance(j, str) for j in locked):
        raise ModelError(
            'robot.locked must be a list of joint names, e.g. locked = ["wrist1"]',
            key="robot.locked",
        )
    for j in locked:
        if j not in joints:
            raise _names_error("robot.locked", "joint", j, joints)
    if len(set(locked)) != len(locked):
        raise ModelError(f"robot.locked lists a joint twice: {list(locked)}", key="robot.locked")
    both = [j for j in locked if j in (actuated or [])]
    if both:
        raise ModelError(
            f"robot.locked: joint {both[0]} is also in robot.actuated; a joint held still is "
            "not driven: remove it from one of them",
            key="robot.locked",
        )
    return list(locked)


def _check_columns(tasks: list[str], actuated: list[str]) -> None:
    cols: dict[str, str] = {}
    for n in tasks:
        cols.setdefault(n, "task")
    for j in actuated:
        for c in (j, f"{j}_d", f"{j}_dd", f"tau_{j}"):
            if c in cols:
                raise ModelError(
                    f"robot: CSV column {c!r} (of actuated joint {j}) clashes with the "
                    f"{cols[c]} column of that name; rename the joint or the task coordinate",
                    key="robot.actuated",
                )
            cols[c] = f"joint {j}"
    for c, who in cols.items():
        if c in RESERVED_COLUMNS:
            raise ModelError(
                f"robot: the {who} column {c!r} clashes with the reserved columns "
                f"{', '.join(RESERVED_COLUMNS)}; rename it",
                key="robot.task" if who == "task" else "robot.actuated",
            )
    if len(set(tasks)) != len(tasks):
        raise ModelError(f"robot.task: duplicated name in {tasks}", key="robot.task")
