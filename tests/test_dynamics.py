"""Inverse dynamics through the closure, the crossing residual and its finite limit."""

import numpy as np
import pytest

from crossing.analysis import analyse_crossing
from crossing.dynamics import crossing_form, efforts, efforts_limit
from crossing.kinematics import motion_state, solve_pose

L, A_HALF = 0.25, 0.2
MASS = {1: 2.81, 2: 1.41, 3: 1.41, 4: 2.81}
INERTIA = {1: 0.02, 2: 0.01, 3: 0.01, 4: 0.02}


def lumped(m, r, length, inertia):
    """Three point masses at (start joint, COM, end joint) equivalent to a planar link.

    Thesis eq. 5.12 with its second row corrected: the first moment about the COM is
    -r m_j1 + (1 - r) m_j3 = 0 (the thesis prints r m_j1 + (1 - r) m_j3, which cannot
    vanish with positive masses).
    """
    M = np.array([[1, 1, 1], [-r, 0, 1 - r], [(r * length) ** 2, 0, ((1 - r) * length) ** 2]])
    return np.linalg.solve(M, [m, 0, inertia])


def ik_points(c):
    """B, D of the thesis working mode by circle intersection (independent of the model)."""
    A, E = np.array([-A_HALF, 0.0]), np.array([A_HALF, 0.0])

    def elbow(base, side):
        d = c - base
        dist = np.linalg.norm(d)
        along = dist / 2
        h = np.sqrt(L**2 - along**2)
        u = d / dist
        return base + along * u + side * h * np.array([-u[1], u[0]])

    return elbow(A, +1), elbow(E, -1)


def lumped_efforts(x_of_t, t, h=1e-4):
    """Actuator torques of the lumped-mass model by virtual work (thesis 5.13-5.25).

    Positions of every point mass from the analytic IK; accelerations by 4th-order
    central differences in time; virtual displacements through J = A^-1 B (eqs 5.23-5.25).
    """

    def points(tt):
        c = x_of_t(tt)
        B, D = ik_points(c)
        A, E = np.array([-A_HALF, 0.0]), np.array([A_HALF, 0.0])
        return {"A": A, "B": B, "C": c, "D": D, "E": E}

    def acc(key_fn):
        f = [key_fn(points(t + k * h)) for k in (-2, -1, 0, 1, 2)]
        return (-f[0] + 16 * f[1] - 30 * f[2] + 16 * f[3] - f[4]) / (12 * h * h)

    P = points(t)
    q1 = np.arctan2(P["B"][1], P["B"][0] + A_HALF)
    q2 = np.arctan2(P["D"][1], P["D"][0] - A_HALF)
    x, y = P["C"]
    a11, a12 = 2 * (x - L * np.cos(q1) + A_HALF), 2 * (y - L * np.sin(q1))
    a21, a22 = 2 * (x - L * np.cos(q2) - A_HALF), 2 * (y - L * np.sin(q2))
    A5 = np.array([[a11, a12], [a21, a22]])
    B5 = -np.diag(
        [L * (a11 * np.sin(q1) - a12 * np.cos(q1)), L * (a21 * np.sin(q2) - a22 * np.cos(q2))]
    )
    J = np.linalg.solve(A5, B5)  # dC/dq
    JB = np.array([[-L * np.sin(q1), 0], [L * np.cos(q1), 0]])
    JD = np.array([[0, -L * np.sin(q2)], [0, L * np.cos(q2)]])
    jac = {"A": np.zeros((2, 2)), "E": np.zeros((2, 2)), "B": JB, "D": JD, "C": J}
    # links: (start, end, index); COM at r = 0.5
    links = [("A", "B", 1), ("B", "C", 2), ("E", "D", 4), ("D", "C", 3)]
    tau = np.zeros(2)
    for a, b, j in links:
        m_start, m_com, m_end = lumped(MASS[j], 0.5, L, INERTIA[j])
        for key, m in ((a, m_start), (b, m_end), (None, m_com)):
            if key is None:
                acc_p = acc(lambda P, a=a, b=b: 0.5 * (P[a] + P[b]))
                jac_p = 0.5 * (jac[a] + jac[b])
            else:
                acc_p = acc(lambda P, key=key: P[key])
                jac_p = jac[key]
            tau += jac_p.T @ (m * acc_p)
    return tau


