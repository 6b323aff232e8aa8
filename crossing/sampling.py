"""A timing law on a path -> samples: the time grid around the pole, poses, efforts.

One place for what every method does after choosing a law ``s(t)`` on a path ``x(s)``:

* :func:`sample_times`: the problem's uniform grid with the crossing instant merged in
  (the finite limit is evaluated exactly there) or, for a law that violates the crossing
  condition, kept off the pole;
* :func:`sample_law`: joint motion (closure solve with continuation), efforts through the
  closure (numeric Pinocchio at every sample) and the Type 2 indicator, with the
  per-sample linear algebra batched;
* :func:`law_remarks`, :func:`locus_times`, :func:`residual_of_law`: the checks every
  sampled law gets.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from crossing._poses import path_poses
from crossing.dynamics import crossing_residual, efforts_limit
from crossing.errors import UnreachablePoseError
from crossing.kinematics import (
    MotionState,
    joint_acceleration,
    joint_velocity,
    motion_state,
    solve_pose,
)
from crossing.mechanism import ClosedLoopMechanism
from crossing.path import LinePath
from crossing.singularity import (
    find_sign_changes,
    normalised_signs,
    signed_rcond_of,
    type2_indicator,
)
from crossing.trajectory import Trajectory

__all__ = [
    "SEGMENT_TOL",
    "SampledTrajectory",
    "type2_signs",
    "sample_times",
    "sample_law",
    "law_remarks",
    "locus_times",
    "residual_of_law",
    "residual_at",
]

SEGMENT_TOL = 1e-4
"""The tolerance on the path segment, in its parameter ``s`` (1e-4 of the line: 28 um on
the five-bar thesis line): a timing law that leaves [0, 1] by at most this much, or runs
backwards over at most this much of ``s``, draws no warning from :func:`law_remarks`
(the eighth-order thesis law dips below s = 0 by about a tenth of it just after the
start; docs/planning.md, "The tolerance on the segment")."""


class _DeferredIndicator:
    """The ``[Jc; S]`` of every sample, kept for the indicator's LUs (signs) and SVDs.

    Only the stack's structural nonzeros are kept ((N, nnz) and the (n, n) pattern: the
    frame Jacobians' zero columns and the planar zero rows), rebuilt exactly on use; the
    values are those of :func:`crossing.singularity.signed_rcond_batch` of the stack,
    bit for bit (the same row normalisation, slogdets and SVDs, batched).
    """

    def __init__(self, A: np.ndarray) -> None:
        self.shape = A.shape
        self.pattern = (A != 0.0).any(axis=0)
        self.values = A[:, self.pattern]
        self._sign: np.ndarray | None = None

    def _stack(self, rows: slice) -> np.ndarray:
        vals = self.values[rows]
        A = np.zeros((len(vals), *self.shape[1:]))
        A[:, self.pattern] = vals
        return A

    @property
    def sign(self) -> np.ndarray:
        """(N,) ``sign(det)`` of each row-normalised stack (its LU; no SVD)."""
        if self._sign is None:
            self._sign = normalised_signs(self._stack(slice(None)))[1]
        return self._sign

    def __call__(self, k: int | None = None) -> np.ndarray:
        """(N,) the indicator of every sample; with ``k``: (1,) of sample ``k`` alone."""
        rows = slice(None) if k is None else slice(k, k + 1)
        An, sign = normalised_signs(self._stack(rows))
        if k is None:
            self._sign = sign
        return signed_rcond_of(An, sign)


class SampledTrajectory(Trajectory):
    """A :class:`~crossing.trajectory.Trajectory` of :func:`sample_law`.

    ``type2`` is the exact indicator of every sample
    (:func:`crossing.singularity.signed_rcond_batch` of its ``[Jc; S]``), computed when
    first read (a CSV, a plot, a caller), not while sampling: the LUs and SVDs of the
    row-normalised ``[Jc; S]`` were the largest cost of a sample on a large tree (the
    PAMINSA's 31x31) and loops that read only the motion and the efforts (sweeps,
    design studies, verification) never need them. :attr:`type2_sign` (N,) is its sign
    from the LUs alone (bit for bit the sign of ``type2``), :meth:`type2_at` one
    sample's value. Copies and pickles carry the computed values.
    """

    @property  # type: ignore[override]
    def type2(self) -> np.ndarray:
        """(N,) signed Type 2 indicator (see :mod:`crossing.singularity`)."""
        v = self.__dict__["_type2"]
        if isinstance(v, _DeferredIndicator):
            v = self.__dict__["_type2"] = v()
        return v

    @type2.setter
    def type2(self, value) -> None:
        self.__dict__["_type2"] = value

    @property
    def type2_sign(self) -> np.ndarray:
        """(N,) the sign (-1, 0, 1) of :attr:`type2`, without its SVDs."""
        v = self.__dict__["_type2"]
        return v.sign if isinstance(v, _DeferredIndicator) else np.sign(v)

    def type2_at(self, k: int) -> float:
        """:attr:`type2` of sample ``k`` alone (one SVD when the column is not computed)."""
        v = self.__dict__["_type2"]
        return float(v(k)[0] if isinstance(v, _DeferredIndicator) else v[k])

    def __getstate__(self) -> dict:
        self.type2  # noqa: B018  (computed before a copy or a pickle)
        return dict(self.__dict__)


def type2_signs(traj: Trajectory) -> np.ndarray:
    """(N,) sign of ``traj.type2`` (without its SVDs for a :class:`SampledTrajectory`)."""
    sign = getattr(traj, "type2_sign", None)
    return np.sign(np.asarray(traj.type2, float)) if sign is None else sign


def _merge_tol(tf: float, dt: float) -> float:
    """Grid points closer than this to the crossing instant are merged into it [s]."""
    return max(1e-9 * max(1.0, abs(tf)), 1e-6 * dt)


def sample_times(
    tf: float,
    samples: int,
    crossing_time: float | None = None,
    *,
    pole: float | None = None,
) -> tuple[np.ndarray, float | None]:
    """The sample instants [s] on ``[0, tf]`` and the crossing instant on the grid.

    Args:
        tf: duration [s].
        samples: number of uniform samples (the problem's ``plan.samples``).
        crossing_time: an instant that must be a sample (the planned crossing, where the
            efforts are the finite limit): uniform points within rounding of it (closer
            than ``max(1e-9 max(1, tf), 1e-6 dt)``) are replaced by it, so that no two
            samples are a few ulp apart (a near-pole solve and duplicate ``t`` rows).
        pole: an instant where the efforts have a pole (a law that violates the crossing
            condition): a uniform point that close to it moves half a step earlier.

    Returns:
        ``(times, crossing_time)``: (N,) strictly increasing instants, and
        ``crossing_time`` (None when not given).
    """
    t = np.linspace(0.0, float(tf), int(samples))
    dt = t[1] - t[0]
    tol = _merge_tol(tf, dt)
    if crossing_time is not None:
        ts = float(crossing_time)
        t = np.concatenate([t[np.abs(t - ts) >= tol], [ts]])
        t.sort()
        return t, ts
    if pole is not None:
        close = np.abs(t - pole) < tol
        t[close] = pole - 0.5 * dt
        t.sort()
    return t, None


def _motions(path, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray):
    """(N, nt) x, xd, xdd of a path at (N,) path states (vectorised for a line)."""
    if isinstance(path, LinePath):
        d = np.asarray(path.end, float) - np.asarray(path.start, float)
        X = np.asarray(path.start, float)[None, :] + s[:, None] * d[None, :]
        return X, sd[:, None] * d[None, :], sdd[:, None] * d[None, :]
    mot = [path.motion(s[k], sd[k], sdd[k]) for k in range(len(s))]
    return tuple(np.array([m[i] for m in mot], float) for i in range(3))


def _projected_efforts(mech: ClosedLoopMechanism, G: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(N, na) actuator efforts balancing the tree efforts ``B`` (N, nv) through the closure.

    ``RNEA = S^T tau + Jc^T lam`` projected on the closure's motions ``G`` (N, nv, nt)
    (``Jc G = 0``, ``Jt G = I``): ``(S G)^T tau = G^T RNEA`` (virtual power; the closure
    forces do no work), an (na, na) solve per sample in place of the (nv, nv) balance
    ``[S; Jc]^T [tau; lam] = RNEA`` of :func:`crossing.dynamics.efforts` (the same
    efforts, to the conditioning of either system; singular at the same Type 2 poses).
    """
    ai = mech.actuated_indices
    SG = G[:, ai, :]  # (N, na, nt): actuated rows of G
    GtB = (B[:, None, :] @ G)[:, 0, :]  # (N, nt)
    return np.linalg.solve(SG.transpose(0, 2, 1), GtB[:, :, None])[:, :, 0]


def sample_law(
    mech: ClosedLoopMechanism,
    path,
    law: Callable[..., Any],
    times: np.ndarray,
    crossing_time: float | None = None,
) -> SampledTrajectory:
    """Sample ``x(s(t))`` on ``times``: joint motion, efforts and the Type 2 indicator.

    Args:
        mech: the mechanism.
        path: the path ``x(s)`` (:class:`~crossing.path.LinePath` or ``TimedPath``).
        law: ``law(t, order)``: ``d^order s / dt^order`` at the (N,) times [1/s^order].
        times: (N,) increasing sample instants [s] (see :func:`sample_times`).
        crossing_time: the planned crossing instant [s], one of ``times``: there the
            efforts are the finite limit of :func:`~crossing.dynamics.efforts_limit`;
            elsewhere the direct solve of the balance through the closure.

    Raises:
        UnreachablePoseError: a sample is outside the workspace (message names t and s).
    """
    times = np.asarray(times, float)
    n = len(times)
    s, sd, sdd = (np.asarray(law(times, k), float) * np.ones(n) for k in range(3))
    X, XD, XDD = _motions(path, s, sd, sdd)
    kins = path_poses(
        mech, X, labels=lambda k: f"at t = {times[k]:.6g} s (s = {s[k]:.6g})", path=path, s=s
    )
    cidx = None
    if crossing_time is not None:
        hit = np.flatnonzero(times == crossing_time)
        cidx = int(hit[0]) if hit.size else None
    if cidx is not None:  # the singular sample: its pose to round-off (residual, limit)
        kins[cidx] = solve_pose(mech, X[cidx], kins[cidx].q, tol=1e-16, max_iter=4)
    na, nt = mech.n_act, mech.n_task
    nc = kins[0].closure.size
    A1 = np.array(  # (N, nv, nv) [Jc; Jt], regular through Type 2 (the states' own stacks)
        [
            k.jacobian
            if k.jacobian is not None
            else np.concatenate([k.closure_jacobian, k.task_jacobian])
            for k in kins
        ]
    )
    Jc = A1[:, :nc]  # (N, nc, nv)
    Sel = np.broadcast_to(mech.S, (n, *mech.S.shape))
    Q = np.array([k.q for k in kins])
    # G = [Jc; Jt]^-1 [0; I] (N, nv, nt): the joint motion of a unit task velocity on the
    # closure; qd = G xd, and the efforts are the balance projected on those motions
    E = np.zeros((nc + nt, nt))
    E[nc:] = np.eye(nt)
    G = np.linalg.solve(A1, np.broadcast_to(E, (n, nc + nt, nt)))
    QD = (G @ XD[:, :, None])[:, :, 0]
    drift = mech.drifts_many(Q, QD)  # (N, nv) [closure drift; task drift]
    rhs = np.concatenate([-drift[:, :nc], XDD - drift[:, nc:]], axis=1)
    QDD = np.linalg.solve(A1, rhs[:, :, None])[:, :, 0]
    B = mech.rnea_many(Q, QD, QDD)
    tau = np.zeros((n, na))
    regular = np.ones(n, bool)
    if cidx is not None:
        regular[cidx] = False
    tau[regular] = _projected_efforts(mech, G[regular], B[regular])
    if cidx is not None:
        c = cidx
        here = MotionState(X[c], XD[c], XDD[c], Q[c], QD[c], QDD[c], kins[c])  # solved above

        def state_at(t: float) -> MotionState:
            if t == crossing_time:
                return here
            x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
            return motion_state(mech, x, xd, xdd, Q[cidx], check_workspace=False)

        eff, _ = efforts_limit(mech, state_at, float(crossing_time))
        tau[cidx] = eff.tau
    ai = mech.actuated_indices
    return SampledTrajectory(  # type2: [Jc; S] of each sample, its SVDs when first read
        robot=mech.name,
        task_names=tuple(mech.task_names),
        actuator_names=tuple(mech.actuator_names),
        effort_units=tuple(mech.effort_units),
        t=times,
        s=s,
        s_d=sd,
        s_dd=sdd,
        x=X,
        xd=XD,
        xdd=XDD,
        q=mech.actuated_positions(Q),
        qd=QD[:, ai],
        qdd=QDD[:, ai],
        tau=tau,
        type2=_DeferredIndicator(np.concatenate([Jc, Sel], axis=1)),
        q_full=Q,
        crossing_index=cidx,
        ball_joints=mech.ball_joints,
    )


def law_remarks(
    mech: ClosedLoopMechanism,
    path,
    law: Callable[..., Any],
    t0: float,
    tf: float,
    n: int = 2001,
    *,
    s_star: float | None = None,
) -> tuple[list[str], str | None]:
    """(warnings, refusal) for a timing law ``s(t)`` on ``[t0, tf]`` [s].

    ``law(t, order)`` gives ``d^order s / dt^order`` [1/s^order] at the (n,) times ``t``;
    it is checked on ``n`` uniform times. Leaving [0, 1] by more than :data:`SEGMENT_TOL`,
    or going backwards over more than :data:`SEGMENT_TOL` of ``s``, is a warning (a string
    of the list) while the poses stay reachable (a line extends beyond its ends); an
    unreachable extreme pose is a refusal (the second item, else None).
    ``s_star``: the crossing's path parameter; the "runs backwards" warning then names
    the ``timing.crossing_time`` of a uniform pace through it (``s* tf``).
    """
    tt = np.linspace(t0, tf, n)
    s, sd = law(tt, 0), law(tt, 1)
    notes: list[str] = []
    tol = SEGMENT_TOL
    for k in (int(np.argmin(s)), int(np.argmax(s))):
        try:
            solve_pose(mech, path(s[k]))
        except UnreachablePoseError as e:
            return notes, f"the law reaches s = {s[k]:.4g} at t = {tt[k]:.4g} s: {e}"
    if np.min(s) < -tol or np.max(s) > 1 + tol:
        k = int(np.argmin(s)) if np.min(s) < -tol else int(np.argmax(s))
        notes.append(
            f"the law leaves the segment [0, 1] of the path: s = {s[k]:.4g} at t = {tt[k]:.4g} s"
            f" (the poses stay reachable; tolerance {tol:g})"
        )
    back = float(np.max(np.maximum.accumulate(s) - s))  # largest stretch of s run backwards
    if back > tol and np.min(sd) < 0:
        k = int(np.argmin(sd))
        msg = (
            f"the law runs backwards: s_d = {sd[k]:.4g} 1/s at t = {tt[k]:.4g} s (over "
            f"{back:.3g} of s; tolerance {tol:g})"
        )
        if s_star is not None:
            msg += (
                f"; a timing.crossing_time near s* tf = {s_star * (tf - t0) + t0:.4g} s "
                "(the crossing at a uniform pace) avoids it"
            )
        notes.append(msg)
    return notes, None


def locus_times(
    mech: ClosedLoopMechanism, path, law: Callable[..., Any], traj: Trajectory
) -> list[float]:
    """Instants [s] at which the sampled motion ``traj`` of ``law`` meets the Type 2 locus.

    Sign changes of ``traj.type2`` (N,) between samples, refined by root-finding the
    indicator of the pose ``path(law(t))`` (to 1e-12 s); the planned crossing sample
    (``traj.crossing_index``) counts as a zero.
    """
    t = traj.t
    cidx = traj.crossing_index
    vals = np.array(type2_signs(traj), float)  # the brackets: sign changes between samples
    if cidx is not None:
        vals[cidx] = 0.0
    index = dict(zip(t.tolist(), range(len(t)), strict=True))
    at = getattr(traj, "type2_at", lambda k: float(traj.type2[k]))

    def f(tk: float) -> float:
        k = index.get(tk)
        if k is not None:  # a sample: its own value (brackets keep the samples' signs)
            return 0.0 if k == cidx else at(k)
        k = int(np.clip(np.searchsorted(t, tk), 1, len(t) - 1))
        kin = solve_pose(mech, path(float(law(tk, 0))), traj.q_full[k - 1], check_workspace=False)
        return type2_indicator(mech, kin)

    return find_sign_changes(f, t, vals, xtol=1e-12)


def residual_of_law(
    mech: ClosedLoopMechanism,
    path,
    law: Callable[..., Any],
    t: float,
    q_guess: np.ndarray | None = None,
) -> float:
    """``n . RNEA`` (``t_s . W_p``) of the motion ``path(law(t))`` at the instant ``t`` [s].

    ``q_guess``: (nq,) joint positions near the pose (closure solve start), e.g. the
    nearest sample's ``q_full``. Returns N or N m (0 when the crossing condition holds).
    """
    x, xd, xdd = path.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
    st = motion_state(mech, x, xd, xdd, q_guess, check_workspace=False)
    return float(crossing_residual(mech, st.kin, st.qd, st.qdd))


def residual_at(mech: ClosedLoopMechanism, traj: Trajectory, k: int | None) -> float | None:
    """``n . RNEA`` recomputed from the task motion of sample ``k`` of ``traj`` [N or N m].

    The pose is solved again from the sample's ``x`` (numeric Pinocchio), not taken
    from the trajectory. None when ``k`` is None.
    """
    if k is None:
        return None
    kin = solve_pose(mech, traj.x[k], traj.q_full[k], check_workspace=False)
    qd = joint_velocity(kin, traj.xd[k])
    qdd = joint_acceleration(mech, kin, qd, traj.xdd[k])
    return crossing_residual(mech, kin, qd, qdd)
