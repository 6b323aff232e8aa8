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
    assert info.value.data, message  # the offending data travels with the error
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
    (["timing.crossing_time=none"], "timing.crossing_time = none, but timing.crossing_speed"),
    (["timing.crossing_time=none"], "polynomial, piecewise and the fixed-time NLP need timing"),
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
        "timing.crossing_speed", "plan.method", "plan.samples", "plan.payload", "nlp.objective",
        "nlp.path",
        "nlp.nodes", "nlp.enforce_crossing", "nlp.crossing_point", "nlp.effort_weights",
        "limits.effort",
        "limits.velocity", "limits.acceleration", "limits.jerk",
    } <= set(keys)  # fmt: skip
    assert "timing.auto_objective" in keys
    assert len(keys) == 2 + 1 + len(DEFAULTS) + 3 + 4 + 3 + 6 + 4 + 2
    assert {"task.waypoints", "task.payload_key"} <= set(keys)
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


# ------------------------------------------------------------------- physical bounds

HUGE_INT = 10**400  # a 1 followed by 400 zeros: no float holds it


def _keys_of_kind(robot: str, prefix: str) -> list[str]:
    return [
        line.split(":")[0]
        for line in valid_keys(robot)
        if line.split(": ", 1)[1].startswith(prefix)
    ]


NUMBER_KEYS = _keys_of_kind("five_bar", "a number [") + _keys_of_kind("five_bar", "a number (")
VECTOR_KEYS = _keys_of_kind("five_bar", "an array of")


def test_number_keys_found():
    # the helper sees every kind of number key (guards the parametrisations below)
    assert {"timing.duration", "robot.m1", "limits.effort"} <= set(NUMBER_KEYS)
    assert {"path.start", "path.end", "nlp.crossing_point"} <= set(VECTOR_KEYS)


def _toml_with(key: str, text: str) -> str:
    """A small five-bar problem file in which ``key = text``."""
    section, name = key.split(".")
    tables = {
        "robot": ['name = "five_bar"'],
        "path": ["start = [0.1, 0.345]", "end = [-0.1, 0.145]"],
        "timing": ["duration = 2.0", "crossing_time = 1.0"],
    }
    lines = [ln for ln in tables.setdefault(section, []) if not ln.startswith(f"{name} =")]
    tables[section] = [*lines, f"{name} = {text}"]
    return "\n".join(f"[{sec}]\n" + "\n".join(body) + "\n" for sec, body in tables.items())


