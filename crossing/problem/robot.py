"""The ``[robot]`` section: which robot, and the schema of its parameter keys.

Today a robot is named (``robot.name``, a key of ``robots.REGISTRY``) and every entry of
its :attr:`~robots.base.RobotSpec.defaults` is a ``robot.<parameter>`` key. The one
entry point for the rest of :mod:`crossing.problem` is :func:`robot_section`: the raw
``[robot]`` table in, the :class:`~robots.base.RobotSpec` and the schema of the section
out. Other ways to describe a robot (a model file) extend this module only.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import robots as _robots
from crossing.problem.keys import REQUIRED, Key, fail, short
from robots.base import RobotSpec

__all__ = ["UNIT_BOUNDS", "get_robot", "known_robots", "robot_keys", "robot_section", "unit_bounds"]

UNIT_BOUNDS: dict[str, tuple[float, float]] = {
    "m": (-100.0, 100.0),
    "kg": (0.0, 1e4),
    "kg m^2": (0.0, 1e4),
    "m/s^2": (-1e3, 1e3),
    "deg": (-360.0, 360.0),
    "rad": (-2.0 * math.pi, 2.0 * math.pi),
    "-": (-1e3, 1e3),
}
"""Physical bounds of a robot parameter by its unit (``RobotSpec.units``), in that unit:
lengths and offsets within 100 m, masses in [0, 10^4] kg, inertias in [0, 10^4] kg m^2,
gravity within 1000 m/s^2 (100 g), angles within one turn, ratios within 1000. The
robot's own checks (a length > 0, a ratio > 1, ...) come on top. Other units:
:data:`OTHER_BOUNDS`."""
OTHER_BOUNDS: tuple[float, float] = (-1e6, 1e6)
"""Bounds of a robot parameter whose unit is not in :data:`UNIT_BOUNDS`."""


def unit_bounds(unit: str) -> tuple[float, float]:
    """The bounds of a parameter in ``unit`` (spaces ignored), see :data:`UNIT_BOUNDS`."""
    norm = " ".join(unit.split())
    return UNIT_BOUNDS.get(norm, UNIT_BOUNDS.get(norm.replace(" ", ""), OTHER_BOUNDS))


def known_robots() -> str:
    """The registered robot names (built-in and entry points), comma-separated."""
    from crossing.loaders import entry_point_robots

    return ", ".join(sorted(set(_robots.REGISTRY) | set(entry_point_robots())))


def get_robot(name: Any, key: str = "robot.name") -> RobotSpec:
    """The registered :class:`RobotSpec` called ``name``.

    Args:
        name: a key of ``robots.REGISTRY``.
        key: the key to name in messages.

    Raises:
        ProblemError: if ``name`` is not a string or not registered.
    """
    if not isinstance(name, str):
        raise fail(
            f"{key} must be a string (one of {known_robots()}), got {short(name)}",
            key=key,
            value=name,
        )
    if name not in _robots.REGISTRY:
        from crossing.loaders import as_spec, entry_point_robots, runtime_robots

        runtime = runtime_robots()
        if name in runtime:
            return runtime[name]
        eps = entry_point_robots()
        if name in eps:
            return as_spec(eps[name].load(), key=key, call=True)  # installed: trusted
        raise fail(
            f"{key}: unknown robot {short(name)}; known robots: {known_robots()}",
            key=key,
            value=name,
        )
    return _robots.REGISTRY[name]


def robot_keys(spec: RobotSpec | None) -> dict[str, Key]:
    """Keys of ``[robot]``: ``name`` and one key per parameter of ``spec.defaults``.

    Args:
        spec: the robot, or None for the ``name`` key alone.
    """
    from crossing.loaders import entry_point_robots, runtime_robots

    names = set(_robots.REGISTRY) | set(entry_point_robots()) | set(runtime_robots())
    keys = {"name": Key("choice", choices=tuple(sorted(names)))}
    if spec is None:
        return keys
    for pname, default in spec.defaults.items():
        unit = spec.units.get(pname, "")
        low, high = unit_bounds(unit)
        if isinstance(default, bool):
            keys[pname] = Key("bool", default=default)
        elif isinstance(default, numbers.Integral):
            allowed = (1, -1) if unit.replace(" ", "") == "+1/-1" else ()
            keys[pname] = Key(
                "int",
                unit=unit,
                default=int(default),
                choices=allowed,
                minimum=None if allowed else math.ceil(low),
                maximum=None if allowed else math.floor(high),
            )
        elif isinstance(default, numbers.Real):
            keys[pname] = Key("number", unit=unit, default=float(default), bounds=(low, high))
        elif isinstance(default, Sequence) and not isinstance(default, str):
            names = tuple(f"{pname}[{i}]" for i in range(len(default)))
            keys[pname] = Key(
                "vector", unit=unit, default=list(default), names=names, bounds=(low, high)
            )
        else:
            keys[pname] = Key("str", default=default)
    return keys


MODEL_BODY_BOUNDS = {"mass": (0.0, 1e9), "inertia": (-1e9, 1e9)}
"""Bounds of a model file's ``body.<b>.mass`` [kg] and each ``body.<b>.inertia`` entry
[kg m^2]: products of inertia are signed, and a mass or inertia beyond
:data:`UNIT_BOUNDS` is warned about, not refused (a CAD default density); the inertia is
checked as physics by :mod:`crossing.loaders.inertia` (positive semi-definite, triangle
inequality) when the robot is built."""


def _model_body_key(name: str, key: Key) -> Key:
    """``key`` with :data:`MODEL_BODY_BOUNDS` if ``name`` is a model file's body mass/inertia."""
    field = name.rsplit(".", 1)[-1]
    if name.startswith("body.") and field in MODEL_BODY_BOUNDS:
        return dataclasses.replace(key, bounds=MODEL_BODY_BOUNDS[field])
    return key


