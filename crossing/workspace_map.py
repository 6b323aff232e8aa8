"""Workspace maps: reachable region, Type 1 / Type 2 loci, transmission and crossability.

Over a grid of two task coordinates (the others held at a stated pose, a third one as
slices), every grid pose is reached by continuation from the seed THROUGH TASK SPACE: a
flood fill (breadth first) over the grid in which each pose is solved from an
already solved neighbour's configuration, with the project's closure solver
(:func:`crossing.kinematics.solve_pose` from the tangent predictor, and
:func:`crossing.continuation.continue_to`, with step control, when that prediction is not
trusted). The flood passes Type 2 loci (``[Jc; Jt]`` stays regular there: both assembly
modes of the seed's working mode are mapped) and stops at Type 1 ones: a pose whose leg
Type 1 indicators (:func:`crossing.continuation.leg_indicators`) differ in sign from the
seed's is marked ``type1``, and so is every pose reached only through it. A pose with no
assembly is ``unreachable``, one beyond a joint range of the model ``joint_range``, one
outside a robot limit (strokes, folds) ``workspace``; none of them is taken as reached.

Per grid pose: the signed indicators (:func:`crossing.singularity.signed_rcond_batch` of
``[Jc; Jt]`` and ``[Jc; S]``, the values of a plan's ``type2`` column), the transmission
(the inverse condition number of the actuator-rate Jacobian ``dq_act/dx = S [Jc; Jt]^-1
[0; I]``: 1 isotropic, 0 on either locus), and on the Type 2 locus (cells where ``type2``
changes sign between reachable neighbours) the crossability along a direction ``d`` of
the task space: the crossing condition ``a s_dd + b s_d^2 + c = 0`` of the line
``x = p + (s - s*) d`` through the locus point ``p`` (:func:`crossing.dynamics.crossing_form`
reduced by :func:`crossing.dynamics.path_condition`), and the finite limit of the efforts
at the crossing instant of a law with zero jerk there (the thesis's piecewise law), by
:func:`crossing.dynamics.efforts_limit`: ``tau* = T0 + T2 s_d^2`` (exactly affine in
``s_d^2`` once ``s_dd`` is the crossing condition's), hence the range
of crossing speeds whose ``|tau*|`` stay within ``limits.effort`` and the least peak.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from crossing.continuation import continue_to, leg_groups, leg_indicators
from crossing.dynamics import crossing_form, efforts_limit, path_condition
from crossing.errors import CrossingError, ProblemError, UnreachablePoseError
from crossing.kinematics import motion_state, solve_pose
from crossing.mechanism import ClosedLoopMechanism, KinematicState
from crossing.roots import brentq
from crossing.singularity import signed_rcond_batch, type2_indicator, type2_matrix

__all__ = [
    "STATUSES",
    "MapAxis",
    "Crossability",
    "WorkspaceMap",
    "parse_axis",
    "crossability",
    "workspace_map",
    "map_mechanism",
    "nearest_locus",
]

STATUSES = ("ok", "type1", "unreachable", "joint_range", "workspace")
"""Status of a grid pose: reached (``ok``); reached only through a Type 1 singularity
(another working mode); no assembly by continuation; beyond a joint range of the model;
outside a workspace limit of the robot."""
_OK, _TYPE1, _UNREACHABLE, _JOINT, _WORKSPACE = range(5)
MAX_AXIS_POINTS = 2000
"""Most points of one map axis (the map's cost grows with their product)."""
MAP_TOL = 1e-10
"""Closure tolerance of the grid poses (relative, as ``solve_pose``'s ``tol``): one
Newton step fewer than round-off from the tangent prediction; the locus points are
solved to round-off."""
LOCUS_TOL = 1e-8
"""Largest ``|type2|`` of a refined locus point (a sign change between neighbours that
does not refine to a zero is not counted as the locus)."""
MAX_STEP = 0.5
"""Largest predicted joint motion [rad or m] between neighbours solved from the tangent
prediction; beyond it the step goes through :func:`crossing.continuation.continue_to`."""


@dataclass(frozen=True)
class MapAxis:
    """One swept task coordinate.

    Attributes:
        name: task coordinate name (``x``).
        index: its index in the task vector.
        values: (n,) grid values [m or rad], increasing.
    """

    name: str
    index: int
    values: np.ndarray


def parse_axis(text: str, task_names: Sequence[str]) -> MapAxis:
    """``"KEY=LO:HI:N"`` as a :class:`MapAxis`.

    Raises:
        ProblemError: unknown coordinate, malformed range, N < 2 or above
            :data:`MAX_AXIS_POINTS`, LO >= HI.
    """
    names = list(task_names)
    key, eq, rng = str(text).partition("=")
    key = key.strip()
    if not eq or key not in names:
        raise ProblemError(
            f"--over {text}: write COORD=LO:HI:N with COORD one of {', '.join(names)} "
            "(the robot's task coordinates), e.g. --over x=-0.2:0.2:101",
            key="--over",
        )
    parts = rng.split(":")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise ProblemError(
            f"--over {text}: the range must be LO:HI:N (two numbers and a count), e.g. "
            f"{key}=-0.2:0.2:101",
            key="--over",
        ) from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi) or not 2 <= n <= MAX_AXIS_POINTS:
        raise ProblemError(
            f"--over {text}: need finite LO < HI and 2 <= N <= {MAX_AXIS_POINTS}",
            key="--over",
        )
    return MapAxis(key, names.index(key), np.linspace(lo, hi, n))