def test_toml_with_helper_writes_a_valid_problem(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(_toml_with("robot.m1", "3.5"))
    assert load_problem(f).robot_params["m1"] == 3.5


@pytest.mark.parametrize("key", NUMBER_KEYS + VECTOR_KEYS)
@pytest.mark.parametrize("form", ["text", "mapping", "file"])
def test_400_digit_integer_refused_for_every_number_key(key, form, tmp_path):
    value = [HUGE_INT, 0] if key in VECTOR_KEYS else HUGE_INT
    text = f"[{HUGE_INT}, 0]" if key in VECTOR_KEYS else str(HUGE_INT)
    if form == "text":
        msg = _error(THESIS, [f"{key}={text}"])
    elif form == "mapping":
        msg = _error(THESIS, {key: value})
    else:
        f = tmp_path / "p.toml"
        f.write_text(_toml_with(key, text))
        msg = _error(f)
    assert msg.startswith(f"{key} must be ") and "401 digits" in msg and len(msg) < 400, msg


BOUND_CASES = [
    # (problem, override, the bound the message and valid_keys state, unit)
    (THESIS, "timing.duration=1e300", "> 0, in [0.001, 10000]", "s"),
    (THESIS, "timing.duration=1e-300", "> 0, in [0.001, 10000]", "s"),
    (THESIS, "timing.crossing_speed=1e300", "> 0, in [1e-06, 1000]", "1/s"),
    (THESIS, "timing.crossing_speed=1e-300", "> 0, in [1e-06, 1000]", "1/s"),
    (THESIS, "robot.m1=1e300", "in [0, 10000]", "kg"),
    (THESIS, "robot.m1=-1", "in [0, 10000]", "kg"),
    (THESIS, "robot.I1=1e300", "in [0, 10000]", "kg m^2"),
    (THESIS, "robot.L1=1e300", "in [-100, 100]", "m"),
    (THESIS, "robot.gravity=1e300", "in [-1000, 1000]", "m/s^2"),
    (THESIS, "robot.r1=1e300", "in [-1000, 1000]", "-"),
    ("paminsa_thesis", "robot.L_B2=1e300", "in [-100, 100]", "m"),
    ("paminsa_thesis", "robot.L_B10=1e300", "in [-100, 100]", "m"),
    ("paminsa_thesis", "robot.fold_max=1e300", "in [-6.28319, 6.28319]", "rad"),
    ("paminsa_thesis", "robot.m_cw=1e300", "in [0, 10000]", "kg"),
    (THESIS, "path.start=[1e300, 0]", "in [-1000, 1000]", "m or rad"),
    (THESIS, "nlp.crossing_point=[0, -1e300]", "in [-1000, 1000]", "m or rad"),
    (THESIS, "limits.effort=1e-300", "> 0, in [1e-06, 1e+06]", "N m or N"),
    (THESIS, "limits.effort=[1, 1e300]", "> 0, in [1e-06, 1e+06]", "N m or N"),
    (THESIS, "limits.velocity=1e-300", "> 0, in [1e-06, 10000]", "rad/s or m/s"),
    (THESIS, "plan.samples=10000000", "<= 100000", ""),
    (THESIS, "plan.samples=1000000000", "<= 100000", ""),
    (THESIS, "nlp.nodes=100000", "<= 1000", ""),
]


@pytest.mark.parametrize(("source", "override", "bound", "unit"), BOUND_CASES)
def test_physical_bounds_refused_at_load(source, override, bound, unit):
    key = override.split("=")[0]
    unit_text = f" [{unit}]" if unit else ""
    assert f"{key} must be {bound}{unit_text}, got " in _error(source, [override])


@pytest.mark.parametrize(("source", "override", "bound", "unit"), BOUND_CASES)
def test_bounds_are_in_valid_keys(source, override, bound, unit):
    key = override.split("=")[0]
    line = next(ln for ln in valid_keys(load_problem(source).robot) if ln.startswith(f"{key}: "))
    assert bound in line and f"[{unit}]" in (line if unit else "[]"), line


def test_bounds_at_the_edges_are_accepted():
    p = load_problem(
        THESIS,
        {"plan.samples": 100_000, "nlp.nodes": 1000, "robot.m1": 1e4, "robot.gravity": 0.0,
         "timing.duration": 1e4, "timing.crossing_time": 1.0, "limits.effort": 1e-6},
    )  # fmt: skip
    assert (p.samples, p.nlp_nodes, p.robot_params["m1"], p.duration) == (100_000, 1000, 1e4, 1e4)
    assert (
        load_problem(THESIS, ["timing.duration=0.001", "timing.crossing_time=0.0005"]).duration
        == 1e-3
    )


@pytest.mark.parametrize("name", sorted(problems.REGISTRY))
def test_shipped_problems_are_far_inside_the_bounds(name):
    """Every robot parameter of a shipped problem can be scaled by 10 either way (angles,
    bounded by a turn: by 2)."""
    p = load_problem(name)
    units = p.robot_spec().units
    for key, value in p.robot_params.items():
        if isinstance(value, float) and value != 0.0:
            big = 2.0 if units.get(key) in ("deg", "rad") else 10.0
            for factor in (big, 1.0 / big):
                load_problem(name, {f"robot.{key}": value * factor})
    for factor in (10.0, 0.1):
        scaled = load_problem(
            name,
            {
                "timing.duration": p.duration * factor,
                "timing.crossing_time": p.crossing_time * factor,
            },
        )
        assert scaled.duration == p.duration * factor
    load_problem(name, {"plan.samples": p.samples * 10, "nlp.nodes": p.nlp_nodes * 10})


@pytest.mark.parametrize("ts", [1e-300, 1e-7, 2.0 - 1e-7, 2.0 - 1e-15, 2.0 * (1 - 1e-7)])
def test_crossing_time_too_near_an_end_refused(ts):
    msg = _error(THESIS, {"timing.crossing_time": ts})
    assert "timing.crossing_time must be in (0, timing.duration) = (0, 2.0)" in msg
    assert "1e-06 timing.duration = 2e-06 s from both ends" in msg


def test_crossing_time_just_inside_the_margin_loads():
    assert load_problem(THESIS, {"timing.crossing_time": 2e-6}).crossing_time == 2e-6
    assert load_problem(THESIS, {"timing.crossing_time": 2.0 - 2e-6}).crossing_time == 2.0 - 2e-6


# ------------------------------------------------------------------------ TOML files


def _thesis_file(tmp_path, text: str | bytes, name: str = "p.toml") -> Path:
    f = tmp_path / name
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text, encoding="utf-8")
    return f


