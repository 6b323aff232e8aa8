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
_CHUNK = 32
"""Configurations per batch of :meth:`ClosedLoopMechanism.evaluate_many` (cache-sized)."""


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
        param_units: unit of each of ``params`` (``"kg"``, ``"kg m^2"``, ``"m"`` ...),
            from the robot spec; what a cache may skip when only masses change
            (:func:`crossing._poses.inertial_params`). Empty: every change counts.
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
    param_units: Mapping[str, str] = field(default_factory=dict)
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
        self._index_rows()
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

    def _index_rows(self) -> None:
        """Index arrays that gather every closure and task row from one stack per quantity.

        Each frame that appears (closure ends, task frames) is read once per evaluation,
        stacked with a zero frame after them; row ``r`` of ``[closure; task]`` is
        ``W[ia[r], ka[r]] - W[ib[r], ka[r]]`` of the stacked (nf + 1, 6, ...) frame
        quantities ``W`` (Jacobians, classical accelerations; ``ka``: axis 0-2
        translation, 3-5 rotation), ``ib`` pointing at the zero frame for task rows.
        Positions use ``min(ka, 0..2)``; rotation rows and ``rz`` tasks are then
        overwritten from the frame rotations.
        """
        frames: list[int] = []

        def slot(fid: int) -> int:
            if fid not in frames:
                frames.append(fid)
            return frames.index(fid)

        ia, ib, ka, rot = [], [], [], []
        for (fa, fb), (ax, rx) in zip(self._closure_frames, self._closure_axes, strict=True):
            a, b = slot(fa), slot(fb)
            for k in ax:
                ia.append(a), ib.append(b), ka.append(k)
            for k in rx:
                rot.append((len(ka), fa, fb, k))
                ia.append(a), ib.append(b), ka.append(3 + k)
        nc = len(ka)
        rz = []
        for i, (t, fid) in enumerate(zip(self.tasks, self._task_frames, strict=True)):
            ia.append(slot(fid)), ib.append(-1)
            ka.append(5 if t.kind == "rz" else _AXES[t.kind])
            if t.kind == "rz":
                rz.append((nc + i, fid))
        nf = len(frames)
        self._frames = frames
        self._ia = np.array(ia, dtype=int)
        self._ib = np.array([nf if b < 0 else b for b in ib], dtype=int)
        self._ka = np.array(ka, dtype=int)
        self._kp = np.minimum(self._ka, 2)  # position column (rotation rows overwritten)
        # the same rows as flat indices into the frames' stacks, read with one take each
        self._fab = np.concatenate([6 * self._ia + self._ka, 6 * self._ib + self._ka])
        self._pab = np.concatenate([3 * self._ia + self._kp, 3 * self._ib + self._kp])
        self._rot_rows = rot
        self._rz_rows = rz
        self._nc = nc
        self._zero_j = np.zeros((6, self.model.nv))
        self._zero_p = np.zeros(3)
        self._zero_a = np.zeros(6)
        self._zero_v = np.zeros(self.model.nv)

    # kinematics at q ---------------------------------------------------------
    def evaluate(self, q: np.ndarray) -> KinematicState:
        """Closure residual, task coordinates and their Jacobians at ``q`` (nq,).

        One forward kinematics pass and one Jacobian read per distinct frame (the values
        are Pinocchio's, only gathered into rows); the state also holds the stacked
        ``[closure; task]`` and ``[Jc; Jt]`` that the closure solve uses.
        """
        m, d = self.model, self.data
        q = np.array(q, dtype=float)
        _pin.kinematics(m, d, q)
        oMf = d.oMf.tolist()  # the placements by reference (one call, not one per frame)
        fr = self._frames
        J = np.concatenate([_pin.frame_jacobian(m, d, f) for f in fr] + [self._zero_j])
        P = np.concatenate([oMf[f].translation for f in fr] + [self._zero_p])  # (3 nf + 3,)
        n = len(self._ka)
        Jab, Pab = J.take(self._fab, axis=0), P.take(self._pab)  # rows of the a, then b ends
        jac = Jab[:n] - Jab[n:]  # (nv, nv) [Jc; Jt]
        val = Pab[:n] - Pab[n:]  # (nv,) [closure; task]
        for r, fa, fb, k in self._rot_rows:
            Ra, Rb = oMf[fa].rotation, oMf[fb].rotation
            w = Ra @ _pin.pin.log3(Ra.T @ Rb)  # rotation a -> b, world axes
            val[r] = -w[k]
        for r, fid in self._rz_rows:
            R = oMf[fid].rotation
            val[r] = np.arctan2(R[1, 0], R[0, 0])
        nc = self._nc
        return KinematicState._of(q, val[:nc], jac[:nc], val[nc:], jac[nc:], val, jac)

    def evaluate_many(self, Q: np.ndarray, *, stacks: bool = False):
        """:meth:`evaluate` at each row of ``Q`` (N, nq), the gathering into rows batched.

        The same Pinocchio calls per configuration as :meth:`evaluate` (one forward
        kinematics pass, one placement and one Jacobian read per distinct frame), the same
        arithmetic on the values (so the same results bit for bit); the Python glue
        (stacking, row gathering, differences) runs once over the N configurations. The
        states' arrays are views of (N, nv) and (N, nv, nv) stacks.
        With ``stacks``: ``(states, values (N, nv), jacobians (N, nv, nv))``, the stacks the
        states view.
        """
        m, d = self.model, self.data
        Q = np.array(Q, dtype=float).reshape(-1, m.nq)
        n, nv, nc = len(Q), m.nv, self._nc
        if n == 0:
            return ([], np.zeros((0, nv)), np.zeros((0, nv, nv))) if stacks else []
        fr, nf = self._frames, len(self._frames)
        kin, fj, lwa = _pin.kinematics, _pin.pin.getFrameJacobian, _pin.LWA
        r = len(self._ka)
        ia, ib = self._fab[:nc], self._fab[r : r + nc]  # closure rows: a minus b ends
        it = self._fab[nc:r]  # task rows: the a end alone (b is the zero frame)
        pa, pb, pt = self._pab[:nc], self._pab[r : r + nc], self._pab[nc:r]
        jac = np.empty((n, nv, nv))
        P = np.empty((n, nf, 3))  # the frames' origins
        rz_frames = [fid for _, fid in self._rz_rows]
        R = np.zeros((n, len(rz_frames), 2))  # (R[1, 0], R[0, 0]) of each rz task frame
        rot_vals = np.zeros((n, len(self._rot_rows)))
        for c0 in range(0, n, _CHUNK):  # chunks: the (chunk, 6 nf, nv) stack stays in cache
            c1 = min(c0 + _CHUNK, n)
            Js: list[np.ndarray] = []
            for i in range(c0, c1):
                kin(m, d, Q[i])
                oMf = d.oMf.tolist()  # references: copied below before the next pass
                Js += [fj(m, d, f, lwa) for f in fr]
                P[i] = [oMf[f].translation for f in fr]
                for j, fid in enumerate(rz_frames):
                    Rf = oMf[fid].rotation
                    R[i, j] = Rf[1, 0], Rf[0, 0]
                for j, (_, fa, fb, k) in enumerate(self._rot_rows):
                    Ra, Rb = oMf[fa].rotation, oMf[fb].rotation
                    rot_vals[i, j] = -(Ra @ _pin.pin.log3(Ra.T @ Rb))[k]  # as evaluate
            J = np.array(Js).reshape(c1 - c0, 6 * nf, nv)
            jac[c0:c1, :nc] = J[:, ia] - J[:, ib]
            jac[c0:c1, nc:] = J[:, it]
        P = P.reshape(n, 3 * nf)
        val = np.empty((n, nv))
        val[:, :nc] = P[:, pa] - P[:, pb]
        val[:, nc:] = P[:, pt]
        for j, (row, *_) in enumerate(self._rot_rows):
            val[:, row] = rot_vals[:, j]
        for j, (row, _) in enumerate(self._rz_rows):
            val[:, row] = np.arctan2(R[:, j, 0], R[:, j, 1])
        of = KinematicState._of
        states = [
            of(Q[i], val[i, :nc], jac[i, :nc], val[i, nc:], jac[i, nc:], val[i], jac[i])
            for i in range(n)
        ]
        return (states, val, jac) if stacks else states

    def drifts_many(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """(N, nv) ``[closure drift; task drift]`` of :meth:`drifts` at each row of (Q, V).

        The same Pinocchio calls per configuration as :meth:`drifts`, the row gathering
        batched over the N rows of ``Q`` (N, nq) and ``V`` (N, nv).
        """
        m, d = self.model, self.data
        Q, V = np.asarray(Q, float), np.asarray(V, float)
        n, fr = len(Q), self._frames
        fk = _pin.frame_classical_acceleration
        get, lwa = _pin.pin.getFrameClassicalAcceleration, _pin.LWA  # as _pin.frame_acc
        A = np.empty((n, 6 * len(fr)))
        z = self._zero_v
        for i in range(n):
            fk(m, d, Q[i], V[i], z)
            A[i] = np.concatenate([get(m, d, f, lwa).vector for f in fr])
        r, nc = len(self._ka), self._nc
        out = np.empty((n, r))
        out[:, :nc] = A[:, self._fab[:nc]] - A[:, self._fab[r : r + nc]]
        out[:, nc:] = A[:, self._fab[nc:r]]  # task rows: the b end is the zero frame
        return out

    def rnea_many(self, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
        """(N, nv) :meth:`rnea` at each row of ``Q`` (N, nq), ``V`` and ``A`` (N, nv)."""
        m, d = self.model, self.data
        out = np.empty((len(Q), m.nv))
        rnea = _pin.pin.rnea  # as _pin.rnea, the copy made by the assignment
        for i in range(len(Q)):
            out[i] = rnea(m, d, Q[i], V[i], A[i])
        return out

    def drifts(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(closure drift (nc,), task drift (nt,)): ``Jdot v`` of closure rows and tasks.

        With qdd = 0, the second derivative of the closure residual is ``Jdot v`` and that
        of a task coordinate is its drift; so ``J qdd = xdd - drift`` propagates accelerations.
        """
        m, d = self.model, self.data
        _pin.frame_classical_acceleration(m, d, q, v, self._zero_v)
        get, lwa = _pin.pin.getFrameClassicalAcceleration, _pin.LWA  # as _pin.frame_acc
        A = np.concatenate([get(m, d, f, lwa).vector for f in self._frames] + [self._zero_a])
        n = len(self._ka)
        Aab = A.take(self._fab)
        acc = Aab[:n] - Aab[n:]
        return acc[: self._nc], acc[self._nc :]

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
        values: optional (nv,) ``[closure; task]`` (closure and task are views of it).
        jacobian: optional (nv, nv) ``[Jc; Jt]`` (the two Jacobians are views of it).
    """

    q: np.ndarray
    closure: np.ndarray
    closure_jacobian: np.ndarray
    task: np.ndarray
    task_jacobian: np.ndarray
    values: np.ndarray | None = field(default=None, repr=False, compare=False)
    jacobian: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def _of(cls, q, closure, closure_jacobian, task, task_jacobian, values, jacobian):
        """A state from its fields without the frozen dataclass's per-field ``__init__``."""
        obj = object.__new__(cls)
        obj.__dict__.update(
            q=q,
            closure=closure,
            closure_jacobian=closure_jacobian,
            task=task,
            task_jacobian=task_jacobian,
            values=values,
            jacobian=jacobian,
        )
        return obj
