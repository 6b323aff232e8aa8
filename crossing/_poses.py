"""Poses along a motion: closure solves with continuation (the ONE place that does it).

Every sequence of task poses (a path's scan, a law's samples) is solved here, so that a
better continuation solver replaces this one function.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from numpy.polynomial import chebyshev as cheb

from crossing.errors import UnreachablePoseError
from crossing.kinematics import solve_pose
from crossing.mechanism import ClosedLoopMechanism, KinematicState

__all__ = ["path_poses", "geometry_key", "kinematic_key", "TABLE_DEGREE", "CACHE_SIZE"]

TABLE_DEGREE = 64
"""Degree of the Chebyshev interpolant of q(s) on [0, 1] used as the solve's start."""
TABLE_TOL = 1e-15
"""Closure tolerance of the interpolated poses (relative, as solve_pose's ``tol``): the
interpolant must be accurate to round-off for its predictions to pass solve_pose's test
without a Newton step and stay at round-off (not merely within 1e-12)."""
TABLE_SLACK = 1e-3
"""How far beyond [0, 1] (in s) the interpolant still gives starts: a law's overshoot at
rest (the five-bar's eighth-order law dips to s = -1.1e-5); the Chebyshev series
extrapolated that far amplifies its round-off by at most cosh(64 sqrt(4e-3)) ~ 30, and
each start is verified like the others."""
CACHE_SIZE = 32
"""Most (robot kinematics, path) pose interpolants kept for the process."""
INERTIAL_UNITS = ("kg", "kg m^2")
"""Units of the robot parameters that only enter the inertias (left out of
:func:`kinematic_key`)."""
_TABLES: OrderedDict[tuple, np.ndarray | None] = OrderedDict()


def _pose_table(mech: ClosedLoopMechanism, path, key: tuple) -> np.ndarray | None:
    """Chebyshev coefficients (deg + 1, nq) of q(s) on [0, 1] (kept per geometry), or None.

    Interpolates the closure solutions at Chebyshev points of [0, 1] (continuation from
    s = 0 with the analytic guess, the branch every motion from the path's start takes);
    q(s) is analytic wherever ``[Jc; Jt]`` is regular, Type 2 crossings included. None
    when part of the path has no assembly.
    """
    if key in _TABLES:
        _TABLES.move_to_end(key)
        return _TABLES[key]
    u = np.cos(np.pi * (np.arange(TABLE_DEGREE + 1) + 0.5) / (TABLE_DEGREE + 1))[::-1]
    s = 0.5 * (u + 1.0)
    coef = None
    try:
        X = np.array([path(float(v)) for v in s])
        if mech.seed is not None:  # no analytic IK: continuation from the seed
            kins = _follow(mech, X, None, False, None, TABLE_TOL, s=s)
        else:
            kins = _continue(mech, X, None, False, None, tol=TABLE_TOL)
        coef = cheb.chebfit(u, np.array([k.q for k in kins]), TABLE_DEGREE)
    except UnreachablePoseError:
        coef = None
    _TABLES[key] = coef
    while len(_TABLES) > CACHE_SIZE:
        _TABLES.popitem(last=False)
    return coef


