"""The simulator refuses bad input cleanly (classes found by fuzzing, issue 10 part 3).

Every refusal is a CrossingError with a one-line message and its data; the cost of a run
is bounded (at most MAX_STEPS RK4 steps) and refused up front beyond the bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from crossing.cli import main
from crossing.errors import CrossingError, ProblemError, TrajectoryFileError
from crossing.kinematics import joint_velocity, solve_pose
from crossing.problem import load_problem
from crossing.sim import MAX_STEPS, ClosedLoopDynamics, Gains, bandwidth_gains, integrate, simulate
from crossing.trajectory import read_csv, write_csv


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory, thesis_solution):
    p = tmp_path_factory.mktemp("simhard") / "p.csv"
    write_csv(thesis_solution.trajectory, p)
    return p


def _rewrite(src, dst, fn):
    cols = fn(dict(read_csv(src)))
    names = list(cols)
    with open(dst, "w") as fh:
        fh.write(",".join(names) + "\n")
        for row in np.column_stack([cols[n] for n in names]):
            fh.write(",".join(f"{v:.17g}" for v in row) + "\n")
    return dst


def _one_line_with_data(e: CrossingError) -> None:
    assert "\n" not in str(e) and e.data, (str(e), e.data)


@pytest.mark.parametrize("step", [1e-9, 5e-324])
def test_tiny_steps_are_refused_with_the_bound(five_bar_problem, csv_path, step, capsys):
    with pytest.raises(ProblemError, match="at most 1,000,000 per run; use step >= ") as e:
        simulate(five_bar_problem, csv_path, step=step)
    _one_line_with_data(e.value)
    assert e.value.data["bound"] == MAX_STEPS and e.value.data["argument"] == "step"
    rc = main(["simulate", "five_bar_thesis", str(csv_path), "--step", repr(step)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("crossing: error: --step ") and err.count("\n") == 1


def test_very_long_trajectory_is_refused(tmp_path, csv_path):
    # 1e5 s is beyond timing.duration's bound now; its largest value, 1e4 s, still needs
    # 1e7 steps at the 1 ms default
    problem = load_problem("five_bar_thesis", ["timing.duration=1e4"])
    p = _rewrite(csv_path, tmp_path / "long.csv", lambda c: {**c, "t": c["t"] * 5e3})
    with pytest.raises(ProblemError, match=r"1e\+07 RK4 steps over 10000 s") as e:
        simulate(problem, p)
    assert e.value.data["steps"] > MAX_STEPS
    # the bound holds for the integrator itself, and for a last time of 1e300
    mech = problem.robot_spec().build(problem.robot_params)
    kin = solve_pose(mech, np.asarray(problem.path_start))
    with pytest.raises(ProblemError, match="RK4 steps"):
        integrate(ClosedLoopDynamics(mech), kin.q, kin.q * 0, [0.0, 1e300], lambda *a: [0, 0])


def test_last_time_of_1e300_is_refused(five_bar_problem, tmp_path, csv_path, capsys):
    def far(c):
        c["t"] = c["t"].copy()
        c["t"][-1] = 1e300
        return c

    p = _rewrite(csv_path, tmp_path / "far.csv", far)
    with pytest.raises(TrajectoryFileError, match="ends at t = 1e.300 s but the problem lasts 2"):
        simulate(five_bar_problem, p)
    rc = main(["simulate", "five_bar_thesis", str(p)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err


def test_huge_bandwidth_is_refused(five_bar_problem, five_bar, csv_path, capsys):
    with pytest.raises(ProblemError, match=r"at most 2000 rad/s \(2 / step\)") as e:
        simulate(five_bar_problem, csv_path, "pd", pd_bandwidth=1e300)
    _one_line_with_data(e.value)
    kin = solve_pose(five_bar, np.asarray(five_bar_problem.path_start))
    with pytest.raises(ProblemError, match="overflow"):
        bandwidth_gains(five_bar, kin, 1e300)
    rc = main(
        ["simulate", "five_bar_thesis", str(csv_path), "--controller", "pd"]
        + ["--pd-bandwidth", "1e300"]
    )
    err = capsys.readouterr().err
    assert (
        rc == 2
        and err.startswith("crossing: error: --pd-bandwidth 1e+300")
        and err.count("\n") == 1
    )


BAD_CALLS = [
    ("step", dict(step="0.01")),
    ("step", dict(step=True)),
    ("mismatch", dict(mismatch="robot.m1=2")),
    ("mismatch", dict(mismatch=42)),
    ("mismatch", dict(mismatch=[3])),
    ("controller", dict(controller=3)),
    ("saturate", dict(saturate="1")),
    ("saturate", dict(saturate=float("inf"))),
    ("friction", dict(friction=None)),
    ("friction", dict(friction=float("nan"))),
    ("gains", dict(gains={"kp": 1.0})),
    ("kp", dict(controller="pd", gains=Gains(kp="abc"))),
    ("task_kp", dict(gains=Gains(task_kp="x"))),
    ("tolerance", dict(tolerance="x")),
    ("tolerance", dict(tolerance=-1.0)),
    ("tolerance", dict(tolerance=(1e-3,))),
    ("pd_bandwidth", dict(controller="pd", pd_bandwidth="30")),
    ("interp", dict(interp="quadratic")),
    ("baumgarte", dict(baumgarte="x")),
    ("baumgarte", dict(baumgarte=(1.0,))),
]


@pytest.mark.parametrize(("argument", "kwargs"), BAD_CALLS, ids=[repr(k) for _, k in BAD_CALLS])
def test_bad_arguments_raise_library_errors(five_bar_problem, csv_path, argument, kwargs):
    with pytest.raises(CrossingError) as e:
        simulate(five_bar_problem, csv_path, **kwargs)
    _one_line_with_data(e.value)
    assert e.value.data.get("argument") == argument


@pytest.mark.parametrize("trajectory", [None, 42, "", b"p.csv"])
def test_bad_problem_or_trajectory_objects(five_bar_problem, csv_path, trajectory):
    with pytest.raises(CrossingError) as e:
        simulate(five_bar_problem, trajectory)
    _one_line_with_data(e.value)
    with pytest.raises(ProblemError, match="expected a Problem"):
        simulate(None, csv_path)


def test_binary_csv_is_a_trajectory_error(five_bar_problem, tmp_path, capsys):
    p = tmp_path / "bin.csv"
    p.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(TrajectoryFileError):
        simulate(five_bar_problem, p)
    rc = main(["simulate", "five_bar_thesis", str(p)])
    assert rc == 2 and "Traceback" not in capsys.readouterr().err


def test_out_is_not_the_input(csv_path, capsys):
    before = csv_path.read_bytes()
    rc = main(["simulate", "five_bar_thesis", str(csv_path), "--out", str(csv_path)])
    assert rc == 2 and "is the input trajectory" in capsys.readouterr().err
    assert csv_path.read_bytes() == before


def test_progress_reports_time_and_fraction(five_bar_problem, five_bar):
    kin = solve_pose(five_bar, np.array([0.1, 0.345]))
    v0 = joint_velocity(kin, np.array([-0.3, -0.3]))
    t = np.linspace(0.0, 0.2, 21)
    seen = []
    run = integrate(
        ClosedLoopDynamics(five_bar),
        kin.q,
        v0,
        t,
        lambda *a: np.zeros(2),
        step=1e-2,
        progress=lambda tt, f: seen.append((tt, f)),
        progress_every=0.0,
    )
    assert run.completed
    np.testing.assert_allclose([s[0] for s in seen], t[1:])
    np.testing.assert_allclose([s[1] for s in seen], t[1:] / 0.2)


def test_cli_tolerance_values(csv_path, capsys):
    for bad in ("x", "1e-3,abc", "0", "1,2,3", "-1e-3"):
        rc = main(["simulate", "five_bar_thesis", str(csv_path), f"--tolerance={bad}"])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("crossing: error: --tolerance") and err.count("\n") == 1


def test_integrate_and_plot_validate_their_arguments(five_bar, tmp_path):
    from crossing.sim.plot import plot_simulation

    dyn = ClosedLoopDynamics(five_bar)
    q = solve_pose(five_bar, np.array([0.1, 0.345])).q
    zero = np.zeros(five_bar.model.nv)
    t = [0.0, 0.01]
    for kwargs, argument in (
        (dict(dyn=None, q0=q, v0=zero), "dyn"),
        (dict(dyn=dyn, q0=q[:-1], v0=zero), "q0"),
        (dict(dyn=dyn, q0=q, v0="x"), "v0"),
        (dict(dyn=dyn, q0=q, v0=zero, saturate="1"), "saturate"),
        (dict(dyn=dyn, q0=q, v0=zero, times=[0.0]), "times"),
        (dict(dyn=dyn, q0=q, v0=zero, times=[0.0, 0.0]), "times"),
        (dict(dyn=dyn, q0=q, v0=zero, step="1e-3"), "step"),
    ):
        kwargs = {"times": t, "control": lambda *a: np.zeros(2), **kwargs}
        with pytest.raises(ProblemError) as e:
            integrate(**kwargs)
        assert e.value.data["argument"] == argument
    with pytest.raises(CrossingError):
        plot_simulation(None, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_argument_checks_accept_or_refuse_cleanly(five_bar_problem):
    """Property (hypothesis): any object given to the argument checks is either accepted as
    a finite value in range or refused with a one-line CrossingError carrying data."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from crossing.sim.control import gain_vector
    from crossing.sim.integration import check_step, count_steps
    from crossing.sim.model import parse_mismatch
    from crossing.sim.result import tolerance_of

    scalar = st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(10**400), max_value=10**400),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=12),
        st.binary(max_size=4),
    )
    anything = st.one_of(
        scalar,
        st.lists(scalar, max_size=4),
        st.tuples(scalar, scalar),
        st.dictionaries(st.text(max_size=6), scalar, max_size=3),
        st.lists(st.text(max_size=16).map(lambda s: f"robot.m1={s}"), max_size=3),
    )

    def refused(fn, *a):
        try:
            return fn(*a), None
        except CrossingError as e:
            _one_line_with_data(e)
            return None, e

    @settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
    @given(anything)
    def prop(x):
        h, e = refused(check_step, x)
        if e is None:
            assert np.isfinite(h) and h > 0
            refused(count_steps, np.array([0.0, 2.0]), h)
        tol, e = refused(tolerance_of, x)
        if e is None:
            assert tol.position > 0 and tol.angle > 0 and np.isfinite(tol.position)
        f, e = refused(parse_mismatch, x, five_bar_problem)
        if e is None:
            assert all(np.isfinite(v) and v > 0 for v in f.values())
        g, e = refused(gain_vector, x, "kp", 2)
        if e is None:
            assert g.shape == (2,) and np.all(np.isfinite(g)) and np.all(g >= 0)

    prop()
