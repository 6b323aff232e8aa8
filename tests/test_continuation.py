"""Pose solve along a path by continuation (crossing.continuation), and the mode watch."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from crossing import loaders
from crossing.continuation import follow_path, leg_groups, leg_indicators
from crossing.errors import ProblemError, UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.path import LinePath
from robots.five_bar import SPEC as FIVE_BAR

MODELS = Path(__file__).resolve().parents[1] / "robots" / "models"
RRR = {
    "model": "three_rrr.xml",
    "task": {k: {"frame": "centre", "kind": k if k != "phi" else "rz"} for k in ("x", "y", "phi")},
}
RRR_LINE = LinePath(np.array([0.03, 0.02, -0.45]), np.array([-0.03, -0.02, -1.0]))
FB_LINE = LinePath(np.array([0.1, 0.345]), np.array([-0.1, 0.145]))


@pytest.fixture(scope="module")
def rrr():
    spec = loaders.load_robot(RRR, MODELS)
    return spec.build(spec.defaults)


def mirrored_leg2_reference(m):
    """Joint values with leg 2's elbow mirrored across A2 -> C2 (its other working mode)."""
    names = [m.model.names[j] for j in range(1, m.model.njoints)]
    q = dict(zip(names, (float(v) for v in m.seed), strict=True))
    import pinocchio as pin

    d = m.model.createData()
    pin.framesForwardKinematics(m.model, d, m.seed)
    A = d.oMi[m.model.getJointId("a2")].translation
    C = d.oMf[m.model.getFrameId("tip2")].translation
    th = np.arctan2(C[1] - A[1], C[0] - A[0])
    q["a2"] = 2 * th - q["a2"]
    q["b2"] = -q["b2"]
    return q


def test_line_through_the_singularity(rrr):
    s = np.linspace(0, 1, 101)
    q0 = solve_pose(rrr, RRR_LINE(0.0)).q  # the seed carried to path.start
    pp = follow_path(rrr, RRR_LINE, s, q0)
    for k in pp.kin:
        assert np.max(np.abs(k.closure)) < 1e-10
    np.testing.assert_allclose(pp.x, np.array([RRR_LINE(v) for v in s]), atol=1e-10)
    # exactly one Type 2 sign change, at the crossing found by the analysis (s* ~ 0.52)
    assert len(pp.type2_changes) == 1
    k = pp.type2_changes[0]
    assert s[k - 1] < 0.5197 < s[k]
    # working modes kept: leg signs constant along the path
    assert np.all(np.sign(pp.type1) == np.sign(pp.type1[0]))
    assert pp.evaluations <= 4 * len(s)  # cheap: predictor + one or two corrections
    with pytest.raises(UnreachablePoseError, match=r"Type 2 indicator changes sign.*sample 52"):
        follow_path(rrr, RRR_LINE, s, q0, allowed_type2=0)


def test_agrees_with_the_analytic_inverse_kinematics():
    m = FIVE_BAR.build(FIVE_BAR.defaults)
    s = np.linspace(0, 1, 41)
    pp = follow_path(m, FB_LINE, s, m.ik_guess(FB_LINE(0.0)))
    q = None
    for k, v in enumerate(s):
        q = solve_pose(m, FB_LINE(v), q).q
        np.testing.assert_allclose(pp.q[k], q, atol=1e-10)


def test_seed_in_the_other_working_mode_is_kept(rrr, tmp_path):
    ref = mirrored_leg2_reference(rrr)
    # the file's elbow ranges keep the legs in mode +1: free leg 2 of its range
    text = (MODELS / "three_rrr.xml").read_text()
    head, tail = text.split('name="b2"', 1)
    tail = tail.replace(' range="-2.94 -0.2"', "", 1)
    (tmp_path / "r.xml").write_text(head + 'name="b2"' + tail)
    with pytest.raises(ProblemError, match=r"robot.reference: the seed has joint b2 .* limit"):
        loaders.load_robot({**RRR, "reference": ref}, MODELS)
    other = loaders.load_robot({**RRR, "model": "r.xml", "reference": ref}, tmp_path).build({})
    g = leg_groups(other)
    assert "b2" in g[0].label
    s0 = np.sign(leg_indicators(rrr, rrr.evaluate(rrr.seed), g))
    s1 = np.sign(leg_indicators(other, other.evaluate(other.seed), g))
    # legs 2, 3 and the whole [Jc; Jt]: leg 2 differs, and with it the whole
    assert s0[0] == -s1[0] and s0[1] == s1[1] and s0[2] == -s1[2]
    pp = follow_path(other, RRR_LINE, np.linspace(0, 1, 41), solve_pose(other, RRR_LINE(0)).q)
    assert np.all(np.sign(pp.type1[:, 0]) == s1[0])
    # the analytic-free pose solve keeps the seed's mode at every pose of the line
    for v in (0.0, 0.3, 0.9):
        q = solve_pose(other, RRR_LINE(v)).q
        assert np.sign(leg_indicators(other, other.evaluate(q), g)[0]) == s1[0]
    # a Newton start in the seed's other mode is refused, not taken silently
    q_wrong = solve_pose(rrr, RRR_LINE(0.3)).q
    with pytest.raises(UnreachablePoseError, match=r"working mode.*b2"):
        solve_pose(other, RRR_LINE(0.3), q_wrong)


