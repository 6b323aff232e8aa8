"""ClosedLoopMechanism: a Pinocchio tree, loop closures, actuated joints, task coordinates.

Nothing here is robot-specific. A robot module builds the tree (``pin.Model``), says
which frames must coincide (``Closure``), which joints are actuated and which named
task coordinates describe the end-effector / platform (``TaskCoordinate``).

Shapes: ``q`` (nq,) joint positions [rad or m]; ``v`` (nv,) joint velocities; the tree
must have nq == nv (revolute and prismatic joints only).
Closure rows: each :class:`Closure` constrains the world components ``axes`` of
``p_a - p_b`` (frame origins) and, optionally, the world components ``rot_axes`` of the
relative rotation. Planar closures have redundant rows (z translation, x/y rotations);
the robot lists only the independent ones, and the constructor checks the count:
``n_closure_rows + n_actuated == nv`` and ``n_closure_rows + n_task == nv``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing import _pin
from crossing.errors import CrossingError

_AXES = {"x": 0, "y": 1, "z": 2}


def _is_prismatic(shortname: str) -> bool:
    """True for Pinocchio prismatic joints (JointModelPX/PY/PZ, ...Prismatic...)."""
    return "Prismatic" in shortname or shortname.startswith("JointModelP")


@dataclass(frozen=True)
class Closure:
    """A loop closure: frames ``frame_a`` and ``frame_b`` coincide along some world axes.

    Attributes:
        name: label used in messages.
        frame_a: name of a frame on one branch of the tree.
        frame_b: name of a frame on the other branch.
        axes: world axes ("x", "y", "z") along which the frame origins coincide.
        rot_axes: world axes about which the frame orientations coincide.
    """

    name: str
    frame_a: str
    frame_b: str
    axes: tuple[str, ...] = ("x", "y", "z")
    rot_axes: tuple[str, ...] = ()

    @property
    def n_rows(self) -> int:
        """Number of constraint rows."""
        return len(self.axes) + len(self.rot_axes)


@dataclass(frozen=True)
class TaskCoordinate:
    """A named task coordinate read from a frame.

    Attributes:
        name: column name, e.g. ``"x"``.
        frame: frame name.
        kind: ``"x"``, ``"y"``, ``"z"`` (world position component [m]) or ``"rz"``
            (rotation angle of the frame about world z [rad], for platforms that only yaw).
    """

    name: str
    frame: str
    kind: str


@dataclass(frozen=True)
class LinearLimit:
    """A workspace limit linear in the joint positions: ``lower <= row . q <= upper``.

    Robots state the limits an optimiser must respect (strokes, fold angles) in this form
    so that they hold symbolically too (the free-path NLP); ``workspace_check`` stays the
    numeric truth.

    Attributes:
        name: what is limited, for messages (e.g. "slider stroke of leg 1").
        row: (nq,) coefficients [1 or 1/m].
        lower, upper: bounds [rad or m].
    """

    name: str
    row: np.ndarray
    lower: float
    upper: float


@dataclass
class ClosedLoopMechanism:
    """A closed-loop mechanism over a Pinocchio tree.

    Attributes:
        name: robot name.
        model: the tree, ``pin.Model`` (nq == nv).
        closures: loop closures; their rows must be independent away from singularities.
        actuated: names of the actuated joints (1-dof each), in actuator order.
        tasks: task coordinates, in order.
        params: the robot parameters the model was built with.
        ik_guess: optional ``ik_guess(x) -> q`` (nq,), an analytic inverse kinematics
            used as the starting guess of the closure solve; it raises
            ``UnreachablePoseError`` for a pose outside the workspace.
        workspace_check: optional ``check(q, x) -> str | None``: a message naming the
            violated limit (stroke, fold angle, ...) or None when the pose is admissible.
        effort_units: unit per actuator ("N m" or "N").
        linear_limits: optional ``limits(q_ref) -> [LinearLimit, ...]``: the workspace
            limits that are linear in q, on the angle branch of the configuration
            ``q_ref`` (nq,) (angles are only defined modulo 2 pi).
        seed: optional (nq,) assembled configuration that fixes the assembly and working
            modes (model-file robots: the closure solved at ``robot.reference``); the start
            of continuation (:mod:`crossing.continuation`).
    """

    name: str
    model: Any
    closures: Sequence[Closure]
    actuated: Sequence[str]
    tasks: Sequence[TaskCoordinate]
    params: Mapping[str, Any] = field(default_factory=dict)
    ik_guess: Callable[[np.ndarray], np.ndarray] | None = None
    workspace_check: Callable[[np.ndarray, np.ndarray], str | None] | None = None
    effort_units: Sequence[str] | None = None
    linear_limits: Callable[[np.ndarray], Sequence[LinearLimit]] | None = None
    seed: np.ndarray | None = None

    def __post_init__(self) -> None:
        m = self.model
        if m.nq != m.nv:
            raise CrossingError(
                f"{self.name}: the tree has nq={m.nq} != nv={m.nv}; use revolute and "
                "prismatic joints only (no free-flyer, spherical or unbounded joints)"
            )
        self.data = m.createData()
        self._closure_frames = [
            (_pin.frame_id(m, c.frame_a), _pin.frame_id(m, c.frame_b)) for c in self.closures
        ]
        self._closure_axes = [
            ([_AXES[a] for a in c.axes], [_AXES[a] for a in c.rot_axes]) for c in self.closures
        ]
        self._task_frames = [_pin.frame_id(m, t.frame) for t in self.tasks]
        for t in self.tasks:
            if t.kind not in ("x", "y", "z", "rz"):
                raise CrossingError(f"task coordinate {t.name}: unknown kind {t.kind!r}")
        self._act_idx = []
        for j in self.actuated:
            jid = _pin.joint_id(m, j)
            if m.joints[jid].nv != 1:
                raise CrossingError(f"actuated joint {j} must have 1 dof")
            self._act_idx.append(m.joints[jid].idx_v)
        self.S = np.zeros((len(self.actuated), m.nv))
        self.S[np.arange(len(self.actuated)), self._act_idx] = 1.0
        nc = sum(c.n_rows for c in self.closures)
        if nc + len(self.actuated) != m.nv or nc + len(self.tasks) != m.nv:
            raise CrossingError(
                f"{self.name}: {nc} closure rows + {len(self.actuated)} actuators and "
                f"{len(self.tasks)} task coordinates do not match nv={m.nv}; list only the "
                "independent closure directions (drop redundant planar rows)"
            )
        if self.effort_units is None:
            self.effort_units = tuple(
                "N" if _is_prismatic(m.joints[_pin.joint_id(m, j)].shortname()) else "N m"
                for j in self.actuated
            )

    # sizes -----------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Number of tree joint coordinates."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of tree joint velocities (== nq)."""
        return self.model.nv

    @property
    def n_closure(self) -> int:
        """Number of closure rows."""
        return self.nv - len(self.actuated)

    @property
    def n_act(self) -> int:
        """Number of actuators."""
        return len(self.actuated)

    @property
    def n_task(self) -> int:
        """Number of task coordinates."""
        return len(self.tasks)

    @property
    def task_names(self) -> list[str]:
        """Names of the task coordinates."""
        return [t.name for t in self.tasks]

    @property
    def actuator_names(self) -> list[str]:
        """Names of the actuated joints."""
        return list(self.actuated)

    @property
    def actuated_indices(self) -> list[int]:
        """Indices of the actuated joints in q and v."""
        return list(self._act_idx)

    # kinematics at q ---------------------------------------------------------
    def evaluate(self, q: np.ndarray) -> KinematicState:
        """Closure residual, task coordinates and their Jacobians at ``q`` (nq,)."""
        m, d = self.model, self.data
        q = np.asarray(q, dtype=float)
        _pin.kinematics(m, d, q)
        res, jac = [], []
        for (fa, fb), (ax, rx) in zip(self._closure_frames, self._closure_axes, strict=True):
            pa, Ra = _pin.frame_pose(d, fa)
            pb, Rb = _pin.frame_pose(d, fb)
            Ja = _pin.frame_jacobian(m, d, fa)
            Jb = _pin.frame_jacobian(m, d, fb)
            if ax:
                res.append((pa - pb)[ax])
                jac.append((Ja[:3] - Jb[:3])[ax])
            if rx:
                w = Ra @ _pin.pin.log3(Ra.T @ Rb)  # rotation a -> b, world axes
                res.append(-w[rx])
                jac.append((Ja[3:] - Jb[3:])[rx])
        tval, tjac = [], []
        for t, fid in zip(self.tasks, self._task_frames, strict=True):
            p, R = _pin.frame_pose(d, fid)
            J = _pin.frame_jacobian(m, d, fid)
            if t.kind == "rz":
                tval.append(np.arctan2(R[1, 0], R[0, 0]))
                tjac.append(J[5])
            else:
                k = _AXES[t.kind]
                tval.append(p[k])
                tjac.append(J[k])
        return KinematicState(
            q=q.copy(),
            closure=np.concatenate(res) if res else np.zeros(0),
            closure_jacobian=np.vstack(jac) if jac else np.zeros((0, self.nv)),
            task=np.array(tval),
            task_jacobian=np.vstack(tjac),
        )

    def drifts(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(closure drift (nc,), task drift (nt,)): ``Jdot v`` of closure rows and tasks.

        With qdd = 0, the second derivative of the closure residual is ``Jdot v`` and that
        of a task coordinate is its drift; so ``J qdd = xdd - drift`` propagates accelerations.
        """
        m, d = self.model, self.data
        _pin.frame_classical_acceleration(m, d, q, v, np.zeros(self.nv))
        cd = []
        for (fa, fb), (ax, rx) in zip(self._closure_frames, self._closure_axes, strict=True):
            aa = _pin.frame_acc(m, d, fa)
            ab = _pin.frame_acc(m, d, fb)
            if ax:
                cd.append((aa[:3] - ab[:3])[ax])
            if rx:
                cd.append((aa[3:] - ab[3:])[rx])
        td = []
        for t, fid in zip(self.tasks, self._task_frames, strict=True):
            a = _pin.frame_acc(m, d, fid)
            td.append(a[5] if t.kind == "rz" else a[_AXES[t.kind]])
        return (np.concatenate(cd) if cd else np.zeros(0)), np.array(td)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(nv,) tree inverse dynamics RNEA(q, v, a) [N m or N] (gravity included)."""
        return _pin.rnea(self.model, self.data, q, v, a)

    def check_workspace(self, q: np.ndarray, x: np.ndarray) -> str | None:
        """Message naming a violated workspace limit at (q, x), or None."""
        return None if self.workspace_check is None else self.workspace_check(q, x)


@dataclass(frozen=True)
class KinematicState:
    """Closure and task quantities at one configuration.

    Attributes:
        q: (nq,) joint positions [rad or m].
        closure: (nc,) closure residual [m or rad].
        closure_jacobian: (nc, nv).
        task: (nt,) task coordinates [m or rad].
        task_jacobian: (nt, nv).
    """

    q: np.ndarray
    closure: np.ndarray
    closure_jacobian: np.ndarray
    task: np.ndarray
    task_jacobian: np.ndarray
