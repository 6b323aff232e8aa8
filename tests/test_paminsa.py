"""PAMINSA-4D3L (robots/paminsa.py): kinematics, singularities, crossing condition, statics,
planning of the thesis case (Briot 2007, 5.3.2), against independent computations.

The independent reference (``_ne_residual``) rebuilds every body of the legs from the
thesis geometry (eqs 3.1, A.1-A.8, written again here, not imported) and sums the
Newton-Euler virtual power of inertia and gravity along the uncontrollable twist, with
time derivatives by finite differences: no Pinocchio, no closure solve.
"""

import numpy as np
import pytest

import crossing
from crossing.analysis import analyse_crossing
from crossing.dynamics import crossing_form, efforts, path_condition
from crossing.errors import NotSingularError, ProblemError, UnreachablePoseError
from crossing.kinematics import motion_state, solve_pose
from crossing.path import LinePath
from crossing.singularity import type2_indicator, uncontrollable_motion
from robots import REGISTRY

SPEC = REGISTRY["paminsa"]
PS = np.array([0.25, 0.0, -0.45, 0.0])
LINE = LinePath(np.array([0.0, 0.0, -0.45, 0.0]), np.array([0.3, 0.0, -0.45, 0.0]))
TS_UNIT = np.array([0.0, 0.1, 0.0, 1.0]) / np.sqrt(1.01)
G = np.array([-5 * np.pi / 6, -np.pi / 6, np.pi / 2])
TABLE_6_2 = np.array(  # thesis table 6.2: x, y, z [m], phi [deg]
    [
        [0.124, 0.096, -0.6, 34.72],
        [0.015, 0.047, -0.615, -20.23],
        [-0.149, 0.009, -0.733, 4.53],
        [0.072, 0.129, -0.497, 9.23],
        [-0.053, 0.09, -0.54, 33.92],
        [-0.134, -0.075, -0.389, -3.5],
        [-0.173, -0.042, -0.687, 15.64],
    ]
)


def _mech(**over):
    return SPEC.build(SPEC.params(over))


@pytest.fixture(scope="module")
def mech():
    return _mech()


@pytest.fixture(scope="module")
def problem():
    return crossing.load_problem("paminsa_thesis")


@pytest.fixture(scope="module")
def piecewise(problem):
    return crossing.plan(problem, "piecewise")


def _form_at_ps(m):
    kin = solve_pose(m, PS)
    return crossing_form(m, kin)


def _xdds(form, xds=0.05):
    cond = path_condition(form, LINE.tangent(0.0), LINE.curvature(0.0))
    return 0.3 * cond.required_acceleration(xds / 0.3)


def _cv2(p):
    """Thesis eq. 2.8 (C_v2 / g) with the counterweight added to m7."""
    k = p["k"]
    m7 = p["m7"] + p["m_cw"]
    return (
        ((k - 1) * p["m4"] - m7 + k * p["m9"]) / k
        + ((k - 2) * p["m_B3"] - p["m_B7"]) / (2 * k)
        + (p["m_B4"] + p["m_B8"]) / 2
    )


# --------------------------------------------------------------------- independent model


def _legs(p, x):
    """World geometry of every leg from the thesis formulas (3.1, A.1-A.8).

    Returns per leg: q (actuator angle), the world points 2, 3, 4, 5, 7, 8, 9, O (as Ob) and the
    leg-plane pitch angles of B3/B8 (eps, direction 8->9) and B4/B7 (zeta, direction
    9->5), as angles of Ry: a link along local X pitched by t points along
    (cos t, -sin t) in the (X, z) leg plane.
    """
    k, Rb, Rpl, Lc = p["k"], p["Rb"], p["Rpl"], p["Lc"]
    out = []
    for g in G:
        Ob = np.array([Rb * np.cos(g), Rb * np.sin(g), 0.0])
        C = np.array([x[0] + Rpl * np.cos(x[3] + g), x[1] + Rpl * np.sin(x[3] + g)])
        q = np.arctan2(C[1] - Ob[1], C[0] - Ob[0])
        rho = np.hypot(C[0] - Ob[0], C[1] - Ob[1])
        z5 = x[2] + Lc
        X8 = -rho / (k - 1)
        # knee: angle at 8 by the cosine rule, lower branch (clockwise from 8->5)
        d = np.hypot(rho - X8, z5)
        base = np.arctan2(z5, rho - X8)
        beta = np.arccos((p["L_B8"] ** 2 + d**2 - p["L_B4"] ** 2) / (2 * p["L_B8"] * d))
        X9 = X8 + p["L_B8"] * np.cos(base - beta)
        z9 = p["L_B8"] * np.sin(base - beta)
        dirv = np.array([np.cos(q), np.sin(q), 0.0])

        def W(X, z, Ob=Ob, dirv=dirv):
            return Ob + X * dirv + np.array([0.0, 0.0, z])

        P5, P8, P9 = W(rho, z5), W(X8, 0.0), W(X9, z9)
        P3 = W(0.0, z5 / k)
        P4 = P9 + (P5 - P9) / k
        P7 = P8 + (P5 - P9) / k
        eps = np.arctan2(-(z9 - 0.0), X9 - X8)
        zeta = np.arctan2(-(z5 - z9), rho - X9)
        out.append(
            dict(
                q=q,
                Ob=Ob,
                d=dirv,
                P2=P3 + [0, 0, p["L_B2"]],
                P3=P3,
                P4=P4,
                P5=P5,
                P7=P7,
                P8=P8,
                P9=P9,
                eps=eps,
                zeta=zeta,
            )
        )
    return out


