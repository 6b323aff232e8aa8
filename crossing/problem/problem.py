"""A planning problem as data: loaded from TOML, with ``--set KEY=VALUE`` overrides.

A problem file has these sections (every key is also a ``--set`` dot key; see
:func:`valid_keys` for the types, units, bounds and defaults)::

    name = "five_bar_thesis"          # default: the file stem
    description = "..."

    [robot]                           # name + any parameter of that robot's defaults
    name = "five_bar"
    m1 = 2.81                         # robot.m1 [kg], in [0, 1e4]

    [path]
    kind = "line"
    start = [0.1, 0.345]              # one number per task coordinate [m or rad]
    end = [-0.1, 0.145]

    [timing]
    duration = 2.0                    # tf [s], in [1e-3, 1e4]
    crossing_time = 1.0               # ts [s], 1e-6 tf <= ts <= (1 - 1e-6) tf; none: not fixed
    crossing_speed = 1.0              # s_d(ts) [1/s], in [1e-6, 1e3]; none: not fixed
    auto_objective = "peak"           # peak | duration: what "auto" timing minimises

    [plan]
    method = "polynomial"             # polynomial | piecewise | quintic | nlp
    samples = 401                     # in [11, 100000]

    [nlp]
    objective = "effort"              # effort | peak | time
    path = "fixed"                    # fixed | free
    nodes = 40                        # in [4, 1000]
    enforce_crossing = true

    [limits]
    effort = 5.0                      # one bound for all actuators, or one per actuator
    velocity = [3.0, 3.0]
    acceleration = 50.0               # [rad/s^2 or m/s^2]
    jerk = 5000.0                     # [rad/s^3 or m/s^3]

Physical bounds (checked at load, before any model is built; the message names the key
and the bound). Robot parameters are bounded by their unit
(:data:`crossing.problem.robot.UNIT_BOUNDS`): lengths and offsets [m] within 100 m,
masses [kg] in [0, 1e4], inertias [kg m^2] in [0, 1e4], gravity [m/s^2] within 1e3,
angles [deg] within 360 (and [rad] within 2 pi), ratios [-] within 1e3, other units
within 1e6; the robot's own checks (a length > 0, ...) come on top. The other keys:
``timing.duration`` in [1e-3, 1e4] s; ``timing.crossing_time`` at least 1e-6
``timing.duration`` from 0 and from ``timing.duration``; ``timing.crossing_speed`` in
[1e-6, 1e3] 1/s; ``plan.samples`` in [11, 100000] (one pose solve per sample: about a
minute at the maximum); ``nlp.nodes`` in [4, 1000] (the NLP's memory: about 1.4 GB at
the maximum); ``limits.effort`` in [1e-6, 1e6] N m or N; ``limits.velocity`` in
[1e-6, 1e4] rad/s or m/s; ``limits.acceleration`` in [1e-6, 1e6] rad/s^2 or m/s^2;
``limits.jerk`` in [1e-6, 1e9] rad/s^3 or m/s^3; ``path.start``, ``path.end``,
``nlp.crossing_point`` within 1e3 m or rad per coordinate. The shipped problems are far
inside (a factor of 10 on every robot parameter, 2 on the angles).

``timing.crossing_time = none`` (the default) means one thing: the crossing instant is
not fixed. ``plan.method = "nlp"`` then chooses it (a decision variable);
``"polynomial"`` and ``"piecewise"`` need it and refuse to plan; ``"quintic"`` does not
use it. With ``nlp.objective = "time"`` a given ``ts`` is only the initial guess.
``timing.crossing_speed = none`` likewise, and it needs ``timing.crossing_time``.
``"auto"`` for either (``polynomial`` and ``piecewise`` only) asks the planner to search
it (:mod:`crossing.auto_timing`, minimising ``timing.auto_objective``).

``--set`` semantics (:func:`parse_override`): ``KEY`` is a dot path into the file
(``timing.duration``, ``robot.m1``, ``name``); ``VALUE`` is read as a TOML value
(``2``, ``2.5``, ``[0.1, 0.2]``, ``"text"``, ``true``) and, if it is not one, taken as
a string (a bare word such as ``time``). Values are then checked against the schema.
Keys that may be absent (``timing.crossing_time``, ``timing.crossing_speed``,
``limits.*``) are unset with the value ``none``. In Python, overrides are a list of such
strings, one string alone (one override), a mapping dot key -> value, or None.

Sizes (:mod:`crossing.problem.source`): a problem file of at most 256 KiB (a UTF-8
byte-order mark is accepted), strings of at most 10,000 characters, at most 10,000
values in all, nesting of at most 16 levels; beyond, refused before parsing or walking.

Every misuse raises :class:`~crossing.errors.ProblemError` with a one-line message that
names the key and says what to change, and whose ``data`` holds the offending key or
value.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from crossing.errors import ProblemError
from crossing.problem.keys import short
from crossing.problem.overrides import apply_overrides, override_items
from crossing.problem.robot import get_robot, robot_keys, robot_section
from crossing.problem.schema import SECTIONS, dot, sections
from crossing.problem.source import DICT_SOURCE, check_shape, count_items, plain, read_source
from crossing.problem.validate import check_changed_shape, revalidate, validate
from robots.base import RobotSpec

__all__ = ["Problem", "load_problem", "valid_keys"]


def valid_keys(robot_name: str) -> list[str]:
    """Every dot key of a problem for ``robot_name``, with its type, unit and default.

    Args:
        robot_name: a name of ``robots.REGISTRY``, e.g. ``"five_bar"``.

    Returns:
        One line per key, e.g. ``"timing.duration: a number [s], > 0, tf (required)"``,
        in file order (top-level keys, then ``[robot]``, ``[path]``, ``[timing]``,
        ``[plan]``, ``[nlp]``, ``[limits]``).

    Raises:
        ProblemError: if ``robot_name`` is not registered.
    """
    spec = get_robot(robot_name, key="robot_name")
    schema = sections(robot_keys(spec), spec.task_names, spec.actuator_names)
    return [
        f"{dot(section, key)}: {k.describe()}"
        for section, keys in schema.items()
        for key, k in keys.items()
    ]


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple) and any(isinstance(v, Mapping) for v in value):
        return tuple(_freeze(v) for v in value)  # task.waypoints: tables in a tuple
    if isinstance(value, list):
        return tuple(value)
    return value


def _readonly(values: Sequence[float]) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def _limit(value: float | tuple[float, ...] | None, n: int) -> np.ndarray | None:
    if value is None:
        return None
    return _readonly(np.broadcast_to(np.asarray(value, dtype=float), (n,)))


_FIELD_KEYS = {
    "name": ("name",),
    "description": ("description",),
    "path_kind": ("path", "kind"),
    "path_start": ("path", "start"),
    "path_end": ("path", "end"),
    "duration": ("timing", "duration"),
    "crossing_time": ("timing", "crossing_time"),
    "crossing_speed": ("timing", "crossing_speed"),
    "method": ("plan", "method"),
    "samples": ("plan", "samples"),
    "nlp_objective": ("nlp", "objective"),
    "nlp_path": ("nlp", "path"),
    "nlp_nodes": ("nlp", "nodes"),
    "nlp_enforce_crossing": ("nlp", "enforce_crossing"),
    "nlp_crossing_point": ("nlp", "crossing_point"),
    "effort_limit": ("limits", "effort"),
    "velocity_limit": ("limits", "velocity"),
}
"""Each field of :class:`Problem` read from :attr:`Problem.data`: its place there."""


def _same(field_value: Any, data_value: Any) -> bool:
    """A field holds what its data says (arrays by value; a scalar limit broadcast)."""
    if field_value is data_value:
        return True
    if field_value is None or data_value is None:
        return False
    if isinstance(field_value, np.ndarray) or isinstance(data_value, tuple | list):
        try:
            a = np.asarray(field_value, dtype=float)
            b = np.asarray(data_value, dtype=float)
        except (TypeError, ValueError):
            return False
        if b.ndim == 0 and a.ndim == 1:
            b = np.broadcast_to(b, a.shape)
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))
    if type(field_value) is not type(data_value) and not (
        isinstance(field_value, int | float)
        and isinstance(data_value, int | float)
        and not isinstance(field_value, bool)
        and not isinstance(data_value, bool)
    ):
        return False
    try:
        return bool(field_value == data_value)
    except (TypeError, ValueError):
        return False


def _check_fields(problem: Problem) -> None:
    """Refuse a :class:`Problem` whose fields are not those of its validated data.

    Every field is read from :attr:`Problem.data` by :func:`load_problem`; a Problem
    made otherwise (``dataclasses.replace(problem, samples=0)``) skipped the validation
    and would fail deep inside a planner.

    Raises:
        ProblemError: naming the field, its data key and value, and the way to change it.
    """
    data = problem.data
    how = (
        "a Problem is made by crossing.load_problem and changed with "
        "problem.with_overrides({{'{key}': ...}}) (dataclasses.replace skips its checks)"
    )
    if not isinstance(data, Mapping) or not all(
        isinstance(data.get(s), Mapping) for s in ("robot", "path", "timing", "plan", "nlp")
    ):
        raise ProblemError(
            f"Problem.data is not a validated problem ({type(data).__name__}): a Problem is "
            "made by crossing.load_problem (dataclasses.replace skips its checks)",
            argument="data",
        )
    for name, place in _FIELD_KEYS.items():
        value = data.get(place[0]) if len(place) == 1 else data[place[0]].get(place[1])
        if not _same(getattr(problem, name), value):
            key = ".".join(place)
            raise ProblemError(
                f"Problem.{name} = {short(getattr(problem, name))} is not its data's {key} = "
                f"{short(value)}: " + how.format(key=key),
                key=key,
                argument=name,
            )
    robot = data["robot"]
    for k, v in problem.robot_params.items():
        if k not in robot or not _same(v, robot[k]):
            raise ProblemError(
                f"Problem.robot_params[{k!r}] = {short(v)} is not its data's robot.{k} = "
                f"{short(robot.get(k))}: " + how.format(key=f"robot.{k}"),
                key=f"robot.{k}",
                argument="robot_params",
            )
    if problem._spec is not None and problem.robot != problem._spec.name:
        raise ProblemError(
            f"Problem.robot = {short(problem.robot)} is not the robot it was built for "
            f"({problem._spec.name!r}): " + how.format(key="robot.name"),
            key="robot.name",
            argument="robot",
        )


# -------------------------------------------------------------------------- Problem


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated planning problem. Build it with :func:`load_problem`.

    Equality compares :attr:`data` (the validated content), not :attr:`source`.

    Attributes:
        name: problem name (``name`` key, default: the file stem).
        description: one line for humans.
        source: path of the TOML file, or ``"<dict>"``.
        robot: robot name, a key of ``robots.REGISTRY``.
        robot_params: every parameter of the robot (defaults merged), SI units; read-only.
        path_kind: ``"line"`` or ``"free"`` (the line is not required: free-path NLP only).
        path_start: start pose, shape ``(n_task,)`` [m or rad]; read-only.
        path_end: end pose, shape ``(n_task,)`` [m or rad]; read-only.
        duration: tf [s], in [1e-3, 1e4].
        crossing_time: ts [s], at least 1e-6 tf from 0 and tf, ``"auto"`` (searched by
            the polynomial laws), or None (not fixed: the ``nlp`` method chooses it, the
            polynomial laws refuse to plan).
        crossing_speed: s_d(ts) [1/s] of the normalised path parameter, in [1e-6, 1e3],
            ``"auto"``, or None (not fixed).
        method: ``"polynomial"``, ``"piecewise"``, ``"quintic"`` or ``"nlp"``.
        samples: number of time samples of the planned law, in [11, 100000].
        nlp_objective: ``"effort"``, ``"peak"`` or ``"time"``.
        nlp_path: ``"fixed"`` or ``"free"``.
        nlp_nodes: number of collocation nodes, in [4, 1000].
        nlp_enforce_crossing: whether the NLP must meet the singularity at ts.
        nlp_crossing_point: free path only: the locus point to cross, shape ``(n_task,)``
            [m or rad], or None (a decision variable).
        effort_limit: bound per actuator, shape ``(n_actuators,)`` [N m or N], or None.
        velocity_limit: bound per actuator, shape ``(n_actuators,)`` [rad/s or m/s], or
            None.
        acceleration_limit: bound per actuator, shape ``(n_actuators,)`` [rad/s^2 or
            m/s^2], or None.
        jerk_limit: bound per actuator, shape ``(n_actuators,)`` [rad/s^3 or m/s^3], or
            None.
        data: the validated nested dict (read-only): every section and key, defaults
            filled, unset optional keys as None, arrays as tuples of floats. It is a valid
            ``source`` of :func:`load_problem`.
    """

    name: str
    description: str
    source: str
    robot: str
    robot_params: Mapping[str, Any]
    path_kind: str
    path_start: np.ndarray
    path_end: np.ndarray
    duration: float
    crossing_time: float | str | None
    crossing_speed: float | str | None
    method: str
    samples: int
    nlp_objective: str
    nlp_path: str
    nlp_nodes: int
    nlp_enforce_crossing: bool
    nlp_crossing_point: np.ndarray | None
    effort_limit: np.ndarray | None
    velocity_limit: np.ndarray | None
    acceleration_limit: np.ndarray | None
    jerk_limit: np.ndarray | None
    data: Mapping[str, Any]
    _given: Mapping[str, Any] = field(default_factory=dict, repr=False)
    _spec: RobotSpec | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        _check_fields(self)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Problem):
            return NotImplemented
        return plain(self.data) == plain(other.data)

    __hash__ = None  # type: ignore[assignment]

    def robot_spec(self) -> RobotSpec:
        """Return the :class:`~robots.base.RobotSpec` of :attr:`robot`."""
        return self._spec if self._spec is not None else get_robot(self.robot)

    def dot_keys(self) -> list[str]:
        """Every dot key of this problem, in file order: what ``--set`` and ``--grid`` take.

        Its robot's own keys: a registered robot's parameters (``robot.m2``), a model
        file's tables and inertial parameters (``robot.model``, ``robot.body.link2.mass``)
        or a module's spec parameters; the other sections as for every problem. The
        schema is the one :func:`load_problem` validates against.
        """
        spec, keys = robot_section(plain(self.data["robot"]), None)
        schema = sections(keys, spec.task_names, spec.actuator_names)
        return [dot(section, key) for section, ks in schema.items() for key in ks]

    def with_overrides(self, overrides: Sequence[str] | Mapping[str, Any] | str | None) -> Problem:
        """Return a copy with ``--set`` overrides applied, re-validated.

        The overrides apply to the keys as given in the source (not to the merged
        defaults), so overriding ``robot.name`` re-validates the robot parameters that
        were given against the new robot, and the others take the new robot's defaults.

        Args:
            overrides: as for :func:`load_problem`: ``["KEY=VALUE", ...]`` (see
                :func:`parse_override`), one such string, a mapping dot key -> value
                (values used as they are), or None.

        Returns:
            A new :class:`Problem` with the same :attr:`source`.

        Raises:
            ProblemError: if an override is malformed or the result is invalid.
        """
        return _build(apply_overrides(plain(self._given), overrides), self.source)

    def with_values(self, overrides: Sequence[str] | Mapping[str, Any] | str | None) -> Problem:
        """``load_problem(self.data, overrides)``, fast: what a sweep runs per case.

        The same result (and the same :class:`~crossing.errors.ProblemError`, message and
        data, for a bad value) as :func:`load_problem` on :attr:`data`, but only the
        sections the overrides touch are validated again, against the schema of this
        problem's robot kept from the first call, and the relations between keys are
        checked; the other sections are shared with this problem. Overrides that change
        the robot (``robot.name``, any ``robot.*`` key of a model file's or a module's
        robot, which loads it again) or a top-level key take the whole path.

        Args:
            overrides: as for :func:`load_problem`.

        Returns:
            A new :class:`Problem` whose :attr:`source` is ``"<dict>"``.

        Raises:
            ProblemError: as :func:`load_problem`.
        """
        return _with_values(self, overrides)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle support (a :class:`Problem` goes to Dask workers and other processes).

        A problem of a registered robot is pickled as its fields, the robot by its name
        (looked up again where it is unpickled); one of a model file or module as what
        it was built from, validated again where it is unpickled (the file must be there
        too). An unpickled problem equals, and plans as, the original.
        """
        try:
            by_name = self._spec is not None and get_robot(self.robot) is self._spec
        except ProblemError:  # a model file's robot: not registered by its name
            by_name = False
        if not by_name:
            return (_rebuild, (plain(self._given), self.source))
        state = {f.name: _thaw(getattr(self, f.name)) for f in fields(self)}
        state["_spec"] = None
        return (_restore, (state,))


def _build(raw: dict[str, Any], source: str) -> Problem:
    check_shape(raw)  # override values too
    spec, data = validate(raw, source)
    if data["robot"].get("model") is not None:  # absolute: data stays a valid source
        data["robot"]["model"] = spec.notes["model"]
        if isinstance(data["robot"].get("closures"), str):  # a robot.yaml, the same way
            data["robot"]["closures"] = spec.notes["closures"]
    robot_params = {k: v for k, v in data["robot"].items() if k in spec.defaults}
    if data["robot"].get("model") is not None:
        from crossing.loaders import check_start

        check_start(spec, robot_params, data["path"]["start"])
    return _make(spec, _freeze(data), MappingProxyType(robot_params), _freeze(raw), source)


def _make(
    spec: RobotSpec,
    data: Mapping[str, Any],
    robot_params: Mapping[str, Any],
    given: Mapping[str, Any],
    source: str,
) -> Problem:
    """The :class:`Problem` of validated, frozen ``data``."""
    n_act = len(spec.actuator_names)
    return Problem(
        name=data["name"],
        description=data["description"],
        source=source,
        robot=spec.name,
        robot_params=robot_params,
        path_kind=data["path"]["kind"],
        path_start=_readonly(data["path"]["start"]),
        path_end=_readonly(data["path"]["end"]),
        duration=data["timing"]["duration"],
        crossing_time=data["timing"]["crossing_time"],
        crossing_speed=data["timing"]["crossing_speed"],
        method=data["plan"]["method"],
        samples=data["plan"]["samples"],
        nlp_objective=data["nlp"]["objective"],
        nlp_path=data["nlp"]["path"],
        nlp_nodes=data["nlp"]["nodes"],
        nlp_enforce_crossing=data["nlp"]["enforce_crossing"],
        nlp_crossing_point=(
            None
            if data["nlp"]["crossing_point"] is None
            else _readonly(data["nlp"]["crossing_point"])
        ),
        effort_limit=_limit(data["limits"]["effort"], n_act),
        velocity_limit=_limit(data["limits"]["velocity"], n_act),
        acceleration_limit=_limit(data["limits"]["acceleration"], n_act),
        jerk_limit=_limit(data["limits"]["jerk"], n_act),
        data=data,
        _given=given,
        _spec=spec,
    )


# ------------------------------------------------------------ fast overrides, pickling


_FAST_REFUSED = ("name", "model", "module")
"""``robot.*`` keys that change which robot it is: :meth:`Problem.with_values` takes the
full path for them."""


def _with_values(problem: Problem, overrides: Any) -> Problem:
    """:meth:`Problem.with_values` (see there)."""
    items = override_items(overrides)
    changed: dict[str, dict[str, Any]] = {}
    for key, value in items:
        section, _, name = key.partition(".")
        if (
            section not in SECTIONS
            or not name
            or "." in name
            or (section == "robot" and name in _FAST_REFUSED)
        ):
            return load_problem(problem.data, overrides)  # the whole path, its messages
        changed.setdefault(section, {})[name] = value
    if "name" not in problem.data["robot"]:  # a model file or module
        if "robot" in changed or problem._spec is None:
            return load_problem(problem.data, overrides)  # its robot loaded again
        spec = problem._spec  # the robot section is not touched: its robot stands
    else:
        try:
            spec = problem.robot_spec()  # unpickled: looked up by name
        except ProblemError:  # not registered in this process: the whole path says so
            return load_problem(problem.data, overrides)
    cache = problem.__dict__.get("_fast")
    if cache is None:
        schema = sections(robot_keys(spec), spec.task_names, spec.actuator_names)
        cache = (schema, count_items(problem.data))
        object.__setattr__(problem, "_fast", cache)  # not a field: not compared, not pickled
    schema, base_items = cache
    if not check_changed_shape(problem.data, changed, base_items):  # near the size limit
        return load_problem(problem.data, overrides)
    data = revalidate(problem.data, changed, schema)
    if "path" in changed and problem.data["robot"].get("model") is not None:
        from crossing.loaders import check_start  # as _build: the start from the seed

        check_start(spec, problem.robot_params, data["path"]["start"])
    frozen = {k: (_freeze(v) if k in changed else v) for k, v in data.items()}
    given = {k: v for k, v in problem.data.items()}
    for s, values in changed.items():
        given[s] = _freeze({**plain(problem.data[s]), **values})
    params = problem.robot_params
    if "robot" in changed:
        params = MappingProxyType({k: v for k, v in data["robot"].items() if k in spec.defaults})
    return _make(spec, MappingProxyType(frozen), params, MappingProxyType(given), DICT_SOURCE)


def _thaw(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, tuple) and any(isinstance(v, Mapping) for v in value):
        return tuple(_thaw(v) for v in value)  # task.waypoints: tables in a tuple
    return value


def _restore(state: dict[str, Any]) -> Problem:
    """Unpickle a :class:`Problem` of a registered robot (see :meth:`Problem.__reduce__`)."""
    state["robot_params"] = MappingProxyType(state["robot_params"])
    for name in ("data", "_given"):
        state[name] = _freeze(state[name])
    for value in state.values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return Problem(**state)


def _rebuild(given: dict[str, Any], source: str) -> Problem:
    """Unpickle a :class:`Problem` of a model file or module: validated again."""
    return _build(given, source)


def load_problem(
    source: str | os.PathLike[str] | Mapping[str, Any],
    overrides: Sequence[str] | Mapping[str, Any] | str | None = (),
) -> Problem:
    """Load and validate a planning problem.

    Args:
        source: a registered problem name (``problems.REGISTRY``, e.g.
            ``"five_bar_thesis"``), a path to a TOML file, or a nested dict with the same
            structure as a file (``Problem.data`` is one); its ``robot`` may be a
            ``RobotSpec`` or a built ``ClosedLoopMechanism`` in place of the table.
        overrides: ``["KEY=VALUE", ...]`` as given to ``--set`` (see
            :func:`parse_override`); one ``"KEY=VALUE"`` string alone (one override,
            never split into characters); a mapping dot key -> value (values used as
            they are, ``None`` unsets an optional key); or None (no override). Applied in
            order before validation.

    Returns:
        The validated :class:`Problem`.

    Raises:
        ProblemError: if the source is of another type, not found, too large or
            malformed, or a key is unknown, of the wrong type, of the wrong length or
            outside its bounds. The message is one line and names the key; ``data``
            holds the key, value or source.
    """
    if isinstance(source, Mapping) and not isinstance(source.get("robot", {}), Mapping):
        from crossing.loaders import register_object  # a RobotSpec or ClosedLoopMechanism

        source = {**source, "robot": {"name": register_object(source["robot"])}}
    raw, where = read_source(source)
    return _build(apply_overrides(raw, overrides), where)
