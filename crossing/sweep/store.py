"""The results file of a sweep: a CSV appended row by row, and its identity beside it.

``sweep.csv`` holds one row per case and method (columns: :func:`result_columns`);
``sweep.json`` (same stem) records what the rows belong to: format
``"crossing-sweep"``, version 1, ``problem`` (the resolved problem data the grid
applies to), ``columns``, ``grid`` (key -> value texts), ``methods``, ``overrides``
(the ``--set`` strings) and ``versions``. Rows are written as soon as their cases finish
and flushed to disk, so an interrupted sweep keeps what it had; opening the same file
again for the same problem and columns skips the cases it already holds (resume), and
a file of another sweep is refused rather than mixed.

Nothing is written before the first rows: opening a store only reads and checks (a
refused resume, or a run that cannot start, leaves the CSV and its record byte for byte
as they were, and a new ``--out`` that gets no row is removed again). A corrupted file
(not UTF-8, not CSV, a cell that is not a value of its column, a record that is not
JSON, nested too deeply or whose ``columns``, ``problem``, ``grid`` or ``methods`` are
of the wrong type) is refused with the file, the line or field, and the fix.
"""

from __future__ import annotations

import copy
import csv
import functools
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crossing.errors import CrossingError
from crossing.problem import parse_override
from crossing.problem.keys import short
from crossing.record import jsonable, versions
from crossing.sweep.grid import TAIL_COLUMNS, value_text

__all__ = ["FORMAT", "VERSION", "ResultStore", "identity_path", "row_cells", "parse_cells"]

FORMAT = "crossing-sweep"
VERSION = 1
MAX_RECORD_BYTES = 64 * 1024 * 1024
"""Largest sweep record read [bytes] (a record of a 10^6-case grid is a few MB)."""


