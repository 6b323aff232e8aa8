"""Poses along a path by continuation, for robots with no analytic inverse kinematics.

From a seed configuration (the closure solved at the robot's reference, which picks the
assembly and working modes), the pose is carried along the task path ``x(s)`` by a
predictor (the tangent ``dq/ds = [Jc; Jt]^-1 [0; dx/ds]``) and a Newton corrector on
``[closure(q); task(q) - x(s)] = 0``, with step control: a step whose corrector does not
converge in a few iterations, or corrects by more than half the predicted motion, is
halved. A pose is never solved from zeros.

Modes are watched between samples, never switched silently:

- working modes: the sign of each leg's Type 1 indicator (:func:`leg_indicators`) and
  of the whole ``[Jc; Jt]``; a change is refused with the sample and the leg's joints;
- jumps: a joint moving by more than ``max_jump`` between two samples is refused;
- assembly modes: a sign change of the Type 2 indicator is the planned crossing, so it
  is recorded (``PathPoses.type2_changes``) and refused only beyond ``allowed_type2``;
- joint limits of the model: a pose outside them is refused with the joint and limit.

Cost per sample on fine grids: one kinematics call for the predictor, one or two for the
corrector, the sign of the Type 2 indicator (one LU); the indicator's values (one SVD
each) are computed for all samples at once at the end.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from crossing import _pin
from crossing.errors import UnreachablePoseError
from crossing.kinematics import _residual, _stack, residual_norm
from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.singularity import type2_indicators, type2_sign

__all__ = [
    "PathPoses",
    "LegGroup",
    "leg_groups",
    "leg_indicators",
    "follow_path",
    "continue_to",
    "limit_violation",
]


@dataclass(frozen=True)
class LegGroup:
    """A square block of the closure/task Jacobian whose determinant marks a working mode.

    Attributes:
        label: what it is, for messages ("closure C, joints q1, qB").
        rows: indices of the closure rows (into ``[Jc; Jt]``).
        cols: indices in v of the joints of that leg.
        joints: their names.
    """

    label: str
    rows: tuple[int, ...]
    cols: tuple[int, ...]
    joints: tuple[str, ...]


def leg_groups(mech: ClosedLoopMechanism) -> list[LegGroup]:
    """The legs of ``mech`` whose working mode has its own sign: one Jacobian block each.

    For a closure, the joints that move one of its frames and not the other are that
    side's leg. When they are as many as the closure rows and move no other row of
    ``[Jc; Jt]`` (no other closure, no task frame), ``det [Jc; Jt]`` is +-the block's
    determinant times that of the rest, so the block's determinant is the leg's Type 1
    indicator (zero when the leg is stretched or folded, its sign the leg's working
    mode). Legs that share joints with other rows (the leg carrying the platform, the
    inner loops of a pantograph) are watched through the sign of the whole ``[Jc; Jt]``.
    """
    m = mech.model
    names = {}
    for name, _iq, _nq, iv, nvj, _ in _pin.joint_dofs(m):
        for c in range(iv, iv + nvj):
            names[c] = name
    row = 0
    blocks = []  # (closure, rows, joints moving its rows, the two sides)
    for c, (fa, fb) in zip(mech.closures, mech._closure_frames, strict=True):
        sa, sb = set(_pin.frame_support(m, fa)), set(_pin.frame_support(m, fb))
        blocks.append((c, tuple(range(row, row + c.n_rows)), sa ^ sb, (sa - sb, sb - sa)))
        row += c.n_rows
    task_cols: set[int] = set(mech.idle_columns)  # idle rows E(q) couple their joints
    for fid in mech._task_frames:
        task_cols |= set(_pin.frame_support(m, fid))
    groups: list[LegGroup] = []
    for i, (c, rows, _, sides) in enumerate(blocks):
        others = task_cols.union(*(b[2] for k, b in enumerate(blocks) if k != i))
        for side in sides:
            cols = tuple(sorted(side))
            if len(cols) == len(rows) and not (set(cols) & others):
                j = tuple(names[v] for v in cols)
                groups.append(LegGroup(f"closure {c.name} (joints {', '.join(j)})", rows, cols, j))
    return groups


def leg_indicators(
    mech: ClosedLoopMechanism, kin: KinematicState, groups: Sequence[LegGroup] | None = None
) -> np.ndarray:
    """(n_legs + 1,) signed Type 1 indicators: each leg's block, then all of ``[Jc; Jt]``.

    Each is ``det / prod(row norms)`` of the block (dimensionless, 0 at the leg's Type 1
    singularity, its sign the working mode).
    """
    A = _stack(kin)
    groups = leg_groups(mech) if groups is None else groups  # [] is no legs, not "find them"
    out = [_normdet(A[np.ix_(g.rows, g.cols)]) for g in groups]
    out.append(_normdet(A))
    return np.array(out)


def _normdet(B: np.ndarray) -> float:
    n = np.linalg.norm(B, axis=1)
    n[n == 0] = 1.0
    return float(np.linalg.det(B / n[:, None]))


def limit_violation(mech: ClosedLoopMechanism, q: np.ndarray) -> str | None:
    """Message naming the first joint outside the model's position limits, or None."""
    for name, iq, lo, up in _pin.joint_table(mech.model):
        if q[iq] < lo - 1e-12 or q[iq] > up + 1e-12:
            side = f"lower limit {lo:.6g}" if q[iq] < lo else f"upper limit {up:.6g}"
            return f"joint {name} = {q[iq]:.6g} beyond its {side} (model file range)"
    return None