def test_efforts_match_lumped_mass_model(thesis_solution):
    """Pinocchio tree + closure vs the thesis's lumped-mass virtual-work model."""
    law = thesis_solution.law
    traj = thesis_solution.trajectory
    p0, p1 = traj.x[0], np.array([-0.1, 0.145])

    def x_of_t(t):
        return p0 + float(law(t, 0)) * (p1 - p0)

    for k in (40, 120, 170, 260, 330):  # regular instants, away from the ends and ts
        ref = lumped_efforts(x_of_t, traj.t[k])
        assert np.allclose(traj.tau[k], ref, rtol=1e-5, atol=1e-6), (traj.t[k], traj.tau[k], ref)


def test_residual_reproduces_eq_5_28(five_bar):
    """Eq. 5.28 at Cs: m_C1 L1 (248 x_d^2 - 48 y_d^2) - 3 sqrt(6) m_C2 y_dd = 0.

    Up to one scale factor: only x_d^2, y_d^2 and y_dd terms; ratio 248 : -48; and the
    y_dd coefficient matches the lumped masses m_C1 = m_S2 r2 (1 - r2),
    m_C2 = m_S2 r2^2 + m_C + m_S3 r3^2 with m_C the two end masses at C.
    """
    kin = solve_pose(five_bar, np.array([0.0, np.sqrt(0.06)]))
    f = crossing_form(five_bar, kin)
    Q, lin = f.quadratic, f.linear
    scale = abs(Q[0, 0])
    assert abs(Q[0, 1]) < 1e-12 * scale and abs(lin[0]) < 1e-12 * scale
    assert abs(f.constant) < 1e-12 * scale
    assert Q[0, 0] / Q[1, 1] == pytest.approx(248 / -48, rel=1e-10)
    l2, l3 = lumped(1.41, 0.5, L, 0.01), lumped(1.41, 0.5, L, 0.01)
    m_c1 = l2[1] * 0.25
    m_c2 = l2[1] * 0.25 + (l2[2] + l3[2]) + l3[1] * 0.25
    ratio_thesis = (-3 * np.sqrt(6) * m_c2) / (m_c1 * L * 248)
    assert lin[1] / Q[0, 0] == pytest.approx(ratio_thesis, rel=1e-10)


def test_required_acceleration_8th_order(five_bar, exact_line):
    """s_dd(ts) = -0.25557 for s_d = 1 on a line through the exact singular point.

    The thesis's eq. 5.38 was built with s_dd(ts) ~ -0.2521 (see test_timing): its
    coefficients are 1.1-1.4 % (5.3 % on t^3) smaller than the condition requires.
    """
    ana = analyse_crossing(five_bar, exact_line, 1.0)
    assert ana.s_star == pytest.approx(0.5, abs=1e-12)
    assert ana.s_dd == pytest.approx(-0.25557, abs=5e-6)
    assert ana.condition.c == 0.0  # gravity normal to the plane does no work


