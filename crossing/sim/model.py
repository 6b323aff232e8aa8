"""Which robot is simulated: the plan's (from its JSON record), and the mismatch.

A CSV planned with ``robot.m2 = 2.0`` and simulated on the default robot used to report
an error "as planned" that came from the model, not from the plan. The record
(:mod:`crossing.record`) holds the planned problem; the simulation's nominal model is that
problem, and a robot given by the caller that differs from it is refused unless each
difference is declared as a mismatch factor (:func:`nominal_problem`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from crossing.errors import CrossingError, ProblemError, TrajectoryFileError
from crossing.record import read_record, record_path

__all__ = [
    "check_csv_hash",
    "check_record_module",
    "load_for_record",
    "nominal_problem",
    "parse_mismatch",
    "record_of",
    "robot_differences",
]


def record_of(trajectory: Any) -> dict[str, Any] | None:
    """The JSON record beside a trajectory CSV path (None: no record, or not a path).

    Raises:
        TrajectoryFileError: an empty path, or a record that is not a crossing record.
    """
    if not isinstance(trajectory, str | os.PathLike):
        return None
    if not os.fspath(trajectory):
        raise TrajectoryFileError("trajectory: empty file name", argument="trajectory")
    return read_record(trajectory)


def check_csv_hash(trajectory: str | os.PathLike, record: Mapping[str, Any]) -> None:
    """Refuse a CSV whose bytes are not those its record was written with.

    The record's ``csv_sha256`` (written by ``crossing plan``, :mod:`crossing.record`) is
    the SHA-256 of the CSV as written; a CSV edited after planning no longer belongs to its
    record (problem, robot, duration), so it is refused rather than simulated against a
    record that does not describe it. A record without the key (older records,
    hand-written ones) is not checked.

    Raises:
        TrajectoryFileError: the hash differs (``data["key"] == "csv_sha256"``), or the
            record's ``csv_sha256`` is not a hex string; the message says how to go on.
    """
    import hashlib

    want = record.get("csv_sha256")
    if want is None:
        return
    where = record_path(trajectory)
    fix = f"re-plan, or delete {where} to simulate the CSV without its record"
    if not isinstance(want, str):
        raise TrajectoryFileError(
            f"{where}: csv_sha256 is not a SHA-256 hex string; {fix}",
            key="csv_sha256",
            path=str(where),
        )
    from crossing.trajectory import MAX_CSV_BYTES

    try:
        if os.stat(trajectory).st_size > MAX_CSV_BYTES:
            return  # the CSV reader refuses it with its own message
        with open(trajectory, "rb") as fh:
            got = hashlib.sha256(fh.read()).hexdigest()
    except OSError:
        return  # the CSV reader reports an unreadable file with its own message
    if got != want.strip().lower():
        raise TrajectoryFileError(
            f"{os.fspath(trajectory)} was changed after planning (its SHA-256 is not the "
            f"csv_sha256 of its record {where}); {fix}",
            key="csv_sha256",
            path=os.fspath(trajectory),
            record=str(where),
            expected=want,
            actual=got,
        )


def parse_mismatch(items: Sequence[str] | Mapping[str, float] | None, problem) -> dict[str, float]:
    """``["robot.m1=1.1", ...]`` (or a mapping ``{"m1": 1.1}``) -> ``{"m1": 1.1}``.

    Raises:
        ProblemError: a bare string (give a list), a malformed item, an unknown or
            non-scalable key, a factor not a finite positive number.
    """
    if items is None:
        return {}
    if isinstance(items, str | bytes):
        raise ProblemError(
            f"mismatch {items!r}: give a list of 'robot.KEY=FACTOR' items, e.g. "
            f"[{items!r}], or a mapping {{'KEY': FACTOR}}",
            argument="mismatch",
            value=repr(items),
        )
    if not isinstance(items, Mapping | Sequence):
        raise ProblemError(
            f"mismatch: give a list of 'robot.KEY=FACTOR' items or a mapping, not "
            f"{type(items).__name__}",
            argument="mismatch",
        )
    if not items:
        return {}
    params = problem.robot_params
    scalable = [k for k, v in params.items() if isinstance(v, float) and not isinstance(v, bool)]
    pairs: list[tuple[str, Any]] = []
    if isinstance(items, Mapping):
        pairs = [
            (str(k) if str(k).startswith("robot.") else f"robot.{k}", v) for k, v in items.items()
        ]
    else:
        for it in items:
            if not isinstance(it, str) or "=" not in it:
                raise ProblemError(
                    f"mismatch {it!r}: expected robot.KEY=FACTOR, e.g. robot.m1=1.1",
                    argument="mismatch",
                    item=repr(it),
                )
            k, v = it.split("=", 1)
            pairs.append((k.strip(), v.strip()))
    out: dict[str, float] = {}
    for k, v in pairs:
        key = k[len("robot.") :] if k.startswith("robot.") else None
        if key is None or key not in scalable:
            raise ProblemError(
                f"mismatch {k!r}: not a scalable robot parameter of {problem.robot}; use one "
                "of: " + ", ".join(f"robot.{n}" for n in scalable),
                argument="mismatch",
                key=k,
            )
        if isinstance(v, bool):
            raise ProblemError(
                f"mismatch {k}={v!r}: the factor must be a number", argument="mismatch", key=k
            )
        try:
            f = float(v)
        except (TypeError, ValueError, OverflowError):
            raise ProblemError(
                f"mismatch {k}={v!r}: the factor must be a number", argument="mismatch", key=k
            ) from None
        if not math.isfinite(f) or f <= 0:
            raise ProblemError(
                f"mismatch {k}={v!r}: the factor must be > 0", argument="mismatch", key=k
            )
        out[key] = out.get(key, 1.0) * f
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        return a == b or math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    if isinstance(a, Sequence) and isinstance(b, Sequence) and not isinstance(a, str):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def robot_differences(planned, given) -> dict[str, tuple[Any, Any]]:
    """``{"robot.KEY": (planned value, given value)}`` where the two problems' robots differ."""
    a, b = planned.data["robot"], given.data["robot"]
    return {
        f"robot.{k}": (a.get(k), b.get(k))
        for k in sorted(set(a) | set(b))
        if not _same(a.get(k), b.get(k))
    }


