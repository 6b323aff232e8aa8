"""The JSON record written beside every CSV (same stem, ``.json``): what produced it.

A CSV alone does not say which problem, overrides, method or solver made it; the record
does, so that ``crossing simulate`` can rebuild the exact problem without repeating
``--set``. Keys (a contract other tools read; extend, never rename):

- ``format``: ``"crossing-record"``; ``version``: integer format version (1).
- ``kind``: ``"plan"`` or ``"simulation"``.
- ``problem``: the resolved problem (``Problem.data``: every section and key, defaults
  filled, overrides applied); ``crossing.load_problem(record["problem"])`` rebuilds it.
- ``overrides``: the ``--set`` strings as given.
- ``method``, ``status``, ``found``, ``message``.
- ``robot``: robot name; ``columns``: the CSV's column names; ``samples``: row count.
- ``duration`` [s] and ``end_pose`` (task coordinates at the last sample).
- ``solver``: method statistics (iterations, solve time ...), JSON-able values only.
- ``versions``: crossing, python, numpy, pinocchio, casadi.
"""

from __future__ import annotations

import json
import math
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crossing.errors import TrajectoryFileError

__all__ = ["FORMAT", "VERSION", "record_path", "versions", "jsonable", "read_record"]

FORMAT = "crossing-record"
VERSION = 1


def record_path(csv_path: str | os.PathLike[str]) -> Path:
    """``run/t.csv`` -> ``run/t.json`` (the record beside a CSV)."""
    return Path(csv_path).with_suffix(".json")


def versions() -> dict[str, str]:
    """Versions of the toolkit and of the libraries that shape its numbers."""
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
