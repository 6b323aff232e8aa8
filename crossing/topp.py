"""Time-optimal path parameterisation (TOPP-RA) of ``tau = A u + B x + C`` with a crossing.

The solver behind :mod:`crossing.time_optimal`; nothing robot-specific. On a grid
``s_0 < ... < s_N`` of a path the constraint is ``|A_k u + B_k x + C_k| <= L`` per grid
point (``u = s_dd``, ``x = s_d^2``; at the crossing index ``k*`` the rows of the finite
limit of the efforts and the crossing equality ``a u + b x + c = 0``). TOPP-RA's
interpolation scheme (Pham & Pham 2018): constant ``u_i`` on stage ``[s_i, s_i+1]``,
``x_i+1 = x_i + 2 D_i u_i``, the rows of both ends hold on each stage.

- Controllable sets (backward pass) by exact 2D LPs in closed form: a stage's rows are
  feasible at ``x`` iff every upper bound on ``u`` is >= every lower bound, each pair is
  one linear inequality in ``x``; the pairs without ``K_i+1`` are vectorised over all
  stages, the few with it are a pure-Python loop. ``backend="toppra"`` uses ``toppra``'s
  Seidel LP solver instead (the cross-check; tested equal to 1e-9).
- Forward pass: the largest ``u_i`` with ``x_i+1`` in ``K_i+1``, ``x_i+1 = x_i + 2 D_i u_i``
  exactly (``toppra``'s own pass shrinks ``x`` by 1e-4 per stage, which breaks the
  consistency of the law built from ``x`` and ``u``).

Each row is scaled by its largest coefficient: the constraint is unchanged and the
arithmetic stays O(1) next to the pole, where the coefficients grow like 1/(s - s*).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PathCoefficients", "ToppResult", "solve_topp", "EQ_TOL", "FORWARD_TOL"]

EQ_TOL = 1e-10
"""Half-width of the crossing equality, relative to its largest coefficient."""
FORWARD_TOL = 1e-6
"""Accepted emptiness of a stage's interval of u in the forward pass (relative)."""


