"""The sampled control loop of ``simulate`` (issue 26): zero-order hold, delay, encoders.

References are closed forms: a slider pair (two prismatic joints welded along x by a
closure, total mass 3 kg, no gravity along x) under piecewise-constant efforts moves on
piecewise quadratics, which RK4 integrates exactly when every tick is a node; encoder
readings against integer counts built by hand. The default loop is checked against
numbers measured on main before the loop existed (the same run there and here gave
bit-identical q, v and tau arrays on the 2-core dev machine: SHA-256 equal).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from crossing.errors import ProblemError
from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate
from crossing.planning import plan
from crossing.problem import load_problem
from crossing.sim import ClosedLoopDynamics, control_loop, integrate, quantise, simulate

MASS = 3.0  # [kg] total of the slider pair


def slider_pair(ma: float = 2.0, mb: float = 1.0) -> ClosedLoopMechanism:
    """Two x sliders whose tips coincide along x: one actuated 1-dof body of ma + mb."""
    m = pin.Model()
    m.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0, 0, 0]))
    for name, mass in (("slide", ma), ("follow", mb)):
        j = m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), name)
        m.appendBodyToJoint(j, pin.Inertia(mass, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
        m.addFrame(pin.Frame(name + "_tip", j, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return ClosedLoopMechanism(
        name="slider_pair",
        model=m,
        closures=[Closure("c", "slide_tip", "follow_tip", axes=("x",))],
        actuated=["slide"],
        tasks=[TaskCoordinate("x", "follow_tip", "x")],
        effort_units=["N"],
    )


@pytest.fixture(scope="module")
def dyn():
    return ClosedLoopDynamics(slider_pair())


def held_motion(forces, period, t, x0=0.0, v0=0.0):
    """Closed form (x, v) at t of a mass MASS under force forces[k] on [k T, (k+1) T)."""
    x, v, s = x0, v0, 0.0
    k = 0
    while s < t - 1e-15:
        h = min(period, t - s)
        a = forces[k] / MASS
        x, v = x + v * h + a * h * h / 2, v + a * h
        s += h
        k += 1
    return x, v


def test_zero_order_hold_is_exact_on_a_constant_effort_tick_sequence(dyn):
    rate = 100.0
    forces = [1.0 + (k % 3) for k in range(20)]  # 1, 2, 3, 1, 2, 3 ... N
    times = np.array([0.0, 0.035, 0.07, 0.1234, 0.15])  # samples off the ticks
    seen = []

    def control(t, q, v):
        k = round(t * rate)
        seen.append((t, k))
        return np.array([forces[k]])

    run = integrate(
        dyn,
        np.zeros(2),
        np.array([0.2, 0.2]),
        times,
        control,
        step=1e-3,
        loop=control_loop(rate=rate),
    )
    assert run.completed
    assert [k for _, k in seen] == list(range(15))  # one call a tick, in [0, 0.15) s
    for i, t in enumerate(times):
        x, v = held_motion(forces, 1 / rate, t, v0=0.2)
        assert run.q[i, 0] == pytest.approx(x, abs=1e-14)
        assert run.q[i, 1] == pytest.approx(x, abs=1e-14)
        assert run.v[i, 0] == pytest.approx(v, abs=1e-13)
        k = min(math.floor(t * rate + 1e-9), 14)  # no tick at the end
        assert run.tau[i, 0] == forces[k]  # the effort held at the sample


def test_delay_reads_the_state_of_delay_seconds_ago(dyn):
    rate, delay = 100.0, 0.0137  # not a multiple of the period
    forces = [2.0, -1.0, 0.5, 3.0, 1.0, -2.0, 0.0, 1.5, 2.5, -0.5, 1.0, 1.0]
    seen = {}

    def control(t, q, v):
        k = round(t * rate)
        seen[k] = (q[0], v[0])
        return np.array([forces[k]])

    integrate(
        dyn,
        np.zeros(2),
        np.zeros(2),
        np.array([0.0, 0.1, 0.12]),
        control,
        step=1e-3,
        loop=control_loop(rate=rate, delay=delay),
    )
    assert sorted(seen) == list(range(12))
    for k, (q, v) in seen.items():
        x, xd = held_motion(forces, 1 / rate, max(k / rate - delay, 0.0))
        assert q == pytest.approx(x, abs=1e-14)
        assert v == pytest.approx(xd, abs=1e-13)


def test_quantise_against_integer_counts():
    counts = 2**17
    d = 2 * math.pi / counts
    c = np.array([-5, 0, 7, 123456, -98765])
    frac = np.array([0.01, 0.5, 0.99, 0.25, 0.75])
    q = (c + frac) * d
    assert np.allclose(quantise(q[:, None], counts)[:, 0], (c + 0.5) * d, rtol=0, atol=1e-15)
    # a slider: counts per metre
    assert quantise(np.array([0.00123, -0.00123]), 1000, [True, True]) == pytest.approx(
        [0.0015, -0.0015]
    )
    # mixed: revolute then prismatic
    got = quantise(np.array([[7.3 * d, 2.6e-3]]), counts, [False, True])
    assert got[0, 0] == pytest.approx(7.5 * d) and got[0, 1] == pytest.approx(
        340.5 / counts
    )  # 2.6e-3 * 2^17 = 340.8


def test_encoder_readings_and_backward_difference_velocity(dyn):
    rate, counts = 200.0, 1000.0  # 1 mm cells on the slider
    forces = [6.0] * 40
    seen = {}

    def control(t, q, v):
        seen[round(t * rate)] = (q[0], v[0], q[1], v[1])
        return np.array([forces[round(t * rate)]])

    integrate(
        dyn,
        np.zeros(2),
        np.zeros(2),
        np.array([0.0, 0.1]),
        control,
        step=1e-3,
        loop=control_loop(rate=rate, encoder=counts),
    )
    prev = None
    for k in range(20):
        x, xd = held_motion(forces, 1 / rate, k / rate)
        r = (math.floor(x * counts + 1e-12) + 0.5) / counts
        qm, vm, q_passive, v_passive = seen[k]
        assert qm == pytest.approx(r, abs=1e-12)
        assert vm == pytest.approx(0.0 if prev is None else (r - prev) * rate, abs=1e-9)
        assert q_passive == pytest.approx(x, abs=1e-14)  # passive joints read exact
        assert v_passive == pytest.approx(xd, abs=1e-13)
        prev = r


def test_saturation_and_noise_act_at_the_ticks(dyn):
    rate = 100.0
    loop = control_loop(rate=rate, noise=0.5, seed=3)
    times = np.linspace(0.0, 0.1, 11)  # a sample on every tick
    run = integrate(
        dyn,
        np.zeros(2),
        np.zeros(2),
        times,
        lambda t, q, v: np.array([1.0]),
        step=1e-3,
        saturate=1.2,
        loop=loop,
    )
    draws = 1.0 + np.random.default_rng(3).normal(0.0, 0.5, (10, 1))[:, 0]  # ticks 0..9
    held = draws[[*range(10), 9]]  # the last sample (t = 0.1 s) holds tick 9's effort
    assert np.allclose(run.demand[:, 0], held, rtol=0, atol=1e-15)
    assert np.allclose(run.tau[:, 0], np.clip(held, -1.2, 1.2), rtol=0, atol=1e-15)
    assert run.saturated_steps == int(np.sum(np.abs(draws[:10]) > 1.2))


def test_loop_arguments_are_checked():
    with pytest.raises(ProblemError, match="give rate too"):
        control_loop(delay=1e-3)
    with pytest.raises(ProblemError, match="give rate too"):
        control_loop(encoder=1000)
    with pytest.raises(ProblemError, match="rate"):
        control_loop(rate=-5)
    with pytest.raises(ProblemError, match="seed"):
        control_loop(rate=10, seed=1.5)


# measured on main (7525e9d) before the loop existed: polynomial thesis law, robot.m2 x1.2,
# saturation 0.3 N m, step 2.5 ms; (max task error [m], final q1 [rad])
BEFORE = {
    "feedforward": (0.022186341009848738, 2.0713388016735506),
    "pd": (0.016739538833884602, 2.1775871201456543),
    "computed-torque": (0.03177199688322307, 2.2098316193715664),
}


@pytest.mark.parametrize("controller", sorted(BEFORE))
def test_default_loop_keeps_the_results_of_before(controller):
    pb = load_problem("five_bar_thesis")
    tr = _polynomial(pb)
    r = simulate(pb, tr, controller=controller, mismatch={"m2": 1.2}, saturate=0.3, step=2.5e-3)
    err, q1 = BEFORE[controller]
    assert r.max_err_task == pytest.approx(err, rel=1e-12, abs=0)
    assert float(r.q_full[-1][0]) == pytest.approx(q1, rel=1e-13, abs=0)
    assert r.record()["solver"]["loop"]["rate"] is None


_PLANS: dict = {}


def _polynomial(pb):
    if "p" not in _PLANS:
        _PLANS["p"] = plan(pb, "polynomial").trajectory
    return _PLANS["p"]


def test_simulate_records_the_loop(tmp_path):
    pb = load_problem("five_bar_thesis")
    tr = _polynomial(pb)
    r = simulate(pb, tr, controller="pd", step=2.5e-3, rate=250, delay=2e-3, encoder=2**17)
    loop = r.record()["solver"]["loop"]
    assert (loop["rate"], loop["delay"], loop["encoder"]) == (250.0, 2e-3, 2.0**17)
    assert "backward difference" in loop["velocity_estimator"]
    assert r.status == "ok"  # the slow thesis law on the exact model survives this loop
    assert "rate 250 Hz" in r.summary()[0]


def test_velocity_filter_is_a_first_order_low_pass_of_the_difference(dyn):
    rate, counts, fc = 200.0, 1000.0, 20.0
    forces = [6.0] * 40
    seen = {}

    def control(t, q, v):
        seen[round(t * rate)] = v[0]
        return np.array([6.0])

    integrate(
        dyn,
        np.zeros(2),
        np.zeros(2),
        np.array([0.0, 0.1]),
        control,
        step=1e-3,
        loop=control_loop(rate=rate, encoder=counts, velocity_filter=fc),
    )
    a = 1 - math.exp(-2 * math.pi * fc / rate)
    v, prev = 0.0, None
    for k in range(20):
        x, _ = held_motion(forces, 1 / rate, k / rate)
        r = (math.floor(x * counts + 1e-12) + 0.5) / counts
        if prev is not None:
            v += a * ((r - prev) * rate - v)
        assert seen[k] == pytest.approx(v, abs=1e-9)
        prev = r
    with pytest.raises(ProblemError, match="give encoder"):
        control_loop(rate=100, velocity_filter=10)
