"""A planning problem as data: loaded from TOML, with ``--set KEY=VALUE`` overrides.

A problem file has these sections (every key is also a ``--set`` dot key; see
:func:`valid_keys` for the types, units and defaults)::

    name = "five_bar_thesis"          # default: the file stem
    description = "..."

    [robot]                           # name + any parameter of that robot's defaults
    name = "five_bar"
    m1 = 2.81                         # robot.m1 [kg]

    [path]
    kind = "line"
    start = [0.1, 0.345]              # one number per task coordinate [m or rad]
    end = [-0.1, 0.145]

    [timing]
    duration = 2.0                    # tf [s]
    crossing_time = 1.0               # ts [s], 0 < ts < tf; absent: no crossing
    crossing_speed = 1.0              # s_d(ts) [1/s]; absent: none

    [plan]
    method = "polynomial"             # polynomial | piecewise | quintic | nlp
    samples = 401

    [nlp]
    objective = "effort"              # effort | peak | time
    path = "fixed"                    # fixed | free
    nodes = 40
    enforce_crossing = true

    [limits]
    effort = 5.0                      # one bound for all actuators, or one per actuator
    velocity = [3.0, 3.0]

``--set`` semantics (:func:`parse_override`): ``KEY`` is a dot path into the file
(``timing.duration``, ``robot.m1``, ``name``); ``VALUE`` is read as a TOML value
(``2``, ``2.5``, ``[0.1, 0.2]``, ``"text"``, ``true``) and, if it is not one, taken as
a string (a bare word such as ``time``). Values are then checked against the schema.
Keys that may be absent (``timing.crossing_time``, ``timing.crossing_speed``,
``limits.*``) are unset with the value ``none``.

Every misuse raises :class:`~crossing.errors.ProblemError` with a one-line message that
names the key and says what to change.
"""

from __future__ import annotations

import copy
import numbers
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

import problems as _problems
import robots as _robots
from crossing.errors import ProblemError
from robots.base import RobotSpec

__all__ = [
    "METHODS",
    "NLP_OBJECTIVES",
    "NLP_PATHS",
    "PATH_KINDS",
    "Problem",
    "load_problem",
    "parse_override",
    "valid_keys",
]

PATH_KINDS: tuple[str, ...] = ("line",)
"""Accepted values of ``path.kind``."""
METHODS: tuple[str, ...] = ("polynomial", "piecewise", "quintic", "nlp")
"""Accepted values of ``plan.method``."""
NLP_OBJECTIVES: tuple[str, ...] = ("effort", "peak", "time")
"""Accepted values of ``nlp.objective``."""
NLP_PATHS: tuple[str, ...] = ("fixed", "free")
"""Accepted values of ``nlp.path``."""

MIN_SAMPLES = 11
"""Smallest accepted ``plan.samples``."""
MIN_NODES = 4
"""Smallest accepted ``nlp.nodes``."""

_DICT_SOURCE = "<dict>"
_DICT_DEFAULT_NAME = "unnamed"
_NONE_WORDS = ("none", "null")
_REQUIRED = object()
_SECTIONS: tuple[str, ...] = ("robot", "path", "timing", "plan", "nlp", "limits")
_TOP_KEYS: tuple[str, ...] = ("name", "description")


# --------------------------------------------------------------------------- schema