def _bodies(p, x):
    """(mass, com, R, I_body, yaw, pitch) of every body; R = Rz(yaw) Ry(pitch)."""
    out = [(p["m_pl"], np.array(x[:3]), None, p["I_pl"], x[3], None)]
    for leg in _legs(p, x):
        q = leg["q"]
        for m, P in (
            (p["m2"], leg["P2"]),
            (p["m3"], leg["P3"]),
            (p["m4"], leg["P4"]),
            (p["m5"], leg["P5"]),
            (p["m7"] + p["m_cw"], leg["P7"]),
            (p["m8"], leg["P8"]),
            (p["m9"], leg["P9"]),
        ):
            out.append((m, P, None, 0.0, q, None))
        links = (
            ("B3", 0.5 * (leg["P7"] + leg["P4"]), leg["eps"]),
            ("B8", 0.5 * (leg["P8"] + leg["P9"]), leg["eps"]),
            ("B4", 0.5 * (leg["P9"] + leg["P5"]), leg["zeta"]),
            ("B7", 0.5 * (leg["P8"] + leg["P7"]), leg["zeta"]),
        )
        for name, com, pitch in links:
            Ib = np.diag([p[f"Ixx_{name}"], p[f"Iyy_{name}"], p[f"Iyy_{name}"]])
            out.append((p[f"m_{name}"], com, "link", Ib, q, pitch))
        out.append((p["m_B2"], 0.5 * (leg["P3"] + leg["P2"]), None, p["I_B2"], q, None))
        out.append((p["m_B10"], leg["Ob"] + 0.5 * p["L_B10"] * leg["d"], None, p["I_B10"], q, None))
        out.append(
            (
                p["m_B1"],
                np.array([0.5 * leg["Ob"][0], 0.5 * leg["Ob"][1], leg["P3"][2] + 0.5 * p["L_B2"]]),
                None,
                0.0,
                q,
                None,
            )
        )
    return out


def _rot(yaw, pitch):
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    Ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    return Rz @ Ry


def _ne_residual(p, x0, xd, xdd, ts, h=1e-4, e=1e-6):
    """Virtual power of inertia + gravity along ts at (x0, xd, xdd): per-body Newton-Euler."""
    g = p["gravity"]
    traj = [_bodies(p, x0 + xd * t + 0.5 * xdd * t * t) for t in (-h, 0.0, h)]
    virt = [_bodies(p, x0 + s * ts) for s in (-e, e)]
    total = 0.0
    for b in range(len(traj[1])):
        m, c0 = traj[1][b][0], traj[1][b][1]
        acc = (traj[2][b][1] - 2 * c0 + traj[0][b][1]) / h**2
        dp = (virt[1][b][1] - virt[0][b][1]) / (2 * e)
        total += m * (acc + np.array([0, 0, g])) @ dp
        kind, yaw = traj[1][b][2], traj[1][b][4]
        yd = (traj[2][b][4] - traj[0][b][4]) / (2 * h)
        ydd = (traj[2][b][4] - 2 * yaw + traj[0][b][4]) / h**2
        dyaw = (virt[1][b][4] - virt[0][b][4]) / (2 * e)
        if kind is None:  # rotation about the vertical only, axial inertia I
            total += traj[1][b][3] * ydd * dyaw
            continue
        pit = traj[1][b][5]
        pd = (traj[2][b][5] - traj[0][b][5]) / (2 * h)
        pdd = (traj[2][b][5] - 2 * pit + traj[0][b][5]) / h**2
        dpit = (virt[1][b][5] - virt[0][b][5]) / (2 * e)
        ez = np.array([0, 0, 1.0])
        ey = _rot(yaw, 0.0) @ np.array([0, 1.0, 0])
        w = yd * ez + pd * ey
        wd = ydd * ez + pdd * ey + pd * yd * np.cross(ez, ey)
        R = _rot(yaw, pit)
        Iw = R @ traj[1][b][3] @ R.T
        total += (Iw @ wd + np.cross(w, Iw @ w)) @ (dyaw * ez + dpit * ey)
    return total


