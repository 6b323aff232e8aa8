"""Planning a task of several segments (a pick-and-place cycle) by composing one-segment plans.

The task (:mod:`crossing.task`) is a list of waypoints at rest joined by straight
segments. Each segment is planned as its own one-segment problem
(:func:`crossing.task.segment_problem`: its ends, its payload, its timing) by
:func:`crossing.planning.plan` with the chosen method, rest to rest: the crossings of a
segment are located by root finding of the Type 2 indicator along it
(:func:`crossing.task.locate_crossings`) and each one gets its own crossing condition,
derived and imposed by the segment's planner. With the time-optimal timing
(``plan.method = "nlp"``, ``nlp.objective = "time"``) the cycle is the minimum-time
rest-to-rest cycle on the fixed polygonal path (rest at every waypoint is imposed by the
task, so the optimum of the cycle is the sum of the segments' optima).

The segments' sampled motions are joined into one :class:`CycleTrajectory` (the cycle's
CSV: today's columns plus ``segment``, the 0-based segment index of each row); a dwell
adds rows at rest at its waypoint (static efforts of the arriving segment's robot),
labelled with the arriving segment. At a waypoint without dwell the arriving segment's
last row (same instant as the next segment's first) is dropped. The payload changes at
the departure from its waypoint.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from crossing.errors import ProblemError
from crossing.planning import build_mechanism, plan
from crossing.solution import OK, Solution
from crossing.task import Segment, Task, locate_crossings, segment_problem, task_of
from crossing.trajectory import Trajectory
from crossing.verify import LIMIT_RTOL, binding_limit, limit_excesses

__all__ = [
    "CONTINUITY_TOL",
    "DWELL_ROWS",
    "CyclePlan",
    "CycleTrajectory",
    "SegmentPlan",
    "join_segments",
    "plan_cycle",
]

DWELL_ROWS = 4
"""Rows added per dwell (at rest, evenly spaced over it, its last instant excluded)."""
CONTINUITY_TOL = 1e-8
"""Largest |q_end(k) - q_start(k+1)| [rad or m] between consecutive segments' joint
positions at their shared waypoint: above, the segments were planned in different
assembly or working modes and the cycle is refused (not ``ok``)."""


@dataclass
class CycleTrajectory(Trajectory):
    """A cycle's sampled motion: a :class:`~crossing.trajectory.Trajectory` of every segment.

    Attributes:
        segment: (N,) 0-based index of the segment of each row (a dwell belongs to the
            segment that arrives at its waypoint); written as the last CSV column
            ``segment``.
        crossing_indices: rows of the crossing instants (every crossing of the cycle).
    """

    segment: np.ndarray | None = None
    crossing_indices: tuple[int, ...] = ()

    def table(self) -> tuple[list[str], np.ndarray]:
        """The trajectory's CSV table with the ``segment`` column appended."""
        cols, data = super().table()
        if self.segment is None:
            return cols, data
        return [*cols, "segment"], np.hstack([data, np.asarray(self.segment, float)[:, None]])


@dataclass
class SegmentPlan:
    """One planned segment of a cycle.

    Attributes:
        segment: the segment (waypoints, path, payload).
        problem: its one-segment problem.
        solution: its plan (the method's :class:`~crossing.Solution`).
        crossings: path parameters of its crossings (root finding) [-].
        t0: its start instant in the cycle [s].
    """

    segment: Segment
    problem: object
    solution: Solution
    crossings: list[float]
    t0: float = 0.0


@dataclass
class CyclePlan:
    """The plan of a whole task.

    Attributes:
        task: the task.
        segments: one :class:`SegmentPlan` per segment, in order.
        solution: the cycle as one :class:`~crossing.Solution` (status ``ok`` when every
            segment is ``ok`` and consecutive segments join; trajectory: the
            :class:`CycleTrajectory`; ``locus_times``: every crossing instant;
            ``extra["cycle"]``: per-segment status, duration, crossings and payload;
            ``extra["binding_limit"]``).
        timings: wall-clock seconds per stage.
    """

    task: Task
    segments: list[SegmentPlan]
    solution: Solution
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """The cycle's status (see :attr:`solution`)."""
        return self.solution.status

    @property
    def cycle_time(self) -> float | None:
        """The cycle's duration, dwells included [s] (None without a trajectory)."""
        tr = self.solution.trajectory
        return None if tr is None else float(tr.t[-1] - tr.t[0])


