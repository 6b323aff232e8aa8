"""The schemas of the sections of a problem, and the bounds of their keys.

:func:`sections` gives the schema of a whole problem for one robot: section (``""`` for
the top level) -> key name -> :class:`~crossing.problem.keys.Key` (the key-schema
language, re-exported here). The ``[robot]`` keys come from
:mod:`crossing.problem.robot`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from crossing.methods import NAMES  # the registry only: no method module is imported
from crossing.problem.keys import (
    NONE_WORDS,
    REQUIRED,
    Key,
    count_text,
    dot,
    fail,
    is_array,
    is_number,
    short,
    toml_text,
)

__all__ = [
    "ACCELERATION_BOUNDS",
    "AUTO_OBJECTIVES",
    "CROSSING_MARGIN",
    "CROSSING_SPEED_BOUNDS",
    "DURATION_BOUNDS",
    "DWELL_BOUNDS",
    "EFFORT_BOUNDS",
    "JERK_BOUNDS",
    "MAX_NODES",
    "MAX_SAMPLES",
    "MAX_WAYPOINTS",
    "METHODS",
    "MIN_NODES",
    "MIN_SAMPLES",
    "NLP_OBJECTIVES",
    "NLP_PATHS",
    "NONE_WORDS",
    "PATH_KINDS",
    "PAYLOAD_BOUNDS",
    "REQUIRED",
    "SECTIONS",
    "TASK_BOUNDS",
    "TOP_KEYS",
    "VELOCITY_BOUNDS",
    "Key",
    "check_section",
    "count_text",
    "dot",
    "fail",
    "is_array",
    "is_number",
    "section_keys_text",
    "sections",
    "short",
    "toml_text",
]

PATH_KINDS: tuple[str, ...] = ("line", "free")
"""Accepted values of ``path.kind`` (``"free"``: the line is not a requirement; with
``nlp.path = "free"`` only, see docs/free_path.md)."""
METHODS: tuple[str, ...] = NAMES
"""Accepted values of ``plan.method``: the registry's :data:`crossing.methods.NAMES`."""
NLP_OBJECTIVES: tuple[str, ...] = ("effort", "peak", "time")
"""Accepted values of ``nlp.objective``."""
NLP_PATHS: tuple[str, ...] = ("fixed", "free")
"""Accepted values of ``nlp.path``."""

MIN_SAMPLES = 11
"""Smallest accepted ``plan.samples``."""
MAX_SAMPLES = 100_000
"""Largest accepted ``plan.samples``: the cost is one pose solve per sample (measured
here: 10,000 samples take 3 s on the five-bar, 8 s on the PAMINSA), so 100,000 is about a
minute; 1 kHz over 100 s."""
MIN_NODES = 4
"""Smallest accepted ``nlp.nodes``."""
MAX_NODES = 1000
"""Largest accepted ``nlp.nodes``: the NLP's memory grows with the nodes (measured here on
the five-bar, fixed path: 200 nodes 0.4 GB, 1,000 nodes 1.4 GB and 34 s; 100,000 nodes
would ask for 18-52 GiB)."""

DURATION_BOUNDS: tuple[float, float] = (1e-3, 1e4)
"""``timing.duration`` [s]: at least 1 ms (the efforts grow as 1/tf^2), at most 10^4 s."""
CROSSING_SPEED_BOUNDS: tuple[float, float] = (1e-6, 1e3)
"""``timing.crossing_speed`` s_d(ts) [1/s] of the path parameter s in [0, 1]."""
CROSSING_MARGIN = 1e-6
"""``timing.crossing_time`` must be at least ``CROSSING_MARGIN * timing.duration`` from
0 and from ``timing.duration`` (nearer, the boundary conditions of the laws are singular
to rounding)."""
TASK_BOUNDS: tuple[float, float] = (-1e3, 1e3)
"""Each task coordinate of ``path.start``, ``path.end``, ``nlp.crossing_point`` [m or
rad]."""
EFFORT_BOUNDS: tuple[float, float] = (1e-6, 1e6)
"""Each bound of ``limits.effort`` [N m or N]."""
VELOCITY_BOUNDS: tuple[float, float] = (1e-6, 1e4)
"""Each bound of ``limits.velocity`` [rad/s or m/s]."""
ACCELERATION_BOUNDS: tuple[float, float] = (1e-6, 1e6)
"""Each bound of ``limits.acceleration`` [rad/s^2 or m/s^2]."""
JERK_BOUNDS: tuple[float, float] = (1e-6, 1e9)
"""Each bound of ``limits.jerk`` [rad/s^3 or m/s^3]."""
PAYLOAD_BOUNDS: tuple[float, float] = (0.0, 1e4)
"""Each end of ``plan.payload`` and each ``task.waypoints[i].payload`` [kg]."""
DWELL_BOUNDS: tuple[float, float] = (0.0, 1e4)
"""Each ``task.waypoints[i].dwell`` [s]."""
MAX_WAYPOINTS = 100
"""Most waypoints of a task."""

