"""Property-based tests over problem overrides (hypothesis): misuse never escapes as
anything but a library error, and what the schema accepts plans without a NaN.

1. Random keys (valid and invalid) get random values (huge, tiny, negative, NaN strings,
   400-digit integers, nested arrays, strings, booleans, and values near the valid ones)
   through ``load_problem``, as ``--set`` texts or as a mapping.
2. Problems at the edges of the schema (every timing key at once, a few robot
   parameters, limits, every method), which mostly load, go through ``crossing.plan``
   with a small sample grid and few NLP nodes.

Asserted: only :class:`~crossing.errors.CrossingError` subclasses escape
``load_problem`` and ``plan``, with a one-line message and non-empty ``data``; a found
solution's trajectory holds no NaN or infinity and its message is one line.

Derandomized (the same examples on every run) and small enough for CI.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crossing
from crossing.errors import CrossingError
from crossing.problem import load_problem, valid_keys

THESIS = "five_bar_thesis"
BASE = load_problem(THESIS)
VALID_KEYS = [line.split(":")[0] for line in valid_keys("five_bar")]
INVALID_KEYS = [
    "timing.durration",
    "robot.mass",
    "robot.m1.x",
    "a.b.c",
    "",
    ".",
    "robot.",
    "timing",
    "foo",
    "limits.torque",
]
CHOICES = {
    "plan.method": ["polynomial", "piecewise", "quintic", "nlp"],
    "nlp.objective": ["effort", "peak", "time"],
    "nlp.path": ["fixed", "free"],
    "path.kind": ["line", "circle"],
    "robot.name": ["five_bar", "paminsa", "six_bar"],
}
NEAR_DEFAULT = {  # keys whose default is none: a typical value to vary
    "timing.crossing_time": 1.0,
    "timing.crossing_speed": 1.0,
    "limits.effort": 1.0,
    "limits.velocity": 3.0,
    "nlp.crossing_point": (0.0, 0.245),
}
FACTORS = [0.0, -1.0, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 1.0, 2.0, 1e3, 1e9, 1e300]
WILD_NUMBERS = [1e300, -1e300, 1e-300, 5e-324, 0.0, -0.0, 10**400, -(10**400), 2**63, 1e308]
WILD_TEXT = ["nan", "NaN", "inf", "-inf", "none", "null", "1e400", "", "[", "[[1]]", '"x"']


def _default(key: str):
    section, _, name = key.rpartition(".")
    value = BASE.data[section][name] if section else BASE.data[name]
    return NEAR_DEFAULT.get(key) if value is None else value


@st.composite
def near_valid(draw, key: str):
    """A value of the key's type near its default (many of these load)."""
    if key in CHOICES:
        return draw(st.sampled_from(CHOICES[key]))
    default = _default(key)
    if isinstance(default, bool):
        return draw(st.booleans())
    if isinstance(default, int):
        return draw(st.sampled_from([default, -default, default + 1, 4, 5, 11, 12, 21]))
    if isinstance(default, float):
        return default * draw(st.sampled_from(FACTORS))
    if isinstance(default, tuple):
        return [x * draw(st.sampled_from([1.0, 1.0, 0.99, 1.01, 0.0, -1.0, 1e3])) for x in default]
    return draw(st.text(max_size=8))


def _nested(depth: int) -> list:
    value: list = [1.0]
    for _ in range(depth - 1):
        value = [value]
    return value


WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(WILD_NUMBERS),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.sampled_from(WILD_TEXT),
    st.text(max_size=12),
    st.booleans(),
    st.none(),
    st.lists(st.one_of(st.floats(), st.integers(), st.text(max_size=3)), max_size=4),
    st.integers(min_value=2, max_value=40).map(_nested),
)


@st.composite
def override(draw):
    """``(key, value)``: mostly valid keys, values near valid or wild."""
    key = draw(
        st.sampled_from(VALID_KEYS) if draw(st.integers(0, 9)) else st.sampled_from(INVALID_KEYS)
    )
    known = key in VALID_KEYS and key not in ("name", "description")
    value = draw(near_valid(key)) if known and draw(st.integers(0, 2)) else draw(WILD)
    return key, value


