"""plan.payload = [lo, hi]: one motion whose crossing condition holds for every payload.

References independent of the code under test: the crossing residual n . RNEA of the
SAME planned motion recomputed with numeric Pinocchio on robots built with
robot.m_pl = lo and hi (crossing.sampling.residual_of_law), and the ordinary plan of the
problem without plan.payload.
"""

import numpy as np
import pytest

import crossing
from crossing.errors import ProblemError
from crossing.path import LinePath
from crossing.sampling import residual_of_law

LO, HI = 1.0, 4.0  # kg, around the PAMINSA's own 2.301 kg
SETS = ["plan.samples=61"]


@pytest.fixture(scope="module")
def robust():
    p = crossing.load_problem("paminsa_thesis", [*SETS, f"plan.payload=[{LO},{HI}]"])
    return p, crossing.plan(p)


def _residual(p, m, sol):
    """n . RNEA [N or N m] of sol's motion at its crossing instant, robot.m_pl = m."""
    pm = p.with_overrides({"plan.payload": None, "robot.m_pl": m})
    mech = crossing.build_mechanism(pm)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    k = sol.trajectory.crossing_index
    return residual_of_law(mech, path, sol.law, sol.crossing_time, sol.trajectory.q_full[k])


def test_paminsa_payload_robust_residual_vanishes_at_both_ends(robust):
    p, sol = robust
    assert sol.found and sol.status == "ok", sol.message
    info = sol.extra["payload"]
    assert info["key"] == "robot.m_pl" and info["range"] == [LO, HI]
    assert "payload-robust for robot.m_pl in [1, 4]" in sol.message
    scale = float(np.max(sol.trajectory.peak_effort))  # ~320 N (the vertical actuator)
    for m, reported in zip((LO, HI), info["residual_at_ends"], strict=True):
        r = _residual(p, m, sol)
        assert abs(r) < 1e-9 * scale
        assert r == pytest.approx(reported, abs=1e-9 * scale)
    # the mid payload too (the residual is affine in the mass)
    assert abs(_residual(p, 0.5 * (LO + HI), sol)) < 1e-9 * scale


def test_paminsa_payload_robust_keeps_the_problem_and_the_method(robust):
    p, sol = robust
    assert sol.method == p.method == "piecewise"
    assert sol.crossing_time == pytest.approx(p.crossing_time)
    assert sol.extra["payload"]["crossing_speed"] == pytest.approx(p.crossing_speed)
    assert float(sol.law(sol.crossing_time, 1)) == pytest.approx(p.crossing_speed, rel=1e-9)


def test_five_bar_payload_is_refused_naming_the_key():
    p = crossing.load_problem("five_bar_thesis", ["plan.payload=[0.0,0.5]"])
    with pytest.raises(ProblemError, match="plan.payload") as e:
        crossing.plan(p)
    assert e.value.data["key"] == "plan.payload"
    assert "robot.m_pl" in str(e.value) and "plan.payload = none" in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "value, match",
    [("[-1.0,2.0]", "plan.payload"), ("[1.0]", "2 "), ("3.0", "plan.payload")],
)
def test_malformed_payload_is_refused_at_load(value, match):
    with pytest.raises(ProblemError, match=match) as e:
        crossing.load_problem("paminsa_thesis", [f"plan.payload={value}"])
    assert e.value.data["key"] == "plan.payload"


@pytest.mark.parametrize("value", ["[2.0,2.0]", "[3.0,1.0]"])
def test_payload_needs_lo_below_hi(value):
    p = crossing.load_problem("paminsa_thesis", [f"plan.payload={value}"])
    with pytest.raises(ProblemError, match="lo < hi") as e:
        crossing.plan(p)
    assert e.value.data["key"] == "plan.payload"


def test_payload_default_is_none():
    p = crossing.load_problem("paminsa_thesis")
    assert p.data["plan"]["payload"] is None