AUTO_OBJECTIVES: tuple[str, ...] = ("peak", "duration")
"""What automatic timing (``timing.crossing_time = "auto"``) minimises."""
SECTIONS: tuple[str, ...] = ("robot", "path", "timing", "plan", "nlp", "limits", "task")
"""The sections of a problem, in file order."""
TOP_KEYS: tuple[str, ...] = ("name", "description")
"""The keys at the top of a problem file."""


def sections(
    robot_keys: Mapping[str, Key],
    task_names: Sequence[str] = ("...",),
    actuator_names: Sequence[str] = ("...",),
) -> dict[str, dict[str, Key]]:
    """Full schema: section (``""`` for top level) -> key -> :class:`Key`.

    Args:
        robot_keys: the keys of ``[robot]`` (see :func:`crossing.problem.robot.robot_keys`).
        task_names: task coordinates of the robot (elements of ``path.start``).
        actuator_names: actuators of the robot (elements of ``limits.*``).
    """
    tasks, acts = tuple(task_names), tuple(actuator_names)
    task_unit = "m or rad"
    return {
        "": {
            "name": Key("str", default=None, default_text="default: the file stem"),
            "description": Key("str", default=""),
        },
        "robot": dict(robot_keys),
        "path": {
            "kind": Key("choice", choices=PATH_KINDS, default="line"),
            "start": Key("vector", unit=task_unit, names=tasks, bounds=TASK_BOUNDS),
            "end": Key("vector", unit=task_unit, names=tasks, bounds=TASK_BOUNDS),
        },
        "timing": {
            "duration": Key(
                "number",
                unit="s",
                positive=True,
                bounds=DURATION_BOUNDS,
                note="tf, the motion time",
            ),
            "crossing_time": Key(
                "number",
                unit="s",
                default=None,
                nullable=True,
                bounds=(0.0, DURATION_BOUNDS[1]),
                note="ts, the singularity crossing time, 0 < ts < timing.duration and at "
                f"least {CROSSING_MARGIN:g} timing.duration from both ends; none: the instant "
                'is not fixed: plan.method = "nlp" chooses it (a decision variable), '
                '"polynomial" and "piecewise" refuse to plan, "quintic" does not use it '
                '(with nlp.objective = "time" a given ts is only the initial guess); '
                '"auto": "polynomial" and "piecewise" search it (timing.auto_objective)',
                words=("auto",),
            ),
            "crossing_speed": Key(
                "number",
                unit="1/s",
                default=None,
                nullable=True,
                positive=True,
                bounds=CROSSING_SPEED_BOUNDS,
                note="s_d(ts) of the path parameter s in [0, 1], > 0: at rest on the locus "
                "the efforts are unbounded, backwards the motion meets it again; needs "
                "timing.crossing_time; none: not fixed, as timing.crossing_time; "
                '"auto": "polynomial" and "piecewise" search it (timing.auto_objective)',
                words=("auto",),
            ),
            "auto_objective": Key(
                "choice",
                choices=AUTO_OBJECTIVES,
                default="peak",
                note='what timing.crossing_time / crossing_speed = "auto" minimise: the peak '
                "effort (max |tau| / limits.effort, or max |tau|) or timing.duration (the "
                "least duration with a valid law within limits.effort, which it needs; "
                "timing.duration is the search's upper end)",
            ),
        },
        "plan": {
            "method": Key("choice", choices=METHODS, default="polynomial"),
            "samples": Key(
                "int",
                default=401,
                minimum=MIN_SAMPLES,
                maximum=MAX_SAMPLES,
                note="one pose solve per sample: the cost grows with it",
            ),
            "payload": Key(
                "vector",
                unit="kg",
                names=("lo", "hi"),
                default=None,
                nullable=True,
                bounds=PAYLOAD_BOUNDS,
                note="[lo, hi], 0 <= lo < hi: plan one motion whose crossing condition "
                "holds for every payload mass robot.m_pl in the range "
                "(crossing.design.plan_payload_robust; robots with robot.m_pl only); "
                "none: plan for the robot's own robot.m_pl",
            ),
        },
        "nlp": {
            "objective": Key("choice", choices=NLP_OBJECTIVES, default="effort"),
            "path": Key("choice", choices=NLP_PATHS, default="fixed"),
            "nodes": Key(
                "int",
                default=40,
                minimum=MIN_NODES,
                maximum=MAX_NODES,
                note="the NLP's memory grows with the nodes (1,000: about 1.4 GB)",
            ),
            "enforce_crossing": Key("bool", default=True),
            "crossing_point": Key(
                "vector",
                unit=task_unit,
                names=tasks,
                default=None,
                nullable=True,
                bounds=TASK_BOUNDS,
                note='nlp.path = "free": the point of the Type 2 locus to cross (to 1e-6); '
                "none: a decision variable",
            ),
            "effort_weights": Key(
                "limit",
                unit="1/(N m)^2 or 1/N^2",
                default=None,
                nullable=True,
                positive=True,
                bounds=(0.0, 1e12),
                names=acts,
                note='w_i of nlp.objective = "effort", the integral of sum w_i tau_i^2; '
                "none: 1/limits.effort^2 when given, else 1/peak^2 of the warm-start law "
                "per actuator; 1: the plain sum (mixes N m and N)",
            ),
        },
        "limits": {
            "effort": Key(
                "limit",
                unit="N m or N",
                default=None,
                nullable=True,
                positive=True,
                bounds=EFFORT_BOUNDS,
                names=acts,
            ),
            "velocity": Key(
                "limit",
                unit="rad/s or m/s",
                default=None,
                nullable=True,
                positive=True,
                bounds=VELOCITY_BOUNDS,
                names=acts,
            ),
            "acceleration": Key(
                "limit",
                unit="rad/s^2 or m/s^2",
                default=None,
                nullable=True,
                positive=True,
                bounds=ACCELERATION_BOUNDS,
                names=acts,
                note="actuated joint acceleration; checked on the sample grid of every "
                'method, planned against by nlp.objective = "time" (fixed path)',
            ),
            "jerk": Key(
                "limit",
                unit="rad/s^3 or m/s^3",
                default=None,
                nullable=True,
                positive=True,
                bounds=JERK_BOUNDS,
                names=acts,
                note="actuated joint jerk, by finite differences of the sampled "
                "acceleration; checked on the sample grid of every method (no method "
                "plans against it yet)",
            ),
        },
        "task": {
            "waypoints": Key(
                "tables",
                default=None,
                nullable=True,
                max_items=MAX_WAYPOINTS,
                fields=_waypoint_fields(tasks),
                note="the task poses of a cycle in order ([[task.waypoints]]), joined by "
                "straight segments planned one by one (crossing cycle); the first two "
                "are path.start and path.end; none: a one-segment problem (docs/tasks.md)",
            ),
            "payload_key": Key(
                "str",
                default="robot.m_pl",
                note="the robot key a waypoint's payload sets (a model-file robot: e.g. "
                "robot.body.<name>.mass)",
            ),
        },
    }