@dataclass(frozen=True)
class Crossability:
    """How a crossing of the Type 2 locus at ``point`` along ``direction`` can be made.

    Attributes:
        point: (nt,) locus pose [m, rad].
        direction: (nt,) task direction of the crossing (``dx/ds``) [m or rad per unit s].
        a, b, c: the crossing condition ``a s_dd + b s_d^2 + c = 0`` along the direction.
        t0, t2: (na,) finite limit of the efforts at the crossing instant,
            ``tau* = t0 + t2 s_d^2`` [N m or N] (zero jerk at the crossing).
        speed_range: (lo, hi) crossing speeds s_d [1/s] whose ``|tau*|`` stay within the
            effort limit (hi may be inf); None when no speed does (or no limit is given:
            then (0, inf)).
        least_peak: ``max_i |tau*_i|`` [N m or N] at ``best_speed``.
        best_speed: the crossing speed [1/s] that minimises ``max_i |tau*_i|`` (with an
            effort limit: ``max_i |tau*_i| / limit_i``).
        tangent: True when the direction is tangent to the uncontrollable motion
            (``a`` = 0: no acceleration meets the condition; the efforts are not given).
    """

    point: np.ndarray
    direction: np.ndarray
    a: float
    b: float
    c: float
    t0: np.ndarray
    t2: np.ndarray
    speed_range: tuple[float, float] | None
    least_peak: float
    best_speed: float
    tangent: bool = False

    def efforts_at(self, speed: float) -> np.ndarray:
        """(na,) finite-limit efforts at the crossing for the crossing speed [1/s]."""
        return self.t0 + self.t2 * float(speed) ** 2


def _speed_range(t0, t2, limit) -> tuple[float, float] | None:
    """(lo, hi) of s_d > 0 with ``|t0 + t2 s_d^2| <= limit`` for every actuator."""
    lo, hi = 0.0, np.inf  # in u = s_d^2
    for a0, a2, lim in zip(t0, t2, limit, strict=True):
        if a2 == 0.0:
            if abs(a0) > lim:
                return None
            continue
        u1, u2 = sorted(((-lim - a0) / a2, (lim - a0) / a2))
        lo, hi = max(lo, u1), min(hi, u2)
    if hi < lo or hi <= 0.0:
        return None
    return float(np.sqrt(max(lo, 0.0))), float(np.sqrt(hi))


def _least_peak(t0, t2, weight) -> tuple[float, float]:
    """(u, value) minimising ``max_i |t0_i + t2_i u| / w_i`` over u = s_d^2 >= 0."""
    f0, f2 = t0 / weight, t2 / weight
    lines = [(f0[i], f2[i]) for i in range(len(f0))] + [(-f0[i], -f2[i]) for i in range(len(f0))]
    cand = [0.0]
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            (a0, a2), (b0, b2) = lines[i], lines[j]
            if a2 != b2:
                u = (b0 - a0) / (a2 - b2)
                if u > 0.0 and np.isfinite(u):
                    cand.append(float(u))
    vals = [float(np.max(np.abs(f0 + f2 * u))) for u in cand]
    k = int(np.argmin(vals))
    return cand[k], vals[k]


def _limit_coefficients(mech, kin: KinematicState, d: np.ndarray, cond) -> tuple:
    """(t0, t2) (na,) of the finite limit ``tau* = t0 + t2 s_d^2`` at the locus pose ``kin``.

    :func:`crossing.dynamics.efforts_limit` of the motion ``x = p + sigma d`` with
    ``sigma(t) = s_d t + s_dd t^2 / 2`` (zero jerk), ``s_dd`` the crossing condition's,
    at two crossing speeds; the limit is affine in ``s_d^2`` (the balance's bordered row
    is ``s_d`` times a fixed row, its right-hand sides quadratic in ``s_d`` once
    divided by it), so two speeds give it exactly.
    """
    p = np.asarray(kin.task, float)
    taus = []
    for sd in (1.0, 2.0):
        sdd = cond.required_acceleration(sd)

        def state_at(t: float, sd=sd, sdd=sdd):
            if t == 0.0:
                return motion_state(mech, p, d * sd, d * sdd, kin.q, check_workspace=False)
            sig = sd * t + 0.5 * sdd * t * t
            v = sd + sdd * t
            return motion_state(mech, p + sig * d, d * v, d * sdd, kin.q, check_workspace=False)

        eff, _ = efforts_limit(mech, state_at, 0.0)
        taus.append(eff.tau)
    t2 = (taus[1] - taus[0]) / 3.0
    return taus[0] - t2, t2


