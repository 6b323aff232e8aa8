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

The discretisation (TOPP-RA's interpolation scheme: constant ``u_i`` per stage, the rows
of both ends hold on each stage, so both one-sided efforts are bounded at every grid
point) and the solver are in :mod:`crossing.topp`.

The result is the law :class:`ConstantAccelerationLaw` (piecewise-constant ``s_dd`` in
time) and the planner :func:`plan_time_optimal` (``Solution`` re-verified by the core).
"""

from __future__ import annotations

import time

import numpy as np

from crossing.dynamics import efforts
from crossing.kinematics import MotionState, joint_acceleration, joint_velocity, solve_pose
from crossing.topp import PathCoefficients, ToppResult, solve_topp  # noqa: F401 (re-export)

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
LIMIT_H = 1e-4
"""Step in s of the central differences of ``G`` at ``s*`` (error O(h^2))."""
REFINE_MAX = 3
"""Re-solves with tightened bounds when the re-sampled peaks exceed the limits."""
REFINE_RTOL = 1e-4
"""Accepted relative excess of the re-sampled peaks over limits.effort / velocity."""
COEFFICIENT_CACHE: dict[tuple, PathCoefficients] = {}
"""Path coefficients by (robot, parameters, path, grid), for the process."""
ANALYSIS_CACHE: dict[tuple, object] = {}
"""Crossing analyses (None: no crossing) by (robot, parameters, path), for the process."""
_CACHE_SIZE = 8


def _abc(mech, path, s: float, q_guess):
    """(A, B, C, qp, q, dq/ds, qpp) at one ``s``: three effort evaluations of the core.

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
    act = mech.actuated_indices
    return ca - c0, cb - c0, c0, dq[act], kin.q, dq, qdd_b[act]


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
    A, B, C, QP, QPP = (np.zeros((n1, na)) for _ in range(5))
    q, dq, s_prev = None, None, None
    solves = 0
    for k, sk in enumerate(s):
        if k == k_star:
            continue
        guess = None if q is None else mech.integrate(q, dq * (float(sk) - s_prev))  # tangent
        A[k], B[k], C[k], QP[k], q, dq, QPP[k] = _abc(mech, path, float(sk), guess)
        s_prev = float(sk)
        solves += 1
    cond = None
    if k_star is not None:
        ss = float(s[k_star])
        kin = solve_pose(mech, path(ss), None, check_workspace=False)
        qg = kin.q
        g = []
        for sj in (ss - h, ss + h, ss - 2 * h, ss + 2 * h):
            a_, b_, c_, _, _, _, _ = _abc(mech, path, sj, qg)
            g.append((sj - ss) * np.array([a_, b_, c_]))
        solves += 5
        gm, gp, gm2, gp2 = g
        # G at s* (one-sided values average to it) and G' (4th-order central difference)
        g0 = (4 * (gm + gp) - (gm2 + gp2)) / 6.0
        dg = (8 * (gp - gm) - (gp2 - gm2)) / (12 * h)
        A[k_star] = dg[0] + 2 * g0[1]
        B[k_star] = dg[1]
        C[k_star] = dg[2]
        dq_star = joint_velocity(kin, path.tangent(ss))  # the task Jacobian is regular at s*
        QP[k_star] = dq_star[mech.actuated_indices]
        QPP[k_star] = joint_acceleration(mech, kin, dq_star, path.curvature(ss))[
            mech.actuated_indices
        ]
        cond = (float(condition.a), float(condition.b), float(condition.c))
    return PathCoefficients(
        s=np.asarray(s, float),
        A=A,
        B=B,
        C=C,
        qp=QP,
        qpp=QPP,
        k_star=k_star,
        condition=cond,
        n_pose_solves=solves,
        build_time=time.perf_counter() - t0,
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


def cached_path_coefficients(
    problem, mech, path, n_grid: int, ana, grading: float = GRADING
) -> tuple[PathCoefficients, bool]:
    """:func:`path_coefficients` on :func:`crossing_grid`, cached for the process.

    Keyed by the robot, its parameters, the path's ends, ``s*``, ``n_grid`` and
    ``grading``; ``ana`` is the crossing analysis (None: the path does not cross).
    Returns (coefficients, whether they came from the cache).
    """
    s_star = None if ana is None else float(ana.s_star)
    key = (*_path_key(problem, mech, path), s_star, int(n_grid), float(grading))
    co = COEFFICIENT_CACHE.get(key)
    if co is not None:
        return co, True
    s, k = crossing_grid(int(n_grid), s_star, grading)
    co = path_coefficients(mech, path, s, k, None if ana is None else ana.condition)
    while len(COEFFICIENT_CACHE) >= _CACHE_SIZE:
        COEFFICIENT_CACHE.pop(next(iter(COEFFICIENT_CACHE)))
    COEFFICIENT_CACHE[key] = co
    return co, False


def _analysis(problem, mech, path):
    """The crossing analysis (cached), or None when the path does not meet the locus.

    Raises:
        NotSingularError: the path meets the locus more than once.
    """
    from crossing.analysis import analyse_crossing
    from crossing.errors import NotSingularError

    key = _path_key(problem, mech, path)
    if key in ANALYSIS_CACHE:
        return ANALYSIS_CACHE[key]
    try:
        ana = analyse_crossing(mech, path, None)
    except NotSingularError as e:
        if "crossings" in e.data:  # several crossings: misuse, as for the other methods
            raise
        ana = None  # the path never meets the locus: plain TOPP
    while len(ANALYSIS_CACHE) >= _CACHE_SIZE:
        ANALYSIS_CACHE.pop(next(iter(ANALYSIS_CACHE)))
    ANALYSIS_CACHE[key] = ana
    return ana


def _path_key(problem, mech, path) -> tuple:
    return (
        getattr(problem, "robot", mech.name),
        repr(sorted(getattr(problem, "robot_params", {}).items())),
        tuple(np.asarray(path.start, float)),
        tuple(np.asarray(path.end, float)),
    )


def _violation(traj, effort_limit, velocity_limit, acceleration_limit=None) -> tuple[float, float]:
    """(largest excess over the limits [limit units], largest relative excess [-]), >= 0."""
    viol, rel = 0.0, 0.0
    for values, lim in (
        (traj.tau, effort_limit),
        (traj.qd, velocity_limit),
        (traj.qdd, acceleration_limit),
    ):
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
    """Minimum-time rest-to-rest timing of a fixed path under effort, rate, acceleration limits.

    Through the Type 2 crossing with the crossing condition met (see the module
    docstring). The law is re-sampled by the core on ``problem.samples`` instants plus the
    crossing instant, and everything reported is recomputed from those samples with
    numeric Pinocchio (efforts, the finite limit at ts, the crossing residual).

    Args:
        problem: the problem (``effort_limit`` (na,) [N m or N], optional
            ``velocity_limit`` (na,) [rad/s or m/s], optional ``acceleration_limit``
            (na,) [rad/s^2 or m/s^2]: ``|dq/ds s_dd + d2q/ds2 s_d^2|`` bounded at every
            grid point, ``samples``).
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
    from crossing import sampling
    from crossing.errors import ProblemError, UnreachablePoseError
    from crossing.solution import Solution, refused, sampled_solution

    if problem.effort_limit is None:
        raise ProblemError(
            'nlp.objective = "time" needs limits.effort (e.g. limits.effort = 0.3435)',
            key="limits.effort",
        )
    if int(n_grid) < 4:
        raise ProblemError(f"the time-optimal grid needs >= 4 stages, got {n_grid}", n_grid=n_grid)
    sample_law = sampling.sample_law
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    ana = _analysis(problem, mech, path)
    timings["analysis"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    co, cached = cached_path_coefficients(problem, mech, path, n_grid, ana, grading)
    timings["coefficients"] = time.perf_counter() - t0
    eff, vel = problem.effort_limit, problem.velocity_limit
    lim_e, lim_v = np.asarray(eff, float), None if vel is None else np.asarray(vel, float)
    acc = getattr(problem, "acceleration_limit", None)
    lim_a = None if acc is None else np.asarray(acc, float)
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
        res = solve_topp(co, lim_e, lim_v, acceleration_limit=lim_a)
        solve_s += res.solve_time
        head = (
            f"nlp (time, fixed path): TOPP-RA on {len(co.s) - 1} stages in {solve_s * 1e3:.1f} ms"
        )
        extra.update(solve_time=solve_s, tf=res.duration, refinements=refinements)
        timings["topp_solve"] = solve_s
        # the nlp method's stage names (benchmarks read them): the solve, the per-path build
        timings["nlp_solve"] = solve_s
        timings["nlp_build"] = 0.0 if cached else co.build_time
        if not res.ok:
            lims = f"limits.effort = {np.array2string(np.asarray(eff), precision=4)}"
            if vel is not None:
                lims += f" with limits.velocity = {np.array2string(np.asarray(vel), precision=4)}"
            if acc is not None:
                lims += (
                    f" with limits.acceleration = {np.array2string(np.asarray(acc), precision=4)}"
                )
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
        viol, rel = _violation(traj, eff, vel, acc)
        if rel <= REFINE_RTOL or refinements >= REFINE_MAX:
            break
        refinements += 1
        lim_e = lim_e * _shrink(traj.tau, eff)
        if vel is not None:
            lim_v = lim_v * _shrink(traj.qd, vel)
        if acc is not None:
            lim_a = lim_a * _shrink(traj.qdd, acc)
    t0 = time.perf_counter()
    residual = None
    locus: list[float] = []
    if ts is not None:
        k = int(np.argmin(np.abs(traj.t - ts)))
        residual = sampling.residual_of_law(mech, path, law, ts, traj.q_full[k])
        locus = sampling.locus_times(mech, path, law, traj)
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
        peak_acceleration=np.max(np.abs(traj.qdd), axis=0).tolist(),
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
    return sampled_solution(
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
