"""Thesis reproduction table: every number Briot (2007) prints for the crossing, beside ours.

Thesis values are typed from the thesis text (``/work/shared/thesis``) with their equation
or table number; every "ours" is computed by the library in this run (Pinocchio model,
crossing analysis, timing-law solvers), never typed. Each row carries the relative
difference ``|ours - thesis| / |thesis|`` and, where the two differ, a one-line
explanation whose numbers are computed in the run too (rounding, misprint, a law solved
for another duration, a different dynamic model, measured rather than modelled values).

A row is a dict: ``quantity`` (equation number first), ``thesis``, ``ours``, ``rel_diff``,
``decimals`` (decimals printed in the thesis, if the comparison is to rounding),
``within_rounding`` (|ours - thesis| <= half a unit of the last printed decimal) and
``note``.
"""

from __future__ import annotations

import numpy as np

import crossing

#: rows whose relative difference exceeds this must carry a note
REL_TOL = 1e-9
#: slack on half a unit of the last decimal (exact ties such as 5.104565 -> 5.10456)
TIE_SLACK = 1e-6


def row(
    quantity: str,
    thesis: float | None,
    ours: float | None,
    note: str = "",
    decimals: int | None = None,
) -> dict:
    """One table row; ``decimals``: decimals printed in the thesis (rounding check)."""
    ours = None if ours is None else float(ours)
    rel = None
    if thesis not in (None, 0) and ours is not None:
        rel = abs(ours - thesis) / abs(thesis)
    within = None
    if decimals is not None and thesis is not None and ours is not None:
        within = bool(abs(ours - thesis) <= 0.5 * 10.0**-decimals * (1 + TIE_SLACK))
        if within and rel is not None and rel > REL_TOL:
            unit = "decimal" if decimals == 1 else "decimals"
            head = f"rounding ({decimals} {unit} printed)"
            note = f"{head}; {note}" if note else head
    return {
        "quantity": quantity,
        "thesis": thesis,
        "ours": ours,
        "rel_diff": rel,
        "decimals": decimals,
        "within_rounding": within,
        "note": note,
    }


# --------------------------------------------------------------------------- five-bar


def thesis_five_bar() -> list[dict]:
    """Five-bar numbers of thesis 5.3.1 beside ours."""
    from crossing.analysis import analyse_crossing
    from crossing.dynamics import crossing_form
    from crossing.kinematics import solve_pose
    from crossing.path import LinePath
    from crossing.singularity import uncontrollable_motion
    from crossing.timing import eighth_order_crossing_law, rest_to_rest_quintic

    prob = crossing.load_problem("five_bar_thesis")
    mech = crossing.build_mechanism(prob)
    rows = []
    kin = solve_pose(mech, np.array([0.0, np.sqrt(0.06)]))
    f = crossing_form(mech, kin)
    ts = uncontrollable_motion(mech, kin).t_s
    rows.append(row("5.26 t_s y-component at Cs", 1.0, float(ts[1]), "t_s = (0, 1) at Cs"))
    rows.append(
        row(
            "5.28 ratio x_d^2 / y_d^2 coefficients",
            248 / -48,
            float(f.quadratic[0, 0] / f.quadratic[1, 1]),
            "same up to one scale factor",
        )
    )
    path = LinePath(np.asarray(prob.path_start), np.asarray(prob.path_end))
    ana = analyse_crossing(mech, path, 1.0)
    rows.append(
        row(
            "5.31 s(ts) (crossing path parameter)",
            0.5,
            ana.s_star,
            "Cs printed as (0, 0.245); the singular point is (0, sqrt(0.06))",
        )
    )
    ys = np.sqrt(0.06)
    exact = analyse_crossing(
        mech, LinePath(np.array([0.1, ys + 0.1]), np.array([-0.1, ys - 0.1])), 1.0
    )
    rows.append(
        row(
            "5.37 s_dd(ts) for s_d = 1 [1/s^2]",
            -0.2521,
            exact.s_dd,
            "thesis value implied by its eq. 5.38 (least squares); ours from the condition",
        )
    )
    law = eighth_order_crossing_law(0, 1, 2, 0, 0.5, 1, 1, exact.s_dd)
    printed = [-0.25851, 3.84228, -5.72792, 3.58909, -1.07101, 0.12606]
    ours = law.monomial_coefficients()[3:9]
    for k, (p, o) in enumerate(zip(printed, ours, strict=True), start=3):
        rows.append(row(f"5.38 coefficient of t^{k}", p, float(o), "built with s_dd = -0.2521"))
    q = rest_to_rest_quintic(0, 2).monomial_coefficients()[3:6]
    for k, (p, o) in enumerate(zip([1.25, -0.9375, 0.1875], q, strict=True), start=3):
        rows.append(row(f"5.39 coefficient of t^{k}", p, float(o), ""))
    return rows