def crossability(
    mech: ClosedLoopMechanism,
    kin: KinematicState,
    direction: np.ndarray,
    effort_limit: np.ndarray | None = None,
) -> Crossability:
    """The crossability of the locus pose ``kin`` along ``direction`` (see the module doc).

    Args:
        mech: the mechanism.
        kin: a configuration on the Type 2 locus.
        direction: (nt,) crossing direction ``dx/ds`` [m or rad per unit s]: the crossing
            speed s_d [1/s] is the rate along it (the problem's path tangent gives the
            problem's ``timing.crossing_speed``).
        effort_limit: (na,) ``limits.effort`` [N m or N], or None.
    """
    d = np.asarray(direction, float)
    p = np.asarray(kin.task, float)
    form = crossing_form(mech, kin)
    cond = path_condition(form, d, np.zeros_like(d))
    na = mech.n_act
    if abs(cond.a) < 1e-12 * (abs(cond.b) + abs(cond.c) + 1.0):
        nan = np.full(na, np.nan)
        return Crossability(p, d, cond.a, cond.b, cond.c, nan, nan, None, np.nan, np.nan, True)
    t0, t2 = _limit_coefficients(mech, kin, d, cond)
    weight = np.ones(na) if effort_limit is None else np.asarray(effort_limit, float)
    u, _ = _least_peak(t0, t2, weight)
    rng = (0.0, np.inf) if effort_limit is None else _speed_range(t0, t2, weight)
    peak = float(np.max(np.abs(t0 + t2 * u)))
    return Crossability(p, d, cond.a, cond.b, cond.c, t0, t2, rng, peak, float(np.sqrt(u)))


@dataclass
class WorkspaceMap:
    """A workspace map (see the module docstring); grids are (n_slices, n0, n1).

    Attributes:
        robot: robot name.
        task_names: the robot's task coordinates.
        axes: the two swept coordinates (rows, columns of the grids).
        slices: the third coordinate (its values the slices), or None (one slice).
        held: (nt,) the pose the other coordinates are held at [m, rad].
        direction: (nt,) crossing direction of the crossability columns.
        status: (ns, n0, n1) index into :data:`STATUSES`.
        type1, type2: signed indicators (NaN where no configuration was found).
        transmission: inverse condition number of ``dq_act/dx`` (NaN: no configuration).
        locus: True on Type 2 locus cells of the reachable region.
        a, b, c, speed_min, speed_max, least_peak, best_speed: crossability of locus
            cells (NaN elsewhere; speed_max may be inf; the speed range only with an
            effort limit).
        peak_at_speed: ``max |tau*|`` [N m or N] of locus cells at the crossing speed
            ``speed`` (the problem's ``timing.crossing_speed``), NaN without one.
        speed: that crossing speed [1/s], or None.
        crossings: the :class:`Crossability` of every locus cell, by (slice, i, j).
        effort_limit: (na,) the limit the speed range was computed for, or None.
        seed_cell: (i, j) the flood started from in each slice.
        message: one line for people: reached cells, locus met or not.
        timings: wall-clock seconds per stage.
        counts: status name -> cells.
    """

    robot: str
    task_names: tuple[str, ...]
    axes: tuple[MapAxis, MapAxis]
    slices: MapAxis | None
    held: np.ndarray
    direction: np.ndarray
    status: np.ndarray
    type1: np.ndarray
    type2: np.ndarray
    transmission: np.ndarray
    locus: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    speed_min: np.ndarray
    speed_max: np.ndarray
    least_peak: np.ndarray
    best_speed: np.ndarray
    peak_at_speed: np.ndarray
    speed: float | None
    crossings: dict[tuple[int, int, int], Crossability]
    effort_limit: np.ndarray | None
    seed_cells: list[tuple[int, int]]
    message: str = ""
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def reachable(self) -> np.ndarray:
        """(ns, n0, n1) True where the pose is reached in the seed's working mode."""
        return self.status == _OK

    @property
    def meets_locus(self) -> bool:
        """Whether the reachable region meets the Type 2 locus."""
        return bool(np.any(self.locus))

    @property
    def counts(self) -> dict[str, int]:
        """Cells per status."""
        return {s: int(np.sum(self.status == k)) for k, s in enumerate(STATUSES)}

    def columns(self) -> list[str]:
        """The CSV columns, in order."""
        head = [self.axes[0].name, self.axes[1].name]
        if self.slices is not None:
            head.append(self.slices.name)
        return head + [
            "reachable",
            "status",
            "type1",
            "type2",
            "transmission",
            "locus",
            "a",
            "b",
            "c",
            "speed_min",
            "speed_max",
            "least_peak",
            "best_speed",
            "peak_at_speed",
        ]

    def csv_bytes(self) -> bytes:
        """The map as CSV: one row per grid pose; blank where a value does not apply."""
        lines = [",".join(self.columns())]
        v0, v1 = self.axes[0].values, self.axes[1].values
        sv = self.slices.values if self.slices is not None else [None]
        num = (
            self.type1,
            self.type2,
            self.transmission,
        )
        cross = (
            self.a,
            self.b,
            self.c,
            self.speed_min,
            self.speed_max,
            self.least_peak,
            self.best_speed,
            self.peak_at_speed,
        )
        for k, z in enumerate(sv):
            for i, x in enumerate(v0):
                for j, y in enumerate(v1):
                    st = int(self.status[k, i, j])
                    row = [_num(x), _num(y)] + ([] if z is None else [_num(z)])
                    row += ["1" if st == _OK else "0", STATUSES[st]]
                    row += [_num(g[k, i, j]) for g in num]
                    row.append("1" if self.locus[k, i, j] else "0")
                    row += [_num(g[k, i, j]) for g in cross]
                    lines.append(",".join(row))
        return ("\n".join(lines) + "\n").encode()

    def record(self) -> dict:
        """JSON-ready summary of the map (axes, held pose, counts, locus, timings)."""
        return {
            "robot": self.robot,
            "axes": {
                a.name: [float(a.values[0]), float(a.values[-1]), len(a.values)] for a in self.axes
            },
            "slices": None
            if self.slices is None
            else {self.slices.name: [float(v) for v in self.slices.values]},
            "held": {n: float(v) for n, v in zip(self.task_names, self.held, strict=True)},
            "direction": {
                n: float(v) for n, v in zip(self.task_names, self.direction, strict=True)
            },
            "counts": self.counts,
            "locus_cells": int(np.sum(self.locus)),
            "meets_locus": self.meets_locus,
            "effort_limit": None if self.effort_limit is None else self.effort_limit.tolist(),
            "message": self.message,
            "timings": dict(self.timings),
        }