def test_leaving_the_workspace_is_refused_with_the_sample(rrr):
    far = LinePath(RRR_LINE(0.0), np.array([0.6, 0.02, -0.45]))
    with pytest.raises(UnreachablePoseError, match=r"s = 0\.\d+"):
        follow_path(rrr, far, np.linspace(0, 1, 21), solve_pose(rrr, far(0)).q)


def test_a_jump_between_samples_is_refused_with_the_joint(rrr):
    with pytest.raises(UnreachablePoseError, match=r"joint \w+ jumps by .* \(sample 1\)"):
        follow_path(
            rrr, RRR_LINE, np.array([0.0, 1.0]), solve_pose(rrr, RRR_LINE(0)).q, max_jump=0.05
        )


def test_seed_far_from_the_path_start_is_refused(rrr):
    with pytest.raises(UnreachablePoseError, match=r"seed does not assemble \(closure residual"):
        follow_path(rrr, RRR_LINE, np.linspace(0, 1, 3), rrr.seed + 3.0)
    far = LinePath(np.array([0.6, 0.0, 0.0]), np.array([0.7, 0.0, 0.0]))
    with pytest.raises(UnreachablePoseError, match=r"not reachable from the seed along"):
        follow_path(rrr, far, np.linspace(0, 1, 3), rrr.seed)


def test_seed_in_the_other_assembly_mode_is_kept():
    """Five-bar, actuators as the file's seed, C mirrored across B-D: the other assembly
    mode (Type 2 sign flipped). Its poses keep its modes; none is switched silently."""
    from crossing.singularity import type2_indicator

    table = {
        "model": "five_bar.xml",
        "task": {"x": {"frame": "C_left", "kind": "x"}, "y": {"frame": "C_left", "kind": "y"}},
    }
    base = loaders.load_robot(table, MODELS).build({})
    q1, _, q2, _ = base.seed
    A, E = np.array([-0.2, 0.0]), np.array([0.2, 0.0])
    B = A + 0.25 * np.array([np.cos(q1), np.sin(q1)])
    D = E + 0.25 * np.array([np.cos(q2), np.sin(q2)])
    C = base.evaluate(base.seed).task
    u = (D - B) / np.linalg.norm(D - B)
    Cm = B + 2 * np.dot(C - B, u) * u - (C - B)  # C reflected across the line B D
    qB = np.arctan2(*(Cm - B)[::-1]) - q1
    qD = np.arctan2(*(Cm - D)[::-1]) - q2
    ref = {"q1": q1, "qB": qB + 0.01, "q2": q2, "qD": qD - 0.01}
    other = loaders.load_robot({**table, "reference": ref}, MODELS).build({})
    k0, k1 = base.evaluate(base.seed), other.evaluate(other.seed)
    np.testing.assert_allclose(k1.task, Cm, atol=1e-12)
    assert np.sign(type2_indicator(base, k0)) == -np.sign(type2_indicator(other, k1))
    g = leg_groups(other)
    s1 = np.sign(leg_indicators(other, k1, g))
    path = LinePath(Cm, Cm + np.array([0.02, -0.02]))
    pp = follow_path(other, path, np.linspace(0, 1, 11), other.seed)
    assert np.all(np.sign(pp.type1) == s1)
    assert np.all(np.sign(pp.type2) == np.sign(type2_indicator(other, k1)))
    # the default pose solve of this robot starts from its seed, not from the base's
    q = solve_pose(other, path(0.5)).q
    np.testing.assert_allclose(q, pp.q[5], atol=1e-9)
