"""The JSON record written beside every CSV (same stem, ``.json``): what produced it.

A CSV alone does not say which problem, overrides, method or solver made it; the record
does, so that ``crossing simulate`` can rebuild the exact problem without repeating
``--set``. Keys (a contract other tools read; extend, never rename):

- ``format``: ``"crossing-record"``; ``version``: integer format version (1).
- ``kind``: ``"plan"``, ``"simulation"`` or ``"cycle"`` (a task of several segments,
  :mod:`crossing.cycle`: ``solver.cycle`` lists the segments).
- ``problem``: the resolved problem (``Problem.data``: every section and key, defaults
  filled, overrides applied); ``crossing.load_problem(record["problem"])`` rebuilds it.
- ``overrides``: the ``--set`` strings as given.
- ``method``, ``status``, ``found``, ``message``.
- ``robot``: robot name; ``columns``: the CSV's column names; ``samples``: row count.
- ``duration`` [s] and ``end_pose`` (task coordinates at the last sample).
- ``solver``: method statistics (iterations, solve time ...), JSON-able values only.
- ``versions``: crossing, python, numpy, pinocchio, casadi.
- ``crossing_time`` [s] (or null), ``warnings`` (list of strings).
- ``csv_sha256``: SHA-256 of the CSV's bytes, written with the CSV (the record and its
  CSV are written together, :mod:`crossing.files`; a reader checks they belong together).
  Required in a ``"plan"`` record.

:func:`read_record` refuses a record whose fields are of the wrong type
(:func:`check_record`), one larger than :data:`MAX_RECORD_BYTES` or nested too deeply.
"""

from __future__ import annotations

import functools
import json
import math
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crossing.errors import TrajectoryFileError

__all__ = [
    "FORMAT",
    "VERSION",
    "record_path",
    "versions",
    "jsonable",
    "read_record",
    "check_record",
    "MAX_RECORD_BYTES",
    "solution_record",
    "record_bytes",
    "write_record",
]

FORMAT = "crossing-record"
VERSION = 1


def record_path(csv_path: str | os.PathLike[str]) -> Path:
    """``run/t.csv`` -> ``run/t.json`` (the record beside a CSV)."""
    return Path(csv_path).with_suffix(".json")


def versions() -> dict[str, str]:
    """Versions of the toolkit and of the libraries that shape its numbers."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    """:func:`versions`, read once per process (5 ms of package metadata a call)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist, key in (("crossing", "crossing"), ("numpy", "numpy"), ("pin", "pinocchio")):
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = "unknown"
    try:
        out["casadi"] = metadata.version("casadi")
    except metadata.PackageNotFoundError:
        out["casadi"] = "unknown"
    return out


def jsonable(value: Any) -> Any:
    """``value`` with tuples, numpy arrays and numpy scalars as plain JSON types.

    Non-finite floats become ``None`` (JSON has no NaN).
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return jsonable(value.tolist())
    if isinstance(value, Sequence) and not isinstance(value, str | bytes):
        return [jsonable(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    try:
        f = float(value)
    except (TypeError, ValueError):
        return str(value)
    return f if math.isfinite(f) else None


MAX_RECORD_BYTES = 16 * 1024 * 1024
"""Largest record read [bytes] (a plan's record is a few kB)."""

_SHA256 = frozenset("0123456789abcdef")


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _texts(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) for x in v)


def _optional(check):
    return lambda v: v is None or check(v)


_FIELDS: dict[str, tuple[Any, str]] = {
    "kind": (
        lambda v: v in ("plan", "simulation", "cycle"),
        '"plan", "simulation" or "cycle"',
    ),
    "problem": (lambda v: isinstance(v, dict), "a table of the problem"),
    "overrides": (lambda v: _texts(v) or isinstance(v, dict), "a list of --set strings"),
    "method": (_optional(lambda v: isinstance(v, str)), "a method name or null"),
    "status": (_optional(lambda v: isinstance(v, str)), "a status text or null"),
    "found": (lambda v: isinstance(v, bool), "true or false"),
    "message": (_optional(lambda v: isinstance(v, str)), "a text or null"),
    "robot": (_optional(lambda v: isinstance(v, str)), "a robot name or null"),
    "columns": (_texts, "a list of column names"),
    "samples": (
        lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 10**9,
        "a row count",
    ),
    "duration": (_optional(_number), "a finite number of seconds or null"),
    "end_pose": (
        _optional(
            lambda v: (
                (isinstance(v, dict) and all(_number(x) for x in v.values()))
                or (isinstance(v, list) and all(_number(x) for x in v))
            )
        ),
        "a table task coordinate -> number, or null",
    ),
    "crossing_time": (_optional(_number), "a finite number of seconds or null"),
    "warnings": (_texts, "a list of texts"),
    "solver": (lambda v: isinstance(v, dict), "a table"),
    "versions": (lambda v: isinstance(v, dict), "a table"),
    "csv_sha256": (
        lambda v: isinstance(v, str) and len(v) == 64 and set(v.lower()) <= _SHA256,
        "a SHA-256 hex string of the CSV (64 hex digits)",
    ),
}
"""Record field -> (check of its value, what it must be). Fields not listed are kept."""


