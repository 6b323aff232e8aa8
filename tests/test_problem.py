"""Tests of crossing.problem (problem files, --set overrides) and the problems registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import problems
import robots
from crossing.errors import ProblemError
from crossing.problem import Problem, load_problem, parse_override, valid_keys
from robots.base import RobotSpec
from robots.five_bar import DEFAULTS

THESIS = "five_bar_thesis"


def _error(source, overrides=()) -> str:
    """Load expecting a ProblemError; return its message (checked to be one line)."""
    with pytest.raises(ProblemError) as info:
        load_problem(source, overrides)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message, message
    assert message.strip()
    return message


@pytest.fixture
def fake_robot(monkeypatch) -> RobotSpec:
    """A second robot with 3 task coordinates, 3 actuators and a list parameter."""
    spec = RobotSpec(
        name="fake3",
        description="test robot",
        task_names=("x", "y", "phi"),
        actuator_names=("q1", "q2", "q3"),
        defaults={"k": 1.0, "offsets": [0.0, 0.5], "n": 2},
        units={"k": "N/m", "offsets": "m", "n": "-"},
        build=lambda params: None,
    )
    monkeypatch.setitem(robots.REGISTRY, spec.name, spec)
    return spec


def _fake_dict(**robot) -> dict:
    return {
        "robot": {"name": "fake3", **robot},
        "path": {"start": [0, 0, 0], "end": [1, 1, 1]},
        "timing": {"duration": 1},
    }


# ------------------------------------------------------------------ registry / loading


def test_registry_holds_every_toml_of_the_package():
    folder = Path(problems.__file__).parent
    assert problems.REGISTRY == {p.stem: p for p in folder.glob("*.toml")}
    assert problems.list_problems() == sorted(problems.REGISTRY)
    assert THESIS in problems.REGISTRY
    assert problems.problem_path(THESIS) == folder / f"{THESIS}.toml"


def test_problem_path_unknown_lists_problems():
    with pytest.raises(ProblemError, match=THESIS):
        problems.problem_path("nope")


@pytest.mark.parametrize("name", sorted(problems.REGISTRY))
def test_every_registered_problem_loads(name):
    p = load_problem(name)
    spec = p.robot_spec()
    # a model-file robot (robot.model) is not registered: it is its file
    assert (p.robot in robots.REGISTRY or p.data["robot"].get("model")) and spec.name == p.robot
    assert p.path_start.shape == p.path_end.shape == (len(spec.task_names),)
    assert set(p.robot_params) == set(spec.defaults)
    assert p.source == str(problems.REGISTRY[name])
    # data is a valid source and gives the same problem back
    assert load_problem(p.data) == p


def test_thesis_values():
    p = load_problem(THESIS)
    assert p.name == THESIS
    assert "5R" in p.description
    assert p.robot == "five_bar"
    assert dict(p.robot_params) == DEFAULTS
    assert p.path_kind == "line"
    np.testing.assert_array_equal(p.path_start, [0.1, 0.345])
    np.testing.assert_array_equal(p.path_end, [-0.1, 0.145])
    assert (p.duration, p.crossing_time, p.crossing_speed) == (2.0, 1.0, 1.0)
    assert (p.method, p.samples) == ("polynomial", 401)
    assert (p.nlp_objective, p.nlp_path, p.nlp_nodes, p.nlp_enforce_crossing) == (
        "effort",
        "fixed",
        40,
        True,
    )
    assert p.effort_limit is None and p.velocity_limit is None
    assert p.data["timing"]["crossing_time"] == 1.0
    assert p.data["limits"]["effort"] is None


def test_load_by_path_str_and_pathlike():
    path = problems.REGISTRY[THESIS]
    by_name = load_problem(THESIS)
    for source in (path, str(path)):
        p = load_problem(source)
        assert p == by_name
        assert p.source == str(path)


def test_name_defaults_to_file_stem(tmp_path):
    text = problems.REGISTRY[THESIS].read_text().replace('name = "five_bar_thesis"\n', "")
    f = tmp_path / "my_case.toml"
    f.write_text(text)
    assert load_problem(f).name == "my_case"


def test_dict_source_minimal_takes_defaults():
    p = load_problem(
        {"robot": {"name": "five_bar"}, "path": {"start": [0, 0.3], "end": [0, 0.2]},
         "timing": {"duration": 3}}
    )  # fmt: skip
    assert p.source == "<dict>"
    assert p.duration == 3.0 and isinstance(p.duration, float)
    assert p.crossing_time is None and p.crossing_speed is None
    assert p.method == "polynomial" and p.samples == 401
    assert p.path_start.dtype == float


def test_problem_is_read_only():
    p = load_problem(THESIS)
    with pytest.raises(ValueError):
        p.path_start[0] = 1.0
    with pytest.raises(TypeError):
        p.robot_params["m1"] = 1.0  # type: ignore[index]


# --------------------------------------------------------------------------- overrides

OVERRIDES = [
    ("name=other", "name", "other"),
    ('description="a b c"', "description", "a b c"),
    ("description=plain", "description", "plain"),
    ("robot.name=five_bar", "robot", "five_bar"),
    ("path.kind=line", "path_kind", "line"),
    ("timing.duration=4", "duration", 4.0),
    ("timing.crossing_time=0.5", "crossing_time", 0.5),
    ("timing.crossing_speed=2", "crossing_speed", 2.0),
    ("plan.method=quintic", "method", "quintic"),
    ("plan.method=piecewise", "method", "piecewise"),
    ('plan.method="nlp"', "method", "nlp"),
    ("plan.samples=11", "samples", 11),
    ("nlp.objective=time", "nlp_objective", "time"),
    ("nlp.objective=peak", "nlp_objective", "peak"),
    ("nlp.path=free", "nlp_path", "free"),
    ("nlp.nodes=4", "nlp_nodes", 4),
    ("nlp.enforce_crossing=false", "nlp_enforce_crossing", False),
]


@pytest.mark.parametrize(("text", "attr", "expected"), OVERRIDES)
def test_override_by_string(text, attr, expected):
    p = load_problem(THESIS, [text])
    assert getattr(p, attr) == expected
    assert type(getattr(p, attr)) is type(expected)


@pytest.mark.parametrize(("text", "attr", "expected"), OVERRIDES)
def test_override_by_mapping(text, attr, expected):
    key = text.split("=")[0]
    p = load_problem(THESIS, {key: expected})
    assert getattr(p, attr) == expected


@pytest.mark.parametrize("param", sorted(DEFAULTS))
def test_override_every_robot_param(param):
    default = DEFAULTS[param]
    new = -default if isinstance(default, int) else default + 1
    p = load_problem(THESIS, [f"robot.{param}={new}"])
    assert p.robot_params[param] == new
    assert type(p.robot_params[param]) is type(default)
    assert load_problem(THESIS, {f"robot.{param}": new}).robot_params[param] == new
    others = {k: v for k, v in p.robot_params.items() if k != param}
    assert others == {k: v for k, v in DEFAULTS.items() if k != param}


def test_float_param_accepts_int_and_stores_float():
    p = load_problem(THESIS, ["robot.m1=3"])
    assert p.robot_params["m1"] == 3.0 and isinstance(p.robot_params["m1"], float)


def test_override_path_arrays():
    p = load_problem(THESIS, ["path.start=[0, 0.3]", "path.end = [0.05, 0.2]"])
    np.testing.assert_array_equal(p.path_start, [0.0, 0.3])
    np.testing.assert_array_equal(p.path_end, [0.05, 0.2])
    q = load_problem(THESIS, {"path.start": np.array([0.0, 0.3]), "path.end": (0.05, 0.2)})
    assert q == p


@pytest.mark.parametrize(
    ("value", "expected"),
    [("5", [5.0, 5.0]), ("2.5", [2.5, 2.5]), ("[1, 2.5]", [1.0, 2.5]), ("none", None)],
)
@pytest.mark.parametrize("key", ["effort", "velocity"])
def test_override_limits_broadcast(key, value, expected):
    p = load_problem(THESIS, [f"limits.{key}={value}"])
    got = getattr(p, f"{key}_limit")
    if expected is None:
        assert got is None
    else:
        assert got.shape == (2,) and got.dtype == float
        np.testing.assert_array_equal(got, expected)


def test_unset_crossing_with_none():
    p = load_problem(THESIS, ["timing.crossing_time=none", "timing.crossing_speed=None"])
    assert p.crossing_time is None and p.crossing_speed is None
    q = load_problem(THESIS, {"timing.crossing_time": None, "timing.crossing_speed": None})
    assert q == p


def test_later_override_wins():
    assert load_problem(THESIS, ["plan.samples=20", "plan.samples=30"]).samples == 30


def test_single_string_override_is_one_override():
    assert load_problem(THESIS, "plan.samples=20").samples == 20


def test_with_overrides_matches_load_and_leaves_original():
    p = load_problem(THESIS)
    q = p.with_overrides(["timing.duration=3", "robot.m1=2"])
    assert q == load_problem(THESIS, ["timing.duration=3", "robot.m1=2"])
    assert q.source == p.source
    assert p.duration == 2.0 and p.robot_params["m1"] == 2.81
    r = q.with_overrides({"plan.method": "nlp"})  # accumulates
    assert (r.method, r.duration, r.robot_params["m1"]) == ("nlp", 3.0, 2.0)


def test_override_robot_name_revalidates_params(fake_robot):
    base = load_problem(THESIS, ["robot.m1=2"])
    # a five-bar parameter given in the problem is unknown for the new robot
    msg = _error(THESIS, ["robot.m1=2", "robot.name=fake3"])
    assert "unknown key 'robot.m1'" in msg and "robot.k" in msg
    with pytest.raises(ProblemError, match="unknown key 'robot.m1'"):
        base.with_overrides(["robot.name=fake3"])
    # defaults merged from the old robot are not carried over; path re-validates too
    with pytest.raises(ProblemError, match=r"path\.start must have 3 numbers \(x, y, phi\)"):
        load_problem(THESIS).with_overrides(["robot.name=fake3"])
    p = load_problem(THESIS).with_overrides(
        ["robot.name=fake3", "path.start=[0, 0, 0]", "path.end=[1, 0, 0]", "limits.effort=2"]
    )
    assert p.robot == "fake3" and dict(p.robot_params) == {"k": 1.0, "offsets": (0.0, 0.5), "n": 2}
    np.testing.assert_array_equal(p.effort_limit, [2.0, 2.0, 2.0])


def test_list_robot_param(fake_robot):
    p = load_problem(_fake_dict(), ["robot.offsets=[1, 2.5]"])
    assert p.robot_params["offsets"] == (1.0, 2.5)
    msg = _error(_fake_dict(), ["robot.offsets=[1, 2, 3]"])
    assert "robot.offsets must have 2 numbers" in msg and "got 3" in msg
    assert "robot.offsets" in _error(_fake_dict(), ["robot.offsets=1"])
    assert "robot.offsets" in _error(_fake_dict(), ['robot.offsets=[1, "a"]'])
    assert "robot.n must be an integer" in _error(_fake_dict(), ["robot.n=2.0"])
    assert load_problem(_fake_dict(n=5)).robot_params["n"] == 5


# ------------------------------------------------------------------------ parse_override


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("timing.duration=2", ("timing.duration", 2)),
        ("timing.duration=2.5", ("timing.duration", 2.5)),
        ("timing.duration=-1e-3", ("timing.duration", -1e-3)),
        ("path.start=[0.1, -0.2]", ("path.start", [0.1, -0.2])),
        ('nlp.objective="peak"', ("nlp.objective", "peak")),
        ("nlp.objective='peak'", ("nlp.objective", "peak")),
        ("nlp.objective=time", ("nlp.objective", "time")),
        ("nlp.enforce_crossing=true", ("nlp.enforce_crossing", True)),
        ("  plan.samples =  31 ", ("plan.samples", 31)),
        ("description=a=b", ("description", "a=b")),
        ("description=two words", ("description", "two words")),
        ("timing.duration=", ("timing.duration", "")),
        ("timing.duration=1\nx = 2", ("timing.duration", "1\nx = 2")),
    ],
)
def test_parse_override(text, expected):
    assert parse_override(text) == expected


def test_parse_override_nan_is_float():
    key, value = parse_override("timing.duration=nan")
    assert key == "timing.duration" and np.isnan(value)


@pytest.mark.parametrize("text", ["timing.duration", "=3", "  = 3"])
def test_parse_override_malformed(text):
    with pytest.raises(ProblemError) as info:
        parse_override(text)
    assert "KEY=VALUE" in str(info.value) and "\n" not in str(info.value)


# ------------------------------------------------------------------------------ errors

ERRORS = [
    # unknown keys
    (
        ["timing.durration=3"],
        "unknown key 'timing.durration'; valid keys in [timing]: "
        "timing.duration, timing.crossing_time, timing.crossing_speed",
    ),
    (["robot.mass=3"], "robot.mass"),
    (["plan.solver=x"], "plan.method"),
    (["nlp.node=3"], "nlp.nodes"),
    (["limits.torque=3"], "limits.effort"),
    (["path.begin=[0, 0]"], "path.start"),
    (["nmae=x"], "unknown key 'nmae'"),
    (["foo.bar=1"], "foo.bar"),
    (["timing.duration.x=1"], "timing.duration.x"),
    (["timing=3"], "[timing]"),
    # wrong types
    (["timing.duration=abc"], "timing.duration must be a number [s], got 'abc'"),
    (["timing.duration=[1, 2]"], "timing.duration must be a number"),
    (["timing.duration=true"], "timing.duration must be a number"),
    (["timing.crossing_time=soon"], "timing.crossing_time must be a number"),
    (["timing.crossing_speed=fast"], "timing.crossing_speed must be a number"),
    (["robot.m1=heavy"], "robot.m1 must be a number [kg]"),
    (["robot.mode_1=1.0"], "robot.mode_1 must be an integer"),
    (["robot.mode_1=true"], "robot.mode_1 must be an integer"),
    (["robot.mode_1=2"], "robot.mode_1 must be +1 or -1"),
    (["plan.samples=40.0"], "plan.samples must be an integer"),
    (["nlp.nodes=many"], "nlp.nodes must be an integer"),
    (["nlp.enforce_crossing=1"], "nlp.enforce_crossing must be true or false"),
    (["nlp.enforce_crossing=yes"], "nlp.enforce_crossing must be true or false"),
    (["name=3"], "name must be a string"),
    (["name="], "name must be a non-empty string"),
    (["description=[1]"], "description must be a string"),
    (["path.start=0.1"], "path.start must be an array of 2 numbers (x, y)"),
    (['path.end=[0.1, "y"]'], "path.end must be an array"),
    (["limits.effort=strong"], "limits.effort must be"),
    (["robot.name=3"], "robot.name must be a string"),
    # wrong lengths
    (["path.start=[1, 2, 3]"], "path.start must have 2 numbers (x, y), got 3"),
    (["path.end=[1]"], "path.end must have 2 numbers (x, y), got 1"),
    (["limits.effort=[1, 2, 3]"], "limits.effort must have 2 numbers (q1, q2), got 3"),
    (["limits.velocity=[]"], "limits.velocity must have 2 numbers (q1, q2), got 0"),
    # out of range
    (["timing.duration=0"], "timing.duration must be > 0"),
    (["timing.duration=-2"], "timing.duration must be > 0"),
    (["timing.crossing_time=0"], "timing.crossing_time must be in (0, timing.duration)"),
    (["timing.crossing_time=2"], "timing.crossing_time must be in (0, timing.duration)"),
    (["timing.crossing_time=-1"], "timing.crossing_time"),
    (["timing.duration=0.5"], "timing.crossing_time must be in (0, timing.duration) = (0, 0.5)"),
    (["timing.crossing_time=none"], "timing.crossing_speed is set but timing.crossing_time"),
    (["plan.samples=10"], "plan.samples must be >= 11, got 10"),
    (["nlp.nodes=3"], "nlp.nodes must be >= 4, got 3"),
    (["limits.effort=0"], "limits.effort must be > 0"),
    (["limits.effort=-1"], "limits.effort must be > 0"),
    (["limits.velocity=[1, 0]"], "limits.velocity must be > 0"),
    (["path.end=[0.1, 0.345]"], "path.end equals path.start"),
    # unknown robot / choices
    (["robot.name=six_bar"], "robot.name: unknown robot 'six_bar'; known robots: five_bar"),
    (["plan.method=magic"], "plan.method must be one of polynomial, piecewise, quintic, nlp"),
    (["nlp.objective=speed"], "nlp.objective must be one of effort, peak, time"),
    (["nlp.path=curvy"], "nlp.path must be one of fixed, free"),
    (["path.kind=circle"], "path.kind must be one of line"),
    # non-finite
    (["timing.duration=nan"], "timing.duration must be a finite number"),
    (["timing.duration=inf"], "timing.duration must be a finite number"),
    (["timing.crossing_speed=-inf"], "timing.crossing_speed must be a finite number"),
    (["timing.crossing_speed=0"], "efforts are unbounded"),
    (["timing.crossing_speed=-1"], "timing.crossing_speed must be > 0"),
    (["robot.m1=nan"], "robot.m1 must be a finite number"),
    (["path.start=[nan, 0]"], "path.start must be a finite number"),
    (["limits.effort=inf"], "limits.effort must be a finite number"),
    # malformed override
    (["timing.duration"], "has no '='"),
]


@pytest.mark.parametrize(("overrides", "expected"), ERRORS)
def test_errors_by_override(overrides, expected):
    assert expected in _error(THESIS, overrides)


def test_mapping_override_types_are_checked():
    assert "timing.duration must be a number" in _error(THESIS, {"timing.duration": "2"})
    assert "timing.duration must be a number" in _error(THESIS, {"timing.duration": None})
    assert "unknown key 'plan.x'" in _error(THESIS, {"plan.x": 1})
    assert "plan.samples must be an integer" in _error(THESIS, {"plan.samples": 40.0})


def _thesis_dict() -> dict:
    return {
        "robot": {"name": "five_bar"},
        "path": {"start": [0.1, 0.345], "end": [-0.1, 0.145]},
        "timing": {"duration": 2.0, "crossing_time": 1.0},
    }


@pytest.mark.parametrize(
    ("remove", "key"),
    [("robot", "robot.name"), ("path", "path.start"), ("timing", "timing.duration")],
)
def test_missing_required_key(remove, key):
    d = _thesis_dict()
    d[remove].pop(key.split(".")[1])
    msg = _error(d)
    assert f"missing required key '{key}'" in msg


def test_missing_section_names_required_key():
    d = _thesis_dict()
    del d["path"]
    assert "path.start" in _error(d)


def test_section_not_a_table():
    d = _thesis_dict()
    d["plan"] = "nlp"
    assert "[plan]" in _error(d)
    assert "[plan]" in _error(d, ["plan.method=nlp"])


def test_unknown_top_level_key_in_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(problems.REGISTRY[THESIS].read_text() + '\n[solver]\nname = "x"\n')
    msg = _error(f)
    assert "unknown key 'solver'" in msg and "[timing]" in msg


def test_malformed_toml(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text('name = "x"\n[timing]\nduration = = 2\n')
    msg = _error(f)
    assert str(f) in msg and "line 3" in msg and "malformed TOML" in msg


def test_not_utf8_file(tmp_path):
    f = tmp_path / "latin.toml"
    f.write_bytes('description = "caf\u00e9"\n'.encode("latin-1"))
    assert "malformed TOML" in _error(f)


def test_unknown_source_lists_registered_problems(tmp_path):
    msg = _error("no_such_problem")
    assert "no_such_problem" in msg and "registered problems" in msg and THESIS in msg
    assert "no_such_problem.toml" in _error(str(tmp_path / "no_such_problem.toml"))
    assert "directory" in _error(tmp_path)


def test_bad_source_type():
    assert "source" in _error(3)  # type: ignore[arg-type]


def test_bad_overrides_type():
    assert "overrides" in _error(THESIS, 3)  # type: ignore[arg-type]


# -------------------------------------------------------------------------- valid_keys


def test_valid_keys_five_bar():
    lines = valid_keys("five_bar")
    keys = [line.split(":")[0] for line in lines]
    assert len(keys) == len(set(keys))
    assert keys[:3] == ["name", "description", "robot.name"]
    assert {f"robot.{k}" for k in DEFAULTS} <= set(keys)
    assert {
        "path.kind", "path.start", "path.end", "timing.duration", "timing.crossing_time",
        "timing.crossing_speed", "plan.method", "plan.samples", "nlp.objective", "nlp.path",
        "nlp.nodes", "nlp.enforce_crossing", "nlp.crossing_point", "limits.effort",
        "limits.velocity",
    } <= set(keys)  # fmt: skip
    assert len(keys) == 2 + 1 + len(DEFAULTS) + 3 + 3 + 2 + 5 + 2
    by_key = dict(line.split(": ", 1) for line in lines)
    assert "[s]" in by_key["timing.duration"] and "required" in by_key["timing.duration"]
    assert "[kg]" in by_key["robot.m1"] and "2.81" in by_key["robot.m1"]
    assert "(x, y)" in by_key["path.start"]


def test_valid_keys_follow_the_robot(fake_robot):
    keys = [line.split(":")[0] for line in valid_keys("fake3")]
    assert {"robot.k", "robot.offsets", "robot.n"} <= set(keys)
    assert "robot.m1" not in keys


def test_every_valid_key_is_overridable():
    p = load_problem(THESIS)
    for line in valid_keys("five_bar"):
        key = line.split(":")[0]
        section, _, name = key.rpartition(".")
        value = p.data[section][name] if section else p.data[name]
        if value is None:
            continue
        assert load_problem(THESIS, {key: value}) == p, key


def test_valid_keys_unknown_robot():
    with pytest.raises(ProblemError, match="five_bar"):
        valid_keys("six_bar")


def test_problem_equality_is_by_content():
    assert load_problem(THESIS) == load_problem(THESIS)
    assert load_problem(THESIS) != load_problem(THESIS, ["plan.samples=12"])
    assert isinstance(load_problem(THESIS), Problem)