def _texts(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _locked(path: Path) -> io.TextIOWrapper:
    """``path`` opened for appending (created empty if missing), locked for this run.

    Raises:
        CrossingError: the folder cannot be written, or another running sweep holds the
            lock.
    """
    try:
        f = path.open("a", encoding="utf-8", newline="")
    except OSError as e:
        raise CrossingError(
            f"--out {path}: cannot open it ({e.strerror or e}); choose a folder you can write to",
            path=str(path),
        ) from None
    try:
        import fcntl
    except ImportError:  # no advisory locks on this platform: runs are not guarded
        return f
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise CrossingError(
            f"--out {path}: another running sweep is writing it; wait for that one to end "
            "(running it again then resumes it) or choose another --out",
            path=str(path),
        ) from None
    except OSError:  # a file system without locks (some network mounts): not guarded
        pass
    return f


def identity_path(csv_path: str | os.PathLike[str]) -> Path:
    """``run/sweep.csv`` -> ``run/sweep.json``."""
    return Path(csv_path).with_suffix(".json")


def _float_text(x: Any) -> str:
    if x is None:
        return ""
    x = float(x)
    return repr(x) if math.isfinite(x) else ""


def row_cells(row: Mapping[str, Any], columns: Sequence[str], grid_keys: Sequence[str]) -> list:
    """A worker row (see :func:`crossing.sweep.worker.run_case`) as CSV cells.

    Missing values (a failed case has no peak) are empty cells, never NaN.
    """
    cells = [value_text(row["values"][k]) for k in grid_keys]
    cells += [row["method"], row["status"], "true" if row["found"] else "false"]
    for col in columns[len(cells) : len(columns) - len(TAIL_COLUMNS)]:
        cells.append(_float_text(row["peaks"].get(col.removeprefix("peak_tau_"))))
    cells += [_float_text(row[c]) for c in TAIL_COLUMNS[:-1]]
    cells.append(" ".join(str(row["message"]).split()))
    return cells


@functools.lru_cache(maxsize=4096)
def _parsed(col: str, cell: str) -> Any:
    return parse_override(f"{col}={cell}")[1]


def _grid_value(col: str, cell: str) -> Any:
    """A grid cell's TOML value (parsed once per distinct text: grid values repeat)."""
    value = _parsed(col, cell)
    return copy.deepcopy(value) if isinstance(value, list) else value


def parse_cells(cells: Sequence[str], columns: Sequence[str], n_grid: int) -> dict[str, Any]:
    """CSV cells -> column -> value (grid values TOML-typed, numbers float, NaN if empty)."""
    out: dict[str, Any] = {}
    for i, (col, cell) in enumerate(zip(columns, cells, strict=True)):
        if i < n_grid:
            out[col] = _grid_value(col, cell)
        elif col in ("method", "status", "message"):
            out[col] = cell
        elif col == "found":
            out[col] = cell == "true"
        else:
            out[col] = float(cell) if cell else math.nan
    return out


def _same_problem(a: Any, b: Any) -> bool:
    return json.dumps(jsonable(a), sort_keys=True) == json.dumps(jsonable(b), sort_keys=True)


class ResultStore:
    """An append-only sweep CSV with its identity record.

    Args:
        path: the CSV path.
        problem: the resolved problem data (``Problem.data``).
        columns: the CSV columns; the first ``n_grid`` are the grid keys.
        n_grid: number of grid keys.
        grid: key -> value texts of this run; methods: this run's methods;
        overrides: the ``--set`` strings (recorded only).

    Raises:
        CrossingError: the file exists and belongs to another sweep (another problem or
            other columns), has no identity record, or is malformed; the message says to
            choose another ``--out`` or delete the file. Or another running sweep is
            writing it: the file is locked (``flock``, where the platform has it) from
            here until :meth:`close`, so that two runs of one sweep never append the same
            cases twice.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        problem: Mapping[str, Any],
        columns: Sequence[str],
        n_grid: int,
        grid: Mapping[str, Sequence[str]],
        methods: Sequence[str],
        overrides: Sequence[str] = (),
    ) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.n_grid = n_grid
        self.rows: dict[tuple[str, ...], list[str]] = {}
        self._file: io.TextIOWrapper | None = None
        self._header = False  # the header is on disk
        ident = identity_path(self.path)
        if ident == self.path:
            raise CrossingError(
                f"--out {self.path}: .json is the sweep record's name; give a .csv file",
                path=str(self.path),
            )
        self._created = not self.path.exists()
        self._record: dict | None = None  # written with the first rows
        self._wrote = False  # rows were appended by this run
        self._keep = -1  # bytes of the file that hold whole rows (-1: all of it)
        self._ident = ident
        self._file = _locked(self.path)
        try:
            self._open(ident, problem, grid, methods, overrides)
        except BaseException:
            self.close()
            raise

    def _open(self, ident, problem, grid, methods, overrides) -> None:
        record = {
            "format": FORMAT,
            "version": VERSION,
            "problem": jsonable(problem),
            "columns": self.columns,
            "grid": {k: list(v) for k, v in grid.items()},
            "methods": list(methods),
            "overrides": list(overrides),
            "versions": versions(),
        }
        if self.path.stat().st_size > 0:
            old = self._check(ident, record)
            self._read()
            for k, v in old["grid"].items():  # the file holds both runs' values
                record["grid"][k] = list(dict.fromkeys([*v, *record["grid"].get(k, [])]))
            record["methods"] = list(dict.fromkeys([*old["methods"], *methods]))
        self._record = record  # nothing is written before the first rows (a refused run
        # leaves the file and its record byte for byte as they were)

    def _refuse(self, why: str) -> CrossingError:
        return CrossingError(
            f"--out {self.path}: {why}; choose another --out, or delete it to start over",
            path=str(self.path),
        )

    def _check(self, ident: Path, record: dict) -> dict:
        if not ident.is_file():
            raise self._refuse(f"exists but has no sweep record {ident.name} beside it")
        try:
            if ident.stat().st_size > MAX_RECORD_BYTES:
                raise self._refuse(
                    f"its record {ident.name} is larger than {MAX_RECORD_BYTES:,} bytes"
                )
            old = json.loads(ident.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
            why = {
                UnicodeDecodeError: "not UTF-8 text",
                RecursionError: "nested too deeply",
            }.get(type(e), "malformed JSON" if isinstance(e, ValueError) else "unreadable")
            raise self._refuse(f"its record {ident.name} is not a sweep record ({why})") from None
        if not isinstance(old, dict) or old.get("format") != FORMAT:
            raise self._refuse(f"{ident.name} is not a sweep record (format {FORMAT!r})")
        if old.get("version") != VERSION:
            raise self._refuse(f"sweep record version {short(old.get('version'))}, not {VERSION}")
        for name, ok, what in (
            ("columns", _texts(old.get("columns")), "a list of column names"),
            ("problem", isinstance(old.get("problem"), dict), "a table of the problem"),
            (
                "grid",
                isinstance(old.get("grid"), dict) and all(_texts(v) for v in old["grid"].values()),
                "a table key -> list of value texts",
            ),
            ("methods", _texts(old.get("methods")), "a list of method names"),
        ):
            if not ok:
                raise self._refuse(f"its record {ident.name} is corrupted: {name!r} is not {what}")
        if old["columns"] != record["columns"]:
            raise self._refuse(
                "belongs to another sweep (columns "
                + ", ".join(old["columns"])
                + ", not "
                + ", ".join(record["columns"])
                + ")"
            )
        if not _same_problem(old["problem"], record["problem"]):
            raise self._refuse("belongs to another sweep (another problem or other --set values)")
        return old

    def _read(self) -> None:
        raw = self.path.read_bytes()
        if raw and not raw.endswith(b"\n"):  # a row torn by an interruption: dropped
            self._keep = raw.rfind(b"\n") + 1  # (cut from the file with the first new rows)
            raw = raw[: self._keep]
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            line = raw[: e.start].count(b"\n") + 1
            raise self._refuse(f"line {line} is not UTF-8 text (not a results file)") from None
        try:
            reader = csv.reader(io.StringIO(text, newline=""))
            header = next(reader, None)
            if header != self.columns:
                raise self._refuse("its header is not the columns of its sweep record")
            for n, cells in enumerate(reader, start=2):
                if len(cells) != len(self.columns):
                    raise self._refuse(f"line {n} has {len(cells)} cells, not {len(self.columns)}")
                bad = self._bad_cell(cells)
                if bad is not None:
                    cell = short(cells[self.columns.index(bad)])
                    raise self._refuse(f"line {n}, column {bad}: {cell} is not a value of it")
                self.rows[self.key(cells)] = cells
        except csv.Error as e:
            raise self._refuse(f"line {reader.line_num}: not CSV ({e})") from None

    def _bad_cell(self, cells: Sequence[str]) -> str | None:
        """The first column whose cell :func:`parse_cells` could not read, or None."""
        for i, (col, cell) in enumerate(zip(self.columns, cells, strict=True)):
            if i < self.n_grid:
                try:
                    _grid_value(col, cell)
                except (CrossingError, ValueError, RecursionError):
                    return col
            elif col in ("method", "status", "message"):
                continue
            elif col == "found":
                if cell not in ("true", "false"):
                    return col
            elif cell:
                try:
                    if not math.isfinite(float(cell)):
                        return col
                except ValueError:
                    return col
        return None

    def key(self, cells: Sequence[str]) -> tuple[str, ...]:
        """Case identity of a row: its grid value texts and its method."""
        return (*cells[: self.n_grid], cells[self.n_grid])

    def _write_record(self, ident: Path, record: dict) -> None:
        from crossing.files import write_outputs

        try:
            write_outputs({ident: json.dumps(record, indent=1) + "\n"})  # whole or not at all
        except CrossingError as e:
            raise CrossingError(
                f"--out {self.path}: {e}; choose a folder you can write to", path=str(self.path)
            ) from None

    def __contains__(self, key: tuple[str, ...]) -> bool:
        return key in self.rows

    def append(self, rows: Sequence[Sequence[str]]) -> None:
        """Append rows (cells) and push them to disk before returning."""
        if self._file is None:
            raise CrossingError(
                f"--out {self.path}: the results file is closed", path=str(self.path)
            )
        try:
            if self._record is not None:
                self._write_record(self._ident, self._record)
                self._record = None
            if self._keep >= 0:
                os.ftruncate(self._file.fileno(), self._keep)
                self._keep = -1
            if not self._header:
                if self.path.stat().st_size == 0:
                    csv.writer(self._file, lineterminator="\n").writerow(self.columns)
                self._header = True
            writer = csv.writer(self._file, lineterminator="\n")
            for cells in rows:
                writer.writerow(cells)
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as e:  # a full disk, a lost mount: the rows on disk stay
            raise CrossingError(
                f"--out {self.path}: cannot append rows ({e.strerror or e}); the rows "
                "written so far are kept: free the disk or fix the folder, then run the same "
                "sweep again to resume",
                path=str(self.path),
                reason=getattr(e, "strerror", None),
            ) from None
        self._wrote = True
        for cells in rows:
            self.rows[self.key(cells)] = list(cells)

    def close(self) -> None:
        """Close the file and release its lock (rows are already on disk)."""
        if self._file is not None:
            self._file.close()
            self._file = None
            if self._created and not self._wrote:  # no row came: leave nothing
                try:
                    if self.path.stat().st_size == 0:
                        self.path.unlink()
                except OSError:
                    pass
