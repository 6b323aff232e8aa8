"""Payload-robust crossings: the condition holds for every payload in a range.

The residual ``a s_dd + b s_d^2 + c`` is affine in a mass: it vanishes over a range iff
it vanishes at both ends, two conditions at the crossing (:func:`plan_payload_robust`).
"""

from __future__ import annotations

import numpy as np

from crossing import regressor as rg
from crossing.design.linear import crossing_rows_of, mech_of, path_of
from crossing.design.parameters import check_vary
from crossing.errors import ProblemError

__all__ = ["plan_payload_robust"]


def plan_payload_robust(problem, lo: float, hi: float, key: str = "robot.m_pl", method=None):
    """A motion whose crossing condition holds for every payload ``key`` in ``[lo, hi]``.

    The residual ``a s_dd + b s_d^2 + c`` is affine in the payload mass ``m``: it vanishes
    for every ``m`` iff it vanishes at both ends, two linear equations in
    ``(s_dd, s_d^2)`` at the crossing. Three cases:

    * the two conditions are one (the payload does not move the residual along ``t_s``,
      as on the PAMINSA's thesis line, or scales it): the problem's own law is robust;
    * they are independent with a solution ``s_d^2 > 0``: the law with that crossing rate
      (one more free condition than the fixed-rate law) is robust;
    * otherwise (``s_d^2 <= 0``, or ``c = 0`` as on the horizontal five-bar: only
      ``s_d = 0`` meets both) no exact law exists. The law is planned for the mid payload,
      which minimises the worst residual over the range (affine: equal and opposite at
      the ends; near ts the efforts grow like residual / |t - ts|), at the rate ``s_d``
      among a few candidates with the smallest worst-case sampled peak over the two
      ends, and a warning says why.

    Returns:
        :class:`crossing.Solution` (``extra["payload"]``: the range, the rate, the
        residual at both ends re-computed on the planned motion, ``exact``).

    Raises:
        ProblemError: ``lo > hi``, negative mass, a key that is not a design parameter.
    """
    from crossing.planning import plan

    if (problem.data.get("plan") or {}).get("payload") is not None:
        problem = problem.with_overrides({"plan.payload": None})  # plan() would recurse
    check_vary(problem, {key: (lo, hi)})
    if problem.crossing_speed is None:
        raise ProblemError("timing.crossing_speed is needed; set it", key="timing.crossing_speed")
    mid = 0.5 * (lo + hi)
    pmid = rg.with_key_values(problem, {key: mid})
    _, rows, _ = crossing_rows_of(pmid)
    pi_lo = rg.parameters(mech_of(rg.with_key_values(pmid, {key: lo})))
    pi_hi = rg.parameters(mech_of(rg.with_key_values(pmid, {key: hi})))
    M = np.array([[*rows.coefficients(pi_lo)], [*rows.coefficients(pi_hi)]])
    sv = np.linalg.svd(M, compute_uv=False)
    exact, why, sd0 = False, "", problem.crossing_speed
    sd = sd0
    if hi == lo or sv[1] <= 1e-10 * sv[0]:
        # one condition (the payload does not move the residual, or scales it): the
        # problem's own law holds for every payload
        exact = True
    else:
        A, rhs = M[:, :2], -M[:, 2]
        if abs(np.linalg.det(A)) > 1e-10 * float(np.max(np.abs(A))) ** 2:
            s_dd, sd2 = np.linalg.solve(A, rhs)
            if sd2 > 0:
                exact, sd = True, float(np.sqrt(sd2))
            else:
                why = (
                    f"the two conditions need s_d(ts)^2 = {sd2:.4g} <= 0 (s_dd(ts) = "
                    f"{s_dd:.4g} 1/s^2): no forward crossing holds for every payload"
                )
        else:
            why = "the two conditions are inconsistent: no (s_dd, s_d) meets both"
        if abs(M[0, 2]) + abs(M[1, 2]) <= 1e-12 * sv[0] and not exact:
            why = (
                "the residual has no gravity/load term along t_s (c = 0), so both "
                "conditions hold only at s_d(ts) = s_dd(ts) = 0"
            )
    worst = None
    if exact:
        sol = plan(pmid.with_overrides({"timing.crossing_speed": sd}), method)
    else:
        sol, sd, worst = _least_worst_peak(pmid, key, lo, hi, sd0, method)
    ends = {}
    if sol.trajectory is not None:
        for m in (lo, hi):
            ends[m] = _residual_on(rg.with_key_values(pmid, {key: m}), sol.trajectory)
    sol.extra["payload"] = {
        "key": key,
        "range": [lo, hi],
        "crossing_speed": sd,
        "exact": exact,
        "residual_at_ends": [ends.get(lo), ends.get(hi)],
        "why": why,
        "worst_peak": worst,
    }
    if exact:
        sol.message += f"; payload-robust for {key} in [{lo:g}, {hi:g}]"
    else:
        sol.warnings.append(
            f"payload-robust: no law meets the crossing condition for every {key} in "
            f"[{lo:g}, {hi:g}]: {why}; planned for {mid:g} (worst residual "
            + ", ".join(f"{v:.3g}" for v in ends.values())
            + f" at the ends) at the s_d(ts) = {sd:.4g} 1/s of the smallest worst-case sampled "
            f"peak ({worst if worst is None else f'{worst:.4g}'}; 1/|t - ts| near ts)"
        )
    return sol


def _least_worst_peak(pmid, key, lo, hi, sd0, method, factors=(0.25, 0.5, 1.0, 2.0)):
    """(Solution, s_d, worst peak): the crossing rate with the smallest worst-case peak.

    Each candidate rate ``factor * sd0`` is planned for the mid payload and its law is
    sampled on the robots at both ends of the range (the sample grid without ts, where
    the efforts of a violated condition are unbounded); the worst peak |tau| over the
    two is the score (mixed units weighed by ``limits.effort`` when given).
    """
    from crossing.planning import plan
    from crossing.sampling import sample_law

    path = path_of(pmid)
    best = None
    for f in factors:
        sd = f * sd0
        sol = plan(pmid.with_overrides({"timing.crossing_speed": sd}), method)
        if not (sol.found and sol.status == "ok"):
            best = best or (sol, sd, None)
            continue
        t = sol.trajectory.t
        t = t[np.abs(t - sol.crossing_time) > 1e-12]
        w = 1.0 if pmid.effort_limit is None else np.asarray(pmid.effort_limit, float)
        peaks = []
        for m in (lo, hi):
            traj = sample_law(mech_of(rg.with_key_values(pmid, {key: m})), path, sol.law, t)
            peaks.append(float(np.max(np.abs(traj.tau) / w)))
        worst = max(peaks)
        if best is None or best[2] is None or worst < best[2]:
            best = (sol, sd, worst)
    return best


def _residual_on(problem, traj) -> float:
    """The residual n . RNEA of ``traj``'s crossing sample on ``problem``'s robot [N or N m]."""
    from crossing.dynamics import crossing_residual
    from crossing.kinematics import joint_acceleration, joint_velocity, solve_pose

    mech = mech_of(problem)
    k = traj.crossing_index
    kin = solve_pose(mech, traj.x[k], traj.q_full[k], check_workspace=False)
    qd = joint_velocity(kin, traj.xd[k])
    qdd = joint_acceleration(mech, kin, qd, traj.xdd[k])
    return float(crossing_residual(mech, kin, qd, qdd))