def _other_differences(planned, given) -> list[str]:
    out = []
    for section, values in planned.data.items():
        if section in ("robot", "name", "description") or not isinstance(values, Mapping):
            continue
        other = given.data.get(section, {})
        out += [
            f"{section}.{k}"
            for k in values
            if isinstance(other, Mapping) and not _same(values.get(k), other.get(k))
        ]
    return out


def load_for_record(source: Any, overrides: Sequence[str], record: Mapping[str, Any] | None):
    """The problem ``source`` with the record's overrides, then ``overrides``, applied.

    So that ``crossing simulate PROBLEM T.csv`` needs no repeated ``--set``: the record's
    overrides come first, the caller's after (they win). If the record's overrides do not
    apply to ``source`` (another problem), the caller's alone are applied and
    :func:`nominal_problem` reports what differs.

    Raises:
        ProblemError: ``source`` or ``overrides`` invalid.
    """
    from crossing import load_problem
    from crossing.problem import parse_override

    given = list(overrides)
    planned = record.get("overrides") if record else None
    if isinstance(planned, list) and planned and all(isinstance(o, str) for o in planned):
        try:
            modules = [
                parse_override(o)[1]
                for o in planned
                if o.split("=", 1)[0].strip() == "robot.module"
            ]
            if modules:  # code named by a record: only the module the caller names
                own = load_problem(source, given).data["robot"].get("module")
                if any(m != own for m in modules):
                    return load_problem(source, given)
            return load_problem(source, [*planned, *given])
        except CrossingError:
            pass
    return load_problem(source, given)