@dataclass(frozen=True)
class _Key:
    """Schema of one key.

    Attributes:
        kind: ``"str"``, ``"choice"``, ``"number"``, ``"int"``, ``"bool"``, ``"vector"``
            (fixed-length array of numbers) or ``"limit"`` (none, a positive number or a
            fixed-length array of positive numbers).
        unit: unit for messages, e.g. ``"s"``; empty if none.
        default: default value, or ``_REQUIRED``.
        nullable: whether ``None`` (``none`` on the command line) is accepted.
        choices: accepted strings (``kind="choice"``) or integers (``kind="int"``).
        positive: numbers must be > 0.
        minimum: smallest accepted integer (``kind="int"``).
        names: element names of a vector or limit, e.g. ``("x", "y")``.
        note: meaning or extra constraint, for :func:`valid_keys`.
        default_text: how to show the default in :func:`valid_keys`, if not its value.
    """

    kind: str
    unit: str = ""
    default: Any = _REQUIRED
    nullable: bool = False
    choices: tuple[Any, ...] = ()
    positive: bool = False
    minimum: int | None = None
    names: tuple[str, ...] = ()
    note: str = ""
    default_text: str = ""

    def type_text(self) -> str:
        """What a value must be, e.g. ``"a number [s]"`` (without range constraints)."""
        unit = f" [{self.unit}]" if self.unit else ""
        if self.kind == "str":
            text = "a string"
        elif self.kind == "choice":
            text = "one of " + ", ".join(repr(c) for c in self.choices)
        elif self.kind == "number":
            text = f"a number{unit}"
        elif self.kind == "int":
            text = "an integer" if self.choices else f"an integer{unit}"
        elif self.kind == "bool":
            text = "true or false"
        elif self.kind == "vector":
            text = f"an array of {_count(self.names)}{unit}"
        elif self.kind == "limit":
            text = f"a number (for every actuator) or an array of {_count(self.names)}{unit}"
        else:  # pragma: no cover - schema bug
            raise AssertionError(self.kind)
        if self.nullable:
            text += ", or none"
        return text

    def describe(self) -> str:
        """Type, constraints and default, for :func:`valid_keys`."""
        text = self.type_text()
        if self.positive:
            text += ", all > 0" if self.kind == "limit" else ", > 0"
        if self.minimum is not None:
            text += f", >= {self.minimum}"
        if self.kind == "int" and self.choices:
            text += ", " + " or ".join(f"{c:+d}" for c in self.choices)
        if self.note:
            text += f"; {self.note}"
        if self.default_text:
            default = self.default_text
        elif self.default is _REQUIRED:
            default = "required"
        elif self.default is None:
            default = "default: none"
        else:
            default = f"default: {_toml_text(self.default)}"
        return f"{text} ({default})"


def _count(names: Sequence[str]) -> str:
    """``"2 numbers (x, y)"``."""
    return f"{len(names)} number{'s' if len(names) != 1 else ''} ({', '.join(names)})"


