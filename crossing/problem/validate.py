"""Validating a raw problem, and validating again only the sections overrides touch.

Every section is checked against its schema, then the relations between keys.

:func:`validate` is the whole check (what :func:`crossing.load_problem` runs);
:func:`revalidate` gives the same result for a validated problem's data with a few
``SECTION.KEY`` values changed, checking only those sections and the relations (what a
sweep runs per case, see :meth:`crossing.problem.Problem.with_values`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from crossing.problem.robot import robot_keys, robot_section
from crossing.problem.schema import (
    CROSSING_MARGIN,
    SECTIONS,
    TOP_KEYS,
    Key,
    check_section,
    fail,
    section_keys_text,
    sections,
    short,
)
from crossing.problem.source import DICT_SOURCE, MAX_ITEMS, check_shape, count_items, plain
from robots.base import RobotSpec

__all__ = [
    "DICT_DEFAULT_NAME",
    "check_changed_shape",
    "check_relations",
    "revalidate",
    "validate",
]

DICT_DEFAULT_NAME = "unnamed"
"""The ``name`` of a problem given as a mapping without one."""


def _section_of(raw: Mapping[str, Any], section: str) -> Mapping[str, Any]:
    value = raw.get(section, {})
    if not isinstance(value, Mapping):
        raise fail(
            f"{section} must be a table [{section}] of keys, got {short(value)}; "
            f"write keys as {section}.KEY",
            key=section,
            value=value,
        )
    return value


def validate(raw: Mapping[str, Any], source: str) -> tuple[RobotSpec, dict[str, Any]]:
    """Validate a raw nested dict; return the robot and the complete normalised dict.

    Raises:
        ProblemError: the first key that is unknown, missing, of the wrong type or out of
            its bounds, or a relation between keys that does not hold.
    """
    if not isinstance(raw, Mapping):
        raise fail(f"a problem must be a table of keys, got {short(raw)}", value=raw)
    top_spec = sections(robot_keys(None))[""]
    for k in raw:
        if k not in SECTIONS and k not in top_spec:
            raise fail(f"unknown key {short(k)}; {section_keys_text('', top_spec)}", key=k)

    source_dir = None if source == DICT_SOURCE else Path(source).parent
    spec, keys = robot_section(_section_of(raw, "robot"), source_dir)
    schema = sections(keys, spec.task_names, spec.actuator_names)

    top = check_section("", top_spec, {k: raw[k] for k in TOP_KEYS if k in raw})
    if top["name"] is None:
        top["name"] = Path(source).stem if source != DICT_SOURCE else DICT_DEFAULT_NAME
    if not top["name"].strip():
        raise fail("name must be a non-empty string, got ''", key="name", value=top["name"])
    data: dict[str, Any] = dict(top)
    for section in SECTIONS:
        data[section] = check_section(section, schema[section], _section_of(raw, section))
    check_relations(data)
    return spec, data


def revalidate(
    data: Mapping[str, Any],
    changed: Mapping[str, Mapping[str, Any]],
    schema: Mapping[str, Mapping[str, Key]],
) -> dict[str, Any]:
    """The validated data of ``data`` with the ``changed`` values, checking only those.

    Equals ``validate(data with changed applied, DICT_SOURCE)[1]`` when the robot stays
    the same: a registered robot whose ``robot.name`` is not changed, or a model file's
    or module's robot whose ``[robot]`` is not changed at all. The other sections of
    ``data`` are valid already, so only the changed sections and the relations between
    keys are checked again.

    Args:
        data: a validated problem's data (``Problem.data``).
        changed: section -> key -> new value (raw, as for ``--set``), sections in
            :data:`SECTIONS`.
        schema: the schema of ``data``'s robot (:func:`crossing.problem.schema.sections`).

    Returns:
        The new data: the untouched sections are ``data``'s own (shared, not copied).

    Raises:
        ProblemError: as :func:`validate`, with the same message.
    """
    out: dict[str, Any] = {k: data[k] for k in TOP_KEYS}
    for section in SECTIONS:
        if section in changed:
            given = {**plain(data[section]), **changed[section]}  # as load_problem(data)
            out[section] = check_section(section, schema[section], given)
        else:
            out[section] = data[section]
    check_relations(out)
    return out


def check_changed_shape(
    data: Mapping[str, Any], changed: Mapping[str, Mapping[str, Any]], base_items: int
) -> bool:
    """``check_shape`` of ``data`` with ``changed`` applied, walking only the changes.

    ``data`` passed the check already. The values are walked in the order the whole
    walk meets them (sections in file order, keys in ``data``'s order, new keys last),
    so the first excess is the one the whole check reports, with its message.

    Args:
        data: a validated problem's data.
        changed: section -> key -> new value.
        base_items: :func:`~crossing.problem.source.count_items` of ``data``.

    Returns:
        False if the changed problem may hold more than :data:`MAX_ITEMS` values (then
        only the whole check can say which key passes it); True otherwise.

    Raises:
        ProblemError: a changed value too long or nested too deep.
    """
    shape = {}
    for section in SECTIONS:
        if section in changed:
            order = list(data[section])
            shape[section] = dict(
                sorted(
                    changed[section].items(),
                    key=lambda kv, o=order: (0, o.index(kv[0])) if kv[0] in o else (1, 0),
                )
            )
    if base_items + count_items(shape) > MAX_ITEMS:
        return False
    check_shape(shape)
    return True


def check_relations(data: Mapping[str, Any]) -> None:
    """The constraints between keys of a problem whose keys are each valid.

    Each relation is between keys of one section: a sweep validates each section's grid
    values once and relies on it (:func:`crossing.sweep.grid.expand`).

    Raises:
        ProblemError: ``path.end`` equal to ``path.start``; ``timing.crossing_time``
            outside ``(0, timing.duration)`` by its margin; ``timing.crossing_speed``
            without ``timing.crossing_time``.
    """
    path, timing = data["path"], data["timing"]
    if path["start"] == path["end"]:
        raise fail(
            f"path.end equals path.start {list(path['start'])}; a line path needs two "
            "distinct points",
            key="path.end",
            value=path["end"],
        )
    tf, ts = timing["duration"], timing["crossing_time"]
    margin = CROSSING_MARGIN * tf
    if isinstance(ts, float | int) and not margin <= ts <= tf - margin:
        raise fail(
            f"timing.crossing_time must be in (0, timing.duration) = (0, {tf!r}) [s], at least "
            f"{CROSSING_MARGIN:g} timing.duration = {margin:.3g} s from both ends, got {ts!r}",
            key="timing.crossing_time",
            value=ts,
        )
    if ts is None and timing["crossing_speed"] is not None:
        raise fail(  # the key left out first: crossing_speed is only a speed at that time
            f"timing.crossing_time = none, but timing.crossing_speed = "
            f"{timing['crossing_speed']!r} is the speed at that instant: plan.method = "
            "polynomial, piecewise and the fixed-time NLP need timing.crossing_time (give "
            "it); without a crossing instant (quintic, nlp.objective = time) set "
            "timing.crossing_speed = none as well",
            key="timing.crossing_time",
            value=None,
        )
