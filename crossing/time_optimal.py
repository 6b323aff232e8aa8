"""Time-optimal timing on a fixed path through a Type 2 crossing (TOPP-RA, crossing exact).

Along a path ``x(s)``, ``s`` in [0, 1], the actuator efforts are affine in the path
acceleration ``u = s_dd`` and the squared path rate ``x = s_d^2`` at each ``s``::

    tau(s) = A(s) u + B(s) x + C(s)                                   (na,)

``A``, ``B``, ``C`` come from three effort evaluations of the core per grid point
(:func:`path_coefficients`, exact: the efforts are affine in ``s_dd`` and in ``s_d^2``).
At the Type 2 crossing ``s*`` they have a simple pole (``tau ~ 1/det``). The crossing is
treated exactly:

- ``s*`` is a grid point; there the crossing condition ``a u + b x + c = 0``
  (:func:`crossing.dynamics.path_condition`) is imposed as an equality, on both sides
  (with the stage's own ``u`` and with the previous stage's ``u`` reaching ``s*``), so the
  acceleration is continuous at ``s*`` and the efforts are bounded next to it;
- the efforts there are bounded by their finite limit, affine in the same variables:
  with ``G = (s - s*) [A, B, C]`` (analytic) and ``u`` constant next to ``s*`` (as on the
  grid), ``tau(s*) = G_A' u + G_B' x + 2 G_B u + G_C'`` (L'Hopital in ``s``, ``dx/ds = 2u``),
  ``G'`` by central differences at ``s* +- h``; this is the core's
  :func:`crossing.dynamics.efforts_limit` of the same motion (tested);
- the rows of the grid points next to ``s*`` stay exact: each row ``|A u + B x + C| <= L``
  is scaled by a positive factor (its largest coefficient), which leaves the constraint
  unchanged and keeps the linear programmes well conditioned; the huge coefficients are
  the true stiffness of the problem (bounded efforts need ``a u + b x + c = O(s - s*)``).

The discretisation is TOPP-RA's "interpolation" scheme (Pham & Pham 2018): on each stage
``[s_i, s_i+1]`` the acceleration ``u_i`` is constant and the constraints hold at both
ends (``(u_i, x_i)`` at ``s_i`` and ``(u_i, x_i + 2 D_i u_i)`` at ``s_i+1``), so both
one-sided limits of the efforts are bounded at every grid point. The controllable sets
(backward pass) come from ``toppra``'s Seidel LP solver; the forward pass is done here
(greedy largest ``u`` with ``x_i+1 = x_i + 2 D_i u_i`` exactly, which the law needs;
``toppra``'s own forward pass shrinks ``x`` by 1e-4 per stage).

The result is the law :class:`ConstantAccelerationLaw` (piecewise-constant ``s_dd`` in
time) and the planner :func:`plan_time_optimal` (``Solution`` re-verified by the core).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from crossing.dynamics import efforts
from crossing.kinematics import MotionState, joint_acceleration, joint_velocity, solve_pose

__all__ = [
    "PathCoefficients",
    "path_coefficients",
    "crossing_grid",
    "ToppResult",
    "solve_topp",
    "ConstantAccelerationLaw",
    "plan_time_optimal",
    "DEFAULT_GRID",
    "COEFFICIENT_CACHE",
    "cached_path_coefficients",
]

DEFAULT_GRID = 2000
"""Default number of stages of the path grid (``s*`` included)."""
GRADING = 0.1
"""Extra point density next to ``s*`` (see :func:`crossing_grid`)."""
EQ_TOL = 1e-10
"""Half-width of the crossing equality, relative to its largest coefficient."""
FORWARD_TOL = 1e-6
"""Accepted emptiness of a stage's interval of u in the forward pass (relative)."""
LIMIT_H = 1e-4
"""Step in s of the central differences of ``G`` at ``s*`` (error O(h^2))."""
REFINE_MAX = 3
"""Re-solves with tightened bounds when the re-sampled peaks exceed the limits."""
REFINE_RTOL = 1e-4
"""Accepted relative excess of the re-sampled peaks over limits.effort / velocity."""
COEFFICIENT_CACHE: dict[tuple, PathCoefficients] = {}
"""Path coefficients by (robot, parameters, path, grid), for the process."""
_CACHE_SIZE = 8


