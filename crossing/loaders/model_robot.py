"""A ``[robot]`` table naming a model file -> a :class:`RobotSpec` whose build gives the mechanism.

The table (keys of a problem's ``[robot]`` section)::

    model = "three_rrr.xml"             # MJCF or URDF, relative to base_dir
    actuated = ["a1", "a2", "a3"]       # MJCF default: the joints of its <actuator>s
    reference = { a1 = 1.2 }            # seed configuration [rad, m]; default qpos0 (MJCF ref)
    gravity = [0.0, -9.81, 0.0]         # default: MJCF <option gravity>, URDF (0, 0, -9.81)
    task = { x = { frame = "platform", kind = "x" }, ... }
    closures = [{ frame_a = ..., frame_b = ..., axes = [...], rot_axes = [...] }]  # URDF
    body = { link1 = { mass = 1.2, com = [...], inertia = [...] } }   # overrides

Closure rows that are redundant at the seed (the z row of a planar ``connect``) are
dropped by rank; then ``closure rows + actuated = nv = closure rows + task`` must hold.
The seed is the closure solved from ``reference`` with the actuated joints held; it picks
the assembly and working modes, which the mechanism then keeps: its ``ik_guess`` carries
the seed's pose to any pose by continuation (:func:`crossing.continuation.continue_to`)
and its ``workspace_check`` refuses joint-limit violations and working-mode changes; the
finite joint ranges of the file are its ``linear_limits`` (what the free-path NLP keeps).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from crossing import _pin
from crossing.continuation import continue_to, leg_groups, leg_indicators, limit_violation
from crossing.errors import ModelError
from crossing.loaders.files import WRAPPER, read_model_file
from crossing.mechanism import _AXES, ClosedLoopMechanism, Closure, LinearLimit, TaskCoordinate
from crossing.singularity import type1_indicator, type2_indicator
from robots.base import RobotSpec

__all__ = ["load_robot", "TABLE_KEYS", "RESERVED_COLUMNS"]

TABLE_KEYS = ("model", "actuated", "reference", "gravity", "task", "closures", "body")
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
            '"x"|"y"|"z"|"rz" } per task coordinate',
            key="robot.task",
        )
    out = []
    for name, spec in task.items():
        key = f"robot.task.{name}"
        if not isinstance(spec, Mapping) or set(spec) != {"frame", "kind"}:
            raise ModelError(f'{key} must be {{ frame = "<frame>", kind = "x" }}', key=key)
        if spec["kind"] not in ("x", "y", "z", "rz"):
            raise ModelError(f"{key}.kind must be x, y, z or rz, got {spec['kind']!r}", key=key)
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


def _closures(table, mf, frames) -> list[Closure]:
    given = table.get("closures")
    model = mf.model
    if mf.kind == "mjcf":
        if given:
            raise ModelError(
                "robot.closures: an MJCF file brings its own loop closures (<equality>"
                "<connect>); remove robot.closures or add <connect> to the file",
                key="robot.closures",
            )
        out = []
        for name, kind, j1, M1, j2, M2 in mf.closures:
            fa = _unique(model, f"{name}_a")
            fb = _unique(model, f"{name}_b")
            _pin.add_frame(model, fa, j1, M1)
            _pin.add_frame(model, fb, j2, M2)
            rot = ("x", "y", "z") if kind == "weld" else ()
            out.append(Closure(name, fa, fb, ("x", "y", "z"), rot))
        return out
    if not given:
        raise ModelError(
            "robot.closures: a URDF describes the open tree only; add [[robot.closures]] "
            'frame_a = "...", frame_b = "..." for each pair of frames that coincide',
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
        out.append(
            Closure(
                str(c.get("name", f"closure{i + 1}")),
                c["frame_a"],
                c["frame_b"],
                _axes(f"{key}.axes", c.get("axes"), ("x", "y", "z")),
                _axes(f"{key}.rot_axes", c.get("rot_axes"), ()),
            )
        )
    return out


def _unique(model, name: str) -> str:
    n, k = name, 1
    while model.existFrame(n):
        k += 1
        n = f"{name}{k}"
    return n


class _Probe:
    """Closure rows and Jacobian of candidate closures at q, before the count is known."""

    def __init__(self, model, closures):
        self.model, self.data = model, model.createData()
        self.fr = [
            (_pin.frame_id(model, c.frame_a), _pin.frame_id(model, c.frame_b)) for c in closures
        ]
        self.closures = closures

    def __call__(self, q):
        _pin.kinematics(self.model, self.data, q)
        res, jac = [], []
        for c, (fa, fb) in zip(self.closures, self.fr, strict=True):
            pa, Ra = _pin.frame_pose(self.data, fa)
            pb, Rb = _pin.frame_pose(self.data, fb)
            Ja = _pin.frame_jacobian(self.model, self.data, fa)
            Jb = _pin.frame_jacobian(self.model, self.data, fb)
            ax = [_AXES[a] for a in c.axes]
            rx = [_AXES[a] for a in c.rot_axes]
            res.append((pa - pb)[ax])
            jac.append((Ja[:3] - Jb[:3])[ax])
            if rx:
                w = Ra @ _pin.pin.log3(Ra.T @ Rb)
                res.append(-w[rx])
                jac.append((Ja[3:] - Jb[3:])[rx])
        return np.concatenate(res), np.vstack(jac)


def _assemble(probe: _Probe, q0: np.ndarray, passive: list[int]) -> tuple[np.ndarray, float]:
    """Gauss-Newton on the closure over the passive joints from q0 (min-norm steps)."""
    q = q0.copy()
    for _ in range(100):
        r, J = probe(q)
        if np.max(np.abs(r)) < 1e-13:
            break
        dq = np.linalg.lstsq(J[:, passive], -r, rcond=1e-12)[0]
        step = 1.0
        for _ls in range(30):
            qn = q.copy()
            qn[passive] += step * dq
            if np.linalg.norm(probe(qn)[0]) < np.linalg.norm(r):
                break
            step *= 0.5
        q = qn
    return q, float(np.max(np.abs(probe(q)[0])))


def _independent_rows(J: np.ndarray, tol: float = 1e-9) -> list[int]:
    keep: list[int] = []
    scale = max(float(np.max(np.abs(J))), 1e-300)
    for i in range(J.shape[0]):
        cand = keep + [i]
        sv = np.linalg.svd(J[cand] / scale, compute_uv=False)
        if sv[-1] > tol:
            keep = cand
    return keep


def _reduce(closures: list[Closure], keep: list[int]) -> list[Closure]:
    out, row = [], 0
    for c in closures:
        ax, rx = [], []
        for a in c.axes:
            if row in keep:
                ax.append(a)
            row += 1
        for a in c.rot_axes:
            if row in keep:
                rx.append(a)
            row += 1
        if ax or rx:
            out.append(Closure(c.name, c.frame_a, c.frame_b, tuple(ax), tuple(rx)))
    return out


def _build(
    path: Path,
    table: Mapping[str, Any],
    params: Mapping[str, Any],
    units: Mapping[str, str] | None = None,
) -> ClosedLoopMechanism:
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
    closures = _closures(table, mf, frames)
    tasks = _tasks(table, frames)
    actuated = table.get("actuated", mf.actuated or None)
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
    _check_columns([t.name for t in tasks], list(actuated))
    ref = table.get("reference", {}) or {}
    q0 = mf.qpos0.copy()
    for j, v in ref.items():
        if j not in joints:
            raise _names_error("robot.reference", "joint", j, joints)
        q0[model.joints[_pin.joint_id(model, j)].idx_q] = float(v)
    act_idx = [model.joints[_pin.joint_id(model, j)].idx_v for j in actuated]
    passive = [i for i in range(model.nv) if i not in act_idx]
    probe = _Probe(model, closures)
    q_seed, res = _assemble(probe, q0, passive)
    if res > 1e-9:
        raise ModelError(
            f"robot.reference: the closure does not assemble from the reference (residual "
            f"{res:.3g} m); give robot.reference joint values near an assembled configuration",
            key="robot.reference",
            residual=res,
        )
    nrows = sum(c.n_rows for c in closures)
    keep = _independent_rows(probe(q_seed)[1])
    nc = len(keep)
    if nc + len(actuated) != model.nv or nc + len(tasks) != model.nv:
        raise ModelError(
            f"robot: {nc} independent closure rows (of {nrows}) + {len(actuated)} actuated "
            f"joints and {nc} + {len(tasks)} task coordinates must both equal nv = {model.nv}; "
            "fix robot.actuated, [robot.task] or the closures",
            key="robot.actuated",
            closure_rows=nc,
            actuated=len(actuated),
            tasks=len(tasks),
            nv=model.nv,
        )
    mech = ClosedLoopMechanism(
        name=path.stem,
        model=model,
        closures=_reduce(closures, keep),
        actuated=list(actuated),
        tasks=tasks,
        params=dict(params),
        param_units=dict(units or {}),
        seed=q_seed,
    )
    kin = mech.evaluate(q_seed)
    t1, t2 = type1_indicator(mech, kin), type2_indicator(mech, kin)
    if abs(t1) < 1e-8 or abs(t2) < 1e-8:
        which = "Type 1" if abs(t1) < 1e-8 else "Type 2"
        raise ModelError(
            f"robot.reference: the seed sits on a {which} singularity (indicators {t1:.2g}, "
            f"{t2:.2g}); move robot.reference off it",
            key="robot.reference",
        )
    lim = limit_violation(mech, q_seed)
    if lim:
        raise ModelError(
            f"robot.reference: the seed has {lim}; move it inside", key="robot.reference"
        )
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
        return continue_to(mech, x, q_seed).q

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
    return mech


def _normdet_batch(B: np.ndarray) -> np.ndarray:
    """(N,) ``det / prod(row norms)`` of the (N, r, r) blocks (continuation's _normdet)."""
    n = np.linalg.norm(B, axis=2)
    n[n == 0] = 1.0
    return np.linalg.det(B / n[:, :, None])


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
                    f"robot.{key}: unknown; valid: robot.body.{b}.mass, .com, .inertia", key=key
                )
            given[key] = v
    structural = {
        k: table[k] for k in ("model", "actuated", "reference", "task", "closures") if k in table
    }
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
        notes={"model": str(path)},
    )
