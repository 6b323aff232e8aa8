"""Path dynamics along a fixed path, pole factored out, as Chebyshev series.

Along a path ``x(s)`` the joint motion is ``qd = q'(s) s_d`` and
``qdd = q'(s) s_dd + q''(s) s_d^2``; the tree RNEA is affine in ``qdd`` and quadratic in
``qd``, and the efforts are a linear map of it, so (exactly, like TOPP)::

    tau(s, s_d, s_dd) = A(s) s_dd + B(s) s_d^2 + C(s)        (na,)

``A``, ``B``, ``C`` come from three effort evaluations of the core at each ``s``
(``(s_d, s_dd) = (0, 0), (0, 1), (1, 0)``). At the Type 2 crossing ``s*`` the balance
matrix ``[S; Jc]^T`` is singular with a simple zero, so ``A``, ``B``, ``C`` have a simple
pole there whose residues are one vector times the crossing coefficients ``a``, ``b``,
``c``. Hence ``G(s) = (s - s*) [A, B, C](s)`` is analytic on the path and
``tau = (G_A s_dd + G_B s_d^2 + G_C) / (s - s*)``; the numerator vanishes at ``s*``
exactly when ``a s_dd + b s_d^2 + c = 0`` and the efforts are then finite (their value
at ``s*`` is the L'Hopital limit, imposed by :mod:`crossing.nlp.fixed`).

``G`` and the actuated joint rates ``q_act'(s)`` (for velocity limits, no pole: the
kinematic matrix ``[Jc; Jt]`` is regular at Type 2 singularities) are fitted by
least-squares Chebyshev series on the path interval; the fit error is measured on
held-out points and reported. Nothing here is robot-specific: only core calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as cheb

from crossing._poses import path_poses
from crossing.dynamics import efforts
from crossing.kinematics import MotionState, joint_acceleration, joint_velocity

__all__ = [
    "PathDynamics",
    "fit_path_dynamics",
    "model_efforts",
    "cached_path_dynamics",
    "MODEL_CACHE",
]


def _coefficients(mech, path, s: float, s_star: float | None, kin):
    t1, t2 = path.tangent(s), path.curvature(s)
    out = []
    for sd, sdd in ((0.0, 0.0), (0.0, 1.0), (1.0, 0.0)):
        xd, xdd = t1 * sd, t1 * sdd + t2 * sd**2
        qd = joint_velocity(kin, xd)
        qdd = joint_acceleration(mech, kin, qd, xdd)
        st = MotionState(x=path(s), xd=xd, xdd=xdd, q=kin.q, qd=qd, qdd=qdd, kin=kin)
        out.append(efforts(mech, st).tau)
    c0, c_a, c_b = out
    A, B = c_a - c0, c_b - c0
    f = 1.0 if s_star is None else (s - s_star)
    qp = joint_velocity(kin, t1)[mech.actuated_indices]
    return np.concatenate([f * A, f * B, f * c0, qp])


@dataclass
class PathDynamics:
    """Chebyshev model of the path dynamics (see the module docstring).

    Attributes:
        s_lo, s_hi: fitted interval of s.
        s_star: crossing parameter (None: no pole factored out).
        coef: (deg + 1, 4 na) Chebyshev coefficients of [G_A, G_B, G_C, q_act'].
        na: number of actuators.
        fit_error: max abs error on held-out points, per block (G_A, G_B, G_C, q').
        n_core_calls: pose solves used by the fit.
        block_sizes: number of coefficients kept per block (G_A, G_B, G_C, q'); the rows
            of ``coef`` past a block's size are zero there (0: the block vanishes, e.g.
            G_C of a robot whose gravity does no work along the path).
    """

    s_lo: float
    s_hi: float
    s_star: float | None
    coef: np.ndarray
    na: int
    fit_error: np.ndarray
    n_core_calls: int
    block_sizes: tuple[int, int, int, int] = ()

    def __post_init__(self):
        if not self.block_sizes:
            self.block_sizes = (int(self.coef.shape[0]),) * 4

    def _u(self, s):
        return (2 * s - (self.s_lo + self.s_hi)) / (self.s_hi - self.s_lo)

    def numpy_eval(self, s, der: int = 0) -> np.ndarray:
        """(len(s), 4 na) values (or s-derivatives of order ``der``) at ``s``."""
        c = self.coef
        scale = 2.0 / (self.s_hi - self.s_lo)
        if der:
            c = cheb.chebder(c, der) * scale**der
        return (
            cheb.chebval(self._u(np.atleast_1d(s)), c).T
            if c.ndim > 1
            else cheb.chebval(self._u(s), c)
        )


def fit_path_dynamics(
    mech,
    path,
    s_star: float | None,
    s_lo: float = 0.0,
    s_hi: float = 1.0,
    degree: int = 40,
    oversample: int = 2,
    rtol: float | None = 1e-8,
) -> PathDynamics:
    """Least-squares Chebyshev fit of ``G`` and ``q_act'`` on ``[s_lo, s_hi]``.

    Sample points are Chebyshev points of the second kind (``oversample * degree`` of
    them), swept in s with continuation of the closure solve; a point closer than 1e-6
    to ``s_star`` is dropped (the pole cancels there only up to round-off). With
    ``rtol``, each block's series is then truncated to the smallest degree whose dropped
    coefficients sum below ``rtol`` times the block's largest one (``block_sizes``), which
    keeps the NLP graph small; ``fit_error`` is measured after truncation.
    """
    m = oversample * degree + 1
    u = -np.cos(np.pi * np.arange(m) / (m - 1))
    uh = -np.cos(np.pi * (np.arange(m - 1) + 0.5) / (m - 1))  # held-out (interleaved)
    s_all = 0.5 * (s_lo + s_hi) + 0.5 * (s_hi - s_lo) * np.concatenate([u, uh])
    order = np.argsort(s_all)
    s_sorted = s_all[order]
    if s_star is not None:
        keep = np.abs(s_sorted - s_star) > 1e-6
    else:
        keep = np.ones_like(s_sorted, bool)
    vals = np.full((len(s_sorted), 4 * mech.n_act), np.nan)
    sk = s_sorted[keep]
    kins = path_poses(
        mech, np.array([path(float(v)) for v in sk]), check_workspace=False, path=path, s=sk
    )
    for i, kin in zip(np.flatnonzero(keep), kins, strict=True):
        vals[i] = _coefficients(mech, path, float(s_sorted[i]), s_star, kin)
    is_fit = np.zeros(len(s_all), bool)
    is_fit[:m] = True
    is_fit = is_fit[order] & keep
    is_held = ~np.zeros(len(s_all), bool)
    is_held[:m] = False
    is_held = is_held[order] & keep
    uu = (2 * s_sorted - (s_lo + s_hi)) / (s_hi - s_lo)
    coef = cheb.chebfit(uu[is_fit], vals[is_fit], degree)
    na = mech.n_act
    sizes = [degree + 1] * 4
    if rtol is not None:
        coef, sizes = _truncate(coef, na, rtol)
    err = np.abs(cheb.chebval(uu[is_held], coef).T - vals[is_held])
    fe = np.array([np.max(err[:, k * na : (k + 1) * na]) for k in range(4)])
    return PathDynamics(
        s_lo=s_lo,
        s_hi=s_hi,
        s_star=s_star,
        coef=coef,
        na=na,
        fit_error=fe,
        n_core_calls=int(np.sum(keep)),
        block_sizes=tuple(int(k) for k in sizes),
    )


def _truncate(coef: np.ndarray, na: int, rtol: float) -> tuple[np.ndarray, list[int]]:
    """Truncate each block's series; returns the coefficients and the kept sizes.

    A block (the na columns of G_A, G_B, G_C or q') drops its trailing coefficients whose
    sum is below ``rtol`` times the block's largest coefficient; a block whose largest
    coefficient is below ``rtol`` times the largest G coefficient is zero (size 0).

    Scaling per block, not per column: a column that is round-off noise (a joint that does
    not move along the path) would otherwise keep every coefficient.
    """
    mag = np.abs(coef)
    g_max = max(float(mag[:, : 3 * na].max()), 1e-300)
    sizes = []
    out = coef.copy()
    for b in range(4):
        blk = mag[:, b * na : (b + 1) * na]
        top = float(blk.max())
        if top <= rtol * (g_max if b < 3 else 1.0):
            sizes.append(0)
            out[:, b * na : (b + 1) * na] = 0.0
            continue
        tail = np.cumsum(blk[::-1].max(axis=1))[::-1]  # tail[k] >= max col sum_{j >= k}
        ok = tail <= rtol * top
        k = int(np.argmax(ok)) if np.any(ok) else coef.shape[0]
        k = max(k, 2)
        sizes.append(k)
        out[k:, b * na : (b + 1) * na] = 0.0
    n = max(max(sizes), 2)
    return out[:n], sizes


def model_efforts(model: PathDynamics, s, sd, sdd) -> np.ndarray:
    """(N, na) efforts of the fitted model at (N,) path states [N m or N]."""
    v = model.numpy_eval(s)
    na = model.na
    num = v[:, :na] * sdd[:, None] + v[:, na : 2 * na] * sd[:, None] ** 2 + v[:, 2 * na : 3 * na]
    return num / (s - model.s_star)[:, None]


CHEB_DEGREE = 40
"""Fitted degree of the Chebyshev path-dynamics model, truncated by ``CHEB_RTOL``."""
CHEB_RTOL = 1e-8
"""Truncation tolerance of the model (relative to each block's largest coefficient)."""
MODEL_CACHE: dict[tuple, PathDynamics] = {}
"""Fitted path dynamics by (robot geometry, path, s*, degree, rtol), for the process."""
CACHE_SIZE = 16
"""Most models kept in :data:`MODEL_CACHE` (the oldest is dropped)."""


def cached_path_dynamics(mech, path, s_star: float) -> tuple[PathDynamics, bool]:
    """The fitted path dynamics of ``mech`` along ``path`` (kept for the process).

    Returns ``(model, was_cached)``.
    """
    from crossing._poses import geometry_key

    g = geometry_key(mech, path)
    key = None if g is None else (*g, float(s_star), CHEB_DEGREE, CHEB_RTOL)
    model = MODEL_CACHE.get(key) if key is not None else None
    if model is not None:
        return model, True
    model = fit_path_dynamics(mech, path, s_star, degree=CHEB_DEGREE, rtol=CHEB_RTOL)
    if key is not None:
        while len(MODEL_CACHE) >= CACHE_SIZE:
            MODEL_CACHE.pop(next(iter(MODEL_CACHE)))
        MODEL_CACHE[key] = model
    return model, False