# --------------------------------------------------------------------------- PAMINSA

# Thesis 5.3.2.2: P0 = (0, 0), Pf = (0.3, 0), Ps = (0.25, 0) [m], tf = 2.4 s, ts = 2 s
# (5.49-5.51), x_d(ts) = 0.05 m/s (5.56), x_dd(ts) = -1.32583 m/s^2 (5.57).
X0, XS, XF, TS, TF = 0.0, 0.25, 0.3, 2.0, 2.4
XD_S, XDD_S = 0.05, -1.32583
PS = np.array([XS, 0.0, -0.45, 0.0])  # Ps at z = -0.45 m, phi = 0
TWIST_4_4 = np.array([0.0, 0.1, 0.0, 1.0])  # eq. 4.4, t_s = [0, 0, 1, 0, 0.1, 0] in (x, y, z, phi)
# Eq. 5.48, in the thesis's order, keyed by CrossingForm.terms() names.
EQ_5_48 = {
    "x_dd": (0.06441, 5),
    "y_dd": (1.2115, 4),
    "z_dd": (-0.14649, 5),
    "phi_dd": (0.04425, 5),
    "1": (0.06827, 5),
    "x_d^2": (6.85084, 5),
    "y_d^2": (0.11720, 5),
    "z_d^2": (-0.18482, 5),
    "phi_d^2": (0.02947, 5),
    "x_d*phi_d": (-0.85175, 5),
    "y_d*phi_d": (0.05643, 5),
    "z_d*phi_d": (0.19423, 5),
    "x_d*y_d": (-5.17625, 5),
    "x_d*z_d": (0.46477, 5),
    "y_d*z_d": (2.94694, 5),
}
EQ_5_58 = [-175.27, 400.63, -365.23, 166.05, -37.65, 3.41]  # t^3 .. t^8
EQ_5_59 = [(-3.3033, 4), (5.10456, 5), (-2.45207, 5), (0.37844, 5)]  # b3 .. b6
EQ_5_60 = {1: (1.0, 0), 2: (-13.25829, 5), 4: (2365.3672, 4), 5: (-11953.07236, 5)}
EQ_5_60[6] = (16158.76157, 5)  # c1, c2, c4, c5, c6 (c3 = 0 is not printed)
EQ_5_61 = [-0.826, 1.276, -0.613, 0.095]  # t^3 .. t^6 [m]
EQ_5_62 = [72722.7, -206718.3, 244555.2, -154122.4, 54571.1, -10292.9, 807.9]  # t^0 .. t^6
EQ_5_63 = [0.217, -0.137, 0.023]  # t^3 .. t^5 [m]
TABLE_6_2 = [  # poses: x, y, z [m], phi [deg]
    (0.124, 0.096, -0.6, 34.72),
    (0.015, 0.047, -0.615, -20.23),
    (-0.149, 0.009, -0.733, 4.53),
    (0.072, 0.129, -0.497, 9.23),
    (-0.053, 0.09, -0.54, 33.92),
    (-0.134, -0.075, -0.389, -3.5),
    (-0.173, -0.042, -0.687, 15.64),
]
TABLE_6_3 = {  # max |tau| over the three rotary actuators [N m]; reduction [%]
    "case 1": [1.78, 1.81, 1.38, 3.31, 3.23, 1.93, 2.4],
    "case 2": [0.46, 0.26, 0.34, 0.47, 0.59, 0.35, 0.55],
    "reduction": [74, 86, 76, 86, 82, 82, 77],
}
M_CW_6_3 = 2.8  # counterweight of 6.3.1 / 6.3.3.1 [kg]


def _paminsa(m_cw: float):
    from robots import REGISTRY

    spec = REGISTRY["paminsa"]
    return spec.build(spec.params({"m_cw": m_cw}))