def _toml_text(value: Any) -> str:
    """A value written as in a TOML file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_text(v) for v in value) + "]"
    return repr(value)


def _robot_schema(spec: RobotSpec | None) -> dict[str, _Key]:
    """Keys of ``[robot]``: ``name`` and one key per parameter of ``spec.defaults``."""
    keys = {"name": _Key("choice", choices=tuple(sorted(_robots.REGISTRY)))}
    if spec is None:
        return keys
    for pname, default in spec.defaults.items():
        unit = spec.units.get(pname, "")
        if isinstance(default, bool):
            keys[pname] = _Key("bool", default=default)
        elif isinstance(default, numbers.Integral):
            allowed = (1, -1) if unit.replace(" ", "") == "+1/-1" else ()
            keys[pname] = _Key("int", unit=unit, default=int(default), choices=allowed)
        elif isinstance(default, numbers.Real):
            keys[pname] = _Key("number", unit=unit, default=float(default))
        elif isinstance(default, Sequence) and not isinstance(default, str):
            names = tuple(f"{pname}[{i}]" for i in range(len(default)))
            keys[pname] = _Key("vector", unit=unit, default=list(default), names=names)
        else:
            keys[pname] = _Key("str", default=default)
    return keys


def _schema(spec: RobotSpec | None) -> dict[str, dict[str, _Key]]:
    """Full schema: section (``""`` for top level) -> key -> :class:`_Key`."""
    tasks = tuple(spec.task_names) if spec else ("...",)
    acts = tuple(spec.actuator_names) if spec else ("...",)
    task_unit = "m or rad"
    return {
        "": {
            "name": _Key("str", default=None, default_text="default: the file stem"),
            "description": _Key("str", default=""),
        },
        "robot": _robot_schema(spec),
        "path": {
            "kind": _Key("choice", choices=PATH_KINDS, default="line"),
            "start": _Key("vector", unit=task_unit, names=tasks),
            "end": _Key("vector", unit=task_unit, names=tasks),
        },
        "timing": {
            "duration": _Key("number", unit="s", positive=True, note="tf, the motion time"),
            "crossing_time": _Key(
                "number",
                unit="s",
                default=None,
                nullable=True,
                note="ts, the singularity crossing time, 0 < ts < timing.duration; "
                "none: no crossing requested",
            ),
            "crossing_speed": _Key(
                "number",
                unit="1/s",
                default=None,
                nullable=True,
                positive=True,
                note="s_d(ts) of the path parameter s in [0, 1], > 0: at rest on the locus "
                "the efforts are unbounded, backwards the motion meets it again; needs "
                "timing.crossing_time",
            ),
        },
        "plan": {
            "method": _Key("choice", choices=METHODS, default="polynomial"),
            "samples": _Key("int", default=401, minimum=MIN_SAMPLES),
        },
        "nlp": {
            "objective": _Key("choice", choices=NLP_OBJECTIVES, default="effort"),
            "path": _Key("choice", choices=NLP_PATHS, default="fixed"),
            "nodes": _Key("int", default=40, minimum=MIN_NODES),
            "enforce_crossing": _Key("bool", default=True),
            "crossing_point": _Key(
                "vector",
                unit=task_unit,
                names=tasks,
                default=None,
                nullable=True,
                note='nlp.path = "free": the point of the Type 2 locus to cross (to 1e-6); '
                "none: a decision variable",
            ),
        },
        "limits": {
            "effort": _Key(
                "limit", unit="N m or N", default=None, nullable=True, positive=True, names=acts
            ),
            "velocity": _Key(
                "limit", unit="rad/s or m/s", default=None, nullable=True, positive=True, names=acts
            ),
        },
    }


def _dot(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _section_keys_text(section: str, keys: Mapping[str, _Key]) -> str:
    if not section:
        return (
            "valid top-level keys: "
            + ", ".join(keys)
            + "; sections: "
            + ", ".join(f"[{s}]" for s in _SECTIONS)
        )
    return f"valid keys in [{section}]: " + ", ".join(_dot(section, k) for k in keys)


def valid_keys(robot_name: str) -> list[str]:
    """Every dot key of a problem for ``robot_name``, with its type, unit and default.

    Args:
        robot_name: a name of ``robots.REGISTRY``, e.g. ``"five_bar"``.

    Returns:
        One line per key, e.g. ``"timing.duration: a number [s], > 0, tf (required)"``,
        in file order (top-level keys, then ``[robot]``, ``[path]``, ``[timing]``,
        ``[plan]``, ``[nlp]``, ``[limits]``).

    Raises:
        ProblemError: if ``robot_name`` is not registered.
    """
    spec = _get_robot(robot_name, key="robot_name")
    return [
        f"{_dot(section, key)}: {k.describe()}"
        for section, keys in _schema(spec).items()
        for key, k in keys.items()
    ]


# ----------------------------------------------------------------------- validation


def _fail(message: str, **data: Any) -> ProblemError:
    """A :class:`ProblemError` whose message is guaranteed to be one line."""
    return ProblemError(" ".join(message.split("\n")).replace("\r", " "), **data)


def _get_robot(name: Any, key: str = "robot.name") -> RobotSpec:
    known = ", ".join(sorted(_robots.REGISTRY))
    if not isinstance(name, str):
        raise _fail(f"{key} must be a string (one of {known}), got {name!r}", key=key, value=name)
    if name not in _robots.REGISTRY:
        raise _fail(f"{key}: unknown robot {name!r}; known robots: {known}", key=key, value=name)
    return _robots.REGISTRY[name]


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _is_array(value: Any) -> bool:
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, Sequence) and not isinstance(value, str | bytes)


def _finite(key: str, value: Any, spec: _Key) -> float:
    """``value`` as a finite float; ``spec`` gives the unit and sign constraint."""
    x = float(value)
    unit = f" [{spec.unit}]" if spec.unit else ""
    if not np.isfinite(x):
        raise _fail(f"{key} must be a finite number{unit}, got {x!r}", key=key, value=value)
    if spec.positive and x <= 0.0:
        why = f" ({spec.note.split(';')[0]})" if spec.note and "> 0" in spec.note else ""
        raise _fail(f"{key} must be > 0{unit}, got {x!r}{why}", key=key, value=value)
    return x


def _check(key: str, spec: _Key, value: Any) -> Any:
    """Validate one value; return it normalised (floats, ints, tuples of floats, None)."""

    def wrong_type() -> ProblemError:
        return _fail(f"{key} must be {spec.type_text()}, got {value!r}", key=key, value=value)

    if spec.nullable and (
        value is None or (isinstance(value, str) and value.strip().lower() in _NONE_WORDS)
    ):
        return None
    if spec.kind == "str":
        if not isinstance(value, str):
            raise wrong_type()
        return value
    if spec.kind == "choice":
        if not isinstance(value, str) or value not in spec.choices:
            raise _fail(
                f"{key} must be one of {', '.join(spec.choices)}, got {value!r}",
                key=key,
                value=value,
            )
        return value
    if spec.kind == "bool":
        if not isinstance(value, bool | np.bool_):
            raise wrong_type()
        return bool(value)
    if spec.kind == "int":
        if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
            raise wrong_type()
        n = int(value)
        if spec.minimum is not None and n < spec.minimum:
            raise _fail(f"{key} must be >= {spec.minimum}, got {n}", key=key, value=value)
        if spec.choices and n not in spec.choices:
            allowed = " or ".join(f"{c:+d}" for c in spec.choices)
            raise _fail(f"{key} must be {allowed}, got {n}", key=key, value=value)
        return n
    if spec.kind == "number":
        if not _is_number(value):
            raise wrong_type()
        return _finite(key, value, spec)
    if spec.kind == "limit" and _is_number(value):
        return _finite(key, value, spec)
    if spec.kind in ("vector", "limit"):
        if not _is_array(value) or not all(_is_number(v) for v in value):
            raise wrong_type()
        if len(value) != len(spec.names):
            raise _fail(
                f"{key} must have {_count(spec.names)}, got {len(value)}",
                key=key,
                value=value,
            )
        return tuple(_finite(key, v, spec) for v in value)
    raise AssertionError(spec.kind)  # pragma: no cover - schema bug


def _check_section(
    section: str, keys: Mapping[str, _Key], given: Mapping[str, Any]
) -> dict[str, Any]:
    """Validate the keys of one section; fill defaults; report unknown or missing keys."""
    for k in given:
        if k not in keys:
            dk = _dot(section, str(k))
            raise _fail(
                f"unknown key {dk!r}; {_section_keys_text(section, keys)}",
                key=dk,
            )
    out: dict[str, Any] = {}
    for k, spec in keys.items():
        dk = _dot(section, k)
        if k in given:
            out[k] = _check(dk, spec, given[k])
        elif spec.default is _REQUIRED:
            where = f"under [{section}]" if section else "at the top of the file"
            raise _fail(
                f"missing required key {dk!r} ({spec.type_text()}); add it {where} "
                f"or pass --set {dk}=VALUE",
                key=dk,
            )
        else:
            out[k] = None if spec.default is None else _check(dk, spec, spec.default)
    return out


def _section_of(raw: Mapping[str, Any], section: str) -> Mapping[str, Any]:
    value = raw.get(section, {})
    if not isinstance(value, Mapping):
        raise _fail(
            f"{section} must be a table [{section}] of keys, got {value!r}; "
            f"write keys as {section}.KEY",
            key=section,
            value=value,
        )
    return value


def _validate(raw: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Validate a raw nested dict; return the complete normalised nested dict."""
    if not isinstance(raw, Mapping):
        raise _fail(f"a problem must be a table of keys, got {raw!r}", value=raw)
    top_spec = _schema(None)[""]
    for k in raw:
        if k not in _SECTIONS and k not in top_spec:
            raise _fail(f"unknown key {k!r}; {_section_keys_text('', top_spec)}", key=k)

    robot_given = _section_of(raw, "robot")
    if "name" not in robot_given:
        raise _fail(
            "missing required key 'robot.name'; add name = \"<robot>\" under [robot] "
            "(known robots: " + ", ".join(sorted(_robots.REGISTRY)) + ")",
            key="robot.name",
        )
    spec = _get_robot(robot_given["name"])
    schema = _schema(spec)

    top = _check_section("", top_spec, {k: raw[k] for k in _TOP_KEYS if k in raw})
    if top["name"] is None:
        top["name"] = Path(source).stem if source != _DICT_SOURCE else _DICT_DEFAULT_NAME
    if not top["name"].strip():
        raise _fail("name must be a non-empty string, got ''", key="name", value=top["name"])
    data: dict[str, Any] = dict(top)
    for section in _SECTIONS:
        data[section] = _check_section(section, schema[section], _section_of(raw, section))

    # Constraints between keys.
    path, timing = data["path"], data["timing"]
    if path["start"] == path["end"]:
        raise _fail(
            f"path.end equals path.start {list(path['start'])}; a line path needs two "
            "distinct points",
            key="path.end",
            value=path["end"],
        )
    tf, ts = timing["duration"], timing["crossing_time"]
    if ts is not None and not 0.0 < ts < tf:
        raise _fail(
            f"timing.crossing_time must be in (0, timing.duration) = (0, {tf!r}) [s], got {ts!r}",
            key="timing.crossing_time",
            value=ts,
        )
    if ts is None and timing["crossing_speed"] is not None:
        raise _fail(
            "timing.crossing_speed is set but timing.crossing_time is not; set "
            "timing.crossing_time or unset timing.crossing_speed (--set "
            "timing.crossing_speed=none)",
            key="timing.crossing_speed",
            value=timing["crossing_speed"],
        )
    return data