def _num(v) -> str:
    v = float(v)
    if np.isnan(v):
        return ""
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def _step(mech, kin: KinematicState, x: np.ndarray, max_step: float) -> KinematicState:
    """The pose at ``x`` from the neighbour ``kin``: tangent predictor, then the solver.

    The prediction ``q + [Jc; Jt]^-1 [0; x - x_kin]`` is corrected by
    :func:`crossing.kinematics.solve_pose`; a correction larger than half the predicted
    motion (another branch), or a predicted motion above ``max_step``, goes through
    :func:`crossing.continuation.continue_to` (step control) instead. A correction that
    does not converge (five Newton steps) is no assembly: the flood tries the pose again
    from another neighbour, and a pose of a coarse grid next to the workspace boundary
    may stay ``unreachable`` where a finer grid reaches it.

    Raises:
        UnreachablePoseError: no assembly by continuation.
    """
    A = (
        kin.jacobian
        if kin.jacobian is not None
        else np.vstack([kin.closure_jacobian, kin.task_jacobian])
    )
    rhs = np.concatenate([np.zeros(kin.closure.size), x - kin.task])
    try:
        dq = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        return continue_to(mech, x, kin.q, check_limits=False)
    move = float(np.max(np.abs(dq))) if dq.size else 0.0
    if move <= max_step:
        pred = mech.integrate(kin.q, dq)
        # raises when there is no assembly
        new = solve_pose(mech, x, pred, tol=MAP_TOL, max_iter=5, check_workspace=False)
        if float(np.max(np.abs(mech.difference(pred, new.q)))) <= 0.5 * move + 1e-9:
            return new
    return continue_to(mech, x, kin.q, check_limits=False)