def check_record_module(record: Mapping[str, Any], problem, where: Any) -> None:
    """Refuse a record whose problem names a ``robot.module`` the caller's does not.

    A record is data found beside a CSV: the Python module its problem names would be
    imported to rebuild it, so it is honoured only when the problem given (on the
    command line) names the same module.

    Raises:
        TrajectoryFileError: the modules differ (``data["key"] == "robot.module"``).
    """
    robot = record.get("problem", {}).get("robot") if isinstance(record, Mapping) else None
    named = robot.get("module") if isinstance(robot, Mapping) else None
    if named is None:
        return
    own = problem.data.get("robot", {}).get("module")
    if named != own:
        raise TrajectoryFileError(
            f"{where}: its problem names the Python module robot.module = {named!r}, which "
            f"the problem given does not ({own!r}); a record never makes this command "
            f"import code: give a problem file with robot.module = {named!r} if you trust "
            "it, or delete the record",
            key="robot.module",
            path=str(where),
        )


def nominal_problem(problem, trajectory: Any, factors: Mapping[str, float]):
    """The planned problem of ``trajectory`` (from its record) checked against ``problem``.

    Args:
        problem: the robot the caller says is simulated.
        trajectory: the plan (a CSV path has a record beside it; other forms have none).
        factors: the declared mismatch ``{"KEY": factor}`` (:func:`parse_mismatch`).

    Returns:
        ``(nominal, record, warnings)``: the problem the plan was made for (the record's,
        else ``problem``), the record (or None) and lines for the caller.

    Raises:
        ProblemError: the robots differ on a key not declared as a mismatch, or whose
            factor does not give the given value (the message lists the keys and the fix).
        TrajectoryFileError: the record is malformed or its problem does not load, or
            the CSV was changed after the record was written (:func:`check_csv_hash`).
    """
    from crossing import load_problem

    if not isinstance(trajectory, str | os.PathLike):
        return problem, None, []
    record = record_of(trajectory)
    if record is None:
        return (
            problem,
            None,
            [
                f"no record {record_path(trajectory)} beside the CSV: the robot could not be "
                f"checked against the plan's; simulating {problem.robot} as given"
            ],
        )
    where = record_path(trajectory)
    check_csv_hash(trajectory, record)
    check_record_module(record, problem, where)
    try:
        planned = load_problem(record["problem"])
    except (CrossingError, KeyError, TypeError) as e:
        raise TrajectoryFileError(
            f"{where}: its problem does not load ({e}); re-plan to write a new record",
            path=str(where),
        ) from None
    diff = robot_differences(planned, problem)
    bad = {}
    for key, (want, got) in diff.items():
        name = key[len("robot.") :]
        f = factors.get(name)
        if (
            f is not None
            and isinstance(want, float)
            and isinstance(got, float)
            and math.isclose(want * f, got, rel_tol=1e-9)
        ):
            continue  # the given robot is the planned one scaled as declared
        bad[key] = (want, got)
    if "robot.name" in bad:
        raise ProblemError(
            f"{trajectory} was planned for robot {bad['robot.name'][0]} (record {where}), "
            f"the problem is robot {bad['robot.name'][1]}: simulate it with the problem it "
            "was planned for",
            key="robot.name",
            planned=bad["robot.name"][0],
            given=bad["robot.name"][1],
        )
    if bad:
        parts, fixes = [], []
        for key, (want, got) in bad.items():
            parts.append(f"{key} = {got!r} (planned {want!r})")
            if isinstance(want, float) and isinstance(got, float) and want != 0:
                fixes.append(f"{key}={got / want:.12g}")
        fix = (
            "; to simulate a robot that differs from the plan declare the difference as a "
            f"mismatch ({', '.join(fixes)}), or drop the override: the record is read by "
            "default"
            if fixes
            else "; drop the override: the record is read by default"
        )
        raise ProblemError(
            f"{trajectory} was planned for another robot (record {where}): "
            + ", ".join(parts)
            + fix,
            keys=sorted(bad),
            planned={k: v[0] for k, v in bad.items()},
            given={k: v[1] for k, v in bad.items()},
        )
    warnings = []
    other = _other_differences(planned, problem)
    if other:
        warnings.append(
            f"{', '.join(other)} differ from the record {where}; the plan's values are used"
        )
    return planned, record, warnings
