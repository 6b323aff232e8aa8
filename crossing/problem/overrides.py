"""``--set KEY=VALUE`` overrides: parsing one, applying many to a raw problem.

``KEY`` is a dot path into the file (``timing.duration``, ``robot.m1``, ``name``);
``VALUE`` is read as a TOML value (``2``, ``2.5``, ``[0.1, 0.2]``, ``"text"``,
``true``) and, if it is not one, taken as a string (a bare word such as ``time``).
Values are checked later, against the schema. Overrides are given as a list of
``"KEY=VALUE"`` strings, one such string alone (one override, never its characters),
a mapping dot key -> value (values used as they are), or None (no override).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

from crossing.problem.robot import robot_keys
from crossing.problem.schema import SECTIONS, fail, sections, short
from crossing.problem.source import MAX_DEPTH, MAX_ITEMS, MAX_TEXT, toml_value_error

__all__ = ["apply_overrides", "override_items", "parse_override"]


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
        raise fail(
            f"an override must be a string KEY=VALUE, got {type(text).__name__} {short(text)}",
            value=text,
        )
    if len(text) > MAX_TEXT:
        raise fail(
            f"override {short(text)} has {len(text):,} characters, more than {MAX_TEXT:,}; "
            "a problem value is a number, a string or a short array",
            value=short(text),
            length=len(text),
        )
    key, sep, value_text = text.partition("=")
    key = key.strip()
    if not sep:
        raise fail(
            f"override {short(text)} has no '='; write KEY=VALUE, e.g. timing.duration=2.0",
            value=text,
        )
    if not key:
        raise fail(
            f"override {short(text)} has no key before '='; write KEY=VALUE, e.g. "
            "timing.duration=2.0",
            value=text,
        )
    value_text = value_text.strip()
    try:
        parsed = tomllib.loads("v = " + value_text)
    except tomllib.TOMLDecodeError:
        return key, value_text
    except RecursionError:
        raise fail(
            f"{key}: the value nests arrays too deeply (a problem nests at most {MAX_DEPTH} "
            "levels); give a number, a string or a flat array",
            key=key,
            value=short(value_text),
        ) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise fail(
            f"{key}: the value is {toml_value_error(exc)}", key=key, value=short(value_text)
        ) from None
    if set(parsed) != {"v"}:  # e.g. a value smuggling a second line "1\nx = 2"
        return key, value_text
    return key, parsed["v"]


def override_items(
    overrides: Sequence[str] | Mapping[str, Any] | str | None,
) -> list[tuple[str, Any]]:
    """``(dot key, value)`` pairs of overrides.

    Args:
        overrides: a list (or tuple) of ``"KEY=VALUE"`` strings; one such string alone,
            which is one override (never split into characters); a mapping dot key ->
            value; or None (no override).

    Raises:
        ProblemError: for any other type, a key that is not a string, or a malformed
            ``KEY=VALUE``.
    """
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        items = []
        for k, v in overrides.items():
            if not isinstance(k, str):
                raise fail(
                    f"an override key must be a dot path string, got {type(k).__name__} {short(k)}",
                    key=short(k),
                )
            items.append((k.strip(), v))
        return items
    if isinstance(overrides, str):
        overrides = [overrides]
    if not isinstance(overrides, Sequence) or isinstance(overrides, bytes | bytearray):
        raise fail(
            "overrides must be a list of 'KEY=VALUE' strings or a mapping KEY -> value, "
            f"got {type(overrides).__name__} {short(overrides)}",
            value=overrides,
        )
    if len(overrides) > MAX_ITEMS:
        raise fail(
            f"{len(overrides):,} overrides, more than {MAX_ITEMS:,}; a problem has a few "
            "dozen keys",
            length=len(overrides),
        )
    return [parse_override(t) for t in overrides]


def apply_overrides(
    raw: dict[str, Any], overrides: Sequence[str] | Mapping[str, Any]
) -> dict[str, Any]:
    """Apply overrides to a raw nested dict (in place); later overrides win.

    Returns:
        ``raw``.

    Raises:
        ProblemError: if an override is malformed or its key is not of the form
            ``KEY`` or ``SECTION.KEY``. Unknown keys of a known form are reported by
            validation.
    """
    for key, value in override_items(overrides):
        parts = key.split(".")
        if len(parts) == 1:
            if key in SECTIONS:
                first = next(iter(sections(robot_keys(None))[key]))
                raise fail(
                    f"{key!r} is the section [{key}]; set one of its keys, e.g. "
                    f"{key}.{first}=VALUE",
                    key=key,
                )
            raw[key] = value  # unknown top-level keys are reported by validation
            continue
        section, name = parts[0], ".".join(parts[1:])
        dotted_robot_key = section == "robot" and parts[1] == "body" and len(parts) == 4
        if (
            (len(parts) > 2 and not dotted_robot_key)
            or not section
            or not name
            or section not in SECTIONS
        ):
            if section in SECTIONS and len(parts) > 2:
                hint = f"keys of [{section}] have the form {section}.KEY"
            else:
                hint = (
                    "sections: "
                    + ", ".join(SECTIONS)
                    + " (every key: the README table, or crossing.problem.valid_keys(robot))"
                )
            raise fail(f"unknown key {key!r}; {hint}", key=key)
        table = raw.setdefault(section, {})
        if not isinstance(table, dict):
            raise fail(
                f"cannot set {key!r}: {section} is {table!r} in the problem, not a table "
                f"[{section}]",
                key=key,
            )
        table[name] = value
    return raw
