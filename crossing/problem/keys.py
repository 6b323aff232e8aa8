"""The key-schema language, and helpers for one-line messages.

A :class:`Key` states what one problem key accepts (kind, unit, default, bounds) and
checks a value against it (:meth:`Key.check`).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from crossing.errors import ProblemError

__all__ = [
    "NONE_WORDS",
    "REQUIRED",
    "Key",
    "count_text",
    "dot",
    "fail",
    "is_array",
    "is_number",
    "short",
    "toml_text",
]

NONE_WORDS: tuple[str, ...] = ("none", "null")
"""Strings that unset a nullable key (case-insensitive)."""


class _Required:
    """Marker of a key without default."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""The ``default`` of a key that must be given."""


def fail(message: str, **data: Any) -> ProblemError:
    """A :class:`ProblemError` whose message is guaranteed to be one line."""
    return ProblemError(" ".join(message.split("\n")).replace("\r", " "), **data)


def dot(section: str, key: str) -> str:
    """The dot key of ``key`` in ``section`` (``""``: top level)."""
    return f"{section}.{key}" if section else key


def count_text(names: Sequence[str]) -> str:
    """``"2 numbers (x, y)"``."""
    return f"{len(names)} number{'s' if len(names) != 1 else ''} ({', '.join(names)})"


