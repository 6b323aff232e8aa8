"""ClosedLoopMechanism: a Pinocchio tree, loop closures, actuated joints, task coordinates.

Nothing here is robot-specific. A robot module builds the tree (``pin.Model``), says
which frames must coincide (``Closure``), which joints are actuated and which named
task coordinates describe the end-effector / platform (``TaskCoordinate``).

Shapes: ``q`` (nq,) joint positions [rad or m, quaternions (x, y, z, w) for ball
joints]; ``v`` (nv,) joint velocities (tangent: a ball joint has 4 coordinates, 3
velocities). Closure rows: each :class:`Closure` constrains the world components
``axes`` of ``p_a - p_b`` (frame origins) and, optionally, the world components
``rot_axes`` of the relative rotation. Rows may be redundant (z translation, x/y
rotations of a planar robot): the independent ones are kept by rank at the seed. The
count rule is the mobility's: actuated joints = task coordinates = nv - rank of the
closure rows - idle motions (:class:`IdleMotions`, see docs/robots.md "Idle motions").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crossing import _pin, task_kinds
from crossing.errors import CrossingError, ModelError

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
        kind: ``"x"``, ``"y"``, ``"z"`` (world position component [m]) or ``"rx"``,
            ``"ry"``, ``"rz"`` (roll, pitch, yaw of the frame rotation [rad],
            ``R = Rz(yaw) Ry(pitch) Rx(roll)``; see :mod:`crossing.task_kinds`).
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


@dataclass(frozen=True)
class IdleMotions:
    """The idle motions at a configuration (see docs/robots.md "Idle motions").

    Motions the closures allow with the actuators locked that move no task coordinate (a
    rod between two ball joints spinning about its axis, two revolutes under a 6-D
    closure, a passive wrist outside the task).

    Attributes:
        count: how many (the dimension of the null space of ``[Jc; Jt]`` restricted to
            the passive joints).
        joints: names of the joints they move.
        basis: (nv, count) orthonormal basis in joint velocities (zero on the actuated
            joints).
    """

    count: int = 0
    joints: tuple[str, ...] = ()
    basis: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    def describe(self) -> str:
        """One line for ``crossing check``: how many, which joints."""
        if not self.count:
            return "none"
        return f"{self.count} (joints {', '.join(self.joints)}; resolved with zero idle velocity)"


RANK_TOL = 1e-9
"""Relative singular-value threshold of the rank decisions (closure rows, idle motions,
task coordinates that cannot move), on row-normalised Jacobians."""


@dataclass
class ClosedLoopMechanism:
    """A closed-loop mechanism over a Pinocchio tree.

    Any joint Pinocchio reads may appear in the tree (revolute, continuous, prismatic,
    spherical, universal, ...): ``q`` is a point of the configuration manifold (nq,)
    (quaternions for ball joints), velocities and every Jacobian are tangent (nv,), and a
    configuration moves only by :func:`crossing._pin.integrate`. Actuated joints have one
    degree of freedom each.

    Closure rows may be redundant (a 6-D closure on a planar robot): at the seed the
    independent rows are kept by rank (:attr:`closures`, the declared ones in
    :attr:`declared_closures`). Idle motions (:class:`IdleMotions`) are found there too and
    resolved by the minimum-norm rule: the velocity (and acceleration) has no component
    along the idle directions at the current configuration. They enter the square systems
    as extra rows ``E(q)`` after the closure rows (``E(q) v = 0``), so that
    ``closure_jacobian`` of a state is ``[Jc; E]`` (:attr:`n_rows` real rows, then
    :attr:`n_idle` idle ones). The count rule is the mobility's: actuated joints = task
    coordinates = nv - rank(closure rows) - idle motions.

    Attributes:
        name: robot name.
        model: the tree, ``pin.Model``.
        closures: loop closures; rows redundant at the seed are dropped by rank.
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
            of continuation (:mod:`crossing.continuation`). Without it, the declared
            closure rows must be independent and the counts must hold as declared
            (``rows + actuated = nv = rows + tasks``); else give one (see
            :func:`crossing.assembly.assemble` and :meth:`set_seed`).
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
        self.data = m.createData()
        self.declared_closures = tuple(self.closures)
        self._declared_frames = [
            (_pin.frame_id(m, c.frame_a), _pin.frame_id(m, c.frame_b)) for c in self.closures
        ]
        for t in self.tasks:
            if t.kind not in task_kinds.KINDS:
                raise CrossingError(
                    f"task coordinate {t.name}: unknown kind {t.kind!r}; valid: "
                    + ", ".join(task_kinds.KINDS)
                )
        self._task_frames = [_pin.frame_id(m, t.frame) for t in self.tasks]
        self._act_idx = []
        for j in self.actuated:
            jid = _pin.joint_id(m, j)
            if m.joints[jid].nv != 1:
                raise CrossingError(
                    f"actuated joint {j} must have 1 dof (it is a {m.joints[jid].shortname()} "
                    f"with {m.joints[jid].nv})"
                )
            self._act_idx.append(m.joints[jid].idx_v)
        jms = [m.joints[_pin.joint_id(m, j)] for j in self.actuated]
        self._act_q = np.array([jm.idx_q for jm in jms], dtype=int)
        self._act_plain = all(jm.nq == 1 for jm in jms)  # positions are q entries
        self.S = np.zeros((len(self.actuated), m.nv))
        self.S[np.arange(len(self.actuated)), self._act_idx] = 1.0
        if self.effort_units is None:
            self.effort_units = tuple(
                "N" if _is_prismatic(m.joints[_pin.joint_id(m, j)].shortname()) else "N m"
                for j in self.actuated
            )
        self._idle_basis: np.ndarray | None = None
        self.idle = IdleMotions(basis=np.zeros((m.nv, 0)))
        nrows = sum(c.n_rows for c in self.closures)
        self._set_rows(list(range(nrows)))
        self.analysed = False
        self.mobility = m.nv - nrows  # as declared; analyse() decides by rank
        if self.seed is not None:
            self.seed = _pin.normalize(m, self.seed)
            self.analyse(self.seed)
        elif nrows + len(self.actuated) != m.nv or nrows + len(self.tasks) != m.nv:
            self.analysed = None  # the rank decisions wait for an assembled configuration

    # rows, rank, idle motions -----------------------------------------------------
    def _set_rows(self, keep: Sequence[int]) -> None:
        """Keep the declared closure rows ``keep`` (indices into all declared rows)."""
        out, row = [], 0
        for c in self.declared_closures:
            ax, rx = [], []
            for a in c.axes:
                if row in keep:
                    ax.append(a)
                row += 1
            for a in c.rot_axes:
                if row in keep:
                    rx.append(a)
                row += 1
            if ax or rx:
                out.append(Closure(c.name, c.frame_a, c.frame_b, tuple(ax), tuple(rx)))
        self.closures = out
        m = self.model
        self._closure_frames = [
            (_pin.frame_id(m, c.frame_a), _pin.frame_id(m, c.frame_b)) for c in self.closures
        ]
        self._closure_axes = [
            ([_AXES[a] for a in c.axes], [_AXES[a] for a in c.rot_axes]) for c in self.closures
        ]
        self._index_rows()

    def declared_closure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(residual (r,), Jacobian (r, nv)) of every declared closure row at ``q`` (nq,).

        All rows as declared (redundant ones included): what an assembly solve uses.
        Rows as in :meth:`evaluate` [m or rad].
        """
        m, d = self.model, self.data
        _pin.kinematics(m, d, np.asarray(q, float))
        res, jac = [], []
        for c, (fa, fb) in zip(self.declared_closures, self._declared_frames, strict=True):
            pa, Ra = _pin.frame_pose(d, fa)
            pb, Rb = _pin.frame_pose(d, fb)
            Ja, Jb = _pin.frame_jacobian(m, d, fa), _pin.frame_jacobian(m, d, fb)
            ax = [_AXES[a] for a in c.axes]
            rx = [_AXES[a] for a in c.rot_axes]
            res.append((pa - pb)[ax])
            jac.append((Ja[:3] - Jb[:3])[ax])
            if rx:
                w = Ra @ _pin.pin.log3(Ra.T @ Rb)
                res.append(-w[rx])
                jac.append((Ja[3:] - Jb[3:])[rx])
        if not res:
            return np.zeros(0), np.zeros((0, m.nv))
        return np.concatenate(res), np.vstack(jac)

    def set_seed(self, q: np.ndarray) -> None:
        """Make the assembled ``q`` (nq,) the seed and redo the rank decisions there.

        Raises:
            ModelError: a task coordinate cannot move, or the count rule fails there
                (:meth:`analyse`).
        """
        self.seed = _pin.normalize(self.model, q)
        self.analyse(self.seed)

    def analyse(self, q: np.ndarray) -> None:
        """Rank decisions at the assembled ``q`` (nq,): rows kept, idle motions, counts.

        Keeps the closure rows independent at ``q`` (row-normalised Jacobian, relative
        threshold :data:`RANK_TOL`), finds the idle motions (null space of ``[Jc; Jt]``
        restricted to the passive joints), refuses task coordinates that no motion of the
        mechanism changes, and checks the mobility count rule.

        Raises:
            ModelError: the count rule fails (the message says which of actuated joints,
                task coordinates and mobility less idle motions is off), or a task
                coordinate cannot move.
        """
        m = self.model
        nv = m.nv
        q = _pin.normalize(m, q)
        _, J_all = self.declared_closure(q)
        keep = _independent_rows(J_all)
        self._set_rows(keep)
        self._idle_basis = None
        self.idle = IdleMotions(basis=np.zeros((nv, 0)))
        kin = self.evaluate(q)
        Jc, Jt = kin.closure_jacobian, kin.task_jacobian
        rank = len(keep)
        mobility = nv - rank
        Nc = _null_space(Jc, nv)  # (nv, mobility) motions the closures allow
        for i, t in enumerate(self.tasks):
            row = Jt[i]
            moved = np.linalg.norm(row @ Nc) if Nc.size else 0.0
            if not moved > RANK_TOL * max(np.linalg.norm(row), 1.0):
                raise ModelError(
                    f"{self.name}: task coordinate {t.name} (kind {t.kind} of frame {t.frame}) "
                    "cannot move: no motion the closures allow changes it at the seed (e.g. x "
                    "along the joint axes of a robot in the y-z plane); drop it from the task "
                    "coordinates or choose another kind or frame",
                    key="robot.task",
                    task=t.name,
                )
        passive = [i for i in range(nv) if i not in self._act_idx]
        A = np.vstack([Jc, Jt])[:, passive]
        Np = _null_space(A, len(passive))
        k = Np.shape[1]
        N0 = np.zeros((nv, k))
        N0[passive] = Np
        names = {}
        for name, _iq, _nq, iv, nvj, _ in _pin.joint_dofs(m):
            for c in range(iv, iv + nvj):
                names[c] = name
        cols = sorted({c for c in range(nv) if k and np.max(np.abs(N0[c])) > 1e-9})
        joints = tuple(dict.fromkeys(names[c] for c in cols))
        self.idle = IdleMotions(count=k, joints=joints, basis=N0)
        self.mobility = mobility
        self._idle_cols = tuple(cols)
        na, nt, free = len(self.actuated), len(self.tasks), mobility - k
        if not na or not nt:
            raise ModelError(
                f"{self.name}: {na} actuated joints and {nt} task coordinates; a mechanism "
                "needs at least one of each (give robot.actuated and the task coordinates)",
                key="robot.actuated",
            )
        if na != free or nt != free:
            why = (
                f"{self.name}: the closures leave {mobility} degrees of freedom (nv = {nv} "
                f"joint velocities less {rank} independent closure rows of {len(J_all)})"
            )
            if k:
                why += (
                    f", {k} of them idle (moving no task coordinate with the actuators locked: "
                    f"joints {', '.join(joints)})"
                )
            why += f", so {free} to control with {na} actuated joints and {nt} task coordinates"
            off = []
            if na != nt:
                off.append(f"actuated joints ({na}) and task coordinates ({nt}) must be as many")
            if na == nt and free > na:
                off.append(
                    f"the mobility less idle motions ({free}) is off: a closure missing, or "
                    "an actuated joint and a task coordinate missing"
                )
            elif na == nt:
                off.append(
                    f"the mobility less idle motions ({free}) is off: a closure extra, or, if "
                    f"the robot does move with {na} degrees of freedom, the seed on a Type 1 "
                    "singularity (a leg stretched or folded); move the seed (robot.reference)"
                )
            else:
                if na != free:
                    off.append(f"the actuated joints are {'too many' if na > free else 'too few'}")
                if nt != free:
                    off.append(f"the task coordinates are {'too many' if nt > free else 'too few'}")
            raise ModelError(
                why + "; " + "; ".join(off) + "; fix robot.actuated, the task or the closures",
                key="robot.actuated",
                mobility=mobility,
                idle=k,
                actuated=na,
                tasks=nt,
                nv=nv,
            )
        if k:
            self._idle_basis = N0
        self.analysed = True

    def _idle_stack(self, val: np.ndarray, jac: np.ndarray):
        """Insert the idle rows into stacks of base rows: (n, nv) values, (n, nv, nv).

        ``val`` (n, nv - k) and ``jac`` (n, nv - k, nv) are ``[closure; task]`` at n
        configurations; the k rows ``E(q)`` go after the closure rows. ``E(q)`` is the
        seed's idle basis projected on the null space of the base rows at q (which holds
        the idle motions there): ``E v = 0`` is the minimum-norm rule, and the projection
        keeps the rows continuous in q (no sign flips of an SVD basis). One code path for
        one configuration and for many (the same results bit for bit).
        """
        k = self._idle_basis.shape[1]
        nc = self._nc
        Nt = np.linalg.svd(jac)[2][:, -k:]  # (n, k, nv) orthonormal null bases
        E = (self._idle_basis.T @ Nt.transpose(0, 2, 1)) @ Nt  # (n, k, nv)
        n = len(val)
        vout = np.concatenate([val[:, :nc], np.zeros((n, k)), val[:, nc:]], axis=1)
        jout = np.concatenate([jac[:, :nc], E, jac[:, nc:]], axis=1)
        return vout, jout

    # the configuration manifold ------------------------------------------------
    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(nq,) ``q (+) v``: ``q`` (nq,) moved by the tangent motion ``v`` (nv,).

        :func:`crossing._pin.integrate` (plain ``q + v`` when every joint is revolute or
        prismatic, nq == nv).
        """
        if self.model.nq == self.model.nv:
            return q + v
        return _pin.integrate(self.model, q, v)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """(nv,) ``q1 (-) q0``: the tangent motion from ``q0`` to ``q1`` (both (nq,))."""
        if self.model.nq == self.model.nv:
            return q1 - q0
        return _pin.difference(self.model, q0, q1)

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """(nq,) ``q`` back on the manifold (unit quaternions); a copy."""
        if self.model.nq == self.model.nv:
            return np.array(q, dtype=float)
        return _pin.normalize(self.model, q)

    # sizes -----------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Number of tree joint coordinates (nq >= nv with ball or continuous joints)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of tree joint velocities."""
        return self.model.nv

    @property
    def n_closure(self) -> int:
        """Number of closure rows of the square systems: real rows then idle rows."""
        return self.nv - len(self.actuated)

    @property
    def n_rows(self) -> int:
        """Number of independent closure rows (the real constraints, no idle rows)."""
        return self._nc

    @property
    def n_idle(self) -> int:
        """Number of idle motions (0 when none or not analysed)."""
        return 0 if self._idle_basis is None else self._idle_basis.shape[1]

    @property
    def idle_columns(self) -> tuple[int, ...]:
        """Indices in v of the joints that the idle motions move."""
        return self._idle_cols if self._idle_basis is not None else ()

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
        """Indices of the actuated joints in v."""
        return list(self._act_idx)

    @property
    def actuated_q_indices(self) -> list[int]:
        """Indices in q of the actuated joints (their first coordinate)."""
        m = self.model
        return [m.joints[_pin.joint_id(m, j)].idx_q for j in self.actuated]

    @property
    def ball_joints(self) -> tuple[tuple[str, int], ...]:
        """(name, index in q) of every ball (spherical) joint: its quaternion's 4 entries."""
        return tuple(
            (name, iq)
            for name, iq, _nq, _iv, _nv, short in _pin.joint_dofs(self.model)
            if short == "JointModelSpherical"
        )

    def actuated_positions(self, Q: np.ndarray) -> np.ndarray:
        """(..., na) actuated joint positions [rad or m] of configurations ``Q`` (..., nq).

        A revolute or prismatic joint's coordinate; a continuous joint (unit complex
        number ``(cos, sin)``, nq = 2) its angle ``atan2(sin, cos)``, unwrapped along the
        first axis of a stack of samples (N, nq) so that it stays continuous.
        """
        Q = np.asarray(Q, float)
        if self._act_plain:
            return Q[..., self._act_q]
        m = self.model
        cols = []
        for j in self.actuated:
            jm = m.joints[_pin.joint_id(m, j)]
            if jm.nq == 1:
                cols.append(Q[..., jm.idx_q])
            else:
                a = np.arctan2(Q[..., jm.idx_q + 1], Q[..., jm.idx_q])
                cols.append(np.unwrap(a, axis=0) if a.ndim == 1 else a)
        return np.stack(cols, axis=-1) if cols else np.zeros((*Q.shape[:-1], 0))

    def _index_rows(self) -> None:
        """Index arrays that gather every closure and task row from one stack per quantity.

        Each frame that appears (closure ends, task frames) is read once per evaluation,
        stacked with a zero frame after them; row ``r`` of ``[closure; task]`` is
        ``W[ia[r], ka[r]] - W[ib[r], ka[r]]`` of the stacked (nf + 1, 6, ...) frame
        quantities ``W`` (Jacobians, classical accelerations; ``ka``: axis 0-2
        translation, 3-5 rotation), ``ib`` pointing at the zero frame for task rows.
        Positions use ``min(ka, 0..2)``; rotation closure rows are then overwritten from
        the frame rotations, and rotation tasks (rx, ry, rz) from the frames' rpy angles
        and the inverse rpy Jacobian (:mod:`crossing.task_kinds`).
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
        rpy: dict[int, list[tuple[int, int]]] = {}
        for i, (t, fid) in enumerate(zip(self.tasks, self._task_frames, strict=True)):
            ia.append(slot(fid)), ib.append(-1)
            k = task_kinds.index(t.kind)
            if task_kinds.is_rotation(t.kind):
                ka.append(3 + k)
                rpy.setdefault(fid, []).append((nc + i, k))
            else:
                ka.append(k)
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
        # per rotation task frame: (frame id, its slot, [(row, rpy index), ...])
        self._rpy_frames = [(fid, frames.index(fid), rows) for fid, rows in rpy.items()]
        # (row, frame id) of the yaw (rz) tasks among them
        self._rz_rows = [(r, fid) for fid, rows in rpy.items() for r, i in rows if i == 2]
        self._nc = nc
        self._zero_j = np.zeros((6, self.model.nv))
        self._zero_p = np.zeros(3)
        self._zero_a = np.zeros(6)
        self._zero_v = np.zeros(self.model.nv)

    def _rpy_stack(self, val: np.ndarray, jac: np.ndarray, J: np.ndarray, R: np.ndarray):
        """Overwrite the rotation task rows of stacks with rpy angles and their rates.

        ``val`` (n, nb), ``jac`` (n, nb, nv): the base rows at n configurations; ``J``
        (n, 6 nf (+ 6), nv) the stacked frame Jacobians; ``R`` (n, n_rpy_frames, 3, 3) the
        rotation of each rotation-task frame. Angles from :mod:`crossing.task_kinds`, rate
        rows ``Jinv(rpy) @ J_angular`` (Pinocchio's inverse rpy Jacobian), summed in the
        order :meth:`evaluate` sums them (the same results bit for bit).
        """
        inv = _pin.rpy_jacobian_inverse
        for j, (_fid, sl, rows) in enumerate(self._rpy_frames):
            Rt = R[:, j].transpose(1, 2, 0)  # (3, 3, n): Rt[a, b] is the (n,) entries
            ang = np.stack([task_kinds.rpy_angle(Rt, i, np.arctan2, np.sqrt) for i in range(3)], 1)
            Jinv = np.array([inv(a) for a in ang])  # (n, 3, 3)
            Jw = J[:, 6 * sl + 3 : 6 * sl + 6]  # (n, 3, nv)
            for r, i in rows:
                val[:, r] = ang[:, i]
                jac[:, r] = (
                    Jinv[:, i, 0, None] * Jw[:, 0]
                    + Jinv[:, i, 1, None] * Jw[:, 1]
                    + Jinv[:, i, 2, None] * Jw[:, 2]
                )

    # kinematics at q ---------------------------------------------------------
    def evaluate(self, q: np.ndarray) -> KinematicState:
        """Closure residual, task coordinates and their Jacobians at ``q`` (nq,).

        One forward kinematics pass and one Jacobian read per distinct frame (the values
        are Pinocchio's, only gathered into rows); the state also holds the stacked
        ``[closure; task]`` and ``[Jc; Jt]`` that the closure solve uses (with the idle
        rows ``E(q)`` after the closure rows when there are idle motions). Jacobians are
        (rows, nv): tangent to the configuration manifold.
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
        jac = Jab[:n] - Jab[n:]  # (nv - k, nv) [Jc; Jt]
        val = Pab[:n] - Pab[n:]  # (nv - k,) [closure; task]
        for r, fa, fb, k in self._rot_rows:
            Ra, Rb = oMf[fa].rotation, oMf[fb].rotation
            w = Ra @ _pin.pin.log3(Ra.T @ Rb)  # rotation a -> b, world axes
            val[r] = -w[k]
        for fid, sl, rows in self._rpy_frames:  # _rpy_stack's arithmetic, one configuration
            R = oMf[fid].rotation
            ang = np.array([task_kinds.rpy_angle(R, i, np.arctan2, np.sqrt) for i in range(3)])
            Jinv = _pin.rpy_jacobian_inverse(ang)
            Jw = J[6 * sl + 3 : 6 * sl + 6]
            for r, i in rows:
                val[r] = ang[i]
                jac[r] = Jinv[i, 0] * Jw[0] + Jinv[i, 1] * Jw[1] + Jinv[i, 2] * Jw[2]
        nc = self._nc
        if self._idle_basis is not None:
            v2, j2 = self._idle_stack(val[None], jac[None])
            val, jac = v2[0], j2[0]
            nc += self._idle_basis.shape[1]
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
        nv = m.nv
        n, nb, nc = len(Q), len(self._ka), self._nc
        if n == 0:
            return ([], np.zeros((0, nv)), np.zeros((0, nv, nv))) if stacks else []
        fr, nf = self._frames, len(self._frames)
        kin, fj, lwa = _pin.kinematics, _pin.pin.getFrameJacobian, _pin.LWA
        r = nb
        ia, ib = self._fab[:nc], self._fab[r : r + nc]  # closure rows: a minus b ends
        it = self._fab[nc:r]  # task rows: the a end alone (b is the zero frame)
        pa, pb, pt = self._pab[:nc], self._pab[r : r + nc], self._pab[nc:r]
        jac = np.empty((n, nb, nv))
        val_rpy = np.zeros((n, nb))  # the rotation tasks' angles (their rows only)
        P = np.empty((n, nf, 3))  # the frames' origins
        rot_vals = np.zeros((n, len(self._rot_rows)))
        rpy_frames = [fid for fid, _, _ in self._rpy_frames]
        Rr = np.empty((n, len(rpy_frames), 3, 3))  # rotations of the rotation-task frames
        for c0 in range(0, n, _CHUNK):  # chunks: the (chunk, 6 nf, nv) stack stays in cache
            c1 = min(c0 + _CHUNK, n)
            Js: list[np.ndarray] = []
            for i in range(c0, c1):
                kin(m, d, Q[i])
                oMf = d.oMf.tolist()  # references: copied below before the next pass
                Js += [fj(m, d, f, lwa) for f in fr]
                P[i] = [oMf[f].translation for f in fr]
                for j, (_, fa, fb, k) in enumerate(self._rot_rows):
                    Ra, Rb = oMf[fa].rotation, oMf[fb].rotation
                    rot_vals[i, j] = -(Ra @ _pin.pin.log3(Ra.T @ Rb))[k]  # as evaluate
                for j, fid in enumerate(rpy_frames):
                    Rr[i, j] = oMf[fid].rotation
            J = np.array(Js).reshape(c1 - c0, 6 * nf, nv)
            jac[c0:c1, :nc] = J[:, ia] - J[:, ib]
            jac[c0:c1, nc:] = J[:, it]
            if rpy_frames:
                self._rpy_stack(val_rpy[c0:c1], jac[c0:c1], J, Rr[c0:c1])
        P = P.reshape(n, 3 * nf)
        val = np.empty((n, nb))
        val[:, :nc] = P[:, pa] - P[:, pb]
        val[:, nc:] = P[:, pt]
        for j, (row, *_) in enumerate(self._rot_rows):
            val[:, row] = rot_vals[:, j]
        for _fid, _sl, rows in self._rpy_frames:
            for r, _i in rows:
                val[:, r] = val_rpy[:, r]
        if self._idle_basis is not None:
            val, jac = self._idle_stack(val, jac)
            nc += self._idle_basis.shape[1]
        of = KinematicState._of
        states = [
            of(Q[i], val[i, :nc], jac[i, :nc], val[i, nc:], jac[i, nc:], val[i], jac[i])
            for i in range(n)
        ]
        return (states, val, jac) if stacks else states

    def _frame_accelerations(self, q, v) -> np.ndarray:
        """(6 nf + 6,) classical frame accelerations at (q, v, qdd = 0), then zeros.

        The angular slots of rotation-task frames hold their rpy angles' drift instead.
        """
        m, d = self.model, self.data
        _pin.frame_classical_acceleration(m, d, q, v, self._zero_v)
        get, lwa = _pin.pin.getFrameClassicalAcceleration, _pin.LWA  # as _pin.frame_acc
        A = np.concatenate([get(m, d, f, lwa).vector for f in self._frames] + [self._zero_a])
        for fid, sl, _rows in self._rpy_frames:
            R = _pin.frame_rotation(m, d, fid)
            ang = np.array([task_kinds.rpy_angle(R, i, math.atan2, math.sqrt) for i in range(3)])
            w = _pin.frame_velocity(m, d, fid)[3:]
            Jinv = _pin.rpy_jacobian_inverse(ang)
            rate = Jinv @ w
            Jd = _pin.rpy_jacobian_derivative(ang, rate)
            A[6 * sl + 3 : 6 * sl + 6] = Jinv @ (A[6 * sl + 3 : 6 * sl + 6] - Jd @ rate)
        return A

    def drifts_many(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """(N, nv) ``[closure drift; task drift]`` of :meth:`drifts` at each row of (Q, V).

        The same Pinocchio calls per configuration as :meth:`drifts`, the row gathering
        batched over the N rows of ``Q`` (N, nq) and ``V`` (N, nv).
        """
        Q, V = np.asarray(Q, float), np.asarray(V, float)
        n = len(Q)
        if self._idle_basis is not None or self._rpy_frames:
            return np.array([np.concatenate(self.drifts(Q[i], V[i])) for i in range(n)])
        m, d = self.model, self.data
        fr = self._frames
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
        of a task coordinate is its drift; so ``J qdd = xdd - drift`` propagates
        accelerations. The idle rows' drift is zero (minimum-norm accelerations); rotation
        tasks' drift is ``Jinv (alpha - Jinv_dot-term)`` of their rpy angles.
        """
        A = self._frame_accelerations(q, v)
        n = len(self._ka)
        Aab = A.take(self._fab)
        acc = Aab[:n] - Aab[n:]
        c = acc[: self._nc]
        if self._idle_basis is not None:
            c = np.concatenate([c, np.zeros(self._idle_basis.shape[1])])
        return c, acc[self._nc :]

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(nv,) tree inverse dynamics RNEA(q, v, a) [N m or N] (gravity included)."""
        return _pin.rnea(self.model, self.data, q, v, a)

    def check_workspace(self, q: np.ndarray, x: np.ndarray) -> str | None:
        """Message naming a violated workspace limit at (q, x), or None."""
        return None if self.workspace_check is None else self.workspace_check(q, x)


def _null_space(A: np.ndarray, n: int) -> np.ndarray:
    """(n, n - rank) orthonormal null space of ``A`` (r, n), rank on normalised rows."""
    if A.shape[0] == 0:
        return np.eye(n)
    norms = np.linalg.norm(A, axis=1)
    big = norms > 1e-12 * max(float(norms.max()), 1e-300)
    B = A[big] / norms[big, None]
    if B.shape[0] == 0:
        return np.eye(n)
    _, sv, Vt = np.linalg.svd(B)
    rank = int(np.sum(sv > RANK_TOL * sv[0]))
    return Vt[rank:].T


def _independent_rows(J: np.ndarray) -> list[int]:
    """Indices of the rows of ``J`` (r, nv) kept greedily while they raise the rank."""
    keep: list[int] = []
    norms = np.linalg.norm(J, axis=1) if J.size else np.zeros(len(J))
    top = max(float(norms.max()) if len(norms) else 0.0, 1e-300)
    for i in range(J.shape[0]):
        if norms[i] <= 1e-12 * top:
            continue
        cand = keep + [i]
        B = J[cand] / norms[cand, None]
        sv = np.linalg.svd(B, compute_uv=False)
        if sv[-1] > RANK_TOL * sv[0]:
            keep = cand
    return keep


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