def check_record(data: Any, where: str | os.PathLike[str] = "record") -> dict[str, Any]:
    """Refuse a record whose fields are of the wrong type (see the module docstring).

    A record of kind ``"plan"`` or ``"cycle"`` must hold its CSV's ``csv_sha256`` (a
    record without it could describe another CSV). Fields the format does not define are
    kept as they are.

    Args:
        data: the parsed JSON record.
        where: the record's path, for messages.

    Returns:
        ``data``.

    Raises:
        TrajectoryFileError: not a crossing record of this version, or a field of the wrong
            type (``data["key"]`` names it); the message says to re-plan.
    """
    fix = "re-plan to write a new one, or delete it"
    if not isinstance(data, Mapping) or data.get("format") != FORMAT:
        raise TrajectoryFileError(
            f"{where}: not a crossing record (no format {FORMAT!r}); {fix}", path=str(where)
        )
    if data.get("version") != VERSION or isinstance(data.get("version"), bool):
        raise TrajectoryFileError(
            f"{where}: record version {_short(data.get('version'))}, this toolkit reads "
            f"{VERSION}; re-plan with this version",
            path=str(where),
        )
    for key, (ok, what) in _FIELDS.items():
        if key in data and not ok(data[key]):
            raise TrajectoryFileError(
                f"{where}: {key} is not {what} (got {_short(data[key])}); {fix}",
                path=str(where),
                key=key,
            )
    if data.get("kind") in ("plan", "cycle") and "csv_sha256" not in data:
        raise TrajectoryFileError(
            f"{where}: a plan's record without the csv_sha256 of its CSV (it could describe "
            f"another CSV); {fix}",
            path=str(where),
            key="csv_sha256",
        )
    return dict(data)


def _short(value: Any) -> str:
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else "<a huge int>"
    return text if len(text) <= 40 else text[:37] + "..."