class _Classifier:
    """Statuses of solved poses, batched over a wavefront of the flood.

    The leg Type 1 indicators are those of :func:`crossing.continuation.leg_indicators`
    (``det / prod(row norms)`` of each leg's block of ``[Jc; Jt]``, then of the whole
    matrix), evaluated on the stack of the wavefront; joint ranges those of
    :func:`crossing.continuation.limit_violation` (the model's, to 1e-12); then the
    robot's own ``workspace_check``.
    """

    def __init__(self, mech: ClosedLoopMechanism, groups, ref: np.ndarray) -> None:
        from crossing import _pin

        self.mech, self.groups, self.ref = mech, groups, ref
        table = _pin.joint_table(mech.model)
        self.iq = np.array([t[1] for t in table], int)
        self.lo = np.array([t[2] for t in table]) - 1e-12
        self.up = np.array([t[3] for t in table]) + 1e-12

    def __call__(self, kins: Sequence[KinematicState], X: np.ndarray) -> np.ndarray:
        """(N,) status codes of the states ``kins`` at the poses ``X`` (N, nt)."""
        if not len(kins):
            return np.zeros(0, int)
        A = np.array([_stack_of(k) for k in kins])
        blocks = [A[:, list(g.rows)][:, :, list(g.cols)] for g in self.groups] + [A]
        signs = np.stack([np.sign(_normdets(B)) for B in blocks], axis=1)
        out = np.full(len(kins), _OK, int)
        out[np.any(signs * self.ref[None, :] < 0, axis=1)] = _TYPE1
        Q = np.array([k.q for k in kins])[:, self.iq]
        beyond = np.any((Q < self.lo) | (Q > self.up), axis=1)
        out[(out == _OK) & beyond] = _JOINT
        if self.mech.workspace_check is not None:
            idx = np.flatnonzero(out == _OK)
            batch = getattr(self.mech, "workspace_check_states", None)  # the same decisions
            if batch is not None:
                msgs = list(batch([kins[n] for n in idx], X[idx]))
            else:
                msgs = [self.mech.check_workspace(kins[n].q, X[n]) for n in idx]
            out[idx[[bool(m) for m in msgs]]] = _WORKSPACE
        return out


def _normdets(B: np.ndarray) -> np.ndarray:
    """(N,) ``det(B / row norms)`` of a stack (N, n, n) (zero rows left as they are)."""
    n = np.linalg.norm(B, axis=2)
    n[n == 0] = 1.0
    return np.linalg.det(B / n[:, :, None])


def _stack_of(kin: KinematicState) -> np.ndarray:
    if kin.jacobian is not None:
        return kin.jacobian
    return np.vstack([kin.closure_jacobian, kin.task_jacobian])


def _flood(mech, X, start, kin0, classify, report, tries: int = 2):
    """Flood one slice from ``start`` (configuration ``kin0``), wavefront by wavefront.

    Each wavefront holds the poses next to the last one's reached poses; each is solved
    from one reached neighbour (:func:`_step`), then the wavefront is classified at once.
    Returns ``(status (n0, n1), reached, behind)``: the configurations of the reached
    poses and of the poses found in another working mode (behind a Type 1 locus: a
    second flood from the poses where the working mode changed marks that region).
    """
    n0, n1 = X.shape[:2]
    status = np.full((n0, n1), _UNREACHABLE, int)
    reached: dict[tuple[int, int], KinematicState] = {}
    behind: dict[tuple[int, int], KinematicState] = {}
    attempts = np.zeros((n0, n1), int)

    def wave(front: list, store: dict, is_behind: bool) -> list:
        cand: dict[tuple[int, int], tuple[int, int]] = {}
        for i, j in front:
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if not (0 <= a < n0 and 0 <= b < n1) or attempts[a, b] >= tries:
                    continue
                if (a, b) in reached or (a, b) in behind or (a, b) in cand:
                    continue
                cand[(a, b)] = (i, j)
        cells, kins = [], []
        for c, parent in cand.items():
            attempts[c] += 1
            try:
                kins.append(_step(mech, store[parent], X[c], MAX_STEP))
                cells.append(c)
            except UnreachablePoseError as e:
                if "working-mode" in str(e) and not is_behind:
                    status[c] = _TYPE1
                    attempts[c] = tries
        report()
        if is_behind:
            for c, k in zip(cells, kins, strict=True):
                status[c] = _TYPE1
                behind[c] = k
            return cells
        codes = classify(kins, np.array([X[c] for c in cells]).reshape(len(cells), X.shape[-1]))
        nxt = []
        for c, k, st in zip(cells, kins, codes.tolist(), strict=True):
            status[c] = st
            if st == _OK:
                reached[c] = k
                nxt.append(c)
            else:
                attempts[c] = tries  # a limit or another mode: never taken
                if st == _TYPE1:
                    behind[c] = k
        return nxt

    status[start] = int(classify([kin0], X[start][None, :])[0])
    if status[start] != _OK:
        return status, reached, behind
    reached[start] = kin0
    front = [start]
    while front:
        front = wave(front, reached, False)
    front = list(behind)
    if front:  # what lies behind the Type 1 locus is marked, never taken
        attempts[status == _UNREACHABLE] = 0
        while front:
            front = wave(front, behind, True)
    return status, reached, behind