@dataclass(frozen=True)
class PathPoses:
    """Poses along a path.

    Attributes:
        s: (N,) path parameters [-].
        q: (N, nq) joint positions [rad or m].
        x: (N, nt) task poses [m, rad].
        type2: (N,) signed Type 2 indicator.
        type1: (N, n_legs + 1) leg Type 1 indicators (see :func:`leg_indicators`).
        type2_changes: sample indices k where the Type 2 sign differs from sample k-1.
        kin: the :class:`KinematicState` at every sample.
        evaluations: kinematics calls made (predictor + corrector).
    """

    s: np.ndarray
    q: np.ndarray
    x: np.ndarray
    type2: np.ndarray
    type1: np.ndarray
    type2_changes: list[int]
    kin: list[KinematicState]
    evaluations: int


def _tangent(path: Callable[[float], np.ndarray], s: float) -> np.ndarray:
    t = getattr(path, "tangent", None)
    if t is not None:
        return np.asarray(t(s), float)
    h = 1e-6
    return (np.asarray(path(s + h)) - np.asarray(path(s - h))) / (2 * h)


def follow_path(
    mech: ClosedLoopMechanism,
    path: Callable[[float], np.ndarray],
    s: np.ndarray,
    q_seed: np.ndarray,
    *,
    allowed_type2: int | None = None,
    check_limits: bool = True,
    max_step: float = 0.1,
    max_jump: float = 0.5,
    tol: float = 1e-12,
) -> PathPoses:
    """Carry the pose along ``path`` from ``q_seed`` by continuation (see the module doc).

    Args:
        mech: the mechanism.
        path: ``path(s) -> (nt,)`` task pose [m, rad]; ``path.tangent(s)`` used if present.
        s: (N,) increasing path parameters; the first pose is solved from ``q_seed``.
        q_seed: (nq,) configuration near ``path(s[0])`` in the wanted modes.
        allowed_type2: number of Type 2 sign changes allowed (None: any, recorded).
        check_limits: refuse poses outside the model's joint limits.
        max_step: largest predicted joint motion per continuation step [rad or m].
        max_jump: largest joint motion between two samples [rad or m].
        tol: corrector tolerance on the residual [m, rad] (times 1 + |x|).

    Raises:
        UnreachablePoseError: a pose is not reachable by continuation (the message names
            the sample), a working mode changes (the leg and its joints named), a joint
            jumps or leaves its limits (joint named), or too many Type 2 sign changes.
    """
    s = np.asarray(s, float)
    groups = leg_groups(mech)
    counter = [0]
    kin = _to_start(
        mech,
        np.asarray(path(s[0]), float),
        np.asarray(q_seed, float),
        max_step,
        tol,
        counter,
        groups,
    )
    kins = [kin]
    t1 = [leg_indicators(mech, kin, groups)]
    t2 = [type2_sign(mech, kin)]  # the indicator's own sign; its values batched below
    changes: list[int] = []
    _check_pose(mech, kin.q, 0, s[0], check_limits)
    for k in range(1, len(s)):
        kin = _advance(mech, path, s[k - 1], s[k], kins[-1], max_step, tol, counter)
        dq = mech.difference(kins[-1].q, kin.q)
        j = int(np.argmax(np.abs(dq)))
        if abs(dq[j]) > max_jump:
            raise UnreachablePoseError(
                f"{mech.name}: joint {_joint_name(mech, j)} jumps by {dq[j]:.3g} between s = "
                f"{s[k - 1]:.6g} and s = {s[k]:.6g} (sample {k}): a mode switch; refine the "
                "samples or move the path away from the singularity",
                s=float(s[k]),
                joint=_joint_name(mech, j),
            )
        ind = leg_indicators(mech, kin, groups)
        flip = np.flatnonzero(np.sign(ind) * np.sign(t1[-1]) < 0)
        if flip.size:
            g = flip[0]
            what = groups[g].label if g < len(groups) else "the whole [Jc; Jt] (a leg)"
            raise UnreachablePoseError(
                f"{mech.name}: working mode changes between s = {s[k - 1]:.6g} and s = "
                f"{s[k]:.6g} (sample {k}): the Type 1 indicator of {what} changes sign "
                f"({t1[-1][g]:.3g} -> {ind[g]:.3g}); the path crosses a Type 1 singularity: "
                "move it inside the workspace",
                s=float(s[k]),
                leg=what,
            )
        v2 = type2_sign(mech, kin)
        if v2 * t2[-1] < 0 or (v2 == 0.0) != (t2[-1] == 0.0):
            changes.append(k)
            if allowed_type2 is not None and len(changes) > allowed_type2:
                raise UnreachablePoseError(
                    f"{mech.name}: the Type 2 indicator changes sign between s = "
                    f"{s[k - 1]:.6g} and s = {s[k]:.6g} (sample {k}), change number "
                    f"{len(changes)} where {allowed_type2} is allowed: an unplanned change "
                    "of assembly mode; shorten the path",
                    s=float(s[k]),
                )
        _check_pose(mech, kin.q, k, s[k], check_limits)
        kins.append(kin)
        t1.append(ind)
        t2.append(v2)
    return PathPoses(
        s=s,
        q=np.array([k.q for k in kins]),
        x=np.array([k.task for k in kins]),
        type2=type2_indicators(mech, kins),
        type1=np.array(t1),
        type2_changes=changes,
        kin=kins,
        evaluations=counter[0],
    )


