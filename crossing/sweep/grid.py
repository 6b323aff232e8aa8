"""Sweep grids: ``KEY=V1,V2,...`` or ``KEY=LO:HI:N`` specs -> the Cartesian product of cases.

Values are TOML values, as for ``--set`` (:func:`crossing.problem.parse_override`):
``0.5``, ``2``, ``true``, ``"text"`` or a bare word, and arrays ``[-0.1, 0.145]``.
Values are separated by commas *outside* brackets and quotes, so a list of arrays is
written ``path.end=[-0.1,0.145],[-0.1,0.15]``. ``LO:HI:N`` is ``N`` evenly spaced
numbers from ``LO`` to ``HI``, both included (``numpy.linspace``, rounded to 12
significant digits).

Bounds (refused up front, before any case is built): a sweep holds at most
:data:`MAX_CASES` cases (the product of the grid's value counts times the methods), and
a key's values are distinct (a value given twice, or a ``LO:HI:N`` whose values round
to the same number, would plan the same case twice).
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.methods import NAMES
from crossing.problem import parse_override
from crossing.problem.keys import short
from crossing.problem.schema import SECTIONS

__all__ = [
    "Case",
    "parse_grid",
    "parse_grid_spec",
    "split_values",
    "value_text",
    "expand",
    "result_columns",
    "FIXED_COLUMNS",
    "TAIL_COLUMNS",
    "MAX_CASES",
    "check_size",
]

MAX_CASES = 1_000_000
"""Most cases of one sweep (grid points times methods); a larger sweep is refused."""

FIXED_COLUMNS = ("method", "status", "found")
"""Columns after the grid keys, before the peak efforts."""
TAIL_COLUMNS = (
    "effort_integral",
    "duration",
    "crossing_time",
    "crossing_residual",
    "max_limit_violation",
    "solve_time",
    "message",
)
"""Columns after the peak efforts."""

_RESERVED = {
    "plan.method": "give the methods as methods (--method on the command line), not a grid",
    "robot.name": "sweep one robot at a time (the effort columns are the robot's)",
}


@dataclass(frozen=True)
class Case:
    """One point of the grid and one method.

    Attributes:
        index: position in the sweep (grid order, methods innermost).
        values: grid key -> value (TOML-typed: float, int, bool, str or list).
        method: planning method name.
    """

    index: int
    values: Mapping[str, Any]
    method: str

    @property
    def key(self) -> tuple[str, ...]:
        """Identity of the case in a results file: the value texts and the method."""
        return (*(value_text(v) for v in self.values.values()), self.method)


def value_text(value: Any) -> str:
    """A grid value as written in the CSV (TOML text; floats round-trip exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Sequence):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return str(value)


