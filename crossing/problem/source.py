"""Where a problem comes from, and the limits on its size and shape.

A problem comes from a registered name, a TOML file or a mapping; these limits hold
before any key is validated.

A problem is a few dozen numbers, strings and short arrays, so anything much larger is a
mistake and is refused quickly, with the key, before it can cost time or memory:

- a TOML file of more than :data:`MAX_FILE_BYTES` bytes (not read);
- a string (or a ``--set`` text) of more than :data:`MAX_TEXT` characters;
- more than :data:`MAX_ITEMS` values in all (array elements and table entries);
- arrays or tables nested more than :data:`MAX_DEPTH` levels.

A UTF-8 byte-order mark at the start of a file is accepted (and ignored); text that is
not UTF-8, malformed TOML and integers of more than 4,300 digits are refused with the file
and the reason.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import problems as _problems
from crossing.problem.keys import dot, fail, short

__all__ = [
    "DICT_SOURCE",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_ITEMS",
    "MAX_TEXT",
    "check_shape",
    "count_items",
    "loads_toml",
    "plain",
    "read_source",
    "read_toml",
]

MAX_FILE_BYTES = 256 * 1024
"""Largest problem file read [bytes] (the shipped ones are about 1 kB)."""
MAX_TEXT = 10_000
"""Longest string value, table key or ``--set`` text [characters]."""
MAX_ITEMS = 10_000
"""Most values in one problem: array elements plus table entries, at every level."""
MAX_DEPTH = 16
"""Deepest nesting of tables and arrays below the top of a problem."""

DICT_SOURCE = "<dict>"
"""The :attr:`~crossing.problem.Problem.source` of a problem given as a mapping."""

_BOM = "\ufeff"


def _name(key: Any) -> str:
    return key if isinstance(key, str) else short(key)


def _length(value: Any) -> int:
    try:
        return len(value)
    except (OverflowError, TypeError):  # e.g. range(10**30)
        return MAX_ITEMS + 1


def toml_value_error(exc: ValueError) -> str:
    """What is wrong, for a ``ValueError`` of ``tomllib`` that is not a decode error."""
    if "digits" in str(exc):
        return "an integer of more than 4,300 digits; give a number within the key's bounds"
    return str(exc)


def check_shape(raw: Any, what: str = "the problem") -> None:
    """Refuse a problem (or one override value) too big or too deep to be one.

    The walk is iterative and stops at the first excess, so it costs at most
    :data:`MAX_ITEMS` steps whatever the input (a 2-million-number array is refused
    without reading its elements; a table that contains itself hits :data:`MAX_DEPTH`).

    Args:
        raw: a nested structure of mappings, sequences and scalars.
        what: how to name ``raw`` itself in messages (e.g. a dot key).

    Raises:
        ProblemError: naming the dot key where the limit is passed.
    """
    items = 0
    stack: list[tuple[Any, int, str]] = [(raw, 0, "")]
    while stack:
        value, depth, key = stack.pop()
        where = key or what
        if depth > MAX_DEPTH:
            raise fail(
                f"{where}: arrays or tables nested deeper than {MAX_DEPTH} levels; a problem "
                "value is a number, a string, a flat array of numbers or a table: flatten it",
                key=where,
            )
        if isinstance(value, str | bytes | bytearray):
            if len(value) > MAX_TEXT:
                raise fail(
                    f"{where}: a text of {len(value):,} characters, more than {MAX_TEXT:,}; "
                    "shorten it",
                    key=where,
                    length=len(value),
                )
            continue
        if isinstance(value, Mapping):
            n, children = _length(value), None
        elif isinstance(value, np.ndarray):
            n = int(value.size)
            children = value.ravel() if value.dtype == object else ()
        elif isinstance(value, Sequence):
            n, children = _length(value), value
        else:
            continue
        items += n
        if items > MAX_ITEMS:
            raise fail(
                f"{where}: more than {MAX_ITEMS:,} values in the problem (this one holds "
                f"{'more than ' if n > MAX_ITEMS else ''}{min(n, MAX_ITEMS):,}); problem arrays "
                "hold one number per task coordinate or actuator: shorten it",
                key=where,
                length=n,
            )
        if isinstance(value, Mapping):
            for k, v in value.items():
                name = _name(k)
                if len(name) > MAX_TEXT:
                    raise fail(
                        f"{where}: a key of {len(name):,} characters, more than {MAX_TEXT:,}",
                        key=where,
                    )
                deeper = dot(key, name) if key.count(".") < 3 else key
                stack.append((v, depth + 1, deeper))
        else:
            stack.extend((v, depth + 1, key) for v in children)


def count_items(value: Any) -> int:
    """The values of a nested problem as :func:`check_shape` counts them.

    Every mapping and sequence adds its length (arrays: their size).
    """
    if isinstance(value, Mapping):
        return len(value) + sum(count_items(v) for v in value.values())
    if isinstance(value, list | tuple):
        return len(value) + sum(count_items(v) for v in value)
    if isinstance(value, np.ndarray):
        return int(value.size)
    return 0


def plain(value: Any) -> Any:
    """A mutable copy of a nested problem: mappings -> ``dict``, lists/tuples -> ``list``.

    Other values are shared (numbers and strings are immutable; arrays are copied). Call
    it after :func:`check_shape`: the recursion is as deep as the nesting.
    """
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.copy()
    return value


def loads_toml(text: str, where: str) -> dict[str, Any]:
    """Parse TOML text (a leading byte-order mark is ignored).

    Args:
        text: the TOML document.
        where: the file (or ``--set`` text) for messages.

    Raises:
        ProblemError: malformed TOML, too deeply nested, or an integer of more digits
            than Python converts.
    """
    if text.startswith(_BOM):
        text = text[len(_BOM) :]
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise fail(f"malformed TOML in {where}: {exc}; fix it there", source=where) from None
    except RecursionError:
        raise fail(
            f"malformed TOML in {where}: arrays or tables nested too deeply (a problem "
            f"nests at most {MAX_DEPTH} levels); flatten them",
            source=where,
        ) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise fail(f"malformed TOML in {where}: {toml_value_error(exc)}", source=where) from None


def read_toml(path: Path) -> dict[str, Any]:
    """Read a problem file, refusing it by size before parsing.

    Raises:
        ProblemError: unreadable, larger than :data:`MAX_FILE_BYTES`, not UTF-8, malformed.
    """
    try:
        with path.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise fail(
            f"cannot read problem file {path}: {exc.strerror or exc}", source=str(path)
        ) from None
    if len(data) > MAX_FILE_BYTES:
        raise fail(
            f"problem file {path} is larger than {MAX_FILE_BYTES:,} bytes; a problem is a few "
            "dozen keys (the shipped ones are about 1 kB): give the right file",
            source=str(path),
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(
            f"malformed TOML in {path}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
            "save the file as UTF-8",
            source=str(path),
        ) from None
    return loads_toml(text, str(path))


def _path_kind(path: Path) -> str:
    """``"file"``, ``"dir"``, ``"other"`` or ``"missing"`` (never raises)."""
    try:
        if path.is_file():
            return "file"
        if path.is_dir():
            return "dir"
        return "other" if path.exists() else "missing"
    except (OSError, ValueError):  # a name too long, an embedded NUL byte
        return "missing"


def read_source(source: Any) -> tuple[dict[str, Any], str]:
    """The raw nested dict of a problem source, and where it came from.

    Args:
        source: a registered problem name (``problems.REGISTRY``), a path (``str`` or
            ``os.PathLike``) to a TOML file, or a mapping with the structure of a file.

    Returns:
        ``(raw, where)``: a fresh mutable nested dict (size and shape checked, keys and
        values not yet validated) and the file path or :data:`DICT_SOURCE`.

    Raises:
        ProblemError: if the source is of another type, not found, unreadable, too big,
            or malformed.
    """
    if isinstance(source, Mapping):
        check_shape(source)
        return plain(source), DICT_SOURCE
    text: Any = None
    if isinstance(source, str | os.PathLike):
        try:
            text = os.fspath(source)
        except TypeError:
            text = None
    if not isinstance(text, str):
        hint = " (decode bytes to str)" if isinstance(source, bytes | bytearray) else ""
        raise fail(
            "a problem source must be a registered name, a path to a .toml file or a "
            f"dict, got {type(source).__name__} {short(source)}{hint}",
            source=source,
        )
    if isinstance(source, str) and text in _problems.REGISTRY:
        path = _problems.REGISTRY[text]
    else:
        path = Path(text)
        kind = _path_kind(path)
        if kind != "file":
            what = {
                "dir": "a directory, not a problem file",
                "other": "not a regular file",
                "missing": "neither a registered problem nor an existing file",
            }[kind]
            raise fail(
                f"problem {short(text, 120)} is {what}; give a path to a .toml file or one of "
                "the registered problems: " + (", ".join(_problems.list_problems()) or "(none)"),
                source=text,
            )
    raw = read_toml(path)
    check_shape(raw, str(path))
    return raw, str(path)
