"""Problem.with_values (the fast override path a sweep runs per case) against
load_problem on the problem's data, and pickled problems against the originals."""

from __future__ import annotations

import math
import pickle
from collections.abc import Mapping
from dataclasses import fields
from types import MappingProxyType

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crossing
from crossing.errors import ProblemError
from crossing.problem import Problem, load_problem
from crossing.problem.source import plain

THESIS = "five_bar_thesis"
PAMINSA = "paminsa_thesis"


def _same(a, b, where="") -> None:
    """Equal values of the same types all the way down (tuples stay tuples, mapping
    proxies stay proxies, arrays keep their dtype and read-only flag)."""
    assert type(a) is type(b), (where, type(a), type(b))
    if isinstance(a, Mapping):
        assert list(a) == list(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert np.array_equal(a, b, equal_nan=True), where
        assert a.flags.writeable == b.flags.writeable, where
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, where


def _same_problem(a: Problem, b: Problem) -> None:
    for f in fields(Problem):
        if f.name != "_spec":
            _same(getattr(a, f.name), getattr(b, f.name), f.name)
    sa, sb = a.robot_spec(), b.robot_spec()
    if "model" in a.data["robot"]:  # a model file's robot is loaded again each time
        assert (sa.name, sa.notes, sa.defaults) == (sb.name, sb.notes, sb.defaults)
    else:
        assert sa is sb


def _outcome(fn):
    try:
        return fn(), None
    except ProblemError as e:
        return None, e


def _check(base: Problem, overrides) -> Problem | None:
    """with_values and load_problem(base.data, ...) agree: same problem or same error."""
    slow, slow_err = _outcome(lambda: load_problem(base.data, overrides))
    fast, fast_err = _outcome(lambda: base.with_values(overrides))
    if slow_err is not None:
        assert fast_err is not None, (overrides, str(slow_err))
        assert str(fast_err) == str(slow_err)
        assert fast_err.data == slow_err.data
        return None
    assert fast_err is None, (overrides, str(fast_err))
    _same_problem(fast, slow)
    assert fast == slow
    return fast


@pytest.fixture(scope="module")
def five_bar():
    return load_problem(THESIS, ["plan.samples=41"])


CASES = [
    {"timing.crossing_speed": 0.7},
    {"timing.crossing_speed": 0.7, "robot.m2": 1.5},
    {"robot.m2": 2, "robot.L1": 0.3, "path.end": [-0.1, 0.15]},
    {"limits.effort": [3.0, 4.0], "limits.velocity": 5.0, "nlp.nodes": 12},
    {"timing.crossing_time": None, "timing.crossing_speed": None, "plan.method": "nlp"},
    {"plan.method": "quintic", "nlp.objective": "time"},
    ["timing.duration=3", "timing.crossing_time=1.5", "timing.duration=4"],
    # refused: each with the whole path's message
    {"timing.crossing_speed": "fast"},
    {"timing.crossing_speed": -1.0},
    {"robot.m2": 1e300},
    {"robot.m2": -1.0},
    {"robot.m2": True},
    {"timing.crossing_time": 5.0},
    {"timing.crossing_time": None},
    {"path.end": [0.1, 0.345]},
    {"path.end": [0.1]},
    {"limits.effort": [1.0, 2.0, 3.0]},
    {"timing.nope": 1.0},
    {"robot.nope": 1.0},
    {"plan.method": "magic"},
    {"timing.duration": "x" * 10_001},
    {"path.end": [[[[[[[[[[[[[[[[[[0.1]]]]]]]]]]]]]]]]]]},
    {"path.end": list(range(10_001))},
    {"path.end": [[[[[[[[[[[[[[[[[[0.1]]]]]]]]]]]]]]]]]], "timing.duration": "x" * 10_001},
    {"timing.duration": "x" * 10_001, "path.end": "y" * 10_001, "robot.new": "z" * 10_001},
    {"timing.duration": 0.5, "robot.m2": -1.0, "path.end": "x"},
    # the whole path: another robot, a top-level key, a dotted key, a section alone
    {"robot.name": "paminsa"},
    {"name": "renamed"},
    {"timing.a.b": 1.0},
    {"timing": 1.0},
    ["timing.crossing_speed"],
]


@pytest.mark.parametrize("overrides", CASES, ids=range(len(CASES)))
def test_with_values_is_load_problem_on_the_data(five_bar, overrides):
    _check(five_bar, overrides)


def test_with_values_on_another_robot_and_a_model_file():
    for source in (PAMINSA, "five_bar_mjcf"):
        base = load_problem(source)
        key = next(k for k in base.robot_params if isinstance(base.robot_params[k], float))
        assert _check(base, {f"robot.{key}": 1.5 * base.robot_params[key] + 0.1}) is not None
        assert _check(base, {"timing.duration": 3.0, "timing.crossing_time": 1.5}) is not None
        _check(base, {"timing.crossing_speed": "fast"})


def test_with_values_shares_the_untouched_sections(five_bar):
    p = five_bar.with_values({"timing.crossing_speed": 0.9})
    assert p.data["robot"] is five_bar.data["robot"]
    assert p.robot_params is five_bar.robot_params
    assert p.crossing_speed == 0.9 and five_bar.crossing_speed == 1.0
    assert p.data["path"] is five_bar.data["path"]
    q = five_bar.with_values({"robot.m2": 2.0})
    assert q.robot_params["m2"] == 2.0 and five_bar.robot_params["m2"] == DEFAULT_M2


DEFAULT_M2 = 1.41  # robots/five_bar.py DEFAULTS (the thesis value)

_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.none(),
    st.text(max_size=5),
    st.lists(st.floats(-1.0, 1.0), max_size=3),
)
_SECTION_KEYS = [  # keys every robot has (no [robot] key)
    "timing.duration",
    "timing.crossing_time",
    "timing.crossing_speed",
    "path.start",
    "path.end",
    "plan.samples",
    "nlp.nodes",
    "limits.effort",
]
_KEYS = st.sampled_from(["robot.m2", "robot.L1", "robot.mode_1", *_SECTION_KEYS])


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_KEYS, _VALUES, min_size=1, max_size=3))
def test_with_values_agrees_on_random_values(overrides):
    _check(load_problem(THESIS), overrides)