def plan_cycle(problem, method: str | None = None) -> CyclePlan:
    """Plan the task of ``problem`` segment by segment with ``method``.

    Args:
        problem: a :class:`~crossing.problem.Problem` with ``[[task.waypoints]]``.
        method: ``plan.method`` for every segment (default: the problem's).

    Returns:
        The :class:`CyclePlan`; numerical failure of a segment is its status (the cycle
        is then not ``ok`` and its message names the segment).

    Raises:
        ProblemError: the problem has no task, or a segment problem is invalid.
        RestOnLocusError: a waypoint on the Type 2 locus (named).
        UnreachablePoseError: a waypoint or segment out of reach (named).
    """
    task = task_of(problem)
    if task is None:
        raise ProblemError(
            "this problem has no task (task.waypoints = none): plan it with crossing plan, "
            "or add [[task.waypoints]] tables (docs/tasks.md)",
            key="task.waypoints",
        )
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    crossings = locate_crossings(build_mechanism(problem), task)
    timings["crossings"] = time.perf_counter() - t0
    plans: list[SegmentPlan] = []
    for seg, roots in zip(task.segments, crossings, strict=True):
        if len(roots) > 1:
            raise ProblemError(
                f"segment {seg.index} ({seg.start.label} -> {seg.end.label}) crosses the Type 2 "
                f"locus {len(roots)} times (s = {', '.join(f'{r:.4g}' for r in roots)}); each "
                "segment is planned with at most one crossing so far: add a waypoint between "
                "the crossings",
                key=f"task.waypoints[{seg.end.index}].pose",
                crossings=roots,
            )
        sp = segment_problem(problem, task, seg)
        ts = time.perf_counter()
        sol = plan(sp, method)
        timings[f"segment_{seg.index}"] = time.perf_counter() - ts
        plans.append(SegmentPlan(seg, sp, sol, roots))
    ts = time.perf_counter()
    whole = join_segments(problem, task, plans)
    timings["join"] = time.perf_counter() - ts
    timings["total"] = time.perf_counter() - t0
    whole.timings.update(timings)
    return CyclePlan(task=task, segments=plans, solution=whole, timings=timings)


def _static_rows(sp: SegmentPlan) -> dict[str, np.ndarray]:
    """The last row of a segment at rest with zero acceleration (static efforts)."""
    from crossing.dynamics import efforts
    from crossing.kinematics import motion_state

    tr = sp.solution.trajectory
    mech = build_mechanism(sp.problem)
    z = np.zeros(mech.n_task)
    st = motion_state(mech, tr.x[-1], z, z, tr.q_full[-1], check_workspace=False)
    return {"tau": efforts(mech, st).tau, "qdd": st.qdd[mech.actuated_indices]}