def path_poses(
    mech: ClosedLoopMechanism,
    X: np.ndarray,
    q0: np.ndarray | None = None,
    *,
    check_workspace: bool = True,
    labels: Callable[[int], str] | None = None,
    path=None,
    s: np.ndarray | None = None,
) -> list[KinematicState]:
    """Closure solutions along the (N, nt) task poses ``X``, in order, by continuation.

    With ``path`` (a :class:`~crossing.path.LinePath`) and the (N,) path parameters
    ``s`` of ``X``, each solve on [0, 1] (give or take :data:`TABLE_SLACK`) starts from
    the cached interpolant of q(s) along that path (accurate to about 1e-13: one Newton
    check, rarely a step); else
    from a secant prediction through the two previous solutions (scaled by the
    projection of the pose step on the previous step), which usually needs a single
    Newton step; it falls back to the previous solution. ``q0``: (nq,) start for the
    first pose (else the analytic inverse kinematics). Every pose is solved by Newton
    on the numeric model: the interpolant is only a starting guess.

    Raises:
        UnreachablePoseError: a pose has no assembly or violates a workspace limit;
            ``labels(k)`` (e.g. ``"at t = 0.3 s"``) prefixes the message.
    """
    X = np.atleast_2d(np.asarray(X, float))
    starts = None
    if path is not None and s is not None:
        key = kinematic_key(mech, path)
        coef = None if key is None else _pose_table(mech, path, key)
        if coef is not None:
            s = np.asarray(s, float)
            inside = (s >= -TABLE_SLACK) & (s <= 1.0 + TABLE_SLACK)
            # (N, nq): the Chebyshev basis at the samples times the coefficients (one BLAS
            # product; Clenshaw's chebval costs ~10x more ufunc calls)
            u = 2.0 * np.clip(s, -TABLE_SLACK, 1.0 + TABLE_SLACK) - 1.0
            qs = cheb.chebvander(u, TABLE_DEGREE) @ coef
            if mech.nq != mech.nv:  # back on the manifold (unit quaternions)
                qs = np.array([mech.normalize(q) for q in qs])
            if inside.all():  # the usual: every start in one batch, no per-pose lists
                solved = _already_solved(mech, X, qs)
                return _continue(mech, X, q0, check_workspace, labels, qs, solved=solved)
            starts = [qs[k] if inside[k] else None for k in range(len(X))]
            if mech.seed is not None:
                starts = None  # poses off the interpolant: follow them all
    if mech.seed is not None and starts is None:
        return _follow(mech, X, q0, check_workspace, labels, s=s)
    return _continue(mech, X, q0, check_workspace, labels, starts)


def _follow(
    mech, X, q0, check_workspace, labels, tol: float = 1e-12, s=None
) -> list[KinematicState]:
    """The poses ``X`` (N, nt) by :func:`crossing.continuation.follow_path` from the seed.

    For robots with no analytic inverse kinematics (``mech.seed`` set): the poses are
    joined by straight segments and followed by predictor + Newton with step control
    from ``q0`` (else the seed), so that a switch of working mode, a jump of a joint or a
    joint limit is refused, never taken; the Type 2 sign changes are those of the motion
    (the planned crossing; callers refuse extra ones). The segments' parameter is the
    poses' path parameter ``s`` (N,) when given and increasing, else the fraction of the
    samples on [0, 1], so that messages speak of s on [0, 1]. Each pose then passes the
    robot's workspace check (``check_workspace``).
    """
    from crossing.continuation import follow_path

    X = np.atleast_2d(np.asarray(X, float))
    n = len(X)
    if n == 0:
        return []
    par = None if s is None else np.asarray(s, float)
    if par is None or par.shape != (n,) or (n > 1 and not np.all(np.diff(par) > 0)):
        par = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)

    def seg(sig: float) -> int:
        return min(max(int(np.searchsorted(par, sig, side="right")) - 1, 0), max(n - 2, 0))

    def poly(sig: float) -> np.ndarray:
        k = seg(sig)
        if n == 1:
            return X[0]
        if sig == par[k]:
            return X[k]  # the samples exactly
        if sig == par[k + 1]:
            return X[k + 1]
        return X[k] + (sig - par[k]) / (par[k + 1] - par[k]) * (X[k + 1] - X[k])

    def tangent(sig: float) -> np.ndarray:
        if n == 1:
            return np.zeros(X.shape[1])
        k = seg(sig)  # on a knot, the segment ahead (continuation always moves forward)
        return (X[k + 1] - X[k]) / (par[k + 1] - par[k])

    poly.tangent = tangent  # type: ignore[attr-defined]
    seed = mech.seed if q0 is None else np.asarray(q0, float)
    try:
        pp = follow_path(mech, poly, par, seed, check_limits=check_workspace, tol=tol)
    except UnreachablePoseError as e:
        sv = e.data.get("s")
        if labels is None or sv is None:
            raise
        k = int(np.argmin(np.abs(par - float(sv))))
        raise UnreachablePoseError(f"{labels(k)}: {e}", x=X[k], index=k) from None
    out = pp.kin
    if check_workspace:
        msgs = _workspace_messages(mech, out, X)
        for k in range(len(out)):
            msg = msgs[k]
            if msg:
                m = f"{mech.name}: pose {X[k].tolist()} violates {msg}"
                raise UnreachablePoseError(
                    m if labels is None else f"{labels(k)}: {m}", x=X[k], index=k, limit=msg
                )
    return out


