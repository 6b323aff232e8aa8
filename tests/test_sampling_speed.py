"""The batched sampling path held to the per-sample computation it replaces.

``ClosedLoopMechanism.evaluate_many / drifts_many / rnea_many`` against ``evaluate``,
``drifts`` and ``rnea`` at random states (bit for bit: the same Pinocchio calls and the same
arithmetic), and ``sample_law`` against an independent per-sample chain
(``motion_state`` -> ``dynamics.efforts`` (the (nv, nv) balance) and
``singularity.type2_indicator``) on a law through each robot's path.
"""

from __future__ import annotations

import numpy as np
import pytest

import crossing
from crossing.dynamics import efforts
from crossing.kinematics import motion_state
from crossing.path import LinePath
from crossing.sampling import sample_law
from crossing.singularity import type2_indicator

ROBOTS = ["five_bar_thesis", "paminsa_thesis", "three_rrr_line"]
METHOD = {"paminsa_thesis": "piecewise"}  # the problem file's law (else polynomial)


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    p = crossing.load_problem(request.param)
    mech = crossing.build_mechanism(p)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    return p, mech, path, METHOD.get(request.param, "polynomial")


def _states_near_path(mech, path, n, rng):
    """(n, nq) configurations near the path's poses (off the closure) and (n, nv) rates."""
    from crossing.kinematics import solve_pose

    q = solve_pose(mech, path(0.3)).q
    Q = q + 0.05 * rng.standard_normal((n, mech.nq))
    V = rng.standard_normal((n, mech.nv))
    A = rng.standard_normal((n, mech.nv))
    return Q, V, A


def test_batched_model_reads_match_the_single_ones_bit_for_bit(robot):
    _, mech, path, _ = robot
    rng = np.random.default_rng(13)
    n = 40  # more than one chunk of evaluate_many
    Q, V, A = _states_near_path(mech, path, n, rng)
    many = mech.evaluate_many(Q)
    assert len(many) == n
    for q, k in zip(Q, many, strict=True):
        ref = mech.evaluate(q)
        np.testing.assert_array_equal(k.q, ref.q)
        for f in ("closure", "task", "closure_jacobian", "task_jacobian", "values", "jacobian"):
            np.testing.assert_array_equal(getattr(k, f), getattr(ref, f), err_msg=f)
    D = mech.drifts_many(Q, V)
    R = mech.rnea_many(Q, V, A)
    for i in range(n):
        c, t = mech.drifts(Q[i], V[i])
        np.testing.assert_array_equal(D[i], np.concatenate([c, t]))
        np.testing.assert_array_equal(R[i], mech.rnea(Q[i], V[i], A[i]))
    assert mech.evaluate_many(np.zeros((0, mech.nq))) == []


def _random_law(rng, tf):
    """A forward law s(t) on [0, tf] from 0 to 1 (random quintic-like smooth blend)."""
    a = rng.uniform(-0.3, 0.3)

    def law(t, k):
        u = np.asarray(t, float) / tf
        b = 10 * u**3 - 15 * u**4 + 6 * u**5  # 0 -> 1, rest to rest
        w = u**2 * (1 - u) ** 2  # a bump that keeps the ends
        if k == 0:
            return b + a * w
        if k == 1:
            return (30 * u**2 - 60 * u**3 + 30 * u**4 + a * (2 * u - 6 * u**2 + 4 * u**3)) / tf
        return (60 * u - 180 * u**2 + 120 * u**3 + a * (2 - 12 * u + 12 * u**2)) / tf**2

    return law


def test_sample_law_matches_the_per_sample_chain(robot):
    p, mech, path, _ = robot
    rng = np.random.default_rng(7)
    tf = float(p.duration)
    law = _random_law(rng, tf)
    times = np.sort(rng.uniform(0.0, tf, 25))
    traj = sample_law(mech, path, law, times)
    for k, t in enumerate(times):
        x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        st = motion_state(mech, x, xd, xdd, traj.q_full[k], check_workspace=False)
        eff = efforts(mech, st)
        np.testing.assert_allclose(traj.q_full[k], st.q, rtol=0, atol=1e-12)
        scale_v = 1.0 + np.abs(st.qd).max()
        np.testing.assert_allclose(traj.qd[k], st.qd[mech.actuated_indices], atol=1e-12 * scale_v)
        scale_a = 1.0 + np.abs(st.qdd).max()
        np.testing.assert_allclose(traj.qdd[k], st.qdd[mech.actuated_indices], atol=1e-11 * scale_a)
        # the efforts: the (na, na) projected balance against the (nv, nv) one, to the
        # conditioning of the balance (its rcond times round-off)
        tol = 1e-13 / max(eff.rcond, 1e-6) * (1.0 + np.abs(eff.tau).max())
        np.testing.assert_allclose(traj.tau[k], eff.tau, rtol=0, atol=tol)
        assert traj.type2[k] == pytest.approx(type2_indicator(mech, st.kin), abs=1e-13)


