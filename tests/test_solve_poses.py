"""solve_poses (solve_pose's Newton on many poses at once) against solve_pose, pose by pose.

References: solve_pose from the same guesses (the one-pose solver), and the closure
residual recomputed by mech.evaluate at the returned configurations. Robots: the
five-bar, the PAMINSA (31 joints, a yaw task), the MJCF Delta (ball joints, nq != nv),
the spatial RSSR (ball joints, an idle spin).
"""

import numpy as np
import pytest
from mechanism_models import rssr

import crossing
from crossing.errors import UnreachablePoseError
from crossing.kinematics import solve_pose, solve_poses

RNG = np.random.default_rng(11)


def _single(mech, X, Q, **kw):
    out = []
    for x, q in zip(X, Q, strict=True):
        try:
            out.append(solve_pose(mech, x, q, check_workspace=False, **kw))
        except UnreachablePoseError:
            out.append(None)
    return out


def _agree(mech, X, Q, **kw):
    kins, ok = solve_poses(mech, X, Q, **kw)
    ref = _single(mech, X, Q, **kw)
    assert ok.tolist() == [r is not None for r in ref]
    for k, r in enumerate(ref):
        if r is None:
            continue
        assert np.allclose(kins[k].q, r.q, rtol=0, atol=1e-13)
        assert np.allclose(kins[k].task, X[k], rtol=0, atol=1e-9)
        again = mech.evaluate(kins[k].q)  # the state is the model's at its q
        assert np.allclose(again.values, kins[k].values, rtol=0, atol=1e-15)
        assert np.max(np.abs(again.closure)) < 1e-9
    return ok


def _poses(x0, n, span, far=0.0):
    X = x0 + RNG.uniform(-span, span, (n, x0.size))
    if far:
        X[: n // 4] += RNG.uniform(-far, far, (n // 4, x0.size))  # some without assembly
    return X


@pytest.mark.parametrize(
    "name, span, far",
    [("five_bar_thesis", 0.05, 0.5), ("paminsa_thesis", 0.04, 0.6), ("delta_line", 0.02, 0.5)],
)
def test_solve_poses_is_solve_pose_pose_by_pose(name, span, far):
    problem = crossing.load_problem(name)
    mech = crossing.build_mechanism(problem)
    x0 = np.asarray(problem.path_start, float)
    q0 = solve_pose(mech, x0).q
    X = _poses(x0, 12, span)
    ok = _agree(mech, X, np.tile(q0, (len(X), 1)))
    assert ok.all()
    # far poses (some unreachable), few iterations: the same verdicts
    X = _poses(x0, 12, span, far)
    ok = _agree(mech, X, np.tile(q0, (len(X), 1)), tol=1e-10, max_iter=6)
    assert 0 < ok.sum() < len(X)


def test_solve_poses_on_the_configuration_manifold():
    mech, q0 = rssr()
    assert mech.nq != mech.nv
    x0 = mech.evaluate(q0).task
    X = _poses(x0, 12, 0.15)
    ok = _agree(mech, X, np.tile(q0, (len(X), 1)))
    assert ok.all()
    kins, _ = solve_poses(mech, X, np.tile(q0, (len(X), 1)))
    quat = np.array([k.q[1:5] for k in kins])
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)


def test_solve_poses_marks_non_finite_poses_and_takes_none(five_bar):
    q0 = solve_pose(five_bar, np.array([0.1, 0.3])).q
    X = np.array([[0.1, 0.3], [np.nan, 0.3]])
    kins, ok = solve_poses(five_bar, X, np.tile(q0, (2, 1)))
    assert ok.tolist() == [True, False]
    assert solve_poses(five_bar, np.zeros((0, 2)), np.zeros((0, 4)))[1].shape == (0,)