def toml_text(value: Any) -> str:
    """A value written as in a TOML file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    return repr(value)


def is_number(value: Any) -> bool:
    """A real number that is not a boolean."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def is_array(value: Any) -> bool:
    """A 1-D sequence (list, tuple, 1-D ndarray), not a string."""
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, Sequence) and not isinstance(value, str | bytes)


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for a one-line message: never huge, never raising.

    Integers of more than 20 digits are shown by their first and last digits and their
    length; other representations longer than ``limit`` characters are cut.
    """
    if isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_):
        n = int(value)
        if n.bit_length() > 64:
            digits = _digits(abs(n))
            if digits is None:
                return f"<an integer of about {int(n.bit_length() * 0.30103)} digits>"
            return f"{'-' if n < 0 else ''}{digits[:6]}...{digits[-3:]} ({len(digits)} digits)"
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the message
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 5] + " ...]"[: 5 if text[0] == "[" else 4]


def _digits(n: int) -> str | None:
    try:
        return str(n)
    except ValueError:  # more digits than sys.get_int_max_str_digits()
        return None


def _g(x: float) -> str:
    """A bound for messages: ``10000``, ``1e-06``, ``6.28319``."""
    return f"{x:g}"


@dataclass(frozen=True)
class Key:
    """Schema of one key.

    Attributes:
        kind: ``"str"``, ``"choice"``, ``"number"``, ``"int"``, ``"bool"``, ``"vector"``
            (fixed-length array of numbers), ``"limit"`` (none, a positive number or a
            fixed-length array of positive numbers), ``"model"`` (a structural value of a
            model-file robot, checked by :mod:`crossing.loaders`, kept as given) or
            ``"tables"`` (an array of tables, TOML ``[[section.key]]``, each checked
            against :attr:`fields`).
        unit: unit for messages, e.g. ``"s"``; empty if none.
        default: default value, or :data:`REQUIRED`.
        nullable: whether ``None`` (``none`` on the command line) is accepted.
        choices: accepted strings (``kind="choice"``) or integers (``kind="int"``).
        positive: numbers must be > 0.
        minimum: smallest accepted integer (``kind="int"``).
        maximum: largest accepted integer (``kind="int"``).
        bounds: ``(low, high)``: every number (each element of a vector or limit) must lie
            in ``[low, high]`` (``(0, high]`` if ``positive`` and ``low == 0``), in
            ``unit``; None: any finite number.
        names: element names of a vector or limit, e.g. ``("x", "y")``.
        note: meaning or extra constraint, for ``valid_keys``.
        default_text: how to show the default in ``valid_keys``, if not its value.
        words: strings accepted besides the kind's values, kept as given in lower case
            (``("auto",)``: the value is chosen by the planner).
        fields: ``kind="tables"``: (name, :class:`Key`) of each key of one table.
        max_items: ``kind="tables"``: most tables accepted.
    """

    kind: str
    unit: str = ""
    default: Any = REQUIRED
    nullable: bool = False
    choices: tuple[Any, ...] = ()
    positive: bool = False
    minimum: int | None = None
    maximum: int | None = None
    bounds: tuple[float, float] | None = None
    names: tuple[str, ...] = ()
    note: str = ""
    default_text: str = ""
    words: tuple[str, ...] = ()
    fields: tuple[tuple[str, Key], ...] = ()
    max_items: int = 1000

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
            text = f"an array of {count_text(self.names)}{unit}"
        elif self.kind == "limit":
            text = f"a number (for every actuator) or an array of {count_text(self.names)}{unit}"
        elif self.kind == "model":
            text = self.note or "a value checked by the model-file loader"
        elif self.kind == "tables":
            text = f"a list of at most {self.max_items} tables, each of " + ", ".join(
                f"{n} ({k.type_text()})" for n, k in self.fields
            )
        else:  # pragma: no cover - schema bug
            raise AssertionError(self.kind)
        if self.words:
            text += "".join(f', or "{w}"' for w in self.words)
        if self.nullable:
            text += ", or none"
        return text

    def range_text(self) -> str:
        """The accepted range of a number, e.g. ``"> 0 and <= 10000"``; ``""`` if none."""
        if self.kind == "int":
            parts = []
            if self.minimum is not None:
                parts.append(f">= {self.minimum}")
            if self.maximum is not None:
                parts.append(f"<= {self.maximum}")
            return " and ".join(parts)
        if self.bounds is None:
            return "> 0" if self.positive else ""
        low, high = self.bounds
        if self.positive and low <= 0.0:
            return f"> 0 and <= {_g(high)}"
        if self.positive:
            return f"> 0, in [{_g(low)}, {_g(high)}]"
        return f"in [{_g(low)}, {_g(high)}]"

    def describe(self) -> str:
        """Type, constraints and default, for ``valid_keys``."""
        text = self.type_text()
        bounds = self.range_text()
        if bounds:
            text += f", {'each ' if self.kind in ('vector', 'limit') else ''}{bounds}"
        if self.kind == "int" and self.choices:
            text += ", " + " or ".join(f"{c:+d}" for c in self.choices)
        if self.note:
            text += f"; {self.note}"
        if self.default_text:
            default = self.default_text
        elif self.default is REQUIRED:
            default = "required"
        elif self.default is None:
            default = "default: none"
        else:
            default = f"default: {toml_text(self.default)}"
        return f"{text} ({default})"

    def _real(self, key: str, value: Any) -> float:
        """``value`` as a finite float within the bounds of the key."""
        unit = f" [{self.unit}]" if self.unit else ""
        try:
            x, overflow = float(value), False
        except (OverflowError, TypeError, ValueError):  # e.g. an integer of 400 digits
            x, overflow = float("nan"), True
        if overflow:
            raise fail(
                f"{key} must be {self.range_text() or 'a number a float can hold'}{unit}, "
                f"got {short(value)}",
                key=key,
                value=value,
            )
        if not np.isfinite(x):
            within = f", {self.range_text()}" if self.bounds is not None else ""
            raise fail(
                f"{key} must be a finite number{unit}{within}, got {x!r}", key=key, value=value
            )
        low, high = self.bounds if self.bounds is not None else (-np.inf, np.inf)
        if (self.positive and x <= 0.0) or not low <= x <= high:
            why = f" ({self.note.split(';')[0]})" if self.note and "> 0" in self.note else ""
            raise fail(
                f"{key} must be {self.range_text()}{unit}, got {x!r}{why}", key=key, value=value
            )
        return x

    def check(self, key: str, value: Any) -> Any:
        """Validate one value of dot key ``key``.

        Returns:
            The value normalised: floats, ints, tuples of floats, or None.

        Raises:
            ProblemError: naming ``key``, if the value does not fit the schema; the
                message gives the accepted type or range.
        """

        def wrong_type() -> ProblemError:
            return fail(
                f"{key} must be {self.type_text()}, got {short(value)}", key=key, value=value
            )

        if self.nullable and (
            value is None or (isinstance(value, str) and value.strip().lower() in NONE_WORDS)
        ):
            return None
        if self.words and isinstance(value, str) and value.strip().lower() in self.words:
            return value.strip().lower()
        if self.kind == "str":
            if not isinstance(value, str):
                raise wrong_type()
            return value
        if self.kind == "model":  # already checked by crossing.loaders.load_robot
            return value
        if self.kind == "tables":
            return self._tables(key, value)
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise fail(
                    f"{key} must be one of {', '.join(self.choices)}, got {short(value)}",
                    key=key,
                    value=value,
                )
            return value
        if self.kind == "bool":
            if not isinstance(value, bool | np.bool_):
                raise wrong_type()
            return bool(value)
        if self.kind == "int":
            if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
                raise wrong_type()
            n = int(value)
            if self.minimum is not None and n < self.minimum:
                raise fail(f"{key} must be >= {self.minimum}, got {short(n)}", key=key, value=value)
            if self.maximum is not None and n > self.maximum:
                why = f" ({self.note})" if self.note else ""
                raise fail(
                    f"{key} must be <= {self.maximum}, got {short(n)}{why}", key=key, value=value
                )
            if self.choices and n not in self.choices:
                allowed = " or ".join(f"{c:+d}" for c in self.choices)
                raise fail(f"{key} must be {allowed}, got {short(n)}", key=key, value=value)
            return n
        if self.kind == "number":
            if not is_number(value):
                raise wrong_type()
            return self._real(key, value)
        if self.kind == "limit" and is_number(value):
            return self._real(key, value)
        if self.kind in ("vector", "limit"):
            if not is_array(value):
                raise wrong_type()
            if len(value) != len(self.names):
                raise fail(
                    f"{key} must have {count_text(self.names)}, got {len(value)}",
                    key=key,
                    value=value,
                )
            if not all(is_number(v) for v in value):
                raise wrong_type()
            return tuple(self._real(key, v) for v in value)
        raise AssertionError(self.kind)  # pragma: no cover - schema bug

    def _tables(self, key: str, value: Any) -> tuple[Mapping[str, Any], ...]:
        """``kind="tables"``: each table's keys checked, defaults filled, read-only."""
        if not is_array(value) or not all(isinstance(v, Mapping) for v in value):
            raise fail(
                f"{key} must be an array of tables ([[{key}]] in TOML), got {short(value)}",
                key=key,
                value=value,
            )
        if len(value) > self.max_items:
            raise fail(
                f"{key} must have at most {self.max_items} tables, got {len(value)}",
                key=key,
                value=len(value),
            )
        fields = dict(self.fields)
        out = []
        for i, table in enumerate(value):
            where = f"{key}[{i}]"
            for k in table:
                if k not in fields:
                    raise fail(
                        f"unknown key {short(k)} in {where}; valid keys: " + ", ".join(fields),
                        key=f"{where}.{k}",
                    )
            row: dict[str, Any] = {}
            for k, spec in fields.items():
                if k in table:
                    row[k] = spec.check(f"{where}.{k}", table[k])
                elif spec.default is REQUIRED:
                    raise fail(
                        f"missing required key {where}.{k} ({spec.type_text()})",
                        key=f"{where}.{k}",
                    )
                else:
                    row[k] = (
                        None if spec.default is None else spec.check(f"{where}.{k}", spec.default)
                    )
            out.append(MappingProxyType(row))
        return tuple(out)