def read_record(csv_path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The record beside ``csv_path``, or None if there is none.

    Args:
        csv_path: the CSV whose record (same stem, ``.json``) is read.

    Raises:
        TrajectoryFileError: ``csv_path`` is not a path; the record exists but is not a
            crossing record (malformed JSON, too big or too deep, another format or
            version, a field of the wrong type: :func:`check_record`).
    """
    if not isinstance(csv_path, str | os.PathLike) or not os.fspath(csv_path):
        raise TrajectoryFileError(
            f"read_record: give the path of a trajectory CSV, not {_short(csv_path)}",
            argument="csv_path",
        )
    path = record_path(csv_path)
    if not path.is_file():
        return None
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_RECORD_BYTES + 1)
        if len(raw) > MAX_RECORD_BYTES:
            raise ValueError(f"larger than {MAX_RECORD_BYTES:,} bytes")
        data = json.loads(raw.decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        why = {RecursionError: "nested too deeply", UnicodeDecodeError: "not UTF-8"}.get(
            type(e), type(e).__name__ if type(e) is not ValueError else str(e)[:80]
        )
        raise TrajectoryFileError(
            f"{path}: not a readable crossing record ({why}); delete it or "
            "re-plan to write a new one",
            path=str(path),
        ) from None
    # crossing.sweep.store.FORMAT, not imported: the sweep depends on this module (a test
    # of the sweep ties the two)
    if isinstance(data, dict) and data.get("format") == "crossing-sweep":
        raise TrajectoryFileError(
            f"{csv_path} holds a sweep's results ({path} is its sweep record), not a "
            "trajectory: give a CSV written by 'crossing plan --out' (re-plan a case of "
            "the sweep with 'crossing plan PROBLEM --set KEY=VALUE ... --out case.csv')",
            path=str(path),
        )
    return check_record(data, path)


def solution_record(
    problem: Any,
    solution: Any,
    overrides: Sequence[str] | Mapping[str, Any] = (),
    kind: str = "plan",
) -> dict[str, Any]:
    """The record of a plan (see the module docstring for the keys).

    Args:
        problem: the resolved :class:`crossing.Problem` (overrides applied).
        solution: the :class:`crossing.Solution` whose trajectory is written.
        overrides: the ``--set`` strings (or mapping) as given, for humans; the problem
            already has them applied.
        kind: ``"plan"``, ``"simulation"`` or ``"cycle"``.

    Returns:
        A dict of JSON types only.

    Raises:
        TrajectoryFileError: ``problem`` is not a Problem, ``solution`` not a Solution.
    """
    if not hasattr(problem, "robot_spec") or not isinstance(
        getattr(problem, "data", None), Mapping
    ):
        raise TrajectoryFileError(
            f"solution_record: give the Problem that was planned (crossing.load_problem), "
            f"not {_short(problem)}",
            argument="problem",
        )
    if not hasattr(solution, "found"):
        raise TrajectoryFileError(
            f"solution_record: give the Solution of crossing.plan, not {_short(solution)}",
            argument="solution",
        )
    traj = getattr(solution, "trajectory", None)
    columns: list[str] = []
    samples = 0
    duration = None
    end_pose: dict[str, float] | None = None
    if traj is not None:
        columns, table = traj.table()
        samples = int(len(traj.t))
        duration = float(traj.t[-1] - traj.t[0]) if samples else None
        if samples:
            end_pose = {n: float(v) for n, v in zip(traj.task_names, traj.x[-1], strict=True)}
    solver: dict[str, Any] = {}
    extra = getattr(solution, "extra", None) or {}
    for k, v in extra.items():
        if _is_data(v):
            solver[str(k)] = jsonable(v)
    timings = getattr(solution, "timings", None)
    if timings:
        solver["timings"] = jsonable(dict(timings))
    if isinstance(overrides, Mapping):
        given: Any = {str(k): jsonable(v) for k, v in overrides.items()}
    elif isinstance(overrides, str):
        given = [overrides]
    else:
        given = [str(o) for o in overrides]
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "problem": jsonable(problem.data),
        "overrides": given,
        "method": getattr(solution, "method", None),
        "status": getattr(solution, "status", None),
        "found": bool(getattr(solution, "found", False)),
        "message": getattr(solution, "message", None),
        "robot": getattr(traj, "robot", None) or getattr(problem, "robot", None),
        "columns": list(columns),
        "samples": samples,
        "duration": duration,
        "end_pose": end_pose,
        "crossing_time": jsonable(getattr(solution, "crossing_time", None)),
        "warnings": [str(w) for w in getattr(solution, "warnings", ())],
        "solver": solver,
        "versions": versions(),
    }


def _is_data(value: Any) -> bool:
    """Numbers, strings, arrays and containers of them (not models, laws or closures)."""
    if value is None or isinstance(value, str | bytes | bool | int | float):
        return not isinstance(value, bytes)
    if hasattr(value, "dtype") and hasattr(value, "tolist"):
        return getattr(value.dtype, "kind", "O") in "biuf"
    if isinstance(value, Mapping):
        return all(_is_data(v) for v in value.values())
    if isinstance(value, Sequence):
        return all(_is_data(v) for v in value)
    return False


def record_bytes(data: Mapping[str, Any]) -> bytes:
    """``data`` as UTF-8 JSON text (indented, non-finite floats as null)."""
    return (json.dumps(jsonable(data), indent=1, allow_nan=False) + "\n").encode("utf-8")


def write_record(csv_path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` atomically to the record beside the CSV ``csv_path``; its path.

    The record's ``csv_sha256`` is set to the SHA-256 of the CSV as it is on disk.

    Raises:
        CrossingError: ``data`` is not a crossing record (:func:`check_record`), the CSV
            does not exist, or the record path cannot be written (:mod:`crossing.files`).
    """
    import hashlib

    from crossing import files

    if not isinstance(csv_path, str | os.PathLike) or not isinstance(data, Mapping):
        raise TrajectoryFileError(
            "write_record(csv_path, data): give the CSV's path and the dict of "
            f"solution_record, not {type(csv_path).__name__} and {type(data).__name__}",
            argument="csv_path" if isinstance(data, Mapping) else "data",
        )
    try:
        digest = hashlib.sha256(Path(csv_path).read_bytes()).hexdigest()
    except OSError as e:
        raise TrajectoryFileError(
            f"{os.fspath(csv_path)}: cannot read the CSV the record describes "
            f"({e.strerror or e}); write the CSV first (crossing.write_csv writes both)",
            path=os.fspath(csv_path),
        ) from None
    data = check_record({**data, "csv_sha256": digest}, record_path(csv_path))
    return files.write_bytes(record_path(csv_path), record_bytes(data))