def continue_to(
    mech: ClosedLoopMechanism,
    x: np.ndarray,
    q_seed: np.ndarray,
    *,
    check_limits: bool = True,
    tol: float = 1e-12,
) -> KinematicState:
    """The pose at ``x`` (nt,) reached from ``q_seed`` along the straight task line.

    Used as the inverse-kinematics guess of model-file robots: the seed's pose is joined
    to ``x`` by a straight line followed by continuation (Type 2 crossings allowed: they
    are how the far side of the locus is reached; working-mode changes refused).
    """
    x = np.asarray(x, float)
    poses = follow_path(
        mech, lambda _s: x, np.array([0.0]), q_seed, check_limits=check_limits, tol=tol
    )
    return poses.kin[0]


def _to_start(mech, x, q_seed, max_step, tol, counter, groups) -> KinematicState:
    """The pose at x reached from the assembled q_seed along the straight task line."""
    kin = mech.evaluate(q_seed)
    counter[0] += 1
    res = float(np.max(np.abs(kin.closure))) if kin.closure.size else 0.0
    if not res <= 1e-8:
        raise UnreachablePoseError(
            f"{mech.name}: the seed does not assemble (closure residual {res:.3g}); start "
            "from an assembled configuration (mech.seed, or a pose solved before)",
            residual=res,
        )
    x0 = kin.task
    if np.max(np.abs(x - x0)) <= tol * (1 + np.max(np.abs(x))):
        return kin

    def line(si: float) -> np.ndarray:
        return x0 + si * (x - x0)

    line.tangent = lambda si: x - x0  # type: ignore[attr-defined]
    try:
        new = _advance(mech, line, 0.0, 1.0, kin, max_step, tol, counter)
    except UnreachablePoseError as e:
        raise UnreachablePoseError(
            f"{mech.name}: the pose {_fmt(mech, x)} is not reachable from the seed along the "
            f"straight line from {_fmt(mech, x0)} ({e}); move the seed (robot.reference) or "
            "the path start",
            x=x,
        ) from None
    a, b = leg_indicators(mech, kin, groups), leg_indicators(mech, new, groups)
    bad = np.flatnonzero(np.sign(a) * np.sign(b) < 0)
    if bad.size:
        what = groups[bad[0]].label if bad[0] < len(groups) else "[Jc; Jt]"
        raise UnreachablePoseError(
            f"{mech.name}: the pose {_fmt(mech, x)} is reached from the seed only through a "
            f"working-mode change (Type 1 indicator of {what}); move the seed or the path",
            x=x,
        )
    return new