def _indicators(mech, kins: dict, shape):
    """type1, type2, transmission grids (NaN where no configuration)."""
    t1, t2, tr = (np.full(shape, np.nan) for _ in range(3))
    if not kins:
        return t1, t2, tr
    cells = list(kins)
    A1 = np.array(
        [
            kins[c].jacobian
            if kins[c].jacobian is not None
            else np.vstack([kins[c].closure_jacobian, kins[c].task_jacobian])
            for c in cells
        ]
    )
    A2 = np.array([type2_matrix(mech, kins[c]) for c in cells])
    v1, v2 = signed_rcond_batch(A1), signed_rcond_batch(A2)
    nc, nt = mech.n_closure, mech.n_task
    E = np.zeros((nc + nt, nt))
    E[nc:] = np.eye(nt)
    try:
        G = np.linalg.solve(A1, np.broadcast_to(E, (len(cells), nc + nt, nt)))
        sv = np.linalg.svd(G[:, mech.actuated_indices, :], compute_uv=False)
        trans = np.where(sv[:, 0] > 0, sv[:, -1] / np.where(sv[:, 0] > 0, sv[:, 0], 1.0), 0.0)
    except np.linalg.LinAlgError:
        trans = np.full(len(cells), np.nan)
    for k, c in enumerate(cells):
        t1[c], t2[c], tr[c] = v1[k], v2[k], trans[k]
    return t1, t2, tr


def _locus_point(mech, ka: KinematicState, kb: KinematicState, xa, xb) -> KinematicState:
    """The Type 2 locus pose on the segment between two neighbours of opposite sign."""
    qa, dqab = ka.q, mech.difference(ka.q, kb.q)
    memo: dict[float, KinematicState] = {}

    def solve(lam: float) -> KinematicState:
        if lam not in memo:
            memo[lam] = solve_pose(
                mech, xa + lam * (xb - xa), mech.integrate(qa, lam * dqab), check_workspace=False
            )
        return memo[lam]

    fa, fb = type2_indicator(mech, ka), type2_indicator(mech, kb)

    def f(lam: float) -> float:
        if lam == 0.0:
            return fa
        if lam == 1.0:
            return fb
        return type2_indicator(mech, solve(lam))

    lam = brentq(f, 0.0, 1.0, xtol=1e-10)
    return solve_pose(
        mech,
        xa + lam * (xb - xa),
        mech.integrate(qa, lam * dqab),
        tol=1e-15,
        max_iter=10,
        check_workspace=False,
    )