def _ne_form(p, x0, ts):
    """The 15 coefficients (thesis order) from the independent residual."""
    z = np.zeros(4)
    E = np.eye(4)

    def r(v, a):
        return _ne_residual(p, x0, v, a, ts)

    c = r(z, z)
    lin = [r(z, E[i]) - c for i in range(4)]
    sq = [r(E[i], z) - c for i in range(4)]
    cross = [r(E[i] + E[j], z) - c - sq[i] - sq[j] for i in range(4) for j in range(i + 1, 4)]
    return np.array(lin + [c] + sq + cross)


# ------------------------------------------------------------------------------ kinematics


def test_ik_guess_is_on_the_closure(mech):
    for x in (
        PS,
        np.array([0.05, -0.1, -0.6, 0.3]),
        *np.c_[TABLE_6_2[:, :3], np.radians(TABLE_6_2[:, 3])],
    ):
        q0 = mech.ik_guess(x)
        kin0 = mech.evaluate(q0)
        assert np.max(np.abs(kin0.closure)) < 1e-13
        assert np.max(np.abs(kin0.task - x)) < 1e-13
        kin = solve_pose(mech, x)
        assert np.max(np.abs(kin.q - q0)) < 1e-10


def test_closure_at_machine_precision_along_the_trajectory(mech, piecewise):
    traj = piecewise.trajectory
    worst = max(np.max(np.abs(mech.evaluate(q).closure)) for q in traj.q_full)
    assert worst < 1e-12 * (1 + 0.45)  # the core's Newton tolerance
    # one more Newton step reaches round-off
    for x, q in zip(traj.x[::20], traj.q_full[::20], strict=True):
        kin = solve_pose(mech, x, q, tol=1e-16, max_iter=3)
        assert np.max(np.abs(kin.closure)) < 1e-15
    i = {
        n: mech.model.joints[mech.model.getJointId(n)].idx_q
        for n in ("tilt_x", "tilt_y", "psi1", "q1")
    }
    assert np.max(np.abs(traj.q_full[:, [i["tilt_x"], i["tilt_y"]]])) < 1e-13
    # B2 turns with the rotor: psi_1 = q_1 - gamma_1 - pi
    dpsi = traj.q_full[:, i["psi1"]] - (traj.q_full[:, i["q1"]] - G[0] - np.pi)
    assert np.max(np.abs(np.angle(np.exp(1j * dpsi)))) < 1e-11
    # eq. 3.1-3.2: actuator angles point from O_i to C_i, k qv = z_C
    for x, qa in zip(traj.x[::40], traj.q[::40], strict=True):
        C = x[:2] + 0.1 * np.c_[np.cos(x[3] + G), np.sin(x[3] + G)]
        Ob = 0.35 * np.c_[np.cos(G), np.sin(G)]
        np.testing.assert_allclose(qa[:3], np.arctan2(*(C - Ob).T[::-1]), atol=1e-12)
        assert 3 * qa[3] == pytest.approx(x[2], abs=1e-12)


