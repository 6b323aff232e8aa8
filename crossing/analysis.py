"""Locating the crossing along a path and the crossing condition there.

The crossing point is found by root-finding the signed Type 2 indicator along the
path (with continuation of the closure solve), never by trusting a user-given point.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np

from crossing._poses import geometry_key, kinematic_key, path_poses
from crossing.dynamics import CrossingForm, PathCondition, crossing_form, path_condition
from crossing.errors import NotSingularError
from crossing.kinematics import solve_pose
from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.path import LinePath
from crossing.singularity import (
    find_sign_changes,
    type1_indicator,
    type2_indicator,
    uncontrollable_motion,
)

__all__ = ["PathScan", "scan_path", "CrossingAnalysis", "analyse_crossing", "CACHE_SIZE"]

CACHE_SIZE = 32
"""Most (mechanism, path) analyses kept for the process (the oldest is dropped), in each
of the two caches: the kinematic part (scan, s*, crossing pose, n, t_s, type 1) keyed by
:func:`crossing._poses.kinematic_key` (masses, inertias and gravity left out), and the
whole analysis keyed by :func:`crossing._poses.geometry_key` (everything)."""
_CACHE: OrderedDict[tuple, tuple] = OrderedDict()
_KIN_CACHE: OrderedDict[tuple, _Kinematic] = OrderedDict()


@dataclass(frozen=True)
class PathScan:
    """Type 2 indicator along a path.

    Attributes:
        s: (N,) path parameters of the scan; q: (N, nq) joint positions (continuation);
        type2: (N,) indicator; crossings: path parameters where it changes sign.
    """

    s: np.ndarray
    q: np.ndarray
    type2: np.ndarray
    crossings: list[float]


def scan_path(mech: ClosedLoopMechanism, path: LinePath, n: int = 201) -> PathScan:
    """Indicator along ``path`` on ``n`` points and its sign changes refined by Brent.

    Raises:
        UnreachablePoseError: a point of the path is outside the workspace.
    """
    s = np.linspace(0.0, 1.0, n)
    kins = path_poses(mech, np.array([path(si) for si in s]))
    vals = [type2_indicator(mech, kin) for kin in kins]
    qs_arr = np.array([kin.q for kin in kins])

    known = dict(zip(s.tolist(), vals, strict=True))  # brackets keep the scan's own signs

    def f(si: float) -> float:
        if si in known:
            return known[si]
        i = int(np.clip(np.searchsorted(s, si), 1, n - 1))
        return type2_indicator(mech, solve_pose(mech, path(si), qs_arr[i - 1]))

    roots = find_sign_changes(f, s, np.array(vals))
    return PathScan(s=s, q=qs_arr, type2=np.array(vals), crossings=roots)


@dataclass(frozen=True)
class CrossingAnalysis:
    """Everything about the planned crossing of the Type 2 locus.

    Attributes:
        s_star: path parameter where the path meets the locus [-].
        point: (nt,) crossing pose [m, rad].
        kin: kinematic state at the crossing.
        n: (nv,) joint-space uncontrollable motion (|t_s| = 1).
        t_s: (nt,) uncontrollable platform twist (unit).
        form: the crossing residual as a polynomial in the task motion (eq. 5.28/5.48).
        condition: the condition along the path, ``a s_dd + b s_d^2 + c = 0``.
        crossing_speed: the chosen path rate s_d(ts) at the crossing [1/s] (None if not
            given); ``s_d`` is the same value (the former name).
        s_dd: required path acceleration at the crossing [1/s^2] (None without a
            crossing speed).
        type1: Type 1 indicator at the crossing (away from 0: the pose is not doubly
            singular).
        scan: the indicator scan along the path.
    """

    s_star: float
    point: np.ndarray
    kin: KinematicState
    n: np.ndarray
    t_s: np.ndarray
    form: CrossingForm
    condition: PathCondition
    crossing_speed: float | None
    s_dd: float | None
    type1: float
    scan: PathScan

    @property
    def s_d(self) -> float | None:
        """The crossing speed [1/s] (former name of :attr:`crossing_speed`)."""
        return self.crossing_speed


def analyse_crossing(
    mech: ClosedLoopMechanism,
    path: LinePath,
    crossing_speed: float | None = None,
    n_scan: int = 201,
) -> CrossingAnalysis:
    """Locate where ``path`` meets the Type 2 locus and derive the crossing condition.

    Nothing but ``s_dd`` depends on the crossing speed s_d(ts) [1/s]: the analysis of a
    robot geometry and a :class:`~crossing.path.LinePath` is kept for the process
    (:data:`CACHE_SIZE` entries) and only ``crossing_speed`` and ``s_dd`` are set per
    call. Only ``form`` and ``condition`` depend on masses, inertias and gravity: a
    robot that differs from a cached one in those alone reuses its scan, s*, crossing
    pose, n, t_s and type 1 and recomputes the form and condition on its own model.

    Raises:
        NotSingularError: the path never meets the locus, or meets it more than once
            (the polynomial laws plan exactly one crossing).
        UnreachablePoseError: part of the path is outside the workspace.
    """
    key = _key(mech, path, n_scan)
    hit = _CACHE.get(key) if key is not None else None
    if hit is not None:
        _CACHE.move_to_end(key)
        base = hit[1]
    else:
        base = _analyse(mech, path, n_scan)
        if key is not None:
            _put(_CACHE, key, (None, base))
    s_dd = None
    if crossing_speed is not None:
        cond = base.condition
        if abs(cond.a) < 1e-12 * (abs(cond.b) + abs(cond.c) + 1.0):
            raise NotSingularError(
                f"{mech.name}: the path is tangent to the uncontrollable motion at s = "
                f"{base.s_star:.6g} (a = {cond.a:.3g}): no acceleration can satisfy the "
                "crossing condition; choose path.start/path.end so that the path cuts the "
                "locus transversally",
                a=cond.a,
            )
        s_dd = cond.required_acceleration(crossing_speed)
    return replace(base, crossing_speed=crossing_speed, s_dd=s_dd)


def _key(mech: ClosedLoopMechanism, path, n_scan: int) -> tuple | None:
    g = geometry_key(mech, path)
    return None if g is None else (*g, int(n_scan))


def _put(cache: OrderedDict, key: tuple, value) -> None:
    cache[key] = value
    while len(cache) > CACHE_SIZE:
        cache.popitem(last=False)


def _analyse(mech: ClosedLoopMechanism, path, n_scan: int) -> CrossingAnalysis:
    """The speed-independent analysis (``crossing_speed = s_dd = None``)."""
    g = kinematic_key(mech, path)
    key = None if g is None else (*g, int(n_scan))
    k = _KIN_CACHE.get(key) if key is not None else None
    if k is None:
        k = _kinematic(mech, path, n_scan)
        if key is not None:
            _put(_KIN_CACHE, key, k)
    else:
        _KIN_CACHE.move_to_end(key)
    # the kinematic state is the same on this model (kinematics only); the form reads
    # this model's inertias and gravity
    form = crossing_form(mech, k.kin)
    cond = path_condition(form, path.tangent(k.s_star), path.curvature(k.s_star))
    return CrossingAnalysis(
        s_star=k.s_star,
        point=path(k.s_star),
        kin=k.kin,
        n=k.n,
        t_s=k.t_s,
        form=form,
        condition=cond,
        crossing_speed=None,
        s_dd=None,
        type1=k.type1,
        scan=k.scan,
    )


@dataclass(frozen=True)
class _Kinematic:
    """The mass-independent part of an analysis (see :class:`CrossingAnalysis`)."""

    s_star: float
    kin: KinematicState
    n: np.ndarray
    t_s: np.ndarray
    type1: float
    scan: PathScan


def _kinematic(mech: ClosedLoopMechanism, path, n_scan: int) -> _Kinematic:
    """Scan, s*, the crossing pose, n, t_s and the Type 1 indicator there."""
    scan = scan_path(mech, path, n_scan)
    if not scan.crossings:
        raise NotSingularError(
            f"{mech.name}: the path from {path.start.tolist()} to {path.end.tolist()} never "
            "meets the Type 2 locus; move path.start/path.end to opposite sides of it, or "
            "plan without a crossing (plan.method = quintic)",
            indicator_start=float(scan.type2[0]),
            indicator_end=float(scan.type2[-1]),
        )
    if len(scan.crossings) > 1:
        raise NotSingularError(
            f"{mech.name}: the path meets the Type 2 locus {len(scan.crossings)} times (at s = "
            + ", ".join(f"{r:.6g}" for r in scan.crossings)
            + "); the crossing laws plan exactly one crossing: shorten the path",
            crossings=scan.crossings,
        )
    s_star = scan.crossings[0]
    i = int(np.clip(np.searchsorted(scan.s, s_star), 1, len(scan.s) - 1))
    kin = solve_pose(mech, path(s_star), scan.q[i - 1])
    um = uncontrollable_motion(mech, kin)
    return _Kinematic(
        s_star=s_star, kin=kin, n=um.n, t_s=um.t_s, type1=type1_indicator(mech, kin), scan=scan
    )