def map_mechanism(
    mech: ClosedLoopMechanism,
    q_seed: np.ndarray,
    axes: Sequence[MapAxis],
    held: np.ndarray,
    *,
    direction: np.ndarray,
    effort_limit: np.ndarray | None = None,
    speed: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> WorkspaceMap:
    """The map of ``mech`` from the assembled configuration ``q_seed`` (its modes).

    Args:
        mech: the mechanism.
        q_seed: (nq,) assembled configuration that fixes the working and assembly modes.
        axes: two :class:`MapAxis` (the grid), optionally a third (the slices).
        held: (nt,) the pose of the coordinates not swept [m, rad] (swept ones ignored).
        direction: (nt,) crossing direction of the crossability [m or rad per unit s].
        effort_limit: (na,) bound of the speed range [N m or N], or None.
        speed: crossing speed s_d [1/s] of the ``peak_at_speed`` column, or None.
        progress: called with a line about once a second on long maps.
    """
    t_start = time.perf_counter()
    if len(axes) not in (2, 3) or len({a.index for a in axes}) != len(axes):
        raise ProblemError(
            "a map needs two (or three) distinct task coordinates (--over)", key="--over"
        )
    ax0, ax1 = axes[0], axes[1]
    sl = axes[2] if len(axes) == 3 else None
    held = np.asarray(held, float).copy()
    nt = mech.n_task
    groups = leg_groups(mech)
    seed_kin = mech.evaluate(np.asarray(q_seed, float))
    ref = np.sign(leg_indicators(mech, seed_kin, groups))
    classify = _Classifier(mech, groups, ref)
    slice_values = sl.values if sl is not None else [None]
    ns, n0, n1 = len(slice_values), len(ax0.values), len(ax1.values)
    status = np.full((ns, n0, n1), _UNREACHABLE, int)
    t1, t2, tr = (np.full((ns, n0, n1), np.nan) for _ in range(3))
    last = [time.perf_counter()]
    total = ns * n0 * n1

    def report(k=0):
        now = time.perf_counter()
        if progress is not None and now - last[0] > 1.0:
            last[0] = now
            done = int(np.sum(status != _UNREACHABLE))
            progress(f"map: slice {k + 1}/{ns}, {done}/{total} poses classified")

    seeds: list[tuple[int, int]] = []
    all_kins: list[dict] = []
    for k, z in enumerate(slice_values):
        X = np.broadcast_to(held, (n0, n1, nt)).copy()
        if z is not None:
            X[..., sl.index] = z
        X[..., ax0.index] = ax0.values[:, None]
        X[..., ax1.index] = ax1.values[None, :]
        # the grid pose nearest the seed's own pose
        xs = seed_kin.task
        i0 = int(np.argmin(np.abs(ax0.values - xs[ax0.index])))
        j0 = int(np.argmin(np.abs(ax1.values - xs[ax1.index])))
        seeds.append((i0, j0))
        try:
            kin0 = continue_to(mech, X[i0, j0], seed_kin.q, check_limits=False)
        except UnreachablePoseError:
            all_kins.append({})
            continue
        st, kins, behind = _flood(mech, X, (i0, j0), kin0, classify, lambda k=k: report(k))
        status[k] = st
        a, b, c = _indicators(mech, {**behind, **kins}, (n0, n1))
        t1[k], t2[k], tr[k] = a, b, c
        all_kins.append(kins)
    t_flood = time.perf_counter() - t_start
    # the Type 2 locus of the reachable region, and its crossability
    locus = np.zeros((ns, n0, n1), bool)
    grids = {
        k: np.full((ns, n0, n1), np.nan) for k in ("a", "b", "c", "lo", "hi", "peak", "best", "ref")
    }
    crossings: dict[tuple[int, int, int], Crossability] = {}
    d = np.asarray(direction, float)
    for k in range(ns):
        ok = status[k] == _OK
        sgn = np.sign(np.nan_to_num(t2[k]))
        for di, dj in ((1, 0), (0, 1)):
            A = ok[: n0 - di, : n1 - dj] & ok[di:, dj:]
            flip = A & (sgn[: n0 - di, : n1 - dj] * sgn[di:, dj:] < 0)
            for i, j in zip(*np.nonzero(flip), strict=True):
                i, j = int(i), int(j)
                ca, cb = (i, j), (i + di, j + dj)
                cell = ca if abs(t2[k][ca]) <= abs(t2[k][cb]) else cb
                if locus[(k, *cell)]:
                    continue
                ka, kb = all_kins[k][ca], all_kins[k][cb]
                try:
                    kl = _locus_point(mech, ka, kb, ka.task, kb.task)
                    if not abs(type2_indicator(mech, kl)) <= LOCUS_TOL:
                        continue  # a sign change that is no zero (a jump between modes)
                    cr = crossability(mech, kl, d, effort_limit)
                except (CrossingError, np.linalg.LinAlgError):
                    continue
                locus[(k, *cell)] = True
                crossings[(k, *cell)] = cr
                idx = (k, *cell)
                grids["a"][idx], grids["b"][idx], grids["c"][idx] = cr.a, cr.b, cr.c
                if cr.speed_range is not None:
                    grids["lo"][idx], grids["hi"][idx] = cr.speed_range
                grids["peak"][idx], grids["best"][idx] = cr.least_peak, cr.best_speed
                if speed is not None and not cr.tangent:
                    grids["ref"][idx] = float(np.max(np.abs(cr.efforts_at(speed))))
                report(k)
    wm = WorkspaceMap(
        robot=mech.name,
        task_names=tuple(mech.task_names),
        axes=(ax0, ax1),
        slices=sl,
        held=held,
        direction=d,
        status=status,
        type1=t1,
        type2=t2,
        transmission=tr,
        locus=locus,
        a=grids["a"],
        b=grids["b"],
        c=grids["c"],
        speed_min=grids["lo"],
        speed_max=grids["hi"],
        least_peak=grids["peak"],
        best_speed=grids["best"],
        peak_at_speed=grids["ref"],
        speed=speed,
        crossings=crossings,
        effort_limit=None if effort_limit is None else np.asarray(effort_limit, float),
        seed_cells=seeds,
    )
    wm.timings = {"flood": t_flood, "locus": time.perf_counter() - t_start - t_flood}
    wm.timings["total"] = time.perf_counter() - t_start
    wm.message = _message(wm)
    return wm


def _message(wm: WorkspaceMap) -> str:
    c = wm.counts
    total = int(wm.status.size)
    head = f"{wm.robot}: {c['ok']} of {total} grid poses reached from the seed"
    others = ", ".join(f"{v} {k}" for k, v in c.items() if k != "ok" and v)
    if others:
        head += f" ({others})"
    if c["ok"] == 0:
        return head + "; the seed's pose cannot be continued into this grid: move the map"
    if not wm.meets_locus:
        return head + (
            "; the reachable workspace of this map never meets the Type 2 locus: no crossing "
            "is possible here (widen the map or change the held coordinates)"
        )
    msg = head + f"; {int(np.sum(wm.locus))} cells on the Type 2 locus"
    grid = wm.peak_at_speed if wm.speed is not None else wm.least_peak
    finite = np.isfinite(grid) & wm.locus
    if np.any(finite):
        k = np.unravel_index(np.nanargmin(np.where(finite, grid, np.nan)), grid.shape)
        cr = wm.crossings.get(tuple(int(v) for v in k))
        if cr is not None:
            where = ", ".join(
                f"{n} = {v:.4g}" for n, v in zip(wm.task_names, cr.point, strict=True)
            )
            at = (
                f"peak |tau*| {float(grid[k]):.4g} at s_d = {wm.speed:g} 1/s"
                if wm.speed is not None
                else f"peak |tau*| {cr.least_peak:.4g} at s_d = {cr.best_speed:.4g} 1/s"
            )
            msg += f"; the cheapest crossing along the direction is at ({where}): {at}"
    if wm.effort_limit is not None:
        n_ok = int(np.sum(np.isfinite(wm.speed_min) & wm.locus))
        msg += f"; {n_ok} locus cells crossable within limits.effort"
    return msg


def workspace_map(
    problem,
    over: Sequence[str | MapAxis],
    *,
    direction: Sequence[float] | None = None,
    at: dict[str, float] | Sequence[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> WorkspaceMap:
    """The workspace map of ``problem`` (``crossing.map``).

    The seed is the problem's own pose at ``path.start`` (its working and assembly
    modes: the configuration a plan starts from); the coordinates not swept are held at
    ``path.start`` unless ``at`` says otherwise (the seed is continued there first).

    Args:
        problem: a :class:`crossing.Problem`.
        over: two (or three: the third as slices) ``"KEY=LO:HI:N"`` or :class:`MapAxis`.
        direction: (nt,) crossing direction [m or rad per unit s]; default the problem's
            path tangent ``path.end - path.start`` (so the speeds are its
            ``timing.crossing_speed``).
        at: held coordinates, ``{"phi": -0.736}`` or ``["phi=-0.736"]`` [m or rad].
        progress: called with a progress line about once a second (e.g. to stderr).

    Raises:
        ProblemError: a bad axis or direction; UnreachablePoseError: ``path.start`` has
            no assembly.
    """
    from crossing.planning import build_mechanism

    mech = build_mechanism(problem)
    names = mech.task_names
    axes = [a if isinstance(a, MapAxis) else parse_axis(a, names) for a in over]
    start = np.asarray(problem.path_start, float)
    if direction is None:
        d = np.asarray(problem.path_end, float) - start
    else:
        d = np.asarray(direction, float).reshape(-1)
        if d.shape != (mech.n_task,) or not np.all(np.isfinite(d)) or not np.any(d):
            raise ProblemError(
                f"--direction must be {mech.n_task} finite numbers ({', '.join(names)}), not "
                "all zero",
                key="--direction",
            )
    kin = solve_pose(mech, start)
    held = start.copy()
    items = at.items() if isinstance(at, dict) else [str(t).split("=", 1) for t in at or ()]
    for item in items:
        try:
            key, value = item
            held[names.index(str(key).strip())] = float(value)
        except (ValueError, TypeError):
            raise ProblemError(
                f"--at {'='.join(map(str, item))}: write COORD=VALUE with COORD one of "
                f"{', '.join(names)}, e.g. --at {names[-1]}=0",
                key="--at",
            ) from None
    if at:
        kin = continue_to(mech, held, kin.q)
    speed = problem.crossing_speed
    return map_mechanism(
        mech,
        kin.q,
        axes,
        held,
        direction=d,
        effort_limit=problem.effort_limit,
        speed=speed if isinstance(speed, float) else None,
        progress=progress,
    )


def nearest_locus(problem, points: int = 41, spans: Sequence[float] = (1.5, 4.0, 10.0)) -> str:
    """Where the Type 2 locus of the reachable region is nearest to the problem's path.

    Maps of the first two task coordinates over squares centred on the path's middle,
    of half-width each of ``spans`` times the path's largest extent in them (``points``
    per side; the others held at ``path.start``), until one meets the locus. Returns one
    sentence for a message.
    """
    from crossing.planning import build_mechanism

    names = build_mechanism(problem).task_names
    start = np.asarray(problem.path_start, float)
    end = np.asarray(problem.path_end, float)
    mid, ext = 0.5 * (start + end), np.abs(end - start)[:2]
    a, b = start[:2], end[:2]

    def dist(p):
        t = np.clip(np.dot(p[:2] - a, b - a) / max(np.dot(b - a, b - a), 1e-300), 0.0, 1.0)
        return float(np.linalg.norm(p[:2] - (a + t * (b - a))))

    box = ""
    for span in spans:
        h = span * max(float(np.max(ext)), 1e-3)
        lo, hi = mid[:2] - h, mid[:2] + h
        box = f"{names[0]} in [{lo[0]:.4g}, {hi[0]:.4g}], {names[1]} in [{lo[1]:.4g}, {hi[1]:.4g}]"
        wm = workspace_map(problem, [f"{names[k]}={lo[k]}:{hi[k]}:{points}" for k in (0, 1)])
        if wm.crossings:
            best = min(wm.crossings.values(), key=lambda c: dist(c.point))
            where = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, best.point, strict=True))
            return (
                f"the nearest Type 2 locus point of the reachable region (map of {box}, the "
                f"other coordinates held at path.start) is ({where}), {dist(best.point):.4g} "
                "from the path"
            )
    return (
        f"the region reached from path.start in the map of {box} (the other coordinates "
        "held at path.start) never meets the Type 2 locus either"
    )


def stderr_progress(line: str) -> None:
    """Print a progress line on stderr."""
    print(line, file=sys.stderr, flush=True)