# ------------------------------------------------------------------------ overrides


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``--set`` argument ``KEY=VALUE``.

    ``VALUE`` is read as a TOML value (``tomllib.loads("v = " + VALUE)["v"]``): ``2``,
    ``2.5``, ``[0.1, 0.2]``, ``"quoted"``, ``true``, ``nan``. If it is not a TOML value
    (a bare word such as ``time``), it is taken as the stripped string. Types are
    checked later, against the schema.

    Args:
        text: ``"KEY=VALUE"``; ``KEY`` is a dot path such as ``timing.duration``. Only the
            first ``=`` separates key and value.

    Returns:
        ``(key, value)``.

    Raises:
        ProblemError: if ``text`` is not a string, has no ``=`` or has an empty key.
    """
    if not isinstance(text, str):
        raise _fail(f"an override must be a string KEY=VALUE, got {text!r}", value=text)
    key, sep, value_text = text.partition("=")
    key = key.strip()
    if not sep:
        raise _fail(
            f"override {text!r} has no '='; write KEY=VALUE, e.g. timing.duration=2.0",
            value=text,
        )
    if not key:
        raise _fail(
            f"override {text!r} has no key before '='; write KEY=VALUE, e.g. timing.duration=2.0",
            value=text,
        )
    value_text = value_text.strip()
    try:
        parsed = tomllib.loads("v = " + value_text)
    except tomllib.TOMLDecodeError:
        return key, value_text
    if set(parsed) != {"v"}:  # e.g. a value smuggling a second line "1\nx = 2"
        return key, value_text
    return key, parsed["v"]


def _override_items(overrides: Sequence[str] | Mapping[str, Any]) -> list[tuple[str, Any]]:
    if isinstance(overrides, Mapping):
        items = []
        for k, v in overrides.items():
            if not isinstance(k, str):
                raise _fail(f"an override key must be a dot path string, got {k!r}", key=k)
            items.append((k.strip(), v))
        return items
    if isinstance(overrides, str):
        overrides = [overrides]
    if not isinstance(overrides, Sequence):
        raise _fail(
            "overrides must be a list of 'KEY=VALUE' strings or a mapping KEY -> value, "
            f"got {overrides!r}",
            value=overrides,
        )
    return [parse_override(t) for t in overrides]


def _apply_overrides(
    raw: dict[str, Any], overrides: Sequence[str] | Mapping[str, Any]
) -> dict[str, Any]:
    """Apply overrides to a raw nested dict (in place); later overrides win."""
    for key, value in _override_items(overrides):
        parts = key.split(".")
        if len(parts) == 1:
            if key in _SECTIONS:
                first = next(iter(_schema(None)[key]))
                raise _fail(
                    f"{key!r} is the section [{key}]; set one of its keys, e.g. "
                    f"{key}.{first}=VALUE",
                    key=key,
                )
            raw[key] = value  # unknown top-level keys are reported by validation
            continue
        section, name = parts[0], ".".join(parts[1:])
        if len(parts) > 2 or not section or not name or section not in _SECTIONS:
            if section in _SECTIONS and len(parts) > 2:
                hint = f"keys of [{section}] have the form {section}.KEY"
            else:
                hint = (
                    "sections: "
                    + ", ".join(_SECTIONS)
                    + " (every key: the README table, or crossing.problem.valid_keys(robot))"
                )
            raise _fail(f"unknown key {key!r}; {hint}", key=key)
        table = raw.setdefault(section, {})
        if not isinstance(table, dict):
            raise _fail(
                f"cannot set {key!r}: {section} is {table!r} in the problem, not a table "
                f"[{section}]",
                key=key,
            )
        table[name] = value
    return raw


def _plain(value: Any) -> Any:
    """A deep, mutable copy of a nested mapping (``dict`` tables)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return copy.deepcopy(value)


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(value)
    return value