def join_segments(problem, task: Task, plans: list[SegmentPlan]) -> Solution:
    """The cycle's :class:`~crossing.Solution` of its planned segments (see the module)."""
    method = plans[0].solution.method
    rows = []
    bad = [p for p in plans if p.solution.status != OK or p.solution.trajectory is None]
    summary = []
    for p in plans:
        s = p.solution
        tr = s.trajectory
        summary.append(
            {
                "segment": p.segment.index,
                "from": p.segment.start.name,
                "to": p.segment.end.name,
                "status": s.status,
                "duration": None if tr is None else float(tr.t[-1] - tr.t[0]),
                "crossings_s": list(p.crossings),
                "crossing_time": s.crossing_time,
                "crossing_residual": s.crossing_residual,
                "payload": p.segment.payload,
                "dwell_after": p.segment.end.dwell,
            }
        )
    extra: dict = {"cycle": summary, "segments": len(plans)}
    if bad:
        first = bad[0]
        return Solution(
            found=False,
            status=first.solution.status,
            message=(
                f"cycle not planned: segment {first.segment.index} ({first.segment.start.label} "
                f"-> {first.segment.end.label}): {first.solution.status}: "
                f"{first.solution.message}"
            ),
            method=method,
            extra=extra,
        )
    t_off = 0.0
    cross_t: list[float] = []
    jumps = []
    mech = build_mechanism(problem)
    q_last = None
    for k, p in enumerate(plans):
        tr = p.solution.trajectory
        shift_q, shift_v = np.zeros(mech.nq), np.zeros(mech.nv)
        if q_last is not None:
            shift_q, shift_v = _turns(mech, q_last, tr.q_full[0])
            jumps.append(float(np.max(np.abs(mech.difference(q_last, tr.q_full[0] + shift_q)))))
        p.t0 = t_off
        n = len(tr.t)
        last = k == len(plans) - 1
        dwell = p.segment.end.dwell
        keep = n if (last or dwell > 0.0) else n - 1  # the next segment's first row replaces it
        part = _rows(tr, slice(0, keep), t_off, k)
        part["q_full"] = part["q_full"] + shift_q
        part["q"] = part["q"] + shift_v[mech.actuated_indices]
        q_last = tr.q_full[-1] + shift_q
        if not last or dwell > 0.0:
            static = _static_rows(p)
            if keep == n:
                part["tau"][-1] = static["tau"]
                part["qdd"][-1] = static["qdd"]
        rows.append(part)
        if p.solution.crossing_time is not None:
            cross_t.append(t_off + float(p.solution.crossing_time))
        t_end = t_off + float(tr.t[-1] - tr.t[0])
        if dwell > 0.0:
            dw = _rows(tr, slice(n - 1, n), 0.0, k)
            dw["q_full"] = dw["q_full"] + shift_q
            dw["q"] = dw["q"] + shift_v[mech.actuated_indices]
            times = t_end + dwell * np.arange(1, DWELL_ROWS + (1 if last else 0)) / DWELL_ROWS
            rows.append(_repeat(dw, times, static))
        t_off = t_end + dwell
    cols = {key: np.concatenate([r[key] for r in rows]) for key in rows[0]}
    first = plans[0].solution.trajectory
    idx = tuple(int(np.argmin(np.abs(cols["t"] - tc))) for tc in cross_t)
    traj = CycleTrajectory(
        robot=first.robot,
        task_names=first.task_names,
        actuator_names=first.actuator_names,
        effort_units=first.effort_units,
        crossing_index=None,
        meta={"cycle": True},
        ball_joints=first.ball_joints,
        crossing_indices=idx,
        **cols,
    )
    status, found = OK, True
    dur = float(traj.t[-1])
    msg = (
        f"cycle of {len(plans)} segments ({' -> '.join(w.name for w in task.waypoints)}) in "
        f"{dur:.6g} s with {len(cross_t)} crossing(s) of the Type 2 locus"
    )
    if cross_t:
        msg += " at t = " + ", ".join(f"{t:.6g}" for t in cross_t) + " s"
    warn = [f"segment {p.segment.index}: {w}" for p in plans for w in p.solution.warnings]
    if jumps and max(jumps) > CONTINUITY_TOL:
        k = int(np.argmax(jumps))
        status = "invalid_motion"
        msg += (
            f"; NOT ok: the joint positions jump by {max(jumps):.3g} at "
            f"{plans[k + 1].segment.start.label} (segments planned in different assembly or "
            "working modes)"
        )
    lims = (
        problem.effort_limit,
        problem.velocity_limit,
        problem.acceleration_limit,
        problem.jerk_limit,
    )
    bind = binding_limit(traj, *lims)
    if bind is not None:
        extra["binding_limit"] = {
            "key": bind.key,
            "actuator": bind.actuator,
            "peak": bind.peak,
            "limit": bind.limit,
            "ratio": bind.ratio,
        }
        msg += f"; binding limit {bind.describe()}"
        over = [e for e in limit_excesses(traj, *lims) if e.relative > LIMIT_RTOL]
        if over:
            warn.append(
                "limits exceeded on the cycle's grid (tolerance "
                f"{LIMIT_RTOL:g}): " + "; ".join(e.describe() for e in over)
            )
    extra["join_jump"] = max(jumps) if jumps else 0.0
    extra["crossing_times"] = cross_t
    extra["duration"] = dur
    return Solution(
        found=found,
        status=status,
        message=msg,
        method=method,
        trajectory=traj,
        crossing_time=cross_t[0] if cross_t else None,
        crossing_residual=max(
            (abs(p.solution.crossing_residual) for p in plans if p.solution.crossing_residual),
            default=None,
        ),
        locus_times=cross_t,
        warnings=warn,
        extra=extra,
    )


def _turns(mech, q_prev: np.ndarray, q_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whole turns ``2 pi k`` of the one-dof revolute joints from ``q_next`` to ``q_prev``.

    Returns ((nq,), (nv,)) shifts that, added to the next segment's joint positions, make
    them continuous with the previous segment's (the same configuration, angles not
    wrapped): the two segments were each solved from the analytic inverse kinematics.
    """
    from crossing._pin import joint_dofs

    sq, sv = np.zeros(mech.nq), np.zeros(mech.nv)
    for _, iq, nq, iv, nv, short in joint_dofs(mech.model):
        if nq == nv == 1 and short.startswith("JointModelR") and short != "JointModelRUBZ":
            turns = np.round((q_prev[iq] - q_next[iq]) / (2 * np.pi))
            sq[iq] = sv[iv] = 2 * np.pi * turns
    return sq, sv


_FIELDS = ("t", "s", "s_d", "s_dd", "x", "xd", "xdd", "q", "qd", "qdd", "tau", "type2")


def _rows(tr: Trajectory, sl: slice, t_off: float, k: int) -> dict[str, np.ndarray]:
    out = {f: np.array(np.asarray(getattr(tr, f))[sl], float) for f in _FIELDS}
    out["t"] = out["t"] - float(tr.t[0]) + t_off
    out["q_full"] = np.array(np.asarray(tr.q_full)[sl], float)
    out["segment"] = np.full(len(out["t"]), k, dtype=int)
    return out


def _repeat(row: dict[str, np.ndarray], times: np.ndarray, static) -> dict[str, np.ndarray]:
    """``row`` (one row) at rest at each of ``times`` with the static efforts."""
    m = len(times)
    out = {f: np.repeat(v, m, axis=0) for f, v in row.items()}
    out["t"] = np.asarray(times, float)
    for f in ("s_d", "s_dd", "xd", "xdd", "qd"):
        out[f] = np.zeros_like(out[f])
    out["qdd"] = np.tile(static["qdd"], (m, 1))
    out["tau"] = np.tile(static["tau"], (m, 1))
    return out