def _workspace_messages(mech, kins: list[KinematicState], X: np.ndarray) -> list[str | None]:
    """The robot's workspace message (or None) of each state, evaluated at its own q.

    A robot may provide ``workspace_check_states(kins, X)``, the same decisions batched
    over the states (from their own Jacobians, no second model evaluation; a model-file
    robot does); else ``check_workspace`` per state.
    """
    batch = getattr(mech, "workspace_check_states", None)
    if batch is not None and mech.workspace_check is not None:
        return list(batch(kins, X))
    return [mech.check_workspace(kin.q, X[k]) for k, kin in enumerate(kins)]


def _already_solved(mech, X: np.ndarray, starts) -> dict[int, KinematicState]:
    """The states at the starts that already solve their poses to solve_pose's tolerance.

    The residual part of the acceptance test of :func:`crossing.kinematics.solve_pose`
    (closure and task residual at most 1e-12 (1 + max|x|)) on one model evaluation per
    pose, the tests batched; the caller still applies the workspace check. Poses not in
    the result get the full solve (which also words the errors).
    """
    if isinstance(starts, np.ndarray):  # (N, nq): a start for every pose
        idx, Q = range(len(starts)), starts
    else:
        idx = [k for k, q in enumerate(starts) if q is not None]
        Q = np.array([starts[k] for k in idx])
    if not len(idx):
        return {}
    kins, F, _ = mech.evaluate_many(Q, stacks=True)  # F (n, nv) [closure; task]
    nc = kins[0].closure.size
    Xi = X if isinstance(idx, range) else X[idx]
    F = np.concatenate([F[:, :nc], F[:, nc:] - Xi], axis=1)
    err = np.abs(F).max(axis=1)  # NaN stays NaN and fails the test below
    ok = err <= 1e-12 * (1.0 + np.abs(Xi).max(axis=1))
    return {k: kin for k, kin, good in zip(idx, kins, ok.tolist(), strict=True) if good}


def _continue(
    mech, X, q0, check_workspace, labels, starts=None, tol: float = 1e-12, solved=None
) -> list[KinematicState]:
    out: list[KinematicState] = []
    q_prev = q0
    if solved is None:
        solved = _already_solved(mech, X, starts) if starts is not None else {}
    refused: set[int] = set()
    if check_workspace and solved:
        keys = sorted(solved)
        msgs = _workspace_messages(mech, [solved[k] for k in keys], X[keys])
        refused = {k for k, m in zip(keys, msgs, strict=True) if m}
    if len(solved) == len(X) and not refused:  # every start solves its pose (the usual)
        return [solved[k] for k in range(len(X))]
    for k in range(len(X)):
        guesses = []
        kin = solved.get(k)
        if kin is not None and k not in refused:
            out.append(kin)
            q_prev = kin.q
            continue
        if starts is not None and starts[k] is not None:
            guesses.append(starts[k])
        if k >= 2:
            d0 = X[k - 1] - X[k - 2]
            n0 = float(d0 @ d0)
            if n0 > 0.0:
                r = float(np.clip((X[k] - X[k - 1]) @ d0 / n0, -2.0, 2.0))
                guesses.append(mech.integrate(out[-1].q, r * mech.difference(out[-2].q, out[-1].q)))
        guesses.append(q_prev)
        err = None
        for g in guesses:
            try:
                kin = solve_pose(
                    mech,
                    X[k],
                    g,
                    check_workspace=check_workspace,
                    tol=tol,
                    max_iter=50 if tol >= 1e-12 else 6,
                )
                break
            except UnreachablePoseError as e:
                err = e
        else:
            assert err is not None
            if labels is None:
                raise err
            raise UnreachablePoseError(f"{labels(k)}: {err}", x=X[k], index=k) from None
        out.append(kin)
        q_prev = kin.q
    return out


