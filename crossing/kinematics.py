"""Closed-loop kinematics: closure solve, velocity and acceleration propagation.

The square system ``[Jc; Jt]`` (closure Jacobian stacked with the task Jacobian, nv x nv)
maps joint velocities to (closure velocity = 0, task velocity). It is singular only at
Type 1 (serial) singularities, so it stays invertible through a Type 2 crossing. With
idle motions, ``Jc`` carries the idle rows ``E(q)`` of the mechanism (``E v = 0``): the
velocities and accelerations solved here are the minimum-norm ones (no idle component),
and Newton steps are minimum-norm too. Configurations move by ``mech.integrate``
(the Lie group of the joints: quaternions for ball joints).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from crossing import _pin
from crossing.errors import CrossingError, UnreachablePoseError
from crossing.mechanism import ClosedLoopMechanism, KinematicState

__all__ = [
    "MotionState",
    "solve_pose",
    "solve_poses",
    "joint_velocity",
    "joint_acceleration",
    "motion_state",
]

ROUNDOFF = 1e-12
"""Relative residual at which a Newton step is taken only if the full or the half step
lowers it (round-off: :func:`solve_pose`'s default tolerance)."""
LINE_SEARCH = 20
"""Most step halvings of one Newton step."""
_TRIALS = ((0, 1), (1, 3), (3, 7), (7, LINE_SEARCH))
"""Line-search trials of :func:`solve_poses` evaluated together (step 1, then 1/2 and
1/4, ...): a row searching long costs four batched evaluations, not twenty."""
ACCEPT = 1e-9
"""Relative residual above which a pose has no assembly (the solve did not converge)."""


@dataclass(frozen=True)
class MotionState:
    """Task and joint motion at one instant.

    Attributes:
        x, xd, xdd: (nt,) task position [m, rad], velocity, acceleration.
        q: (nq,) joint positions [rad, m; quaternions for ball joints].
        qd, qdd: (nv,) joint velocities and accelerations.
        kin: the :class:`KinematicState` at q.
    """

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    kin: KinematicState


def _stack(kin: KinematicState) -> np.ndarray:
    """(nv, nv) ``[Jc; Jt]`` (the state's own stack when it has one)."""
    if kin.jacobian is not None:
        return kin.jacobian
    return np.vstack([kin.closure_jacobian, kin.task_jacobian])


def _residual(kin: KinematicState, x: np.ndarray) -> np.ndarray:
    """(nv,) ``[closure; task - x]``."""
    return np.concatenate([kin.closure, kin.task - x])


def residual_norm(kin: KinematicState, x: np.ndarray) -> float:
    """``max |[closure; task - x]|`` at ``kin`` for the pose ``x`` (nt,); NaN if not finite.

    On Python floats: for a few dozen entries that is several times cheaper than numpy's
    ufuncs (whose dispatch is slowed by the dtypes Pinocchio's bindings register).
    """
    c, t = kin.closure.tolist(), kin.task.tolist()
    if not math.isfinite(sum(c) + sum(t)):  # NaN or inf somewhere (max() may skip a NaN)
        return math.nan
    e = max(map(abs, map(operator.sub, t, x.tolist())), default=0.0)
    return max(max(map(abs, c), default=0.0), e)


def solve_pose(
    mech: ClosedLoopMechanism,
    x: np.ndarray,
    q_guess: np.ndarray | None = None,
    *,
    tol: float = 1e-12,
    max_iter: int = 50,
    check_workspace: bool = True,
) -> KinematicState:
    """Joint positions of every joint for the task pose ``x`` (nt,), on the closure.

    Starts from ``q_guess`` if given (continuation along a motion), else from the robot's
    analytic inverse kinematics, and refines with Newton's method on
    ``[closure(q); task(q) - x] = 0``.

    Raises:
        UnreachablePoseError: no assembly at ``x`` (the analytic IK says so, Newton does
            not converge, or a workspace limit of the robot is violated).
    """
    x = np.asarray(x, dtype=float)
    xs = x.tolist() if x.shape == (mech.n_task,) else None
    if xs is None or not all(map(math.isfinite, xs)):
        raise UnreachablePoseError(
            f"pose must be {mech.n_task} finite numbers ({', '.join(mech.task_names)}), got {x}",
            x=x,
        )
    _require_analysed(mech)
    if q_guess is None:
        if mech.ik_guess is None:
            q = _pin.neutral(mech.model) if mech.nq != mech.nv else np.zeros(mech.nq)
        else:
            q = np.asarray(mech.ik_guess(x), dtype=float)
    else:
        q = np.array(q_guess, dtype=float)
    if mech.nq != mech.nv:
        q = mech.normalize(q)
    kin = mech.evaluate(q)
    scale = 1.0 + max(map(abs, xs), default=0.0)
    err = residual_norm(kin, x)
    for _ in range(max_iter):
        if err <= tol * scale or err != err:  # converged, or NaN (refused below)
            break
        F = _residual(kin, x)
        J = _stack(kin)
        try:
            dq = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            dq = np.linalg.lstsq(J, -F, rcond=None)[0]
        # backtracking line search on |F|; at round-off (a residual solve_pose's default
        # already accepts, asked for more) the full and the half step only, and none
        # that lowers |F| ends the solve where it is
        at_roundoff = err <= ROUNDOFF * scale
        step = 1.0
        for _ls in range(2 if at_roundoff else LINE_SEARCH):
            kin_new = mech.evaluate(mech.integrate(q, step * dq))
            err_n = residual_norm(kin_new, x)
            if err_n < err:  # False for NaN
                break
            step *= 0.5
        else:
            if at_roundoff:
                break
        q = mech.integrate(q, step * dq)
        kin, err = kin_new, err_n
    if not err <= ACCEPT * scale:  # NaN fails too
        raise UnreachablePoseError(
            f"{mech.name}: pose {_fmt(mech, x)} is not reachable (closure residual "
            f"{err:.2e}); move it inside the workspace",
            x=x,
        )
    if check_workspace:
        msg = mech.check_workspace(kin.q, x)
        if msg:
            raise UnreachablePoseError(
                f"{mech.name}: pose {_fmt(mech, x)} violates {msg}", x=x, limit=msg
            )
    return kin


def _require_analysed(mech: ClosedLoopMechanism) -> None:
    if mech.analysed is None:
        raise CrossingError(
            f"{mech.name}: its closure rows are redundant or it has idle motions, decided at an "
            "assembled configuration: give the mechanism a seed (crossing.assembly.assemble, "
            "then mech.set_seed)"
        )


def solve_poses(
    mech: ClosedLoopMechanism,
    X: np.ndarray,
    Q_guess: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> tuple[list[KinematicState], np.ndarray]:
    """:func:`solve_pose`'s Newton iteration on N poses at once, from given guesses.

    The same iteration row by row (the residual ``[closure; task - x]``, the tolerance
    ``tol (1 + max|x|)``, the minimum-norm step of ``[Jc; Jt]``, the backtracking line
    search and its round-off rule, ``mech.integrate`` on the configuration manifold),
    with the model evaluated by :meth:`ClosedLoopMechanism.stacks_many` and the steps by
    one stacked ``np.linalg.solve``; each iteration works on the rows not yet finished.
    No workspace check and no error: a row that does not converge is reported in the
    mask (:func:`solve_pose` from the same guess words why).

    Args:
        mech: the mechanism.
        X: (N, nt) task poses [m, rad].
        Q_guess: (N, nq) starting configurations.
        tol: relative closure tolerance (as :func:`solve_pose`'s).
        max_iter: Newton iterations at most.

    Returns:
        ``(states, converged)``: the N final :class:`KinematicState` and an (N,) bool
        mask, True where the residual is at most ``1e-9 (1 + max|x|)`` (where
        :func:`solve_pose` returns instead of raising).
    """
    _require_analysed(mech)
    nt, nv = mech.n_task, mech.nv
    X = np.asarray(X, dtype=float).reshape(-1, nt)
    n = len(X)
    Q = np.array(Q_guess, dtype=float).reshape(n, mech.nq)
    if n == 0:
        return [], np.zeros(0, bool)
    manifold = mech.nq != nv
    if manifold:
        Q = np.array([mech.normalize(q) for q in Q])
    Xp = np.zeros((n, nv))  # the poses padded to [0; x]
    Xp[:, nv - nt :] = X
    finite = np.isfinite(X).all(axis=1)
    scale = 1.0 + np.abs(X).max(axis=1)
    val, jac = mech.stacks_many(Q)
    Qk = Q.copy()  # the configurations the states (val, jac) are at
    err = _errors(val, Xp)
    err[~finite] = np.nan
    live = np.flatnonzero(finite)
    for _ in range(max_iter):
        e = err[live]
        live = live[~(e <= tol * scale[live]) & (e == e)]  # not converged, not NaN
        if not live.size:
            break
        el, sl = err[live], scale[live]
        dq = _steps(jac[live], Xp[live] - val[live])
        at_roundoff = el <= ROUNDOFF * sl
        tries = np.where(at_roundoff, 2, LINE_SEARCH)
        n_l = len(live)
        step = np.ones(n_l)  # the step q moves by: the accepted one, or halved past the last
        accepted = np.zeros(n_l, bool)
        q_try = np.empty((n_l, mech.nq))
        v_try, j_try, e_try = np.empty((n_l, nv)), np.empty((n_l, nv, nv)), el.copy()
        search = np.arange(n_l)
        for lo, hi in _TRIALS:  # trials lo..hi-1 of the rows still searching, at once
            search = search[tries[search] > lo]
            if not search.size:
                break
            ns = len(search)
            if hi - lo == 1:  # one trial per row (the full step: most rows end here)
                cnt, pos, ls, r = None, np.arange(ns), np.full(ns, lo), search
                last = pos
            else:
                cnt = np.minimum(hi, tries[search]) - lo
                last = np.cumsum(cnt) - 1
                pos = np.repeat(np.arange(ns), cnt)  # index into search of each trial
                ls = lo + np.arange(len(pos)) - np.repeat(last + 1 - cnt, cnt)
                r = search[pos]
            qt = mech.integrate_many(Q[live[r]], (0.5**ls)[:, None] * dq[r])
            vt, jt = mech.stacks_many(qt)
            et = _errors(vt, Xp[live[r]])
            good = et < el[r]  # False for NaN
            if cnt is None:
                first = np.where(good, pos, -1)
            else:  # each row's first improving trial (its trials are contiguous, in order)
                big = len(pos)
                first = np.minimum.reduceat(np.where(good, np.arange(big), big), last + 1 - cnt)
                first[first == big] = -1
            exhausted = (first < 0) & (tries[search] <= hi)
            pick = np.where(first >= 0, first, last)  # else its last trial
            take = (first >= 0) | exhausted
            sel, k = search[take], pick[take]
            q_try[sel], v_try[sel], j_try[sel], e_try[sel] = qt[k], vt[k], jt[k], et[k]
            step[sel] = 0.5 ** (ls[k] + np.where(first[take] >= 0, 0, 1))
            accepted[search[first >= 0]] = True
            search = search[~take]
        # rows at round-off that no step improves end where they are
        done = ~accepted & at_roundoff
        go = np.flatnonzero(~done)
        rows = live[go]
        Q[live[accepted]] = q_try[accepted]
        # as solve_pose: q moves by the last step, halved once more, when none improved
        miss = np.flatnonzero(~accepted & ~at_roundoff)
        if miss.size:
            Q[live[miss]] = mech.integrate_many(Q[live[miss]], step[miss, None] * dq[miss])
        Qk[rows], val[rows], jac[rows], err[rows] = q_try[go], v_try[go], j_try[go], e_try[go]
        live = rows
    converged = err <= ACCEPT * scale  # NaN fails too
    return mech.states_of(Qk, val, jac), converged


def _errors(val: np.ndarray, Xp: np.ndarray) -> np.ndarray:
    """(N,) :func:`residual_norm` of stacked ``[closure; task]`` (N, nv) at ``[0; x]``."""
    F = val - Xp
    e = np.abs(F).max(axis=1) if F.shape[1] else np.zeros(len(F))
    e[~np.isfinite(val).all(axis=1)] = np.nan
    return e


def _steps(J: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(N, nv) Newton steps ``J^-1 rhs`` of a stack; least squares where J is singular."""
    try:
        return np.linalg.solve(J, rhs[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        out = np.empty_like(rhs)
        for k in range(len(J)):
            try:
                out[k] = np.linalg.solve(J[k], rhs[k])
            except np.linalg.LinAlgError:
                out[k] = np.linalg.lstsq(J[k], rhs[k], rcond=None)[0]
        return out


def _fmt(mech: ClosedLoopMechanism, x: np.ndarray) -> str:
    return "(" + ", ".join(f"{n}={v:.6g}" for n, v in zip(mech.task_names, x, strict=True)) + ")"


def joint_velocity(kin: KinematicState, xd: np.ndarray) -> np.ndarray:
    """(nv,) joint velocities for task velocity ``xd`` (nt,), on the closure."""
    rhs = np.concatenate([np.zeros(kin.closure.size), xd])
    return np.linalg.solve(_stack(kin), rhs)


def joint_acceleration(
    mech: ClosedLoopMechanism, kin: KinematicState, qd: np.ndarray, xdd: np.ndarray
) -> np.ndarray:
    """(nv,) joint accelerations for task acceleration ``xdd`` (nt,) at (q, qd).

    Solves ``[Jc; Jt] qdd = [-Jc_dot qd; xdd - Jt_dot qd]`` (drift from Pinocchio's
    classical frame accelerations at zero joint acceleration).
    """
    cdrift, tdrift = mech.drifts(kin.q, qd)
    rhs = np.concatenate([-cdrift, np.asarray(xdd) - tdrift])
    return np.linalg.solve(_stack(kin), rhs)


def motion_state(
    mech: ClosedLoopMechanism,
    x: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    q_guess: np.ndarray | None = None,
    check_workspace: bool = True,
) -> MotionState:
    """Full joint motion (q, qd, qdd) for a task motion (x, xd, xdd)."""
    kin = solve_pose(mech, x, q_guess, check_workspace=check_workspace)
    qd = joint_velocity(kin, np.asarray(xd, dtype=float))
    qdd = joint_acceleration(mech, kin, qd, np.asarray(xdd, dtype=float))
    return MotionState(
        x=np.asarray(x, float),
        xd=np.asarray(xd, float),
        xdd=np.asarray(xdd, float),
        q=kin.q,
        qd=qd,
        qdd=qdd,
        kin=kin,
    )