def _line():
    from crossing.path import LinePath

    return LinePath(np.array([X0, 0.0, -0.45, 0.0]), np.array([XF, 0.0, -0.45, 0.0]))


def _xdd_s(form) -> float:
    """x_dd(ts) [m/s^2] that the crossing condition requires for x_d(ts) = 0.05 m/s."""
    from crossing.dynamics import path_condition

    line = _line()
    cond = path_condition(form, line.tangent(0.0), line.curvature(0.0))
    length = XF - X0
    return length * cond.required_acceleration(XD_S / length)


def _form_at_ps(m_cw: float):
    from crossing.dynamics import crossing_form
    from crossing.kinematics import solve_pose

    mech = _paminsa(m_cw)
    return crossing_form(mech, solve_pose(mech, PS))


def paminsa_crossing_rows() -> list[dict]:
    """Eqs 3.12, 4.4, 5.48, 5.51, 5.56, 5.57 and the counterweight they imply."""
    from scipy.optimize import brentq

    from crossing.analysis import analyse_crossing
    from crossing.dynamics import CrossingForm
    from crossing.path import LinePath

    prob = crossing.load_problem("paminsa_thesis", {"plan.samples": 61})
    mech = crossing.build_mechanism(prob)
    path = LinePath(np.asarray(prob.path_start), np.asarray(prob.path_end))
    ana = analyse_crossing(mech, path, prob.crossing_speed)
    m_cw = float(mech.params["m_cw"])
    rows = [
        row(
            "3.12 singular circle radius at phi = 0 [m]",
            0.25,
            float(np.hypot(ana.point[0], ana.point[1])),
        ),
        row("4.4 t_s: y / phi components at Ps", 0.1, float(ana.t_s[1] / ana.t_s[3])),
    ]
    # eq. 5.48 is t_s . W_p with the printed (unnormalised) twist of 4.4; ours has |t_s| = 1
    scale = float(TWIST_4_4 @ ana.t_s) / float(ana.t_s @ ana.t_s)
    ours = {k: scale * v for k, v in ana.form.terms()}
    ident_th = EQ_5_48["y_dd"][0] - 10 * EQ_5_48["phi_dd"][0]
    ident = ours["y_dd"] - 10 * ours["phi_dd"]
    dm = 0.1
    f_hi = _form_at_ps(m_cw + dm)
    dc = (scale * f_hi.constant - ours["1"]) / dm
    m_th = brentq(lambda m: _xdd_s(_form_at_ps(m)) - XDD_S, m_cw - 1.0, m_cw + 1.0, xtol=1e-6)
    c_th = scale * _form_at_ps(m_th).constant
    ours_th = {k: scale * v for k, v in _form_at_ps(m_th).terms()}
    for name, (th, dec) in EQ_5_48.items():
        if "phi" in name:
            note = (
                f"thesis phi terms break the identity y_dd - 10 phi_dd = 0.1 m_pl - 10 I_pl: "
                f"printed {ident_th:.4f}, model {ident:.4f}"
            )
        elif name == "1":
            note = (
                f"counterweight-sensitive ({dc:.3f} per kg); m_cw = {m_th:.3f} kg (which gives "
                f"5.57) gives {c_th:.5f}"
            )
        else:
            note = (
                f"different model: appendix E gives ours (Newton-Euler checked); "
                f"m_cw = {m_th:.3f} kg gives {ours_th[name]:.5g}"
            )
        rows.append(
            row(f"5.48 coefficient of {name} (m_cw = {m_cw:g} kg)", th, ours[name], note, dec)
        )

    sol = crossing.plan(prob, "piecewise")
    tangent_x = float(path.tangent(ana.s_star)[0])
    if sol.found:
        rows.append(
            row(
                "5.51 instant the planned motion meets the locus [s]",
                TS,
                sol.locus_times[0] if sol.locus_times else None,
                "",
            )
        )
        rows.append(
            row(
                "5.56 x_d(ts) of the planned piecewise law [m/s]",
                XD_S,
                tangent_x * float(sol.law(sol.crossing_time, 1)),
            )
        )
    rows.append(
        row(
            f"5.57 x_dd(ts) for x_d = 0.05, model m_cw = {m_cw:g} kg [m/s^2]",
            XDD_S,
            tangent_x * ana.s_dd,
            f"different dynamic model: 5.57 follows from 5.48 (next row) and needs m_cw = "
            f"{m_th:.3f} kg",
        )
    )
    th = {k: v for k, (v, _) in EQ_5_48.items()}
    names = tuple(mech.task_names)
    lin = np.array([th[f"{n}_dd"] for n in names])
    quad = np.diag([th[f"{n}_d^2"] for n in names])
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            quad[i, j] = quad[j, i] = 0.5 * th[f"{a}_d*{names[j]}_d"]
    printed_form = CrossingForm(constant=th["1"], linear=lin, quadratic=quad, names=names)
    xdd_printed = _xdd_s(printed_form)
    # first-order bound of 5.48's rounding (half a unit of each printed decimal) on x_dd(ts)
    grads = {"x_dd": xdd_printed / th["x_dd"], "x_d^2": XD_S**2 / th["x_dd"]}
    grads["1"] = 1.0 / th["x_dd"]
    bound = sum(abs(g) * 0.5 * 10.0 ** -EQ_5_48[k][1] for k, g in grads.items())
    rows.append(
        row(
            "5.57 x_dd(ts) from the printed 5.48 coefficients [m/s^2]",
            XDD_S,
            xdd_printed,
            f"5.57 is 5.48 solved for x_dd: difference {abs(xdd_printed - XDD_S):.1e}, "
            f"within 5.48's rounding bound {bound:.1e}",
            5,
        )
    )
    slope = (_xdd_s(_form_at_ps(m_cw + dm)) - _xdd_s(_form_at_ps(m_cw))) / dm
    rows.append(
        row(
            "6.3.1 counterweight that reproduces 5.57 [kg]",
            M_CW_6_3,
            m_th,
            f"the thesis's 5.48/5.57 model is not the {M_CW_6_3:g} kg one: x_dd(ts) moves "
            f"{slope:.1f} m/s^2 per kg",
        )
    )
    return rows