def _readonly(values: Sequence[float]) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def _limit(value: float | tuple[float, ...] | None, n: int) -> np.ndarray | None:
    if value is None:
        return None
    return _readonly(np.broadcast_to(np.asarray(value, dtype=float), (n,)))


# -------------------------------------------------------------------------- Problem


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated planning problem. Build it with :func:`load_problem`.

    Equality compares :attr:`data` (the validated content), not :attr:`source`.

    Attributes:
        name: problem name (``name`` key, default: the file stem).
        description: one line for humans.
        source: path of the TOML file, or ``"<dict>"``.
        robot: robot name, a key of ``robots.REGISTRY``.
        robot_params: every parameter of the robot (defaults merged), SI units; read-only.
        path_kind: ``"line"``.
        path_start: start pose, shape ``(n_task,)`` [m or rad]; read-only.
        path_end: end pose, shape ``(n_task,)`` [m or rad]; read-only.
        duration: tf [s], > 0.
        crossing_time: ts [s] with 0 < ts < tf, or None (no crossing requested).
        crossing_speed: s_d(ts) [1/s] of the normalised path parameter, or None.
        method: ``"polynomial"``, ``"piecewise"``, ``"quintic"`` or ``"nlp"``.
        samples: number of time samples of the planned law (>= 11).
        nlp_objective: ``"effort"``, ``"peak"`` or ``"time"``.
        nlp_path: ``"fixed"`` or ``"free"``.
        nlp_nodes: number of collocation nodes (>= 4).
        nlp_enforce_crossing: whether the NLP must meet the singularity at ts.
        nlp_crossing_point: free path only: the locus point to cross, shape ``(n_task,)``
            [m or rad], or None (a decision variable).
        effort_limit: bound per actuator, shape ``(n_actuators,)`` [N m or N], or None.
        velocity_limit: bound per actuator, shape ``(n_actuators,)`` [rad/s or m/s], or
            None.
        data: the validated nested dict (read-only): every section and key, defaults
            filled, unset optional keys as None, arrays as tuples of floats. It is a valid
            ``source`` of :func:`load_problem`.
    """

    name: str
    description: str
    source: str
    robot: str
    robot_params: Mapping[str, Any]
    path_kind: str
    path_start: np.ndarray
    path_end: np.ndarray
    duration: float
    crossing_time: float | None
    crossing_speed: float | None
    method: str
    samples: int
    nlp_objective: str
    nlp_path: str
    nlp_nodes: int
    nlp_enforce_crossing: bool
    nlp_crossing_point: np.ndarray | None
    effort_limit: np.ndarray | None
    velocity_limit: np.ndarray | None
    data: Mapping[str, Any]
    _given: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Problem):
            return NotImplemented
        return _plain(self.data) == _plain(other.data)

    __hash__ = None  # type: ignore[assignment]

    def robot_spec(self) -> RobotSpec:
        """Return the :class:`~robots.base.RobotSpec` of :attr:`robot`."""
        return _get_robot(self.robot)

    def with_overrides(self, overrides: Sequence[str] | Mapping[str, Any]) -> Problem:
        """Return a copy with ``--set`` overrides applied, re-validated.

        The overrides apply to the keys as given in the source (not to the merged
        defaults), so overriding ``robot.name`` re-validates the robot parameters that
        were given against the new robot, and the others take the new robot's defaults.

        Args:
            overrides: ``["KEY=VALUE", ...]`` (see :func:`parse_override`) or a mapping
                dot key -> value (values used as they are).

        Returns:
            A new :class:`Problem` with the same :attr:`source`.

        Raises:
            ProblemError: if an override is malformed or the result is invalid.
        """
        return _build(_apply_overrides(_plain(self._given), overrides), self.source)


def _build(raw: dict[str, Any], source: str) -> Problem:
    data = _validate(raw, source)
    spec = _get_robot(data["robot"]["name"])
    robot_params = {k: v for k, v in data["robot"].items() if k != "name"}
    n_act = len(spec.actuator_names)
    frozen = _freeze(data)
    return Problem(
        name=data["name"],
        description=data["description"],
        source=source,
        robot=spec.name,
        robot_params=MappingProxyType(robot_params),
        path_kind=data["path"]["kind"],
        path_start=_readonly(data["path"]["start"]),
        path_end=_readonly(data["path"]["end"]),
        duration=data["timing"]["duration"],
        crossing_time=data["timing"]["crossing_time"],
        crossing_speed=data["timing"]["crossing_speed"],
        method=data["plan"]["method"],
        samples=data["plan"]["samples"],
        nlp_objective=data["nlp"]["objective"],
        nlp_path=data["nlp"]["path"],
        nlp_nodes=data["nlp"]["nodes"],
        nlp_enforce_crossing=data["nlp"]["enforce_crossing"],
        nlp_crossing_point=(
            None
            if data["nlp"]["crossing_point"] is None
            else _readonly(data["nlp"]["crossing_point"])
        ),
        effort_limit=_limit(data["limits"]["effort"], n_act),
        velocity_limit=_limit(data["limits"]["velocity"], n_act),
        data=frozen,
        _given=_freeze(raw),
    )


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise _fail(
            f"malformed TOML in {path}: {exc}; fix the file there", source=str(path)
        ) from None
    except UnicodeDecodeError as exc:
        raise _fail(
            f"malformed TOML in {path}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
            "save the file as UTF-8",
            source=str(path),
        ) from None
    except OSError as exc:
        raise _fail(f"cannot read problem file {path}: {exc.strerror}", source=str(path)) from None


def load_problem(
    source: str | os.PathLike[str] | Mapping[str, Any],
    overrides: Sequence[str] | Mapping[str, Any] = (),
) -> Problem:
    """Load and validate a planning problem.

    Args:
        source: a registered problem name (``problems.REGISTRY``, e.g.
            ``"five_bar_thesis"``), a path to a TOML file, or a nested dict with the same
            structure as a file (``Problem.data`` is one).
        overrides: ``["KEY=VALUE", ...]`` as given to ``--set`` (see
            :func:`parse_override`), or a mapping dot key -> value (values used as they
            are, ``None`` unsets an optional key). Applied in order before validation.

    Returns:
        The validated :class:`Problem`.

    Raises:
        ProblemError: if the source is not found or malformed, or a key is unknown, of the
            wrong type, of the wrong length or out of range. The message is one line and
            names the key.
    """
    if isinstance(source, Mapping):
        raw, where = _plain(source), _DICT_SOURCE
    elif isinstance(source, str | os.PathLike):
        text = os.fspath(source)
        if isinstance(source, str) and text in _problems.REGISTRY:
            path = _problems.REGISTRY[text]
        else:
            path = Path(text)
            if not path.is_file():
                what = (
                    "a directory, not a problem file"
                    if path.is_dir()
                    else ("neither a registered problem nor an existing file")
                )
                raise _fail(
                    f"problem {text!r} is {what}; give a path to a .toml file or one of the "
                    "registered problems: " + (", ".join(_problems.list_problems()) or "(none)"),
                    source=text,
                )
        raw, where = _read_toml(path), str(path)
    else:
        raise _fail(
            "a problem source must be a registered name, a path to a .toml file or a "
            f"dict, got {source!r}",
            source=source,
        )
    return _build(_apply_overrides(raw, overrides), where)