@pytest.mark.parametrize(
    "source, sets",
    [
        (THESIS, ["plan.samples=41"]),
        (THESIS, ["plan.samples=41", "limits.effort=[3.0, 4.0]", "robot.m2=1.6"]),
        (PAMINSA, ["plan.samples=41"]),
    ],
)
def test_a_pickled_problem_is_the_same_and_plans_the_same(source, sets):
    p = load_problem(source, sets)
    back = pickle.loads(pickle.dumps(p))
    _same_problem(back, p)
    assert isinstance(back.data, MappingProxyType) and back == p
    with pytest.raises(TypeError):
        back.data["timing"]["duration"] = 1.0  # still read-only
    assert not back.path_start.flags.writeable
    a, b = crossing.plan(p), crossing.plan(back)
    assert a.status == b.status and a.found and b.found
    np.testing.assert_array_equal(a.trajectory.t, b.trajectory.t)
    np.testing.assert_array_equal(a.trajectory.tau, b.trajectory.tau)
    # and the unpickled problem takes fast overrides like the original
    fast = back.with_values({"timing.crossing_speed": 0.8})
    _same_problem(fast, p.with_values({"timing.crossing_speed": 0.8}))
    assert fast.data["robot"] is back.data["robot"]  # the fast path: [robot] shared


def test_a_pickled_model_file_problem_is_validated_again():
    p = load_problem("five_bar_mjcf")
    back = pickle.loads(pickle.dumps(p))
    assert back == p and back.source == p.source
    _same_problem(back, p)


MODEL_CASES = [
    {"timing.crossing_speed": 0.8},
    {"timing.duration": 3.0, "timing.crossing_time": 1.5},
    {"plan.method": "piecewise", "plan.samples": 61},
    {"nlp.nodes": 12, "nlp.objective": "time"},
    # refused: the whole path's message
    {"timing.crossing_time": 5.0},
    {"timing.crossing_speed": "fast"},
    {"path.end": [0.1]},
    {"limits.effort": [1.0]},
    {"plan.method": "magic"},
]


@pytest.mark.parametrize("source", ["five_bar_mjcf", "five_bar_urdf", "three_rrr_line"])
def test_with_values_on_model_files_keeps_the_loaded_robot(source):
    """A model file's robot is not loaded again for a case that leaves [robot] alone (6-8
    ms a case before): the same problem, or the same error, as load_problem."""
    base = load_problem(source, ["plan.samples=41"])
    for overrides in MODEL_CASES:
        fast = _check(base, overrides)
        if fast is not None:
            assert fast.data["robot"] is base.data["robot"]  # shared: not loaded again
            assert fast.robot_spec() is base.robot_spec()
    back = pickle.loads(pickle.dumps(base))  # as on a Dask worker
    assert back.with_values({"timing.crossing_speed": 0.8}).data["robot"] is back.data["robot"]
    body = next(k for k in base.robot_params if k.startswith("body.") and k.endswith(".mass"))
    changed = _check(base, {f"robot.{body}": 2.0 * base.robot_params[body]})
    assert changed.robot_params[body] == 2.0 * base.robot_params[body]  # loaded again


@pytest.mark.parametrize("source", [THESIS, PAMINSA, "five_bar_mjcf", "three_rrr_line"])
def test_dot_keys_are_the_keys_a_problem_takes(source):
    """Every key of dot_keys() takes its own value back (load_problem on the data), and a
    key of another robot is not among them."""
    base = load_problem(source)
    keys = base.dot_keys()
    assert len(keys) == len(set(keys))
    for k in keys:
        section, _, name = k.partition(".")
        value = base.data[section].get(name) if name else base.data[k]
        if value is None:
            continue
        assert load_problem(base.data, {k: plain(value)}) == base, k
    if "robot.model" in keys:  # a model file: its bodies, not a registered robot's masses
        assert any(k.startswith("robot.body.") and k.endswith(".mass") for k in keys)
        assert "robot.m2" not in keys and "robot.name" not in keys
    else:
        assert "robot.name" in keys and "robot.model" not in keys


_MODEL_KEYS = st.sampled_from(_SECTION_KEYS)  # [robot] untouched: the loaded robot stands


@pytest.fixture(scope="module")
def rrr_model():
    return load_problem("three_rrr_line", ["plan.samples=41"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=st.dictionaries(_MODEL_KEYS, _VALUES, min_size=1, max_size=3))
def test_with_values_on_a_model_file_agrees_on_random_values(rrr_model, overrides):
    _check(rrr_model, overrides)