def _with_duration(value_text: str) -> str:
    return (
        problems.REGISTRY[THESIS].read_text().replace("duration = 2.0", f"duration = {value_text}")
    )


@pytest.mark.parametrize("depth", [17, 200, 5000])
def test_toml_deeply_nested_arrays_refused(tmp_path, depth):
    nested = "[" * depth + "]" * depth
    msg = _error(_thesis_file(tmp_path, _with_duration(nested)))
    assert "nested" in msg and "16 levels" in msg
    msg = _error(THESIS, [f"timing.duration={nested}"])
    assert "timing.duration" in msg or "10,000" in msg


def test_override_nesting_within_the_text_limit_refused():
    nested = "[" * 3000 + "]" * 3000  # 6,000 characters: parsed, too deep for the parser
    msg = _error(THESIS, [f"timing.duration={nested}"])
    assert msg.startswith("timing.duration: the value nests arrays too deeply"), msg


def test_toml_byte_order_mark_accepted(tmp_path):
    body = problems.REGISTRY[THESIS].read_text(encoding="utf-8")
    f = _thesis_file(tmp_path, b"\xef\xbb\xbf" + body.encode("utf-8"), "five_bar_thesis.toml")
    assert load_problem(f) == load_problem(THESIS)


def test_toml_huge_array_refused_by_size_before_parsing(tmp_path):
    two_million = "[" + ", ".join(["1"] * 2_000_000) + "]"
    f = _thesis_file(tmp_path, _with_duration(two_million))
    msg = _error(f)
    assert "larger than 262,144 bytes" in msg and str(f) in msg


def test_toml_array_of_many_numbers_under_the_file_limit_refused(tmp_path):
    f = _thesis_file(tmp_path, _with_duration("[" + ", ".join(["1"] * 20_000) + "]"))
    msg = _error(f)
    assert msg.startswith("timing.duration: more than 10,000 values"), msg


@pytest.mark.parametrize(
    ("value_text", "expected"),
    [
        ("[2.0]", "timing.duration must be a number [s], got [2.0]"),
        ("{ a = 1 }", "timing.duration must be a number [s], got {'a': 1}"),
        ("1979-05-27", "timing.duration must be a number [s], got datetime.date(1979, 5, 27)"),
        ('"2.0"', "timing.duration must be a number [s], got '2.0'"),
        ("true", "timing.duration must be a number [s], got True"),
        ("1" + "0" * 5000, "an integer of more than 4,300 digits"),
        ("nan", "timing.duration must be a finite number"),
    ],
)
def test_toml_wrong_values_one_line(tmp_path, value_text, expected):
    assert expected in _error(_thesis_file(tmp_path, _with_duration(value_text)))