def robot_section(
    raw_robot: Mapping[str, Any], source_dir: Path | None = None
) -> tuple[RobotSpec, dict[str, Key]]:
    """Resolve the raw ``[robot]`` table to a robot and the schema of the section.

    Args:
        raw_robot: the ``[robot]`` table as given (not yet validated).
        source_dir: folder of the problem file (relative paths in the table are
            relative to it), or None for a problem given as a dict.

    Returns:
        ``(spec, keys)``: the robot and the schema of every key of ``[robot]``.

    Raises:
        ProblemError: if the robot is missing or unknown.
    """
    given = [k for k in ("name", "model", "module") if k in raw_robot]
    if len(given) > 1:
        raise fail(
            f"robot: give one of robot.name, robot.model, robot.module, not "
            f"{' and '.join('robot.' + k for k in given)}",
            key=f"robot.{given[1]}",
        )
    if "model" in raw_robot:
        from crossing.loaders import TABLE_KEYS, load_robot

        base = Path.cwd() if source_dir is None else Path(source_dir)
        spec = load_robot(raw_robot, base)
        keys = {k: _model_body_key(k, v) for k, v in robot_keys(spec).items() if k != "name"}
        notes = {
            "model": "MJCF or URDF file, relative to the problem file",
            "actuated": "actuated joint names (MJCF default: its <actuator>s)",
            "reference": "{ joint = value } start of the assembly [rad, m] (default: the "
            "MJCF keyframe, else the file's ref / q = 0)",
            "task": "{ name = { frame = ..., kind = x|y|z|rx|ry|rz } }, in order",
            "closures": "URDF: [[robot.closures]] frame_a, frame_b, axes, rot_axes; or "
            '"robot.yaml" (Gepetto closed_loop file, relative to the problem file)',
            "locked": "[joint, ...] held still at their reference values",
            "body": "{ body = { mass, com, inertia } } inertial overrides",
        }
        for k in TABLE_KEYS:
            if k not in keys:
                keys[k] = Key("model", default=None, note=notes[k])
        keys["model"] = Key("model", default=REQUIRED, note=notes["model"])
        return spec, keys
    if "module" in raw_robot:
        from crossing.loaders import spec_from_module

        spec = spec_from_module(raw_robot["module"])
        keys = {k: v for k, v in robot_keys(spec).items() if k != "name"}
        keys["module"] = Key("str", default=REQUIRED, note='"package.module:SPEC"')
        return spec, keys
    if "name" not in raw_robot:
        raise fail(
            "missing required key 'robot.name'; add name = \"<robot>\" under [robot] "
            f'(known robots: {known_robots()}), or model = "<file>" (docs/robots.md)',
            key="robot.name",
        )
    spec = get_robot(raw_robot["name"])
    return spec, robot_keys(spec)