def _advance(mech, path, s0, s1, kin, max_step, tol, counter) -> KinematicState:
    """Continuation from (s0, kin) to s1 with step control."""
    sig = s0
    h = s1 - s0
    hmin = 1e-9 * max(abs(s1 - s0), 1e-12)
    while sig < s1:
        A = _stack(kin)
        rhs = np.concatenate([np.zeros(kin.closure.size), _tangent(path, sig)])
        try:
            dqds = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            dqds = np.linalg.lstsq(A, rhs, rcond=None)[0]
        speed = float(np.max(np.abs(dqds)))
        h = min(h, s1 - sig, max_step / speed if speed > 0 else np.inf)
        while True:
            pred = mech.integrate(kin.q, h * dqds)
            new = _correct(mech, np.asarray(path(sig + h), float), pred, tol, 6, counter)
            if new is not None:
                corr = float(np.max(np.abs(mech.difference(pred, new.q))))
                if corr <= 0.5 * max(h * speed, 1e-9) + 1e-9:
                    break
            h *= 0.5
            if h < hmin:
                raise UnreachablePoseError(
                    f"{mech.name}: the continuation stalls at path parameter s = {sig:.6g} "
                    f"(pose {_fmt(mech, path(sig))}, next sample at s = {s1:.6g}): a Type 1 "
                    "singularity or the workspace boundary; move the path inside the workspace",
                    s=float(sig),
                )
        sig = s1 if s1 - (sig + h) <= 1e-15 * max(1.0, abs(s1)) else sig + h
        kin = new
        h *= 2.0
    return kin


def _correct(mech, x, q, tol, max_iter, counter) -> KinematicState | None:
    """Newton on [closure; task - x] from q; None if it does not converge."""
    scale = 1.0 + max(map(abs, x.tolist()), default=0.0)
    kin = mech.evaluate(q)
    counter[0] += 1
    for _ in range(max_iter):
        err = residual_norm(kin, x)
        if err != err:  # not finite
            return None
        if err <= tol * scale:
            return kin
        try:
            dq = np.linalg.solve(_stack(kin), -_residual(kin, x))
        except np.linalg.LinAlgError:
            return None
        kin = mech.evaluate(mech.integrate(kin.q, dq))
        counter[0] += 1
    err = residual_norm(kin, x)
    return kin if err <= 1e3 * tol * scale else None  # NaN fails too


def _check_pose(mech, q, k, sk, check_limits) -> None:
    if check_limits:
        msg = limit_violation(mech, q)
        if msg:
            raise UnreachablePoseError(
                f"{mech.name}: at s = {sk:.6g} (sample {k}) {msg}; keep the path inside the "
                "joint ranges",
                s=float(sk),
                limit=msg,
            )


def _joint_name(mech: ClosedLoopMechanism, iv: int) -> str:
    m = mech.model
    for j in range(1, m.njoints):
        if m.joints[j].idx_v == iv:
            return m.names[j]
    return str(iv)


def _fmt(mech: ClosedLoopMechanism, x) -> str:
    x = np.asarray(x, float)
    return "(" + ", ".join(f"{n}={v:.6g}" for n, v in zip(mech.task_names, x, strict=True)) + ")"