@pytest.mark.parametrize(
    "data",
    [b"\xff\xfe\x00n\x00a", 'description = "caf\u00e9"\n'.encode("cp1252"), b'name = "\x80"\n'],
)
def test_toml_not_utf8(tmp_path, data):
    msg = _error(_thesis_file(tmp_path, data))
    assert "not UTF-8" in msg and "save the file as UTF-8" in msg


def test_toml_device_is_not_a_regular_file():
    assert "not a regular file" in _error("/dev/null")


def test_long_string_values_refused():
    msg = _error(THESIS, {"description": "x" * 20_000})
    assert msg.startswith("description: a text of 20,000 characters") and len(msg) < 300
    msg = _error(THESIS, ["description=" + "x" * 20_000])
    assert "more than 10,000" in msg and len(msg) < 300


# ------------------------------------------------------------------------ Python API

BAD_SOURCES = [
    10**400,
    10**5000,
    None,
    [1, 2],
    ("five_bar_thesis",),
    b"five_bar_thesis",
    bytearray(b"x"),
    3.5,
    object(),
    "five\0bar",
    "x" * 100_000,
]


@pytest.mark.parametrize("source", BAD_SOURCES, ids=lambda s: type(s).__name__)
def test_bad_source_objects(source):
    msg = _error(source)
    assert len(msg) < 400, msg


def _minimal(**extra) -> dict:
    d = {"robot": {"name": "five_bar"}, "path": {"start": [0, 0.3], "end": [0, 0.2]},
         "timing": {"duration": 1}}  # fmt: skip
    d.update(extra)
    return d


def test_mapping_sources_with_odd_content():
    assert "unknown key 1" in _error({1: 2, **_minimal()})
    d = _minimal()
    d["robot"][(1, 2)] = 3
    assert "unknown key 'robot.(1, 2)'" in _error(d)
    cycle = _minimal()
    cycle["robot"]["self"] = cycle
    assert "nested deeper than 16 levels" in _error(cycle)
    d = _minimal()
    d["path"]["start"] = np.zeros(2_000_000)
    assert _error(d).startswith("path.start: more than 10,000 values")
    d = _minimal()
    d["path"]["start"] = range(10**30)
    assert "path.start: more than 10,000 values" in _error(d)
    d = _minimal()
    d["path"]["start"] = __import__("threading").Lock()  # cannot be copied
    assert "path.start must be an array of 2 numbers" in _error(d)
    d = _minimal()
    d["timing"]["duration"] = __import__("fractions").Fraction(10**400)
    assert "timing.duration must be > 0, in [0.001, 10000] [s]" in _error(d)


def test_mapping_source_is_not_modified():
    d = _minimal()
    before = repr(d)
    load_problem(d, ["timing.duration=3", "robot.m1=2"])
    assert repr(d) == before


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (b"plan.samples=20", "overrides must be a list"),
        ({"plan.samples=20"}, "overrides must be a list"),
        (3, "overrides must be a list"),
        ([3], "an override must be a string"),
        ([None], "an override must be a string"),
        ({10**5000: 3}, "an override key must be a dot path string"),
        ({("a",): 3}, "an override key must be a dot path string"),
        ({"timing.duration": 10**5000}, "timing.duration must be > 0"),
        ({"path.start": [[[[[[[[[[[[[[[[[[[0]]]]]]]]]]]]]]]]]]]}, "nested deeper"),
        (["x"] * 10_001, "more than 10,000"),
    ],
)
def test_bad_overrides_objects(overrides, expected):
    assert expected in _error(THESIS, overrides)


def test_overrides_none_is_no_override():
    assert load_problem(THESIS, None) == load_problem(THESIS)


