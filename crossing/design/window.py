"""The s_dd(ts) window of a timing law: where it stays on the reachable path.

Independent of the masses; with :func:`crossing.design.linear.crossing_rows_of` it
tells which masses can possibly work (:func:`law_acceleration_window`).
"""

from __future__ import annotations

import numpy as np

from crossing.design.linear import crossing_rows_of, mech_of, path_of
from crossing.errors import ProblemError

__all__ = ["law_acceleration_window"]


def _reachable_segment(mech, path, reach: float = 20.0, tol: float = 1e-6):
    """[s_lo, s_hi] of the path's reachable part around [0, 1] (bisection of each end)."""
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose

    def ok(s: float) -> bool:
        try:
            solve_pose(mech, path(s))
            return True
        except CrossingError:
            return False

    ends = []
    for inside, outside in ((0.0, -reach), (1.0, 1.0 + reach)):
        a, b = inside, outside
        if ok(b):
            ends.append(b)
            continue
        while abs(b - a) > tol:
            m = 0.5 * (a + b)
            a, b = (m, b) if ok(m) else (a, m)
        ends.append(a)
    return ends[0], ends[1]


def law_acceleration_window(problem, method: str | None = None, n: int = 4001):
    """The s_dd(ts) [1/s^2] for which the method's law stays on the reachable path.

    The polynomial and piecewise laws are linear in their boundary conditions, so
    ``s(t) = s_0(t) + s_dd g(t)``; keeping ``s_lo <= s(t) <= s_hi`` (the reachable part
    of the line) at every one of ``n`` instants is an interval of ``s_dd``: a necessary
    condition of validity that does not depend on the masses. With
    :func:`crossing_rows_of` it gives the masses that can possibly work.

    Returns:
        ((lo, hi) or None when empty, (s_lo, s_hi) the reachable segment).

    Raises:
        ProblemError: a method other than polynomial or piecewise, or no crossing rate.
    """
    from crossing.timing import eighth_order_crossing_law, piecewise_crossing_law

    method = method or problem.method
    laws = {"polynomial": eighth_order_crossing_law, "piecewise": piecewise_crossing_law}
    if method not in laws or problem.crossing_speed is None:
        raise ProblemError(
            "the acceleration window needs plan.method = polynomial or piecewise and "
            "timing.crossing_speed",
            key="plan.method",
        )
    ana, _, _ = crossing_rows_of(problem)
    tf, ts, sd = problem.duration, problem.crossing_time, problem.crossing_speed
    t = np.linspace(0.0, tf, n)

    def s_of(sdd: float) -> np.ndarray:
        return laws[method](0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd)(t, 0)

    s0, g = s_of(0.0), s_of(1.0) - s_of(0.0)
    if not np.allclose(s_of(3.0), s0 + 3.0 * g, rtol=0, atol=1e-9):
        raise ProblemError(f"the {method} law is not affine in s_dd(ts)", key="plan.method")
    s_lo, s_hi = _reachable_segment(mech_of(problem), path_of(problem))
    lo, hi = -np.inf, np.inf
    for gi, si in zip(g, s0, strict=True):
        if abs(gi) < 1e-15:
            if not s_lo <= si <= s_hi:
                return None, (s_lo, s_hi)
            continue
        a, b = (s_lo - si) / gi, (s_hi - si) / gi
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return ((float(lo), float(hi)) if lo <= hi else None), (s_lo, s_hi)
