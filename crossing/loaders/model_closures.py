"""The closure at the seed: assemble it, then keep its independent rows.

:class:`_Probe` evaluates the rows and Jacobian of candidate closures (those
:func:`crossing.loaders.model_table._closures` read, before their count is known),
:func:`_assemble` solves the closure over the passive joints from the reference
configuration (the seed), :func:`_independent_rows` picks the rows independent at the
seed (the z row of a planar ``connect`` goes) and :func:`_reduce` keeps only those in the
:class:`Closure` list :func:`crossing.loaders.model_robot._build` gives the mechanism.
Kinematics and Jacobians come from Pinocchio (:mod:`crossing._pin`).
"""

from __future__ import annotations

import numpy as np

from crossing import _pin
from crossing.mechanism import _AXES, Closure


class _Probe:
    """Closure rows and Jacobian of candidate closures at q, before the count is known."""

    def __init__(self, model, closures):
        self.model, self.data = model, model.createData()
        self.fr = [
            (_pin.frame_id(model, c.frame_a), _pin.frame_id(model, c.frame_b)) for c in closures
        ]
        self.closures = closures

    def __call__(self, q):
        _pin.kinematics(self.model, self.data, q)
        res, jac = [], []
        for c, (fa, fb) in zip(self.closures, self.fr, strict=True):
            pa, Ra = _pin.frame_pose(self.data, fa)
            pb, Rb = _pin.frame_pose(self.data, fb)
            Ja = _pin.frame_jacobian(self.model, self.data, fa)
            Jb = _pin.frame_jacobian(self.model, self.data, fb)
            ax = [_AXES[a] for a in c.axes]
            rx = [_AXES[a] for a in c.rot_axes]
            res.append((pa - pb)[ax])
            jac.append((Ja[:3] - Jb[:3])[ax])
            if rx:
                w = Ra @ _pin.pin.log3(Ra.T @ Rb)
                res.append(-w[rx])
                jac.append((Ja[3:] - Jb[3:])[rx])
        return np.concatenate(res), np.vstack(jac)


def _assemble(probe: _Probe, q0: np.ndarray, passive: list[int]) -> tuple[np.ndarray, float]:
    """Gauss-Newton on the closure over the passive joints from q0 (min-norm steps)."""
    q = q0.copy()
    for _ in range(100):
        r, J = probe(q)
        if np.max(np.abs(r)) < 1e-13:
            break
        dq = np.linalg.lstsq(J[:, passive], -r, rcond=1e-12)[0]
        step = 1.0
        for _ls in range(30):
            qn = q.copy()
            qn[passive] += step * dq
            if np.linalg.norm(probe(qn)[0]) < np.linalg.norm(r):
                break
            step *= 0.5
        q = qn
    return q, float(np.max(np.abs(probe(q)[0])))


def _independent_rows(J: np.ndarray, tol: float = 1e-9) -> list[int]:
    keep: list[int] = []
    scale = max(float(np.max(np.abs(J))), 1e-300)
    for i in range(J.shape[0]):
        cand = keep + [i]
        sv = np.linalg.svd(J[cand] / scale, compute_uv=False)
        if sv[-1] > tol:
            keep = cand
    return keep


def _reduce(closures: list[Closure], keep: list[int]) -> list[Closure]:
    out, row = [], 0
    for c in closures:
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
    return out