@dataclass
class PathCoefficients:
    """``tau = A u + B x + C`` on a grid of a path, the crossing row in place of the pole.

    Attributes:
        s: (N+1,) grid of the path parameter, ``s[k_star] = s*`` [-].
        A, B, C: (N+1, na) coefficients of ``u = s_dd`` [N m s^2], ``x = s_d^2``
            [N m s^2] and the constant [N m] (N for prismatic actuators); at ``k_star``
            the coefficients of the finite limit of the efforts.
        qp: (N+1, na) actuated joint rates per unit path rate ``dq_act/ds`` [rad or m].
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

    def efforts(self, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(N+1, na) efforts for (N+1,) accelerations ``u`` and squared rates ``x``."""
        return self.A * u[:, None] + self.B * x[:, None] + self.C


def _abc(mech, path, s: float, q_guess):
    """(A, B, C, qp, q, dq/ds) at one ``s``: three effort evaluations of the core.

    The states are ``(s_d, s_dd) = (0, 0), (0, 1), (1, 0)``. At ``s_d = 0`` the closure
    and task drifts (quadratic in the joint rates) vanish, so the joint acceleration of
    ``s_dd = 1`` is the joint rate of the tangent, ``dq/ds``, already solved.
    """
    kin = solve_pose(mech, path(s), q_guess, check_workspace=False)
    x, t1, t2 = path(s), path.tangent(s), path.curvature(s)
    z = np.zeros(mech.nv)
    zt = np.zeros_like(t1)
    dq = joint_velocity(kin, t1)  # (nv,) dq/ds; also the tangent predictor of the next pose
    qdd_b = joint_acceleration(mech, kin, dq, t2)
    out = []
    for xd, xdd, qd, qdd in ((zt, zt, z, z), (zt, t1, z, dq), (t1, t2, dq, qdd_b)):
        st = MotionState(x=x, xd=xd, xdd=xdd, q=kin.q, qd=qd, qdd=qdd, kin=kin)
        out.append(efforts(mech, st).tau)
    c0, ca, cb = out
    return ca - c0, cb - c0, c0, dq[mech.actuated_indices], kin.q, dq


def crossing_grid(
    n: int, s_star: float | None, grading: float = GRADING
) -> tuple[np.ndarray, int | None]:
    """``n`` stages on [0, 1], denser next to ``s*``, with ``s*`` a grid point.

    The point density is ``1 + grading / sqrt(|s - s*| + 1e-3)`` (uniform without a
    crossing or with ``grading = 0``); the grid point nearest to ``s*`` moves onto it.

    Returns:
        ((n+1,) grid, index of ``s*`` or None).
    """
    if s_star is None or grading == 0.0:
        s = np.linspace(0.0, 1.0, n + 1)
    else:
        f = np.linspace(0.0, 1.0, 20 * n + 1)
        rho = 1.0 + grading / np.sqrt(np.abs(f - s_star) + 1e-3)
        cdf = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]))])
        s = np.interp(np.linspace(0.0, 1.0, n + 1), cdf / cdf[-1], f)
        s[0], s[-1] = 0.0, 1.0
    if s_star is None:
        return s, None
    k = int(np.clip(np.argmin(np.abs(s - s_star)), 1, n - 1))
    s[k] = s_star
    return s, k


def path_coefficients(
    mech, path, s: np.ndarray, k_star: int | None, condition=None, h: float = LIMIT_H
) -> PathCoefficients:
    """Coefficients of the efforts on the grid ``s`` (see the module docstring).

    Args:
        mech: the mechanism.
        path: the path (``path(s)``, ``tangent``, ``curvature``).
        s: (N+1,) increasing grid on [0, 1] [-].
        k_star: index of the crossing ``s*`` in ``s`` (None: the path does not cross).
        condition: the :class:`~crossing.dynamics.PathCondition` at ``s*`` (with k_star).
        h: step of the central differences of ``G`` at ``s*`` [-].
    """
    t0 = time.perf_counter()
    n1, na = len(s), mech.n_act
    A, B, C, QP = (np.zeros((n1, na)) for _ in range(4))
    q, dq, s_prev = None, None, None
    solves = 0
    for k, sk in enumerate(s):
        if k == k_star:
            continue
        guess = None if q is None else q + dq * (float(sk) - s_prev)  # tangent predictor
        A[k], B[k], C[k], QP[k], q, dq = _abc(mech, path, float(sk), guess)
        s_prev = float(sk)
        solves += 1
    cond = None
    if k_star is not None:
        ss = float(s[k_star])
        kin = solve_pose(mech, path(ss), None, check_workspace=False)
        qg = kin.q
        g = []
        for sj in (ss - h, ss + h, ss - 2 * h, ss + 2 * h):
            a_, b_, c_, _, _, _ = _abc(mech, path, sj, qg)
            g.append((sj - ss) * np.array([a_, b_, c_]))
        solves += 5
        gm, gp, gm2, gp2 = g
        # G at s* (one-sided values average to it) and G' (4th-order central difference)
        g0 = (4 * (gm + gp) - (gm2 + gp2)) / 6.0
        dg = (8 * (gp - gm) - (gp2 - gm2)) / (12 * h)
        A[k_star] = dg[0] + 2 * g0[1]
        B[k_star] = dg[1]
        C[k_star] = dg[2]
        QP[k_star] = joint_velocity(kin, path.tangent(ss))[mech.actuated_indices]
        cond = (float(condition.a), float(condition.b), float(condition.c))
    return PathCoefficients(
        s=np.asarray(s, float),
        A=A,
        B=B,
        C=C,
        qp=QP,
        k_star=k_star,
        condition=cond,
        n_pose_solves=solves,
        build_time=time.perf_counter() - t0,
    )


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