def _pw_law(tf: float, xdd_s: float = XDD_S):
    from crossing.timing import piecewise_crossing_law

    return piecewise_crossing_law(0.0, TS, tf, X0, XS, XF, XD_S, xdd_s, jerk_s=0.0)


def _c_coefficients(law) -> np.ndarray:
    """Segment 2 in v = (x - xs)/(xf - xs), monomials in (t - ts) (eq. 5.60): [c0..c6]."""
    c = law.segments[1].monomial_coefficients(TS)
    c[0] -= XS
    return c / (XF - XS)


def paminsa_law_rows() -> list[dict]:
    """Eqs 5.58-5.63: the PAMINSA timing laws from the thesis's conditions 5.49-5.57."""
    from scipy.optimize import minimize_scalar

    from crossing.timing import eighth_order_crossing_law, rest_to_rest_quintic

    rows = []
    law8 = eighth_order_crossing_law(0.0, TS, TF, X0, XS, XF, XD_S, XDD_S)
    c8 = law8.monomial_coefficients()
    tt = np.linspace(0.0, TF, 2401)
    x8 = np.asarray(law8(tt, 0))
    note8 = (
        f"built from 5.49-5.57 (thesis x_dd(ts)); x(t) spans [{x8.min():.2f}, {x8.max():.2f}] m "
        "(thesis: not reproducible by the prototype)"
    )
    for k, p in enumerate(EQ_5_58, start=3):
        rows.append(
            row(f"5.58 coefficient of t^{k} [m/s^{k}]", p, c8[k], note8 if k == 3 else "", 2)
        )

    law = _pw_law(TF)
    b = law.segments[0].monomial_coefficients(0.0) / (XS - X0)
    for k, (p, dec) in enumerate(EQ_5_59, start=3):
        rows.append(row(f"5.59 b{k}", p, b[k], "", dec))

    def c_err(d: float) -> float:
        c = _c_coefficients(_pw_law(TS + d))
        return float(sum((c[k] / EQ_5_60[k][0] - 1.0) ** 2 for k in (4, 5, 6)))

    d_fit = float(minimize_scalar(c_err, bounds=(0.2, 0.6), method="bounded").x)
    c = _c_coefficients(law)
    xdd_c2 = EQ_5_60[2][0] * 2 * (XF - XS)
    for k, (p, dec) in EQ_5_60.items():
        note = ""
        if k == 2:
            note = (
                f"printed c2 = x_dd(ts) / (2 (xf - xs)) needs x_dd(ts) = {xdd_c2:.7f}: an "
                "unrounded value (5.57 fit row)"
            )
        elif k >= 4:
            note = f"solved for tf - ts = {d_fit:.4f} s, not the stated 0.4 s (see tf = 2.3 s rows)"
        rows.append(row(f"5.60 c{k} (stated tf = {TF:g} s)", p, c[k], note, dec))
    tf_fit = TS + round(d_fit, 3)
    c_fit = _c_coefficients(_pw_law(tf_fit))
    # the laws are affine in x_dd(ts): fit it to the printed c2, c4..c6 (in half units)
    ks = (2, 4, 5, 6)
    half = np.array([0.5 * 10.0 ** -EQ_5_60[k][1] for k in ks])
    printed_c = np.array([EQ_5_60[k][0] for k in ks])
    c_0 = _c_coefficients(_pw_law(tf_fit, 0.0))[list(ks)]
    c_1 = _c_coefficients(_pw_law(tf_fit, 1.0))[list(ks)] - c_0
    xdd_fit = float(((printed_c - c_0) / half) @ (c_1 / half) / ((c_1 / half) @ (c_1 / half)))
    law_fit = _pw_law(tf_fit, xdd_fit)
    worst = max(
        np.max(np.abs(_c_coefficients(law_fit)[list(ks)] - printed_c) / half),
        np.max(np.abs(law_fit.segments[1].monomial_coefficients(0.0) - EQ_5_62) / 0.05),
        max(
            abs(law_fit.segments[0].monomial_coefficients(0.0)[k] / (XS - X0) - p)
            / (0.5 * 10.0**-dec)
            for k, (p, dec) in enumerate(EQ_5_59, start=3)
        ),
    )
    unrounded = f"last digits need the unrounded x_dd(ts) = {xdd_fit:.10f} (5.57 fit row)"
    for k in (4, 5, 6):
        p, dec = EQ_5_60[k]
        rows.append(row(f"5.60 c{k} with tf = {tf_fit:g} s", p, c_fit[k], unrounded, dec))
    rows.append(
        row(
            "5.60 tf - ts solved by the printed c4..c6 [s]",
            round(TF - TS, 12),
            d_fit,
            "the printed c4..c6 are the law for tf = 2.3 s; c1, c2 and b3..b6 do not depend on tf",
        )
    )
    rows.append(
        row(
            f"5.57 x_dd(ts) fitted to the printed c2, c4..c6 (tf = {tf_fit:g} s) [m/s^2]",
            XDD_S,
            xdd_fit,
            f"5.59-5.62 were solved with an unrounded x_dd(ts): with this value every printed "
            f"b, c and 5.62 coefficient is within rounding (worst {worst:.2f} of half a unit)",
            5,
        )
    )

    seg1 = law.segments[0].monomial_coefficients(0.0)
    pr = np.polynomial.Polynomial([0.0, 0.0, 0.0, *EQ_5_61])
    coarse = (
        f"too coarse: as printed x(2 s) = {pr(TS):.4f} m, x_d = {pr.deriv()(TS):.3f} m/s "
        f"(conditions {XS}, {XD_S})"
    )
    for k, p in enumerate(EQ_5_61, start=3):
        rows.append(
            row(f"5.61 coefficient of t^{k} [m/s^{k}]", p, seg1[k], coarse if k == 6 else "", 3)
        )

    seg2 = _pw_law(tf_fit).segments[1].monomial_coefficients(0.0)
    pr2 = np.polynomial.Polynomial(EQ_5_62)
    for k, p in enumerate(EQ_5_62):
        note = f"solved for tf = {tf_fit:g} s (see 5.60)"
        if abs(seg2[k] - p) > 0.05:
            note += f"; {unrounded}"
        if k == 0:
            note += f"; as printed x(2 s) = {pr2(TS):.2f} m, x({tf_fit:g} s) = {pr2(tf_fit):.2f} m"
        rows.append(row(f"5.62 coefficient of t^{k} with tf = {tf_fit:g} s", p, seg2[k], note, 1))
    rows.append(
        row(
            f"5.62 coefficient of t^0 (stated tf = {TF:g} s)",
            EQ_5_62[0],
            law.segments[1].monomial_coefficients(0.0)[0],
            f"5.62 expands the law for tf = {tf_fit:g} s (previous rows)",
            1,
        )
    )

    q5 = rest_to_rest_quintic(0.0, TF, X0, XF)
    c5 = q5.monomial_coefficients()
    pq = np.polynomial.Polynomial([0.0, 0.0, 0.0, *EQ_5_63])
    for k, p in enumerate(EQ_5_63, start=3):
        note = ""
        if k == 4:
            note = (
                f"misprint: off by {abs(c5[k] - p):.2e}, beyond the 5e-4 rounding; as printed "
                f"x({TF:g} s) = {pq(TF):.4f} m, not {XF}"
            )
        rows.append(row(f"5.63 coefficient of t^{k} [m/s^{k}]", p, c5[k], note, 3))

    from scipy.optimize import brentq

    t_cross = brentq(lambda t: float(q5(t, 0)) - XS, 0.0, TF, xtol=1e-12)
    t_printed = brentq(lambda t: pq(t) - XS, 0.0, TF, xtol=1e-12)
    rows.append(
        row(
            '5.63 instant the quintic reaches Ps ("ts ~ 1.8 s") [s]',
            1.8,
            t_cross,
            f"read off the ADAMS plot (fig. 5.8); the printed rounded law reaches Ps at "
            f"{t_printed:.3f} s",
        )
    )
    return rows