def geometry_key(mech: ClosedLoopMechanism, path) -> tuple | None:
    """A hashable key of what a timing-independent cache along ``path`` depends on.

    The robot (name, parameters and a fingerprint of the Pinocchio model's placements,
    inertias, gravity and joint limits, so that a model edited in place is a new key)
    and the path (a :class:`~crossing.path.LinePath`'s ends). None for other paths (a
    free-path motion is not cached). For caches of kinematics only (poses, the Type 2
    scan), :func:`kinematic_key`.
    """
    k = kinematic_key(mech, path)
    if k is None:
        return None
    m = mech.model
    parts = [np.asarray(m.gravity.linear, float).ravel()]
    for j in range(m.njoints):
        inert = m.inertias[j]
        parts.append(np.array([inert.mass], float))
        parts.append(np.asarray(inert.lever, float).ravel())
        parts.append(np.asarray(inert.inertia, float).ravel())
    fp = np.concatenate(parts).tobytes()
    return (*k, _params_repr(mech.params), hash(fp), fp)


def kinematic_key(mech: ClosedLoopMechanism, path) -> tuple | None:
    """A hashable key of what poses along ``path`` depend on: kinematics only.

    The robot's name, actuated joints, task coordinates and seed (assembly mode), its
    parameters except the inertial ones (:func:`inertial_params`), a fingerprint of the
    Pinocchio model's joint and frame placements and joint limits (a model edited in
    place is a new key), and the path (a :class:`~crossing.path.LinePath`'s ends).
    Masses, inertias and the model's gravity vector are left out (a ``gravity``
    parameter stays, conservatively): the closure, the task map, the Type 2 indicator
    and the workspace checks read none of them (the built-in robots'
    ``workspace_check`` and ``ik_guess`` read lengths, strokes and fold angles; a
    model-file robot's limits are its joint limits, in the fingerprint). None for other
    paths (a free-path motion is not cached).
    """
    from crossing.path import LinePath

    if not isinstance(path, LinePath):
        return None
    m = mech.model
    parts = []
    for j in range(m.njoints):
        parts.append(np.asarray(m.jointPlacements[j].translation, float).ravel())
        parts.append(np.asarray(m.jointPlacements[j].rotation, float).ravel())
    for f in m.frames:
        parts.append(np.array([float(f.parentJoint)]))
        parts.append(np.asarray(f.placement.translation, float).ravel())
        parts.append(np.asarray(f.placement.rotation, float).ravel())
    parts.append(np.asarray(m.lowerPositionLimit, float).ravel())
    parts.append(np.asarray(m.upperPositionLimit, float).ravel())
    fp = np.concatenate(parts).tobytes()
    skip = inertial_params(mech)
    kin_params = {k: v for k, v in dict(mech.params).items() if str(k) not in skip}
    seed = None if mech.seed is None else np.asarray(mech.seed, float).tobytes()
    return (
        mech.name,
        tuple(mech.actuated),
        tuple((t.name, t.frame, t.kind) for t in mech.tasks),
        seed,
        _params_repr(kin_params),
        hash(fp),
        fp,
        np.asarray(path.start, float).tobytes(),
        np.asarray(path.end, float).tobytes(),
    )


def _params_repr(params) -> str:
    return repr(sorted((str(k), repr(v)) for k, v in dict(params).items()))


def inertial_params(mech: ClosedLoopMechanism) -> frozenset[str]:
    """The names in ``mech.params`` that only set masses or inertias (kg, kg m^2).

    From ``mech.param_units``, which the builders fill from the robot spec's units (the
    built-in robots' ``UNITS``; a model-file robot's ``body.<b>.mass`` kg and
    ``body.<b>.inertia`` kg m^2). Centres of mass (m) and gravity (m/s^2) stay in the
    kinematic key (conservative: a change re-solves). A mechanism without units: no
    parameter is inertial (every change re-solves).
    """
    units = dict(mech.param_units or {})
    out = {str(k) for k in dict(mech.params) if units.get(k) in INERTIAL_UNITS}
    return frozenset(out)