def split_values(text: str) -> list[str]:
    """Split ``V1,V2,...`` on the commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def _number(text: str) -> float | None:
    try:
        v = tomllib.loads("v = " + text.strip())["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):
        return None
    if not isinstance(v, int | float) or isinstance(v, bool):
        return None
    try:
        return float(v)
    except OverflowError:  # an integer beyond the floats
        return math.inf if v > 0 else -math.inf


def _range(key: str, text: str) -> list[float] | None:
    """``LO:HI:N`` -> N floats, or None if ``text`` is not a range."""
    parts = text.split(":")
    if len(parts) != 3 or "[" in text or '"' in text:
        return None
    lo, hi = _number(parts[0]), _number(parts[1])
    if lo is None or hi is None:
        return None
    n = _number(parts[2])
    if n is None or not math.isfinite(n) or n != int(n) or n < 1:
        raise ProblemError(
            f"grid {key}={short(text)}: N in LO:HI:N must be an integer >= 1, got "
            f"{short(parts[2])}",
            grid_key=key,
            value=text,
        )
    if n > MAX_CASES:
        raise ProblemError(
            f"grid {key}={short(text)}: N = {n:.6g} values, more than a sweep holds "
            f"({MAX_CASES:,} cases); give a smaller N",
            grid_key=key,
            value=text,
        )
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ProblemError(
            f"grid {key}={short(text)}: LO and HI in LO:HI:N must be finite numbers",
            grid_key=key,
            value=text,
        )
    # 12 significant digits: 0.15, not 0.15000000000000002, in the CSV and the record
    return [float(f"{v:.12g}") for v in np.linspace(lo, hi, int(n))]


def parse_grid_spec(spec: str) -> tuple[str, list[Any]]:
    """Parse one ``--grid`` argument.

    Args:
        spec: ``"KEY=V1,V2,..."`` or ``"KEY=LO:HI:N"``, e.g.
            ``"timing.crossing_speed=0.5:1.5:11"`` or ``"path.end=[-0.1,0.145],[-0.1,0.15]"``.

    Returns:
        ``(key, values)``, values TOML-typed.

    Raises:
        ProblemError: no ``=``, no key, an empty value, or a bad ``N``.
    """
    if not isinstance(spec, str) or "=" not in spec:
        raise ProblemError(
            f"grid {spec!r} has no '='; write KEY=V1,V2,... or KEY=LO:HI:N, e.g. "
            "timing.crossing_speed=0.5:1.5:5",
            value=spec,
        )
    key, _, text = spec.partition("=")
    key, text = key.strip(), text.strip()
    if not key:
        raise ProblemError(f"grid {spec!r} has no key before '='", value=spec)
    rng = _range(key, text)
    if rng is not None:
        return key, rng
    pieces = split_values(text)
    if any(not p for p in pieces):
        raise ProblemError(
            f"grid {key}={text!r}: empty value; give V1,V2,... or LO:HI:N", grid_key=key, value=text
        )
    return key, [parse_override(f"{key}={p}")[1] for p in pieces]


def parse_grid(specs: Sequence[str] | Mapping[str, Any]) -> dict[str, list[Any]]:
    """``--grid`` strings, or a mapping key -> values, as an ordered dict key -> values.

    A mapping value may be a sequence of values, a single value, or a ``"LO:HI:N"`` /
    ``"V1,V2"`` string (parsed as on the command line).

    Raises:
        ProblemError: a key given twice, a malformed spec, or an empty grid.
    """
    grid: dict[str, list[Any]] = {}
    if isinstance(specs, Mapping):
        items = []
        for k, v in specs.items():
            if isinstance(v, str):
                items.append(parse_grid_spec(f"{k}={v}"))
            elif isinstance(v, Sequence) or isinstance(v, np.ndarray):
                _check_count(str(k).strip(), v)  # before a range(10**9) is listed
                vals = [x.item() if isinstance(x, np.generic) else x for x in v]
                items.append((str(k).strip(), vals))
            else:
                items.append((str(k).strip(), [v]))
    elif isinstance(specs, str):
        items = [parse_grid_spec(specs)]
    elif isinstance(specs, Sequence):
        if _length(specs) > 1000:
            raise ProblemError(f"a grid of {_length(specs):,} keys; give at most 1,000")
        items = [parse_grid_spec(s) for s in specs]
    else:
        raise ProblemError(
            f"grid: give a list of 'KEY=V1,V2,...' / 'KEY=LO:HI:N' strings or a mapping "
            f"key -> values, not {type(specs).__name__}",
            argument="grid",
        )
    for key, vals in items:
        if key in grid:
            raise ProblemError(
                f"grid key {key} is given twice; give all its values in one grid", grid_key=key
            )
        if not isinstance(key, str) or not key:
            raise ProblemError(f"grid key {key!r}: give a problem dot key", grid_key=str(key))
        if _length(vals) == 0:
            raise ProblemError(f"grid key {key} has no values", grid_key=key)
        _check_count(key, vals)
        vals = list(vals)
        seen: dict[str, int] = {}
        for v in vals:
            text = _safe_text(key, v)
            seen[text] = seen.get(text, 0) + 1
        twice = [t for t, n in seen.items() if n > 1]
        if twice:
            raise ProblemError(
                f"grid key {key}: value {twice[0]} is given {seen[twice[0]]} times (each "
                "value is one case); give each value once",
                grid_key=key,
                value=twice[0],
            )
        grid[key] = vals
    if not grid:
        raise ProblemError(
            "empty grid: give at least one --grid KEY=V1,V2,... (e.g. "
            "timing.crossing_speed=0.5:1.5:5)"
        )
    check_size(grid, 1)
    return grid


def _check_count(key: str, values: Any) -> None:
    """Refuse more values than a sweep holds, before they are listed."""
    if _length(values) > MAX_CASES:
        raise ProblemError(
            f"grid key {key}: more than {MAX_CASES:,} values, more than a sweep holds; give fewer",
            grid_key=key,
        )


def _length(values: Any) -> int:
    try:
        return len(values)
    except (TypeError, OverflowError):
        return MAX_CASES + 1


def _safe_text(key: str, value: Any) -> str:
    """``value_text(value)``, refusing values a grid cannot hold (deep lists, objects)."""
    if isinstance(value, bool | int | float | str):
        if isinstance(value, str) and len(value) > 10_000:
            raise ProblemError(
                f"grid key {key}: a value of more than 10,000 characters", grid_key=key
            )
        return value_text(value)
    if isinstance(value, list | tuple) and all(
        isinstance(x, bool | int | float | str) for x in value
    ):
        if len(value) > 10_000:
            raise ProblemError(f"grid key {key}: an array of more than 10,000 values", grid_key=key)
        return value_text(value)
    raise ProblemError(
        f"grid key {key}: a value of type {type(value).__name__}; give numbers, booleans, "
        "strings or flat arrays of them",
        grid_key=key,
    )


def check_size(grid: Mapping[str, Sequence[Any]], n_methods: int) -> int:
    """The number of cases of ``grid`` times ``n_methods``; refused beyond :data:`MAX_CASES`.

    Raises:
        ProblemError: more than :data:`MAX_CASES` cases (the message gives the count).
    """
    n = max(1, int(n_methods))
    for vals in grid.values():
        n *= len(vals)
    if n > MAX_CASES:
        sizes = " x ".join(str(len(v)) for v in grid.values())
        meth = f" x {n_methods} methods" if n_methods > 1 else ""
        raise ProblemError(
            f"grid of {n:,} cases ({sizes}{meth}), more than a sweep holds ({MAX_CASES:,}); "
            "sweep fewer values, or split it into several sweeps",
            cases=n,
        )
    return n


def expand(problem, grid: Mapping[str, Sequence[Any]], methods: Sequence[str]) -> list[Case]:
    """Every case of the grid for each method, each validated against the problem.

    Args:
        problem: the base :class:`~crossing.problem.Problem` (``--set`` applied).
        grid: key -> values (see :func:`parse_grid`).
        methods: method names (validated as ``plan.method`` values).

    Each case is validated as ``load_problem(problem.data, values)`` would
    (:meth:`~crossing.problem.Problem.with_values`), section by section: the keys of a
    problem section are checked together, and every relation between keys is within one
    section (:func:`crossing.problem.validate.check_relations`), so a case is valid iff
    the values it gives each section are. Each distinct section combination is checked
    once (:func:`section_outcomes`): a 20 x 10 grid over two sections costs 30 checks,
    not 200. The workers build each case's problem with ``with_values`` again, and a
    case refused there is a ``refused`` row.

    Returns:
        Cases in grid order (the last key varies fastest), methods innermost.

    Raises:
        ProblemError: an unknown key (the message lists the valid keys), a value of the
            wrong type or out of range (the message names the key and value), an unknown
            method, ``plan.method`` in the grid.
    """
    if not grid:
        raise ProblemError("empty grid: give at least one grid key with values (KEY=V1,V2,...)")
    if not methods:
        raise ProblemError("no method: give at least one method (e.g. polynomial)")
    keys = problem.dot_keys()  # its own robot's: registered, model file or module
    for key in grid:
        if key in _RESERVED:
            raise ProblemError(f"grid key {key}: {_RESERVED[key]}", grid_key=key)
        if key not in keys:
            raise ProblemError(
                f"grid key {key!r} is not a problem key; valid keys: {', '.join(keys)}",
                grid_key=key,
            )
    for m in methods:
        if m not in NAMES:  # the sweep's own flag, not the problem's plan.method
            raise ProblemError(
                f"unknown method {m!r}: give --method (methods= in Python) as one or more "
                f"of {', '.join(NAMES)}, comma-separated",
                method=m,
            )
        problem.with_values({"plan.method": m})
    check_size(grid, len(methods))
    errors = section_outcomes(problem, grid)
    by_section = _by_section(grid)
    cases = []
    for combo in itertools.product(*grid.values()):
        values = dict(zip(grid, combo, strict=True))
        for section, keys in by_section.items():
            e = errors.get((section, tuple(value_text(values[k]) for k in keys)))
            if e is not None:
                where = ", ".join(f"{k}={value_text(v)}" for k, v in values.items())
                data = {("grid_key" if k == "key" else k): v for k, v in e.data.items()}
                raise ProblemError(f"grid case {where}: {e}", **data) from None
        for m in methods:
            cases.append(Case(len(cases), values, m))
    return cases


_WHICH_ROBOT = ("robot.name", "robot.model", "robot.module")
"""Grid keys that change which robot it is, and so the schema of every section: their
cases are checked whole."""


def _by_section(grid: Mapping[str, Sequence[Any]]) -> dict[str, list[str]]:
    """Grid keys grouped by problem section (``timing.duration`` -> ``timing``).

    Keys in grid order within a section, sections in problem order (:data:`SECTIONS`);
    one group ``""`` of every key when a key changes which robot it is
    (:data:`_WHICH_ROBOT`).
    """
    if any(k in _WHICH_ROBOT for k in grid):
        return {"": list(grid)}
    out: dict[str, list[str]] = {}
    for key in grid:
        out.setdefault(key.partition(".")[0], []).append(key)
    return {s: out[s] for s in sorted(out, key=_section_rank)}


def _section_rank(section: str) -> int:
    return SECTIONS.index(section) if section in SECTIONS else len(SECTIONS)


def section_outcomes(
    problem, grid: Mapping[str, Sequence[Any]]
) -> dict[tuple[str, tuple[str, ...]], ProblemError]:
    """Check each section's combinations of grid values once; the refused ones.

    Args:
        problem: the base :class:`~crossing.problem.Problem`.
        grid: key -> values.

    Returns:
        ``(section, value texts of its grid keys in grid order) -> the ProblemError``
        that ``problem.with_values`` raises for them, for the refused combinations only
        (section ``""``: the whole case, when a grid key changes which robot it is).
    """
    errors = {}
    for section, keys in _by_section(grid).items():
        for combo in itertools.product(*(grid[k] for k in keys)):
            try:
                problem.with_values(dict(zip(keys, combo, strict=True)))
            except ProblemError as e:
                errors[(section, tuple(value_text(v) for v in combo))] = e
    return errors


def result_columns(grid_keys: Sequence[str], actuators: Sequence[str]) -> list[str]:
    """CSV columns of a sweep: grid keys, method, status, found, peaks, the rest."""
    return [
        *grid_keys,
        *FIXED_COLUMNS,
        *(f"peak_tau_{a}" for a in actuators),
        *TAIL_COLUMNS,
    ]