def test_finite_limit_at_crossing(thesis_solution, five_bar):
    """The limit equals the mean of the one-sided values at ts +- 1e-5; lstsq does not."""
    sol = thesis_solution
    traj, law, ts = sol.trajectory, sol.law, sol.crossing_time
    p0, p1 = traj.x[0], np.array([-0.1, 0.145])
    k = traj.crossing_index
    assert traj.t[k] == ts

    def state(t):
        x = p0 + float(law(t, 0)) * (p1 - p0)
        xd = float(law(t, 1)) * (p1 - p0)
        xdd = float(law(t, 2)) * (p1 - p0)
        return motion_state(five_bar, x, xd, xdd, traj.q_full[k])

    tau_p = efforts(five_bar, state(ts + 1e-5)).tau
    tau_m = efforts(five_bar, state(ts - 1e-5)).tau
    mean = 0.5 * (tau_p + tau_m)
    assert np.allclose(traj.tau[k], mean, atol=1e-7)
    assert traj.tau[k] == pytest.approx([0.089, -0.094], abs=1.5e-3)
    # A plain least-squares solve at the singular instant gives the minimum-norm answer,
    # which is wrong. Its value depends on how closure rows are scaled against efforts:
    # the issue quotes (-0.033, 0.028) N m for one scaling; our rows in metres give
    # about (-0.057, 0.051). Either way it is far from the limit.
    st = state(ts)
    M = np.vstack([five_bar.S, st.kin.closure_jacobian]).T
    y = np.linalg.lstsq(M, five_bar.rnea(st.q, st.qd, st.qdd), rcond=None)[0]
    assert np.linalg.norm(y[:2] - traj.tau[k]) > 0.1
    _, _, Vt = np.linalg.svd(M)  # Vt[-1]: the null direction of M
    assert abs(Vt[-1] @ y) < 1e-10  # minimum norm: orthogonal to the null direction
    lim, res = efforts_limit(five_bar, state, ts)
    assert abs(res) < 1e-9
    assert np.allclose(lim.tau, traj.tau[k])


def test_crossing_residual_is_work_along_uncontrollable_motion(five_bar):
    """n . RNEA equals d/dt-free virtual power: finite difference of the kinetic energy.

    For a motion at rest (qd = 0) the residual is n . M qdd, i.e. the directional
    derivative of the kinetic energy rate: check n . RNEA(q, 0, qdd) = n^T M qdd with
    Pinocchio's CRBA (a second Pinocchio algorithm, not the RNEA).
    """
    from crossing import _pin

    kin = solve_pose(five_bar, np.array([0.0, np.sqrt(0.06)]))
    f = crossing_form(five_bar, kin)
    Mq = _pin.mass_matrix(five_bar.model, five_bar.data, kin.q)
    from crossing.kinematics import joint_acceleration
    from crossing.singularity import uncontrollable_motion

    n = uncontrollable_motion(five_bar, kin).n
    for xdd in (np.array([1.0, 0.0]), np.array([0.3, -0.7])):
        qdd = joint_acceleration(five_bar, kin, np.zeros(4), xdd)
        assert f(np.zeros(2), xdd) == pytest.approx(n @ Mq @ qdd, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("problem", ["five_bar_thesis", "paminsa_thesis"])
def test_mass_matrix_gives_the_kinetic_energy(problem):
    """_pin.mass_matrix against Pinocchio's kinetic energy (a separate algorithm).

    The PAMINSA tree is not numbered depth-first, where CRBA is wrong (pinocchio #1897):
    the RNEA-column fallback must still give 1/2 v^T M v = T(q, v).
    """
    from crossing import _pin
    from crossing.planning import build_mechanism
    from crossing.problem import load_problem

    p = load_problem(problem)
    mech = build_mechanism(p)
    q = solve_pose(mech, np.asarray(p.path_start, float)).q
    rng = np.random.default_rng(4)
    M = _pin.mass_matrix(mech.model, mech.data, q)
    for _ in range(3):
        v = rng.normal(size=mech.nv)
        ke, _ = _pin.energies(mech.model, mech.data, q, v)
        assert 0.5 * v @ M @ v == pytest.approx(ke, rel=1e-10)
    assert (problem == "paminsa_thesis") != _pin.tree_is_depth_first(mech.model.parents)


def test_efforts_rcond_is_computed_when_read_and_is_the_inverse_condition_number():
    """Efforts.rcond (lazy: sampling and verification read tau only) is 1 / cond_2 of
    the balance [S; Jc]^T, as numpy's cond computes it independently."""
    import crossing

    p = crossing.load_problem("five_bar_thesis")
    m = crossing.build_mechanism(p)
    st = motion_state(m, np.asarray(p.path_start, float), np.full(2, 0.1), np.zeros(2))
    e = efforts(m, st)
    ref = 1.0 / np.linalg.cond(np.vstack([m.S, st.kin.closure_jacobian]).T, 2)
    assert e.rcond == pytest.approx(ref, rel=1e-12)