@dataclass
class PathCoefficients:
    """``tau = A u + B x + C`` on a grid of a path, the crossing row in place of the pole.

    Attributes:
        s: (N+1,) grid of the path parameter, ``s[k_star] = s*`` [-].
        A, B, C: (N+1, na) coefficients of ``u = s_dd`` [N m s^2], ``x = s_d^2``
            [N m s^2] and the constant [N m] (N for prismatic actuators); at ``k_star``
            the coefficients of the finite limit of the efforts.
        qp: (N+1, na) actuated joint rates per unit path rate ``dq_act/ds`` [rad or m].
        qpp: (N+1, na) ``d2q_act/ds2`` [rad or m] (the actuated joint acceleration is
            ``qp u + qpp x``), or None (no acceleration limit can be imposed).
        k_star: index of the crossing in ``s`` (None: no crossing).
        condition: (a, b, c) of the crossing condition ``a u + b x + c = 0`` (None: none).
        n_pose_solves: closure solves used.
        build_time: wall-clock seconds to compute them.
    """

    s: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    qp: np.ndarray
    k_star: int | None
    condition: tuple[float, float, float] | None
    n_pose_solves: int = 0
    build_time: float = 0.0
    qpp: np.ndarray | None = None

    def efforts(self, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(N+1, na) efforts for (N+1,) accelerations ``u`` and squared rates ``x``."""
        return self.A * u[:, None] + self.B * x[:, None] + self.C


@dataclass
class ToppResult:
    """Outcome of :func:`solve_topp`.

    Attributes:
        ok: a parameterisation was found.
        message: why not, when not ok.
        s: (N+1,) grid [-]; x: (N+1,) squared path rates [1/s^2]; u: (N,) stage
            accelerations [1/s^2]; dt: (N,) stage durations [s].
        duration: total time [s].
        solve_time: wall-clock seconds of the backward and forward passes.
        K: (N+1, 2) controllable sets of x.
    """

    ok: bool
    message: str
    s: np.ndarray
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    dt: np.ndarray | None = None
    duration: float | None = None
    solve_time: float = 0.0
    K: np.ndarray | None = None
    stats: dict = field(default_factory=dict)


def _stage_rows(co: PathCoefficients, effort_limit: np.ndarray, acceleration_limit=None):
    """Rows ``a u + b x + c <= g`` at each grid point (N+1, m) for m = 2 na + 2.

    With ``acceleration_limit`` (na,) [rad/s^2 or m/s^2], 2 na more rows
    ``+-(qp u + qpp x) <= L_acc`` (m = 4 na + 2), after the crossing rows.
    """
    lim = np.asarray(effort_limit, float)
    a = np.hstack([co.A, -co.A])
    b = np.hstack([co.B, -co.B])
    c = np.hstack([co.C, -co.C])
    g = np.tile(np.concatenate([lim, lim]), (len(co.s), 1))
    # crossing equality (two rows; trivial 0 <= 1 elsewhere)
    ae, be, ce, ge = (np.zeros((len(co.s), 2)) for _ in range(4))
    ge[:] = 1.0
    if co.k_star is not None:
        ca, cb, cc = co.condition
        sc = max(abs(ca), abs(cb), abs(cc))
        k = co.k_star
        ae[k] = [ca / sc, -ca / sc]
        be[k] = [cb / sc, -cb / sc]
        ce[k] = [cc / sc, -cc / sc]
        ge[k] = EQ_TOL
    a, b, c, g = (np.hstack(p) for p in ((a, ae), (b, be), (c, ce), (g, ge)))
    if acceleration_limit is not None:
        if co.qpp is None:
            raise ValueError("acceleration limits need PathCoefficients.qpp")
        la = np.asarray(acceleration_limit, float)
        a = np.hstack([a, co.qp, -co.qp])
        b = np.hstack([b, co.qpp, -co.qpp])
        c = np.hstack([c, np.zeros((len(co.s), 2 * len(la)))])
        g = np.hstack([g, np.tile(np.concatenate([la, la]), (len(co.s), 1))])
    # positive row scaling leaves each constraint unchanged and keeps the LPs conditioned
    sc = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.maximum(np.abs(c), np.abs(g)))
    sc[sc == 0] = 1.0
    return a / sc, b / sc, c / sc, g / sc


def _interpolated(a, b, c, g, s):
    """TOPP-RA's interpolation scheme: stage i also holds the rows of s_i+1 at x_i+1."""
    d = np.diff(s)[:, None]
    ai = np.hstack([a, np.vstack([a[1:] + 2 * d * b[1:], a[-1:]])])
    bi = np.hstack([b, np.vstack([b[1:], b[-1:]])])
    ci = np.hstack([c, np.vstack([c[1:], c[-1:]])])
    gi = np.hstack([g, np.vstack([g[1:], g[-1:]])])
    return ai, bi, ci, gi


def _xbound(co: PathCoefficients, velocity_limit) -> np.ndarray:
    n1 = len(co.s)
    xb = np.zeros((n1, 2))
    xb[:, 1] = 1e16
    if velocity_limit is not None:
        vl = np.asarray(velocity_limit, float)
        qp = np.maximum(np.abs(co.qp), 1e-300)
        xb[:, 1] = np.min((vl / qp) ** 2, axis=1)
    return xb


def _toppra():
    """The toppra package, imported when first used (it imports matplotlib: ~0.4 s)."""
    import toppra
    import toppra.algorithm  # noqa: F401
    import toppra.constraint  # noqa: F401

    return toppra


def _backward(a, b, c, g, xb, s):
    """Controllable sets K (N+1, 2) with toppra's Seidel LPs, rest at the end."""
    toppra = _toppra()
    from toppra.constraint import DiscretizationType, LinearConstraint

    class _Rows(LinearConstraint):
        def __init__(self):
            super().__init__()
            self.set_discretization_type(DiscretizationType.Collocation)
            self.identical = False
            self.dof = 1

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            m = a.shape[1]
            F = np.broadcast_to(np.eye(m), (len(s), m, m)).copy()
            return a, b, c, F, g, None, xb

    class _Interval(toppra.interpolator.AbstractGeometricPath):
        @property
        def dof(self):
            return 1

        @property
        def path_interval(self):
            return np.array([s[0], s[-1]])

        def __call__(self, ss, order=0):
            return np.zeros((np.size(ss), 1))

    algo = toppra.algorithm.TOPPRA(
        [_Rows()], _Interval(), gridpoints=s, solver_wrapper="seidel", parametrizer=None
    )
    return algo.compute_controllable_sets(0.0, 0.0)


_A_TINY = 1e-12  # rows are scaled to O(1): |a| below this is a row on x alone


@dataclass
class _Bounds:
    """Stage rows as bounds on u linear in x, and the static bounds on x of each stage.

    Row j of stage i, ``a u + b x + c <= g``, reads ``u <= al_hi - be_hi x`` (a > 0),
    ``u >= al_lo - be_lo x`` (a < 0), or bounds x alone (a = 0). Masked entries are
    +-inf (al) and 0 (be), which never bind.
    """

    al_hi: np.ndarray
    be_hi: np.ndarray
    al_lo: np.ndarray
    be_lo: np.ndarray
    x_hi: np.ndarray  # (N+1,) largest x meeting the stage rows alone
    x_lo: np.ndarray  # (N+1,) smallest such x (>= 0)


def _pair_columns(na: int, acceleration: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Columns of the interpolated rows that are +- the same quantity (see _stage_rows)."""
    m = 2 * na + 2 + (2 * na if acceleration else 0)
    one = np.concatenate([np.arange(na), [2 * na]])
    two = np.concatenate([np.arange(na, 2 * na), [2 * na + 1]])
    if acceleration:
        one = np.concatenate([one, 2 * na + 2 + np.arange(na)])
        two = np.concatenate([two, 3 * na + 2 + np.arange(na)])
    return np.concatenate([one, one + m]), np.concatenate([two, two + m])


def _bounds(a, b, c, g, xb, pairs) -> _Bounds:
    """The :class:`_Bounds` of interpolated rows (N+1, M): exact 2D LPs by pairs of rows.

    A stage's rows are feasible at x iff every upper bound on u is >= every lower bound;
    each pair (upper h, lower l) is one linear inequality in x, so the set of feasible x
    is an interval given by the pairs in closed form. ``pairs``: the columns (p, p') that
    bound the same quantity from both sides (one gives an upper, the other a lower bound
    on u), so only (M/2)^2 pairs per stage are formed.
    """
    r = g - c
    with np.errstate(divide="ignore", invalid="ignore"):
        pos, neg = a > _A_TINY, a < -_A_TINY
        al = np.where(pos | neg, r / a, 0.0)
        be = np.where(pos | neg, b / a, 0.0)
        zero = ~(pos | neg)
        xo_hi = np.min(np.where(zero & (b > _A_TINY), r / b, np.inf), axis=1)
        xo_lo = np.max(np.where(zero & (b < -_A_TINY), r / b, -np.inf), axis=1)
        bad = np.any(zero & (np.abs(b) <= _A_TINY) & (r < 0), axis=1)
        p1, p2 = pairs
        first = pos[:, p1]  # the first column of the pair is the upper bound
        real = pos[:, p1] | pos[:, p2]
        al_hi = np.where(real, np.where(first, al[:, p1], al[:, p2]), np.inf)
        be_hi = np.where(real, np.where(first, be[:, p1], be[:, p2]), 0.0)
        al_lo = np.where(real, np.where(first, al[:, p2], al[:, p1]), -np.inf)
        be_lo = np.where(real, np.where(first, be[:, p2], be[:, p1]), 0.0)
        E = al_hi[:, :, None] - al_lo[:, None, :]
        D = be_hi[:, :, None] - be_lo[:, None, :]
        q = E / D
        p_hi = np.min(np.where(D > 0, q, np.inf), axis=(1, 2))
        p_lo = np.max(np.where(D < 0, q, -np.inf), axis=(1, 2))
        bad |= np.any((D == 0) & (E < 0), axis=(1, 2))
    x_hi = np.minimum(np.minimum(p_hi, xo_hi), xb[:, 1])
    x_lo = np.maximum(np.maximum(p_lo, xo_lo), np.maximum(xb[:, 0], 0.0))
    x_hi[bad] = -np.inf
    return _Bounds(al_hi, be_hi, al_lo, be_lo, x_hi, x_lo)


def _finite_rows(al: np.ndarray, be: np.ndarray) -> list[list[tuple[float, float]]]:
    """Per stage, the (al, be) of the rows that bind (finite al), as Python floats."""
    inf = float("inf")
    return [
        [(a_, b_) for a_, b_ in zip(ra, rb, strict=True) if -inf < a_ < inf]
        for ra, rb in zip(al.tolist(), be.tolist(), strict=True)
    ]


def _backward_exact(bd: _Bounds, s: np.ndarray, rows) -> np.ndarray:
    """Controllable sets K (N+1, 2), rest at the end, by exact 2D LPs (pairs of rows).

    K_i: the x_i from which some u_i meets stage i's rows with x_i + 2 D_i u_i in
    K_i+1. The rows ``u <= (K_hi - x) / 2D`` and ``u >= (K_lo - x) / 2D`` pair with the
    stage's lower and upper rows: ``(K - 2D al) / (1 - 2D be)`` bounds x, from above when
    the denominator is > 0 (lower rows with K_hi) or < 0 (upper rows with K_lo), else
    from below. NaN rows from the first empty set on. Pure-Python inner loop: a stage
    has a handful of rows, where NumPy calls would cost more than the arithmetic.
    """
    n = len(s) - 1
    d2 = (2 * np.diff(s)).tolist()
    lo_rows, hi_rows = rows
    x_hi, x_lo = bd.x_hi.tolist(), bd.x_lo.tolist()
    K = np.full((n + 1, 2), np.nan)
    K[n] = 0.0
    klo, khi = 0.0, 0.0
    inf = float("inf")
    for i in range(n - 1, -1, -1):
        dd = d2[i]
        hi, lo = x_hi[i], x_lo[i]
        for al, be in lo_rows[i]:  # u >= al - be x  with  u <= (khi - x) / dd
            q = 1.0 - dd * be
            v = (khi - dd * al) / q if q != 0.0 else (inf if khi >= dd * al else -inf)
            if q > 0.0:
                hi = v if v < hi else hi
            elif q < 0.0:
                lo = v if v > lo else lo
            elif v < 0.0:
                hi = -inf
        for al, be in hi_rows[i]:  # u <= al - be x  with  u >= (klo - x) / dd
            q = 1.0 - dd * be
            v = (klo - dd * al) / q if q != 0.0 else (inf if klo <= dd * al else -inf)
            if q < 0.0:
                hi = v if v < hi else hi
            elif q > 0.0:
                lo = v if v > lo else lo
            elif v < 0.0:
                hi = -inf
        if not hi >= lo - FORWARD_TOL * max(1.0, abs(hi)):
            return K
        klo, khi = lo, (hi if hi > lo else lo)
        K[i, 0], K[i, 1] = klo, khi
    return K


def _forward(s, K, rows):
    """Greedy forward pass: the largest u_i keeping x_i+1 = x_i + 2 D_i u_i in K_i+1."""
    n = len(s) - 1
    d = np.diff(s).tolist()
    lo_rows, hi_rows = rows
    k_hi, k_lo = K[1:, 1].tolist(), K[1:, 0].tolist()
    x = [0.0] * (n + 1)
    u = [0.0] * n
    xi = 0.0
    inf = float("inf")
    for i in range(n):
        d2 = 2 * d[i]
        hi = min([al - be * xi for al, be in hi_rows[i]], default=inf)
        lo = max([al - be * xi for al, be in lo_rows[i]], default=-inf)
        hi = min(hi, (k_hi[i] - xi) / d2)
        lo = max(lo, (k_lo[i] - xi) / d2)
        # x_i on the boundary of K_i: round-off may leave an empty interval of relative
        # width ~1e-12 (rows are scaled to O(1)); take its lower end then
        if not hi < inf or hi < lo - FORWARD_TOL * max(1.0, abs(lo)):
            return None, None, i
        ui = hi if hi > lo else lo
        u[i] = ui
        xi = xi + d2 * ui
        xi = xi if xi > 0.0 else 0.0
        x[i + 1] = xi
    if x[-1] < 1e-12:
        x[-1] = 0.0
    return np.array(x), np.array(u), None


def solve_topp(
    co: PathCoefficients,
    effort_limit: np.ndarray,
    velocity_limit: np.ndarray | None = None,
    backend: str = "exact",
    acceleration_limit: np.ndarray | None = None,
) -> ToppResult:
    """Time-optimal rest-to-rest ``x(s) = s_d^2`` on the grid of ``co`` under the limits.

    Args:
        co: the path coefficients (:func:`path_coefficients`).
        effort_limit: (na,) bounds of ``|tau_i|`` [N m or N].
        velocity_limit: (na,) bounds of the actuated joint rates [rad/s or m/s], or None.
        backend: controllable sets by "exact" 2D LPs in closed form (pairs of rows,
            vectorised) or by "toppra"'s Seidel LP solver (the cross-check).
        acceleration_limit: (na,) bounds of the actuated joint accelerations
            ``|qp u + qpp x|`` [rad/s^2 or m/s^2] at every grid point, or None.
    """
    if backend == "toppra":
        _toppra()  # import outside the timed solve
    t0 = time.perf_counter()
    s = co.s
    a, b, c, g = _interpolated(*_stage_rows(co, effort_limit, acceleration_limit), s)
    xb = _xbound(co, velocity_limit)
    pairs = _pair_columns(co.A.shape[1], acceleration_limit is not None)
    bd = _bounds(a, b, c, g, xb, pairs)
    t_rows = time.perf_counter() - t0
    rows = (_finite_rows(bd.al_lo[:-1], bd.be_lo[:-1]), _finite_rows(bd.al_hi[:-1], bd.be_hi[:-1]))
    if backend == "exact":
        K = _backward_exact(bd, s, rows)
    else:
        K = _backward(a, b, c, g, xb, s)
    t_back = time.perf_counter() - t0 - t_rows
    if np.isnan(K).any() or K[0, 0] > 1e-9:
        return ToppResult(
            False,
            "no rest-to-rest parameterisation meets the limits (the controllable set at the "
            "start excludes rest)",
            s,
            K=K,
            solve_time=time.perf_counter() - t0,
        )
    x, u, bad = _forward(s, K, rows)
    if x is None:
        return ToppResult(
            False,
            f"forward pass failed at stage {bad} (s = {s[bad]:.6g})",
            s,
            K=K,
            solve_time=time.perf_counter() - t0,
        )
    sq = np.sqrt(x)
    dt = 2 * np.diff(s) / np.maximum(sq[:-1] + sq[1:], 1e-300)
    return ToppResult(
        True,
        "ok",
        s,
        x=x,
        u=u,
        dt=dt,
        duration=float(np.sum(dt)),
        solve_time=time.perf_counter() - t0,
        K=K,
        stats={"rows_time": t_rows, "backward_time": t_back},
    )