def _stage_rows(co: PathCoefficients, effort_limit: np.ndarray):
    """Rows ``a u + b x + c <= g`` at each grid point (N+1, m) for m = 2 na + 2."""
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


def _pair_columns(na: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of the interpolated rows that are +- the same quantity (see _stage_rows)."""
    m = 2 * na + 2
    one = np.concatenate([np.arange(na), [2 * na]])
    two = np.concatenate([np.arange(na, 2 * na), [2 * na + 1]])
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
) -> ToppResult:
    """Time-optimal rest-to-rest ``x(s) = s_d^2`` on the grid of ``co`` under the limits.

    Args:
        co: the path coefficients (:func:`path_coefficients`).
        effort_limit: (na,) bounds of ``|tau_i|`` [N m or N].
        velocity_limit: (na,) bounds of the actuated joint rates [rad/s or m/s], or None.
        backend: controllable sets by "exact" 2D LPs in closed form (pairs of rows,
            vectorised) or by "toppra"'s Seidel LP solver (the cross-check).
    """
    if backend == "toppra":
        _toppra()  # import outside the timed solve
    t0 = time.perf_counter()
    s = co.s
    a, b, c, g = _interpolated(*_stage_rows(co, effort_limit), s)
    xb = _xbound(co, velocity_limit)
    bd = _bounds(a, b, c, g, xb, _pair_columns(co.A.shape[1]))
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


class ConstantAccelerationLaw:
    """The law ``s(t)`` of a grid parameterisation: constant ``s_dd = u_i`` on each stage.

    Callable like the project's timing laws: ``law(t, order)`` with ``order`` 0, 1, 2, 3
    gives ``s`` [-], ``s_d`` [1/s], ``s_dd`` [1/s^2], ``s_ddd`` (0 inside stages) at the
    times ``t`` [s] (scalar -> float, array -> array). Outside [0, tf] it stays at rest at
    the ends. C1 in time; ``s_dd`` jumps at the stage boundaries (the grid points).

    Attributes:
        t: (N+1,) instants of the grid points [s]; s: (N+1,) grid [-]; sd: (N+1,) rates
            [1/s]; u: (N,) stage accelerations [1/s^2].
    """

    def __init__(self, s: np.ndarray, x: np.ndarray, u: np.ndarray, dt: np.ndarray):
        self.s = np.asarray(s, float)
        self.sd = np.sqrt(np.maximum(np.asarray(x, float), 0.0))
        self.u = np.asarray(u, float)
        self.t = np.concatenate([[0.0], np.cumsum(dt)])

    @property
    def duration(self) -> float:
        """The duration tf [s]."""
        return float(self.t[-1])

    def __call__(self, t, order: int = 0):
        """``d^order s / dt^order`` at ``t`` [s]."""
        tt = np.asarray(t, float)
        flat = np.atleast_1d(tt)
        i = np.clip(np.searchsorted(self.t, flat, side="right") - 1, 0, len(self.u) - 1)
        tau = np.clip(flat, 0.0, self.t[-1]) - self.t[i]
        u = self.u[i]
        if order == 0:
            out = self.s[i] + self.sd[i] * tau + 0.5 * u * tau**2
            out = np.where(flat >= self.t[-1], self.s[-1], out)
        elif order == 1:
            out = np.where(flat >= self.t[-1], self.sd[-1], self.sd[i] + u * tau)
        elif order == 2:
            out = np.where((flat < 0.0) | (flat >= self.t[-1]), 0.0, u)
        else:
            out = np.zeros_like(flat)
        return float(out[0]) if tt.ndim == 0 else out


def _sampling():
    """The core's sampler and verification helpers (crossing.sampling, else planning)."""
    import crossing.planning as planning

    try:  # the sampler may move to crossing.sampling; planning keeps a re-export
        from crossing import sampling as smp

        sample_law = smp.sample_law
    except ImportError:
        sample_law = planning.sample_law
    return sample_law, planning


def cached_path_coefficients(
    problem, mech, path, n_grid: int, ana, grading: float = GRADING
) -> tuple[PathCoefficients, bool]:
    """:func:`path_coefficients` on :func:`crossing_grid`, cached for the process.

    Keyed by the robot, its parameters, the path's ends, ``s*``, ``n_grid`` and
    ``grading``; ``ana`` is the crossing analysis (None: the path does not cross).
    Returns (coefficients, whether they came from the cache).
    """
    s_star = None if ana is None else float(ana.s_star)
    key = (
        getattr(problem, "robot", mech.name),
        repr(sorted(getattr(problem, "robot_params", {}).items())),
        tuple(np.asarray(path.start, float)),
        tuple(np.asarray(path.end, float)),
        s_star,
        int(n_grid),
        float(grading),
    )
    co = COEFFICIENT_CACHE.get(key)
    if co is not None:
        return co, True
    s, k = crossing_grid(int(n_grid), s_star, grading)
    co = path_coefficients(mech, path, s, k, None if ana is None else ana.condition)
    while len(COEFFICIENT_CACHE) >= _CACHE_SIZE:
        COEFFICIENT_CACHE.pop(next(iter(COEFFICIENT_CACHE)))
    COEFFICIENT_CACHE[key] = co
    return co, False


def _analysis(mech, path):
    """The crossing analysis, or None when the path does not meet the Type 2 locus."""
    from crossing.analysis import analyse_crossing, scan_path

    if not scan_path(mech, path).crossings:
        return None
    return analyse_crossing(mech, path, None)


def _violation(traj, effort_limit, velocity_limit) -> tuple[float, float]:
    """(largest excess over the limits [limit units], largest relative excess [-]), >= 0."""
    viol, rel = 0.0, 0.0
    for values, lim in ((traj.tau, effort_limit), (traj.qd, velocity_limit)):
        if lim is None:
            continue
        lim = np.asarray(lim, float)
        v = np.abs(np.asarray(values, float)) - lim
        viol, rel = max(viol, float(np.max(v))), max(rel, float(np.max(v / lim)))
    return max(viol, 0.0), max(rel, 0.0)


def _shrink(values: np.ndarray, lim) -> np.ndarray:
    """(na,) factors <= 1 bringing the sampled peaks of ``values`` (N, na) under ``lim``."""
    lim = np.asarray(lim, float)
    peak = np.max(np.abs(values), axis=0)
    return np.minimum(1.0, lim / np.maximum(peak, 1e-300)) * (1 - 0.2 * REFINE_RTOL)


def plan_time_optimal(problem, mech, path, n_grid: int = DEFAULT_GRID, grading: float = GRADING):
    """Minimum-time rest-to-rest timing of a fixed path under the effort (and rate) limits.

    Through the Type 2 crossing with the crossing condition met (see the module
    docstring). The law is re-sampled by the core on ``problem.samples`` instants plus the
    crossing instant, and everything reported is recomputed from those samples with
    numeric Pinocchio (efforts, the finite limit at ts, the crossing residual).

    Args:
        problem: the problem (``effort_limit`` (na,) [N m or N], optional
            ``velocity_limit`` (na,) [rad/s or m/s], ``samples``).
        mech: its mechanism.
        path: the path x(s), s in [0, 1].
        n_grid: number of stages of the path grid (``s*`` included).
        grading: extra grid density next to ``s*`` (:func:`crossing_grid`; 0: uniform).

    Returns:
        A :class:`crossing.Solution` with method "nlp" (the ``nlp`` method's ``"time"``
        objective on a fixed path); ``found=False``, status "infeasible" when no timing
        meets the limits. ``extra`` holds the TOPP statistics (grid, times, tolerance).

    Raises:
        ProblemError: ``limits.effort`` is unset or ``n_grid`` < 4.
    """
    from crossing.errors import ProblemError, UnreachablePoseError
    from crossing.planning import Solution, refused

    if problem.effort_limit is None:
        raise ProblemError(
            'nlp.objective = "time" needs limits.effort (e.g. --set limits.effort=0.3435)',
            key="limits.effort",
        )
    if int(n_grid) < 4:
        raise ProblemError(f"the time-optimal grid needs >= 4 stages, got {n_grid}", n_grid=n_grid)
    sample_law, planning = _sampling()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    ana = _analysis(mech, path)
    timings["analysis"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    co, cached = cached_path_coefficients(problem, mech, path, n_grid, ana, grading)
    timings["coefficients"] = time.perf_counter() - t0
    eff, vel = problem.effort_limit, problem.velocity_limit
    lim_e, lim_v = np.asarray(eff, float), None if vel is None else np.asarray(vel, float)
    extra = {
        "objective": "time",
        "path": "fixed",
        "algorithm": "topp-ra (reachability; crossing condition and finite limit at s*)",
        "grid_stages": int(len(co.s) - 1),
        "s_star": None if co.k_star is None else float(co.s[co.k_star]),
        "coefficient_time": co.build_time,
        "coefficients_cached": cached,
        "pose_solves": co.n_pose_solves,
    }
    solve_s, t_ver, refinements = 0.0, 0.0, 0
    # the limits hold at the grid points; between them the re-sampled efforts may exceed
    # them slightly: tighten the bounds by the measured ratio and re-solve
    while True:
        res = solve_topp(co, lim_e, lim_v)
        solve_s += res.solve_time
        head = (
            f"nlp (time, fixed path): TOPP-RA on {len(co.s) - 1} stages in {solve_s * 1e3:.1f} ms"
        )
        extra.update(solve_time=solve_s, tf=res.duration, refinements=refinements)
        timings["topp_solve"] = solve_s
        if not res.ok:
            lims = f"limits.effort = {np.array2string(np.asarray(eff), precision=4)}"
            if vel is not None:
                lims += f" with limits.velocity = {np.array2string(np.asarray(vel), precision=4)}"
            return refused(
                "nlp",
                "infeasible",
                f"{head}: {res.message}: {lims} cannot be met along this path (through the "
                "crossing): raise limits.effort",
                analysis=ana,
                timings=timings,
                extra=extra,
            )
        law = ConstantAccelerationLaw(co.s, res.x, res.u, res.dt)
        tf = law.duration
        ts = None if co.k_star is None else float(law.t[co.k_star])
        kw = {"analysis": ana, "law": law, "timings": timings, "extra": extra}
        t0 = time.perf_counter()
        times = np.linspace(0.0, tf, problem.samples)
        if ts is not None:
            times = np.unique(np.concatenate([times, [ts]]))
        try:
            traj = sample_law(mech, path, law, times, crossing_time=ts)
        except UnreachablePoseError as e:
            msg = f"{head}; law refused: {e}"
            return refused("nlp", "invalid_motion", msg, crossing_time=ts, **kw)
        t_ver += time.perf_counter() - t0
        viol, rel = _violation(traj, eff, vel)
        if rel <= REFINE_RTOL or refinements >= REFINE_MAX:
            break
        refinements += 1
        lim_e = lim_e * _shrink(traj.tau, eff)
        if vel is not None:
            lim_v = lim_v * _shrink(traj.qd, vel)
    t0 = time.perf_counter()
    residual = None
    locus: list[float] = []
    if ts is not None:
        k = int(np.argmin(np.abs(traj.t - ts)))
        residual = planning.residual_of_law(mech, path, law, ts, traj.q_full[k])
        locus = planning.locus_times(mech, path, law, traj)
    timings["verify"] = t_ver + time.perf_counter() - t0
    extra.update(
        ts=ts,
        crossing_speed=None if ts is None else float(law(ts, 1)),
        crossing_acceleration=None if ts is None else float(law(ts, 2)),
        max_violation=viol,
        max_violation_rel=rel,
        crossing_residual=residual,
        peak_effort=traj.peak_effort.tolist(),
        peak_velocity=np.max(np.abs(traj.qd), axis=0).tolist(),
        effort_integral=traj.effort_integral,
    )
    peak = ", ".join(f"{v:.4g}" for v in traj.peak_effort)
    msg = f"{head}; tf = {tf:.6g} s, peak |tau| = {peak}, re-verified max violation = {viol:.3g}"
    if ts is not None:
        msg += (
            f"; crosses the Type 2 locus at t = {ts:.6g} s (s* = {extra['s_star']:.9g}, "
            f"s_d = {extra['crossing_speed']:.6g} 1/s), residual = {residual:.2e}"
        )
    if ts is None:
        return Solution(found=True, status="ok", message=msg, method="nlp", trajectory=traj, **kw)
    return planning.sampled_solution(
        "nlp",
        msg,
        traj,
        crossing_time=ts,
        crossing_residual=residual,
        locus=locus,
        warnings=[],
        refusal=f"{head}; law refused: ",
        **kw,
    )