def test_deferred_indicator_is_the_exact_one_and_travels_with_copies(robot):
    import copy
    import pickle

    from crossing.sampling import SampledTrajectory, locus_times, type2_signs
    from crossing.singularity import find_sign_changes, signed_rcond_batch, type2_matrix

    p, mech, path, method = robot
    sol = crossing.plan(p, method)
    assert sol.found, sol.message
    traj = sample_law(mech, path, sol.law, sol.trajectory.t, crossing_time=sol.crossing_time)
    assert isinstance(traj, SampledTrajectory)
    sign = traj.type2_sign.copy()
    k = len(traj.t) // 3
    one = traj.type2_at(k)
    # what the user reads: the batched exact indicator of every sample's own [Jc; S]
    ref = signed_rcond_batch(np.array([type2_matrix(mech, mech.evaluate(q)) for q in traj.q_full]))
    locus = locus_times(mech, path, sol.law, traj)  # before the column is computed
    pickled = pickle.loads(pickle.dumps(traj))
    np.testing.assert_array_equal(traj.type2, ref)
    np.testing.assert_array_equal(pickled.type2, ref)
    np.testing.assert_array_equal(copy.copy(traj).type2, ref)
    np.testing.assert_array_equal(sign, np.sign(ref))
    np.testing.assert_array_equal(type2_signs(traj), np.sign(ref))
    assert one == ref[k]
    # the locus from the signs + per-bracket values: the roots of the full column's brackets
    vals = ref.copy()
    if traj.crossing_index is not None:
        vals[traj.crossing_index] = 0.0
    known = dict(zip(traj.t.tolist(), vals.tolist(), strict=True))
    from crossing.kinematics import solve_pose

    def f(tk):
        if tk in known:
            return known[tk]
        j = int(np.clip(np.searchsorted(traj.t, tk), 1, len(traj.t) - 1))
        x = path(float(sol.law(tk, 0)))
        kin = solve_pose(mech, x, traj.q_full[j - 1], check_workspace=False)
        return type2_indicator(mech, kin)

    assert locus == find_sign_changes(f, traj.t, vals, xtol=1e-12)
    assert len(locus) >= 1


WELD = """<mujoco><worldbody>
<body name="a"><joint name="j1" type="hinge" axis="0 0 1" ref="30" range="-90 90"/>
 <inertial pos="0.5 0 0" mass="1" diaginertia="1e-4 0.1 0.1"/><site name="tip" pos="1 0 0"/></body>
<body name="b"><joint name="j2" type="hinge" axis="0 0 1" ref="30"/>
 <inertial pos="0.5 0 0" mass="2" diaginertia="1e-4 0.2 0.2"/></body>
</worldbody><equality><weld name="W" body1="a" body2="b"/></equality></mujoco>"""


def test_batched_reads_of_rotation_closures_and_yaw_tasks_bit_for_bit(tmp_path):
    """A weld's rotation rows (log3) and an rz task: evaluate_many equals evaluate."""
    from crossing import loaders

    (tmp_path / "w.xml").write_text(WELD)
    spec = loaders.load_robot(
        {"model": "w.xml", "actuated": ["j1"], "task": {"th": {"frame": "tip", "kind": "rz"}}},
        tmp_path,
    )
    mech = spec.build(spec.defaults)
    assert mech._rot_rows and mech._rpy_frames  # the rows under test exist
    Q = np.random.default_rng(3).uniform(-1.2, 1.2, (37, mech.nq))
    for q, k in zip(Q, mech.evaluate_many(Q), strict=True):
        ref = mech.evaluate(q)
        np.testing.assert_array_equal(k.values, ref.values)
        np.testing.assert_array_equal(k.jacobian, ref.jacobian)
