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
- ``csv_sha256``: SHA-256 of the CSV's bytes, written by the CLI (the record and its CSV
  are written together, :mod:`crossing.files`; a reader can check they belong together).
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


def read_record(csv_path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The record beside ``csv_path``, or None if there is none.

    Raises:
        TrajectoryFileError: the record exists but is not a crossing record (malformed
            JSON, another format or version).
    """
    path = record_path(csv_path)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise TrajectoryFileError(
            f"{path}: not a readable crossing record ({type(e).__name__}); delete it or "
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
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise TrajectoryFileError(
            f"{path}: not a crossing record (no format {FORMAT!r}); delete it or re-plan",
            path=str(path),
        )
    if data.get("version") != VERSION:
        raise TrajectoryFileError(
            f"{path}: record version {data.get('version')!r}, this toolkit reads {VERSION}; "
            "re-plan with this version",
            path=str(path),
        )
    return data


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
    """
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
    """Write ``data`` atomically to the record beside ``csv_path``; return its path.

    Raises:
        CrossingError: the record path cannot be written (see :mod:`crossing.files`).
    """
    from crossing import files

    return files.write_bytes(record_path(csv_path), record_bytes(data))