def test_single_string_override_is_never_split_into_characters():
    # a plain string is one KEY=VALUE, so a malformed one is one malformed override
    assert "override 'plan' has no '='" in _error(THESIS, "plan")


# ------------------------------------------------------------- crossing_time = none


def test_crossing_time_none_is_documented_once():
    line = next(ln for ln in valid_keys("five_bar") if ln.startswith("timing.crossing_time: "))
    assert 'none: the instant is not fixed: plan.method = "nlp" chooses it' in line
    assert '"polynomial" and "piecewise" refuse to plan, "quintic" does not use it' in line
    assert "no crossing requested" not in line


@pytest.mark.parametrize("method", ["polynomial", "piecewise"])
def test_crossing_time_none_polynomial_laws_refuse(method):
    import crossing

    p = load_problem(THESIS, {"timing.crossing_time": None, "timing.crossing_speed": None,
                              "plan.method": method, "plan.samples": 21})  # fmt: skip
    with pytest.raises(ProblemError, match="timing.crossing_time"):
        crossing.plan(p)


def test_crossing_time_none_quintic_ignores_it():
    import crossing

    base = {"plan.method": "quintic", "plan.samples": 21}
    with_ts = crossing.plan(load_problem(THESIS, base))
    none = crossing.plan(load_problem(THESIS, {**base, "timing.crossing_time": None,
                                               "timing.crossing_speed": None}))  # fmt: skip
    assert none.found and with_ts.found
    np.testing.assert_array_equal(none.trajectory.tau, with_ts.trajectory.tau)


def test_crossing_time_none_nlp_chooses_it():
    import crossing

    unset = {"timing.crossing_time": None, "timing.crossing_speed": None}
    p = load_problem(THESIS, {**unset, "plan.method": "nlp", "nlp.nodes": 10, "plan.samples": 41})
    s = crossing.plan(p)
    assert s.found, s.message
    assert s.crossing_time is not None and 0.0 < s.crossing_time < p.duration


# ---------------------------------------------------------------------------- errors


def test_crossing_error_is_one_line_and_pickles_with_its_data():
    import pickle

    from crossing.errors import CrossingError, UnreachablePoseError

    err = UnreachablePoseError("first line\nsecond line\r\nthird", key="path.start", x=[1.0])
    assert str(err) == "first line second line third"
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is UnreachablePoseError and isinstance(back, CrossingError)
    assert str(back) == str(err) and back.data == {"key": "path.start", "x": [1.0]}
    refused = pickle.loads(pickle.dumps(_caught(THESIS, ["timing.duration=1e300"])))
    assert refused.data["key"] == "timing.duration" and "10000" in str(refused)


def _caught(source, overrides) -> ProblemError:
    with pytest.raises(ProblemError) as info:
        load_problem(source, overrides)
    return info.value


@pytest.mark.parametrize(
    "name", [10**5000, None, ["x"], "y" * 1000], ids=["int", "none", "list", "long"]
)
def test_problem_path_odd_names(name):
    with pytest.raises(ProblemError, match="registered problems") as info:
        problems.problem_path(name)
    # the echoed name is bounded; the list of registered names grows with the registry
    listed = len(", ".join(problems.list_problems()))
    assert len(str(info.value)) < 120 + listed and "problem" in info.value.data


def test_huge_integers_anywhere_in_a_mapping():
    huge = 10**5000  # more digits than Python prints
    assert "robot.name must be a string" in _error(_minimal(robot={"name": huge}))
    d = _minimal()
    d["robot"][huge] = 1
    assert "unknown key 'robot.<an integer of about 5000 digits>'" in _error(d)
    assert "unknown key <an integer of about 5000 digits>" in _error({huge: 1, **_minimal()})
    assert "[timing]" in _error({**_minimal(), "timing": [huge]})
    with pytest.raises(ProblemError, match="robot_name must be a string"):
        valid_keys(huge)  # type: ignore[arg-type]
