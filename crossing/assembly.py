"""Assembly: an assembled configuration of a closed-loop mechanism from a start q0.

With no assembled ``reference`` (a model file's q0 or keyframe is rarely on the closure),
:func:`assemble` solves every declared closure row by damped least squares
(Levenberg-Marquardt) on the configuration manifold: each step ``dq`` (nv,) minimises
``|r + J dq|^2 + lam^2 |dq|^2`` and moves ``q (+) dq`` (:func:`crossing._pin.integrate`,
so ball joints stay unit quaternions). The passive joints move first (the actuated joints
keep the values given); only if that fails do all joints move. The result's rank
decisions are redone (:meth:`~crossing.mechanism.ClosedLoopMechanism.analyse`) and its
modes reported: the signs of the Type 1 indicators (working modes) and of the Type 2
indicator (assembly mode). A result on a Type 1 or Type 2 singularity (a stretched
start, q = 0 of many files) is moved off by a small deterministic perturbation of the
start and assembled again; if none works, :class:`~crossing.errors.AssemblyError` says
what to change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crossing import _pin
from crossing.continuation import leg_groups, leg_indicators
from crossing.errors import AssemblyError, ModelError
from crossing.mechanism import ClosedLoopMechanism
from crossing.singularity import type1_indicator, type2_indicator

__all__ = ["AssemblyReport", "assemble", "SINGULAR_TOL"]

SINGULAR_TOL = 1e-6
"""|indicator| below which an assembled configuration counts as singular (the indicators
are dimensionless inverse condition numbers, :mod:`crossing.singularity`)."""
PERTURBATIONS = (1e-2, 5e-2, 0.2)
"""Amplitudes [rad or m] of the deterministic perturbations tried off a singular start."""


@dataclass(frozen=True)
class AssemblyReport:
    """What :func:`assemble` found.

    Attributes:
        q: (nq,) the assembled configuration.
        residual: max |declared closure rows| at ``q`` [m or rad].
        iterations: damped least-squares steps taken.
        moved: which joints moved: ``"passive"`` (actuated joints kept) or ``"all"``.
        perturbation: amplitude of the perturbation of the start that was needed [rad
            or m] (0: none).
        type1: signed Type 1 indicator of ``[Jc; Jt]`` (its sign: the working mode).
        type2: signed Type 2 indicator of ``[Jc; S]`` (its sign: the assembly mode).
        legs: (leg label, sign of its Type 1 indicator) of each leg with its own block.
        idle: number of idle motions at ``q``.
    """

    q: np.ndarray
    residual: float
    iterations: int
    moved: str
    perturbation: float
    type1: float
    type2: float
    legs: tuple[tuple[str, int], ...]
    idle: int

    def describe(self) -> str:
        """One line: residual, modes, idle motions."""
        legs = ", ".join(f"{lab} {'+' if s > 0 else '-'}" for lab, s in self.legs)
        return (
            f"assembled (residual {self.residual:.2g}, {self.moved} joints moved"
            + (f", start perturbed by {self.perturbation:g}" if self.perturbation else "")
            + f"); working mode: Type 1 indicator {self.type1:+.3g}"
            + (f" ({legs})" if legs else "")
            + f"; assembly mode: Type 2 indicator {self.type2:+.3g}; idle motions {self.idle}"
        )


def _dls(mech, q, cols, tol, max_iter):
    """Levenberg-Marquardt on the declared closure over the v columns ``cols``."""
    r, J = mech.declared_closure(q)
    err = float(np.linalg.norm(r))
    lam = 1e-3
    it = 0
    while it < max_iter:
        if np.max(np.abs(r), initial=0.0) <= tol:
            break
        it += 1
        Jp = J[:, cols]
        H = Jp @ Jp.T + lam**2 * np.eye(len(r))
        dq = np.zeros(mech.nv)
        dq[cols] = -Jp.T @ np.linalg.solve(H, r)
        qn = mech.integrate(q, dq)
        rn, Jn = mech.declared_closure(qn)
        en = float(np.linalg.norm(rn))
        if en < err:
            q, r, J, err = qn, rn, Jn, en
            lam = max(lam / 3.0, 1e-12)
        else:
            lam *= 4.0
            if lam > 1e6:
                break
    return q, float(np.max(np.abs(r), initial=0.0)), it


def _wrap_revolutes(mech, q: np.ndarray) -> np.ndarray:
    """``q`` (nq,) with each revolute angle outside its model range moved by whole turns.

    The least squares of the assembly count turns (e.g. 18.30 rad for -0.55 rad, the same
    configuration): an angle out of its range [lo, up] that a whole number of turns brings
    inside is moved there; every other coordinate is left as it is.
    """
    q = np.array(q, float)
    rng = {iq: (lo, up) for _, iq, lo, up in _pin.joint_table(mech.model)}
    for _name, iq, nq, _iv, _nv, short in _pin.joint_dofs(mech.model):
        if nq != 1 or not short.startswith("JointModelR"):  # a revolute, one angle
            continue
        lo, up = rng[iq]
        if not (np.isfinite(lo) and np.isfinite(up)) or lo <= q[iq] <= up:
            continue
        shifted = q[iq] + 2 * np.pi * np.ceil((lo - q[iq]) / (2 * np.pi))
        if shifted <= up:
            q[iq] = shifted
    return q


def _perturbation(nv: int) -> np.ndarray:
    """A fixed (nv,) direction, unit max-norm, no two entries alike (deterministic)."""
    k = np.arange(nv)
    return np.where(k % 2 == 0, 1.0, -1.0) * (1.0 - 0.5 * k / max(nv, 1))


def assemble(
    mech: ClosedLoopMechanism, q0: np.ndarray, *, tol: float = 1e-12, max_iter: int = 200
) -> tuple[np.ndarray, AssemblyReport]:
    """An assembled configuration near ``q0`` (nq,) and its report (see the module doc).

    The mechanism's rank decisions are redone at the result (:meth:`analyse`); its seed
    is left as it was (``mech.set_seed(q)`` makes the result the seed).

    Raises:
        AssemblyError: no configuration with residual <= 1e-9 is found (the residual
            reached is given), or every one found is singular.
        ModelError: the count rule fails at the assembled configuration.
    """
    q0 = mech.normalize(np.asarray(q0, float))
    if q0.shape != (mech.nq,) or not np.all(np.isfinite(q0)):
        raise AssemblyError(
            f"{mech.name}: the start configuration must be {mech.nq} finite numbers, "
            f"got shape {q0.shape}",
            key="robot.reference",
        )
    passive = [i for i in range(mech.nv) if i not in mech.actuated_indices]
    best = None
    singular = None
    refused: ModelError | None = None
    for amp in (0.0, *PERTURBATIONS):
        start = mech.integrate(q0, amp * _perturbation(mech.nv)) if amp else q0
        q, res, it = _dls(mech, start, passive, tol, max_iter)
        moved = "passive"
        if res > 1e-9:
            q, res, it2 = _dls(mech, q, list(range(mech.nv)), tol, max_iter)
            it += it2
            moved = "all"
        if best is None or res < best:
            best = res
        if res > 1e-9:
            continue
        q = _wrap_revolutes(mech, q)
        try:
            mech.analyse(q)
        except ModelError as e:  # a degenerate assembly (a task that cannot move there)
            refused = e
            continue
        kin = mech.evaluate(q)
        t1, t2 = type1_indicator(mech, kin), type2_indicator(mech, kin)
        groups = leg_groups(mech)
        ind = leg_indicators(mech, kin, groups)
        if min(abs(t1), abs(t2), *np.abs(ind)) < SINGULAR_TOL:
            singular = (t1, t2)
            continue
        legs = tuple((g.label, int(np.sign(v))) for g, v in zip(groups, ind, strict=False))
        report = AssemblyReport(
            q=q,
            residual=res,
            iterations=it,
            moved=moved,
            perturbation=amp,
            type1=t1,
            type2=t2,
            legs=legs,
            idle=mech.n_idle,
        )
        return q, report
    if refused is not None and singular is None:
        raise refused
    if singular is not None:
        raise AssemblyError(
            f"{mech.name}: every assembly found from the start is singular (Type 1 indicator "
            f"{singular[0]:.2g}, Type 2 {singular[1]:.2g}, even with the start perturbed by up "
            f"to {PERTURBATIONS[-1]:g}); give a start configuration (robot.reference) away "
            "from stretched or folded legs",
            key="robot.reference",
        )
    raise AssemblyError(
        f"{mech.name}: the closure does not assemble from the start configuration (best "
        f"residual {best:.3g} m or rad after damped least squares on every joint); give "
        "robot.reference joint values near an assembled configuration",
        key="robot.reference",
        residual=best,
    )