def _text(value) -> str:
    """``value`` as a ``--set`` VALUE text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    if value is None:
        return "none"
    return str(value)


def _check_error(exc: CrossingError) -> None:
    message = str(exc)
    assert message.strip() and "\n" not in message and "\r" not in message, repr(message)
    assert exc.data, f"{type(exc).__name__} without data: {message}"


def _check_finite(solution) -> None:
    assert "\n" not in solution.message, solution.message
    traj = solution.trajectory
    if not solution.found or traj is None:
        return
    fields = (
        {f.name: getattr(traj, f.name) for f in dataclasses.fields(traj)}
        if dataclasses.is_dataclass(traj)
        else vars(traj)
    )
    for name, value in fields.items():
        if isinstance(value, np.ndarray) and value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), f"non-finite {name} in a found trajectory"


SETTINGS = {
    "deadline": None,
    "derandomize": True,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}


@settings(max_examples=200, **SETTINGS)
@given(
    items=st.lists(override(), min_size=1, max_size=4),
    as_text=st.booleans(),
    source=st.sampled_from([THESIS, "paminsa_thesis"]),
)
def test_any_override_loads_or_is_refused_cleanly(items, as_text, source):
    overrides = [f"{k}={_text(v)}" for k, v in items] if as_text else dict(items)
    try:
        load_problem(source, overrides)
    except CrossingError as exc:
        _check_error(exc)


def _edges(key: str) -> list:
    """The accepted extremes of a number key and a few values near its default."""
    from crossing.problem.robot import robot_keys
    from crossing.problem.schema import sections

    spec = BASE.robot_spec()
    schema = sections(robot_keys(spec), spec.task_names, spec.actuator_names)
    section, _, name = key.rpartition(".")
    k = schema[section][name]
    low, high = k.bounds
    low = max(low, 1e-300) if k.positive else low
    default = _default(key)
    return [low, high, default, 2.0 * default, 0.5 * default]


ROBOT_NUMBERS = [k for k, v in BASE.robot_params.items() if isinstance(v, float)]


@st.composite
def edge_problem(draw):
    """Overrides setting every timing key (consistently) and a few other keys to edges."""
    tf = draw(st.sampled_from(_edges("timing.duration")))
    ratio = draw(st.sampled_from([1e-3, 0.5, 0.999, BASE.crossing_time / BASE.duration]))
    items: dict = {
        "plan.method": draw(st.sampled_from(CHOICES["plan.method"])),
        "timing.duration": tf,
        "timing.crossing_time": tf * ratio,
        "timing.crossing_speed": draw(st.sampled_from(_edges("timing.crossing_speed"))),
        "nlp.objective": draw(st.sampled_from(CHOICES["nlp.objective"])),
        "nlp.enforce_crossing": draw(st.booleans()),
    }
    for name in draw(st.lists(st.sampled_from(ROBOT_NUMBERS), max_size=5, unique=True)):
        items[f"robot.{name}"] = draw(st.sampled_from(_edges(f"robot.{name}")))
    for key in ("limits.effort", "limits.velocity"):
        items[key] = draw(st.sampled_from([None, *_edges(key)]))
    return items


@pytest.mark.filterwarnings("ignore")  # warnings are not the contract here; errors are
@settings(max_examples=40, **SETTINGS)
@given(overrides=edge_problem())
def test_what_the_schema_accepts_plans_cleanly(overrides):
    # small enough for CI: few samples, few NLP nodes, the fixed path's solver cache
    small = {"plan.samples": 21, "nlp.nodes": 6, "nlp.path": "fixed"}
    try:
        problem = load_problem(THESIS, {**overrides, **small})
        solution = crossing.plan(problem)
    except CrossingError as exc:
        _check_error(exc)
        return
    _check_finite(solution)