def test_joint_motion_matches_finite_differences(mech):
    rng = np.random.default_rng(3)
    for x in (np.array([0.1, 0.05, -0.5, 0.2]), PS + [0.01, 0, 0, 0]):
        xd, xdd = rng.normal(size=4) * 0.2, rng.normal(size=4) * 0.3
        st = motion_state(mech, x, xd, xdd)
        h = 1e-4
        qs = [solve_pose(mech, x + xd * t + 0.5 * xdd * t * t, st.q).q for t in (-h, 0, h)]
        np.testing.assert_allclose(st.qd, (qs[2] - qs[0]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(st.qdd, (qs[2] - 2 * qs[1] + qs[0]) / h**2, atol=2e-4)


# ---------------------------------------------------------------------------- singularities


@pytest.mark.parametrize("phi_deg, theta_deg", [(0, 0), (30, 0), (15, 120), (-20, 250)])
def test_type2_circle_radius(mech, phi_deg, theta_deg):
    """Eq. 3.12: x^2 + y^2 = Rb^2 + Rpl^2 - 2 Rpl Rb cos(phi), found by the core's scan."""
    phi, th = np.radians(phi_deg), np.radians(theta_deg)
    R = np.sqrt(0.35**2 + 0.1**2 - 2 * 0.1 * 0.35 * np.cos(phi))
    u = np.array([np.cos(th), np.sin(th), 0.0, 0.0])
    a, b = 0.8 * R, 1.15 * R
    path = LinePath(np.array([0, 0, -0.45, phi]) + a * u, np.array([0, 0, -0.45, phi]) + b * u)
    ana = analyse_crossing(mech, path, None, n_scan=9)
    r = np.hypot(*ana.point[:2])
    assert r == pytest.approx(R, abs=1e-9)
    if phi_deg == 0:
        assert R == pytest.approx(0.25, abs=1e-12)
    if phi_deg == 30:
        assert R == pytest.approx(0.2681, abs=1e-4)


def test_type2_at_phi_acos_rpl_over_rb(mech):
    a = np.arccos(0.1 / 0.35)
    path = LinePath(np.array([0.0, 0.0, -0.45, a - 0.2]), np.array([0.0, 0.0, -0.45, a + 0.2]))
    ana = analyse_crossing(mech, path, None, n_scan=9)
    assert ana.point[3] == pytest.approx(a, abs=1e-9)


def test_type1_is_rho_zero(mech):
    with pytest.raises(UnreachablePoseError, match="Type 1"):
        solve_pose(
            mech,
            np.array(
                [
                    0.35 * np.cos(G[0]) - 0.1 * np.cos(G[0]),
                    0.35 * np.sin(G[0]) - 0.1 * np.sin(G[0]),
                    -0.45,
                    0.0,
                ]
            ),
        )


def test_uncontrollable_twist_at_ps(mech):
    """At Ps the twist is a rotation about the vertical through W = (0.15, 0) (eq. 4.4)."""
    kin = solve_pose(mech, PS)
    um = uncontrollable_motion(mech, kin)
    np.testing.assert_allclose(um.t_s, TS_UNIT, atol=1e-10)
    assert um.sigma_ratio < 1e-10
    assert abs(type2_indicator(mech, solve_pose(mech, PS + [1e-3, 0, 0, 0]))) > 0


# ----------------------------------------------------------------------- crossing condition


@pytest.mark.parametrize("m_cw, Lc", [(2.8, 0.0), (0.0, 0.0), (1.3, 0.0275)])
def test_fifteen_coefficients_against_newton_euler(m_cw, Lc):
    m = _mech(m_cw=m_cw, Lc=Lc)
    form = _form_at_ps(m)
    ours = np.array([v for _, v in form.terms()])
    ref = _ne_form(SPEC.params({"m_cw": m_cw, "Lc": Lc}), PS, TS_UNIT)
    np.testing.assert_allclose(ours, ref, rtol=2e-5, atol=2e-5)


def test_quoted_crossing_numbers():
    """Values the issue quotes from an independent reconstruction (Lc = 0).

    Measured here: m_cw = 2.8 kg -> constant +0.013003, x_dd_s -0.39518 m/s^2;
    m_cw = 0 -> constant -2.1287, x_dd_s +30.738 m/s^2. The quoted +0.0131 / -2.14 are
    0.8 % / 0.5 % higher than ours while both x_dd_s agree to 3 digits; the Newton-Euler
    test above (exact per-body geometry) agrees with ours to 1e-5, so we keep our values.
    """
    f28, f0 = _form_at_ps(_mech(m_cw=2.8)), _form_at_ps(_mech(m_cw=0.0))
    assert f28.constant == pytest.approx(0.0131, rel=0.015)
    assert _xdds(f28) == pytest.approx(-0.395, rel=0.01)
    assert f0.constant == pytest.approx(-2.14, rel=0.01)
    assert _xdds(f0) == pytest.approx(30.7, rel=0.01)
    # about 10 m/s^2 per kg of counterweight
    slope = (_xdds(f0) - _xdds(f28)) / 2.8
    assert 9.0 < slope < 12.0
    # the balancing mass that cancels C_v2 (eq. 2.8) cancels the constant too
    p = SPEC.params()
    m_bal = 3 * _cv2({**p, "m_cw": 0.0})
    assert m_bal == pytest.approx(2.783, abs=1e-3)
    assert abs(_form_at_ps(_mech(m_cw=m_bal)).constant) < 1e-10


def test_y_minus_ten_phi_identity():
    """y_dd - 10 phi_dd = (0.1 m_pl - 10 I_pl) / |(0, 0.1, 0, 1)| for any leg masses.

    At Ps the three leg lines O_i C_i meet at (0.35, 0): the acceleration (y_dd, phi_dd) =
    (1, -10) turns the platform about that point, moves every C_i across its leg (rho_i_dd
    = 0) and only turns the legs about their axes, which is inertially decoupled from the
    in-plane pantograph motion of the uncontrollable twist: only the platform remains.
    """
    for over in (
        {},
        {"m_cw": 0.0},
        {"m_B4": 2.0, "Iyy_B3": 0.1},
        {"m_pl": 5.0, "I_pl": 0.1},
        {"m9": 1.0, "m_B10": 3.0},
    ):
        p = SPEC.params(over)
        t = dict(_form_at_ps(_mech(**over)).terms())
        want = (0.1 * p["m_pl"] - 10 * p["I_pl"]) / np.sqrt(1.01)
        assert t["y_dd"] - 10 * t["phi_dd"] == pytest.approx(want, abs=1e-10)


def test_thesis_discrepancies_recorded():
    """Where the thesis (eqs 5.48, 5.57, 6.3.1, appendices A/D) disagrees, with evidence.

    1. Eq. 5.48's phi-terms contradict its other entries: y_dd - 10 phi_dd = 1.2115 -
       0.4425 = 0.769, but the identity above forces 0.1 m_pl - 10 I_pl = 0.0801
       (unnormalised twist (0, 0.1, 0, 1)); no choice of leg masses can fix it.
    2. Eq. 5.48's constant +0.06827 and eq. 5.57's x_dd_s = -1.32583 m/s^2 need a
       counterweight of about 2.9 kg, not the 2.8 kg of 6.3.1 / appendix E (we get +0.0130
       and -0.395 at 2.8 kg): x_dd_s moves about 10 m/s^2 per kg near balance.
    3. "2.8 kg" static balancing: eq. 2.8 with appendix E's masses gives 2.783 kg; 2.8 kg
       leaves |tau_q| of a few 1e-2 N m (table 6.3's measured 0.26-0.59 N m after
       balancing are friction and model errors of the prototype).
    4. Typos fixed in the reconstruction: A.4 ("y_5i k y_3i" is y_5i - k y_3i), A.6 (the
       C of the knee uses L_B3 where L_B8 is meant; both 0.42), A.10 (z_S2 = z_3 + L_B2/2,
       not (q_v + z_5)/2), (5.45) C_c6 multiplies q_v_dot^2, not q_v_dot; A.15 puts B10 on
       the +X side while the slider is on -X (immaterial: only its axial inertia counts).
    5. The printed piecewise coefficients c4..c6 solve tf - ts = 0.3 s, not 0.4 s, and
       5.61-5.62 are rounded too coarsely to meet their own conditions (tests of
       crossing.timing); the exact 8th-order law of 5.58 leaves the workspace (below).
    6. The quintic 5.63 (the same law as ours, 10/15/6 scaled to tf = 2.4 s) reaches
       Ps at t = 1.674 s (1.710 s with its rounded printed coefficients), not "ts ~ 1.8 s"
       as the text says.
    """
    thesis = {"x_dd": 0.06441, "y_dd": 1.2115, "z_dd": -0.14649, "phi_dd": 0.04425, "1": 0.06827}
    assert thesis["y_dd"] - 10 * thesis["phi_dd"] == pytest.approx(0.769, abs=1e-3)
    assert abs((thesis["y_dd"] - 10 * thesis["phi_dd"]) - (0.1 * 2.301 - 10 * 0.015)) > 0.6
    # 2: which counterweight reproduces the thesis x_dd_s?
    from scipy.optimize import brentq

    m_th = brentq(lambda m: _xdds(_form_at_ps(_mech(m_cw=m))) + 1.32583, 2.8, 3.2, xtol=1e-4)
    assert 2.85 < m_th < 2.95
    assert _xdds(_form_at_ps(_mech())) == pytest.approx(-0.395, abs=2e-3)
    # 6: the thesis quintic at ts
    t = brentq(lambda t: 0.217 * t**3 - 0.137 * t**4 + 0.023 * t**5 - 0.25, 1.0, 2.2)
    assert t == pytest.approx(1.710, abs=1e-3)
    sol = crossing.plan(crossing.load_problem("paminsa_thesis", {"plan.samples": 21}), "quintic")
    assert sol.crossing_time == pytest.approx(1.6735, abs=1e-4)


# ------------------------------------------------------------------------------- statics


def test_static_balancing_cancels_rotary_torques():
    """Thesis 6.3.1: with C_v2 = 0 the rotary static torques vanish at any pose (table 6.2);
    tau_qv then matches eq. 2.13 with C_v2 = 0: k m_pl g + 3 (k C_v1 + C_v3)."""
    p0 = SPEC.params()
    m_bal = 3 * _cv2({**p0, "m_cw": 0.0})
    poses = np.c_[TABLE_6_2[:, :3], np.radians(TABLE_6_2[:, 3])]
    p = SPEC.params({"m_cw": m_bal})
    k, g = p["k"], p["gravity"]
    cv1 = (
        p["m5"]
        + (p["m2"] + p["m3"] + p["m4"] + p["m7"] + p["m_cw"]) / k
        + p["m_B4"] / 2
        + (p["m_B1"] + p["m_B7"]) / (2 * k)
        + (p["m_B2"] + p["m_B3"]) / k
    )
    tau_v = g * (k * p["m_pl"] + 3 * (k * cv1 + p["m_B1"] / 2))
    results = {}
    for m_cw in (m_bal, 2.8, 0.0):
        m = _mech(m_cw=m_cw)
        results[m_cw] = np.array(
            [efforts(m, motion_state(m, x, np.zeros(4), np.zeros(4))).tau for x in poses]
        )
    assert np.max(np.abs(results[m_bal][:, :3])) < 1e-10
    np.testing.assert_allclose(results[m_bal][:, 3], tau_v, rtol=1e-12)
    assert np.max(np.abs(results[2.8][:, :3])) < 0.05
    # unbalanced: torques of the order of table 6.3's case 1 (1.4-3.3 N m measured)
    peak = np.max(np.abs(results[0.0][:, :3]), axis=1)
    assert np.all(peak > 0.5) and np.all(peak < 5.0)


# ------------------------------------------------------------------------------- planning


def test_piecewise_plan_crosses_with_finite_efforts(mech, piecewise):
    sol = piecewise
    assert sol.found and sol.status == "ok", sol.message
    traj = sol.trajectory
    assert sol.analysis.s_star == pytest.approx(0.25 / 0.3, abs=1e-9)
    assert sol.analysis.s_dd * 0.3 == pytest.approx(-0.39518, abs=1e-4)
    assert len(sol.locus_times) == 1 and sol.locus_times[0] == pytest.approx(2.0, abs=1e-8)
    assert abs(sol.crossing_residual) < 1e-9
    assert np.all(np.isfinite(traj.tau))
    assert traj.effort_units == ("N m", "N m", "N m", "N")
    # the limit at ts against one-sided quadratic extrapolation from both sides
    kc = traj.crossing_index
    law = sol.law

    def tau(t):
        x, xd, xdd = LINE.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        st = motion_state(mech, x, xd, xdd, traj.q_full[kc], check_workspace=False)
        return efforts(mech, st).tau

    h = 2e-3
    for side in (-1, 1):
        t1, t2, t3 = (tau(2.0 + side * j * h) for j in (1, 2, 3))
        extrap = 3 * t1 - 3 * t2 + t3
        np.testing.assert_allclose(traj.tau[kc], extrap, atol=2e-3 * np.max(np.abs(t1)))


def test_quintic_efforts_grow_like_inverse_distance(mech, problem):
    sol = crossing.plan(crossing.load_problem("paminsa_thesis", {"plan.samples": 61}), "quintic")
    assert sol.found and sol.status == "crossing_violated"
    tc, law = sol.crossing_time, sol.law
    q0 = sol.trajectory.q_full[int(np.argmin(np.abs(sol.trajectory.t - tc)))]

    def tau(t):
        x, xd, xdd = LINE.motion(float(law(t, 0)), float(law(t, 1)), float(law(t, 2)))
        return efforts(mech, motion_state(mech, x, xd, xdd, q0, check_workspace=False)).tau

    for side in (-1, 1):
        a, b = tau(tc + side * 1e-3), tau(tc + side * 1e-4)
        ratio = np.abs(b[:3]) / np.abs(a[:3])
        np.testing.assert_allclose(ratio, 10.0, rtol=0.05)
        # the vertical force stays finite
        assert abs(b[3] - a[3]) < 1.0 and abs(b[3]) < 400


def test_planner_refuses_the_eighth_order_law(problem):
    sol = crossing.plan(problem, "polynomial")
    assert not sol.found and sol.status == "invalid_motion"
    assert "refused" in sol.message and "knee" in sol.message
    tt = np.linspace(0, 2.4, 2001)
    xmin = 0.3 * float(np.min(sol.law(tt, 0)))
    assert xmin == pytest.approx(-6.37, abs=0.05)


def test_planner_refuses_the_unbalanced_piecewise_law():
    prob = crossing.load_problem("paminsa_thesis", {"robot.m_cw": 0.0})
    sol = crossing.plan(prob, "piecewise")
    assert not sol.found and sol.status == "invalid_motion"
    assert sol.analysis.s_dd * 0.3 == pytest.approx(30.74, abs=0.01)
    assert "refused" in sol.message
    tt = np.linspace(0, 2.4, 2001)
    assert 0.3 * float(np.max(sol.law(tt, 0))) == pytest.approx(5.03, abs=0.05)


# ------------------------------------------------------------------------------ bad input


def test_workspace_limits_name_the_violated_limit(mech):
    with pytest.raises(UnreachablePoseError, match="knee of leg 1 unreachable"):
        solve_pose(mech, np.array([0.0, 0.0, -1.0, 0.0]))
    with pytest.raises(UnreachablePoseError, match="pantograph fold"):
        solve_pose(mech, np.array([0.0, 0.0, -0.97, 0.0]))
    with pytest.raises(UnreachablePoseError, match="slider stroke of leg 1"):
        solve_pose(mech, np.array([0.4, 0.0, -0.1, 0.0]))
    with pytest.raises(UnreachablePoseError, match="slider_stroke"):
        solve_pose(_mech(slider_stroke=0.1), PS)


def test_path_missing_the_circle_is_refused():
    prob = crossing.load_problem("paminsa_thesis", {"path.end": [0.1, 0.0, -0.45, 0.0]})
    with pytest.raises(NotSingularError, match="never meets the Type 2 locus"):
        crossing.plan(prob, "piecewise")


def test_parameters_are_checked():
    with pytest.raises(ProblemError, match="L_B7"):
        _mech(L_B4=0.7)
    with pytest.raises(ProblemError, match="robot.k"):
        _mech(k=1.0)
    with pytest.raises(ProblemError, match="robot.nope"):
        SPEC.params({"nope": 1})
    prob = crossing.load_problem("paminsa_thesis", {"robot.Lc": 0.05, "robot.m_pl": 3.0})
    m = crossing.build_mechanism(prob)
    assert m.params["Lc"] == 0.05 and m.params["m_pl"] == 3.0


@pytest.mark.parametrize(
    "pose, expected",
    [
        ([0.0, 0.0, -0.97, 0.0], "pantograph fold of leg 1"),
        ([0.4, 0.0, -0.1, 0.0], "slider stroke of leg 1"),
        ([0.25, 0.0, -0.45, 0.0], None),
        ([0.1, 0.05, -0.3, 0.2], None),
    ],
)
def test_linear_limits_agree_with_the_workspace_check(mech, pose, expected):
    """The NLP's linear workspace limits flag what the numeric workspace check flags."""
    kin = solve_pose(mech, np.array(pose), check_workspace=False)
    msg = mech.check_workspace(kin.q, np.array(pose))
    broken = [
        lim.name
        for lim in mech.linear_limits(kin.q)
        if not lim.lower - 1e-9 <= lim.row @ kin.q <= lim.upper + 1e-9
    ]
    if expected is None:
        assert msg is None and broken == []
    else:
        assert expected in msg and expected in broken


def _old_workspace_check(mech, q):
    """The numpy-scalar workspace check robots/paminsa.py had before (reference copy)."""
    f = {n: float(v) for n, v in mech.params.items()}
    L8, L4 = f["L_B8"], f["L_B4"]
    idx = {mech.model.names[j]: mech.model.joints[j].idx_q for j in range(1, mech.model.njoints)}

    def wrap(a):
        return float((a + np.pi) % (2 * np.pi) - np.pi)

    for n in (1, 2, 3):
        slide = -q[idx[f"s{n}"]]
        if slide <= 0 or slide > f["slider_stroke"] + 1e-12:
            return ("stroke", n)
        a = q[idx[f"a{n}"]]
        d = q[idx[f"d{n}"]]
        fold = abs(wrap(a - d))
        if not f["fold_min"] - 1e-9 <= fold <= f["fold_max"] + 1e-9:
            return ("fold", n)
        u8 = np.array([np.cos(a), -np.sin(a)])
        u5 = np.array([np.cos(d), -np.sin(d)])
        P8 = np.array([q[idx[f"s{n}"]], 0.0])
        P9 = P8 + L8 * u8
        P5 = P9 - L4 * u5
        e = P5 - P8
        if e[0] * (P9 - P8)[1] - e[1] * (P9 - P8)[0] > 0:
            return ("knee", n)
    return None


def _decision(msg):
    if msg is None:
        return None
    kind = "stroke" if "slider stroke" in msg else "fold" if "fold" in msg else "knee"
    return (kind, int(msg.split("leg ")[1][0]))


def test_workspace_check_same_decisions_as_the_numpy_version(mech, piecewise):
    """The float/math workspace check decides as the numpy one on random and edge poses."""
    rng = np.random.default_rng(13)
    idx = {mech.model.names[j]: mech.model.joints[j].idx_q for j in range(1, mech.model.njoints)}
    f = {n: float(v) for n, v in mech.params.items()}
    base = piecewise.trajectory.q_full
    qs = []
    for _ in range(3000):  # around the planned poses, the three tests crossed at random
        q = base[rng.integers(len(base))].copy()
        for n in (1, 2, 3):
            q[idx[f"s{n}"]] += rng.normal(0.0, 0.3 * f["slider_stroke"])
            q[idx[f"a{n}"]] += rng.normal(0.0, 0.6)
            q[idx[f"d{n}"]] += rng.normal(0.0, 0.6)
        qs.append(q)
    for _ in range(3000):  # leg angles anywhere (knee on either root)
        q = base[rng.integers(len(base))].copy()
        for n in (1, 2, 3):
            q[idx[f"a{n}"]] = rng.uniform(-4.0, 4.0)
            q[idx[f"d{n}"]] = rng.uniform(-4.0, 4.0)
        qs.append(q)
    for k in range(0, len(base), 7):  # one ulp around each limit of leg n
        for n in (1, 2, 3):
            for edge in (0.0, f["slider_stroke"] + 1e-12):
                for v in (np.nextafter(-edge, -1.0), -edge, np.nextafter(-edge, 1.0)):
                    q = base[k].copy()
                    q[idx[f"s{n}"]] = v
                    qs.append(q)
            for lim in (f["fold_min"] - 1e-9, f["fold_max"] + 1e-9):
                for sgn in (1.0, -1.0):
                    w = sgn * lim
                    for step in (-2, -1, 0, 1, 2):
                        q = base[k].copy()
                        q[idx[f"a{n}"]] = q[idx[f"d{n}"]] + w + step * np.spacing(w)
                        qs.append(q)
    kinds = set()
    for q in qs:
        old = _old_workspace_check(mech, q)
        assert _decision(mech.check_workspace(q, np.zeros(4))) == old, q
        kinds.add(None if old is None else old[0])
    assert kinds == {None, "stroke", "fold", "knee"}  # every branch decided somewhere


def test_fold_limits_are_radians():
    """robot.fold_min/max are SI (rad): the thesis's 30/150 deg are the defaults; a value
    in degrees is refused naming the key, the unit and the value in radians."""
    import math

    p = crossing.load_problem("paminsa_thesis")
    assert p.robot_params["fold_min"] == pytest.approx(math.radians(30))
    assert p.robot_params["fold_max"] == pytest.approx(math.radians(150))
    with pytest.raises(
        crossing.ProblemError, match=r"rad \(SI, no longer deg\); 5 deg would be 0.0872665"
    ) as e:
        crossing.build_mechanism(crossing.load_problem("paminsa_thesis", ["robot.fold_max=5"]))
    assert e.value.data["key"] == "fold_max"
    with pytest.raises(crossing.ProblemError, match=r"must be in \[-6.28319, 6.28319\] \[rad\]"):
        crossing.load_problem("paminsa_thesis", ["robot.fold_max=150"])
    tight = crossing.load_problem("paminsa_thesis", ["robot.fold_min=2.0"])
    with pytest.raises(crossing.UnreachablePoseError, match=r"1.121 rad .* \[2, 2.618\] rad"):
        crossing.plan(tight)


@pytest.mark.parametrize("key", ["Rb", "L_B1", "L_B3", "L_B5", "L_B10", "slider_stroke"])
def test_negative_lengths_are_refused_with_the_key(key):
    with pytest.raises(crossing.ProblemError, match=rf"robot.{key} must be > 0 \[m\]") as e:
        crossing.build_mechanism(crossing.load_problem("paminsa_thesis", [f"robot.{key}=-0.1"]))
    assert e.value.data["key"] == key