def paminsa_statics_rows() -> list[dict]:
    """Section 6.3.1 and table 6.3: static torques before and after balancing."""
    from crossing.dynamics import efforts
    from crossing.kinematics import motion_state

    poses = [np.array([x, y, z, np.radians(p)]) for x, y, z, p in TABLE_6_2]
    z4 = np.zeros(4)

    def rotary(m_cw: float) -> np.ndarray:
        mech = _paminsa(m_cw)
        return np.array([efforts(mech, motion_state(mech, x, z4, z4)).tau[:3] for x in poses])

    t0, t1 = rotary(0.0), rotary(1.0)
    slope = (t1 - t0).ravel()
    m_bal = float(-(t0.ravel() @ slope) / (slope @ slope))  # static torques are affine in m_cw
    left = float(np.max(np.abs(rotary(m_bal))))
    rows = [
        row(
            "6.3.1 counterweight for complete static balancing [kg]",
            M_CW_6_3,
            m_bal,
            f"rotary static torques at the table 6.2 poses with it: {left:.1e} N m",
            1,
        )
    ]
    case1 = np.max(np.abs(t0), axis=1)
    case2 = np.max(np.abs(rotary(M_CW_6_3)), axis=1)
    ratio = case1 / np.array(TABLE_6_3["case 1"])
    n1 = (
        f"measured on the prototype (friction, unmodelled parts), ours: appendix E statics; "
        f"ours/thesis {ratio.min():.2f}-{ratio.max():.2f} over the poses, no common factor"
    )
    n2 = (
        f"measured residue (friction, model errors): {M_CW_6_3:g} kg is within "
        f"{abs(M_CW_6_3 - m_bal):.3f} kg of complete balancing in the model"
    )
    n3 = (
        "the model balances almost completely (1 - abs(m_cw - m_bal) / m_bal at every pose); "
        f"the prototype keeps {min(TABLE_6_3['case 2'])}-{max(TABLE_6_3['case 2'])} N m"
    )
    reduction = [100 * (1 - c2 / c1) for c1, c2 in zip(case1, case2, strict=True)]
    for label, key, ours, note in (
        ("case 1 (m_cw = 0) [N m]", "case 1", case1, n1),
        (f"case 2 (m_cw = {M_CW_6_3:g} kg) [N m]", "case 2", case2, n2),
        ("reduction [%]", "reduction", reduction, n3),
    ):
        for k in range(len(poses)):
            rows.append(row(f"table 6.3 pose {k + 1} {label}", TABLE_6_3[key][k], ours[k], note))
    return rows


def thesis_paminsa() -> list[dict]:
    """All PAMINSA rows (3.12, 4.4, 5.48, 5.51, 5.56-5.63, 6.3.1, table 6.3)."""
    return paminsa_crossing_rows() + paminsa_law_rows() + paminsa_statics_rows()