def _waypoint_fields(tasks: tuple[str, ...]) -> tuple[tuple[str, Key], ...]:
    """The keys of one ``[[task.waypoints]]`` table."""
    return (
        ("name", Key("str", default=None, nullable=True)),
        ("pose", Key("vector", unit="m or rad", names=tasks, bounds=TASK_BOUNDS)),
        ("rest", Key("bool", default=True)),
        ("dwell", Key("number", unit="s", default=0.0, bounds=DWELL_BOUNDS)),
        ("payload", Key("number", unit="kg", default=None, nullable=True, bounds=PAYLOAD_BOUNDS)),
        (
            "duration",
            Key("number", unit="s", default=None, nullable=True, bounds=DURATION_BOUNDS),
        ),
        (
            "crossing_time",
            Key("number", unit="s", default=None, nullable=True, bounds=(0.0, 1e4)),
        ),
        (
            "crossing_speed",
            Key("number", unit="1/s", default=None, nullable=True, bounds=CROSSING_SPEED_BOUNDS),
        ),
    )


def section_keys_text(section: str, keys: Mapping[str, Key]) -> str:
    """``"valid keys in [timing]: timing.duration, ..."`` for messages."""
    if not section:
        return (
            "valid top-level keys: "
            + ", ".join(keys)
            + "; sections: "
            + ", ".join(f"[{s}]" for s in SECTIONS)
        )
    return f"valid keys in [{section}]: " + ", ".join(dot(section, k) for k in keys)


def check_section(
    section: str, keys: Mapping[str, Key], given: Mapping[str, Any]
) -> dict[str, Any]:
    """Validate the keys of one section; fill defaults; report unknown or missing keys.

    Returns:
        key -> normalised value, for every key of ``keys`` (unset optional keys: None).
    """
    for k in given:
        if k not in keys:
            dk = dot(section, k if isinstance(k, str) else short(k))
            raise fail(f"unknown key {dk!r}; {section_keys_text(section, keys)}", key=dk)
    out: dict[str, Any] = {}
    for k, spec in keys.items():
        dk = dot(section, k)
        if k in given:
            out[k] = spec.check(dk, given[k])
        elif spec.default is REQUIRED:
            where = f"under [{section}]" if section else "at the top of the file"
            raise fail(
                f"missing required key {dk!r} ({spec.type_text()}); add it {where} "
                f"or override {dk}=VALUE",
                key=dk,
            )
        else:
            out[k] = None if spec.default is None else spec.check(dk, spec.default)
    return out
