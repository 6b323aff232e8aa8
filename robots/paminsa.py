"""PAMINSA-4D3L of Briot's thesis (sections 2.1-2.3, 3.1.4, 5.3.2; appendices A, D, E).

Three Scheiner pantograph legs in vertical planes and one shared vertical actuator.
Pose ``x = [x, y, z, phi]`` of the platform centre P (phi: yaw about +z); actuators
``q1, q2, q3`` [rad] (rotary, about +z through O_i: the horizontal direction from O_i to
the leg's output point, thesis eq. 3.1) and ``qv`` [m] (vertical, ``qv = z_C / k``, the
altitude of the input points 3_i). Efforts ``tau_q1..3`` [N m] about +z, ``tau_qv`` [N]
along +z. Gravity along -z; the platform hangs below the base (thesis case z = -0.45 m).

Geometry of leg i (figure 2.8 is lost; this reconstruction fits the text), in the leg
plane with horizontal coordinate X from the vertical axis through O_i along
d_i = (cos q_i, sin q_i) and the world altitude z:

* 5 (output C_i): X5 = rho_i = |C_i - O_i|, z5 = z + Lc; 6 (platform point) is Lc below;
* 8 (input A_i): X8 = -X5 / (k - 1), z8 = 0, sliding along link B10 (turns with q_i);
* 3 (input B_i): X3 = 0, z3 = z5 / k = qv, bottom of the vertical limb B2 (2 at its top);
* 9 (knee): |9 - 8| = L_B8, |9 - 5| = L_B4, the lower root of eq. A.6;
* parallelogram 8-9-4-7: 4 = 9 + (5 - 9)/k, 7 = 8 + (5 - 9)/k; links B8 = 8-9,
  B4 = 9-5 (through 4), B7 = 8-7, B3 = 7-4 (through 3 at 1/k from 7).

Pinocchio tree (31 joints, 27 closure rows, all of them 3-D point coincidences):

* platform branch: PX, PY, PZ (x, y, z of P), RZ (phi), RY, RX (two tilts, held at 0 by
  the three legs); per leg: RZ ``chi_i`` at point 5 (the physical platform-leg pivot),
  then RY ``d_i`` carrying B4 (5 -> 9, masses at 5 and 4);
* carriage branch: PZ ``qv`` (the vertical actuator, carrying the three B1 links); per
  leg: RZ ``psi_i`` on the axis of O_i carrying the vertical limb B2 (points 3 and 2),
  RY ``b_i`` at 3 carrying B3 (7 -> 4), RY ``c_i`` at 7 carrying B7 (7 -> 8, counterweight
  m_cw at 7);
* rotor branch, per leg: RZ ``q_i`` at O_i (B10), PX ``s_i`` (slider, point 8, s_i = X8),
  RY ``a_i`` carrying B8 (8 -> 9).

Closures per leg: 8 (B7 tip = slider), 9 (B8 tip = B4 end), 4 (B3 = B4). Each links two
branches with *different* yaw joints, so the out-of-plane row of each is independent:
closure 8 sets psi_i = q_i (lever |X8| > 0), closures 9 and 4 set chi_i and put the
output point in the leg plane (eq. 3.1) (lever: the horizontal extent of B4, large on
the lower knee root). The real machine also has the B2 guide on the rotor (psi_i = q_i
twice): an overconstraint that changes no actuator effort, so it is not modelled. The
three in-plane z relations z5_i = k qv fix z and the two platform tilts, so no row is
redundant and no world axis is privileged (any leg orientation is fine).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from robots.base import RobotSpec

GAMMA = (-5.0 * 3.141592653589793 / 6.0, -3.141592653589793 / 6.0, 3.141592653589793 / 2.0)

DEFAULTS: dict[str, Any] = {
    # geometry (appendix E, section 2.3.1)
    "Rb": 0.35,
    "Rpl": 0.1,
    "k": 3.0,
    "Lc": 0.0,
    "L_B1": 0.308,
    "L_B2": 0.442,
    "L_B3": 0.42,
    "L_B4": 0.63,
    "L_B5": 0.0275,
    "L_B7": 0.21,
    "L_B8": 0.42,
    "L_B10": 0.3635,
    # joint point masses
    "m2": 0.214,
    "m3": 0.338,
    "m4": 0.262,
    "m5": 0.233,
    "m7": 0.28,
    "m8": 0.305,
    "m9": 0.259,
    # links
    "m_B1": 1.221,
    "m_B2": 0.921,
    "m_B3": 0.406,
    "m_B4": 0.672,
    "m_B7": 0.107,
    "m_B8": 0.403,
    "m_B10": 0.436,
    # platform and counterweight
    "m_pl": 2.301,
    "I_pl": 0.015,
    "m_cw": 2.8,
    # link inertias at the centre of mass (X along the link, Y normal to the leg plane)
    "Ixx_B3": 0.0038,
    "Iyy_B3": 0.02,
    "Ixx_B4": 0.0012,
    "Iyy_B4": 0.048,
    "Ixx_B7": 8e-4,
    "Iyy_B7": 0.003,
    "Ixx_B8": 0.0024,
    "Iyy_B8": 0.02,
    "I_B2": 0.003,
    "I_B10": 0.02,
    # limits (section 2.3.1)
    "slider_stroke": 0.3,
    "fold_min": math.pi / 6,  # 30 deg
    "fold_max": 5 * math.pi / 6,  # 150 deg
    "gravity": 9.81,
}

UNITS: dict[str, str] = {
    "Rb": "m",
    "Rpl": "m",
    "k": "-",
    "Lc": "m",
    **{n: "m" for n in DEFAULTS if n.startswith("L_B")},
    **{n: "kg" for n in ("m2", "m3", "m4", "m5", "m7", "m8", "m9", "m_pl", "m_cw")},
    **{n: "kg" for n in DEFAULTS if n.startswith("m_B")},
    **{n: "kg m^2" for n in DEFAULTS if n.startswith("I")},
    "slider_stroke": "m",
    "fold_min": "rad",
    "fold_max": "rad",
    "gravity": "m/s^2",
}

NOTES: dict[str, str] = {
    "Rb": "radius of the base circle O_1 O_2 O_3 (gamma = -5pi/6, -pi/6, pi/2)",
    "Rpl": "radius of the platform circle 6_1 6_2 6_3",
    "k": "pantograph magnification A_iC_i / A_iB_i (> 1)",
    "Lc": "vertical offset from platform point 6_i up to output point 5_i (not given: 0)",
    "L_B1": "length of B1 (carriage link; B1 only translates: no effect)",
    "L_B5": "listed in appendix E; no link B5 appears in the text: unused",
    "L_B7": "must equal L_B4 / k (parallelogram 8-9-4-7)",
    "L_B8": "must equal L_B3 (parallelogram 8-9-4-7)",
    "L_B10": "rotating slide of input point 8 (only its inertia about the axis matters)",
    "m_cw": "counterweight at point 7 (F_i) of each leg: 0 unbalanced, 2.8 static "
    "balancing (thesis 6.3.1; 2.783 cancels C_v2 exactly), 1.3 dynamic optimum (6.3.2)",
    "m_B1": "carriage link, centre of mass at mid-radius, L_B2/2 above point 3 "
    "(the altitude that reproduces C_v1, C_v3, C_v4 of eqs 2.7-2.10)",
    "I_B2": "axial inertia of the vertical limb B2 (it only turns about the vertical)",
    "I_B10": "inertia of B10 about the vertical through its centre of mass",
    "slider_stroke": "largest distance of input point 8 from the axis of O_i",
    "fold_min": "smallest angle between links B8 and B4 at the knee 9 (pi/6, 30 deg)",
    "fold_max": "largest angle between links B8 and B4 at the knee 9 (5 pi/6, 150 deg)",
    "gravity": "magnitude along -z [m/s^2]",
}


def _check_params(p: Mapping[str, Any]) -> None:
    from crossing.errors import ProblemError

    lengths = ("Rb", "Rpl", *(n for n in DEFAULTS if n.startswith("L_B")), "slider_stroke")
    for key in lengths:  # every length, the unused L_B1 and L_B5 too (Lc is a signed offset)
        if not float(p[key]) > 0:
            raise ProblemError(
                f"robot.{key} must be > 0 [m], got {p[key]!r} (lengths of the PAMINSA are "
                "positive)",
                key=key,
            )
    for key in DEFAULTS:
        if (key.startswith("m") or key.startswith("I")) and float(p[key]) < 0:
            raise ProblemError(f"robot.{key} must be >= 0, got {p[key]!r}", key=key)
    if not float(p["k"]) > 1:
        raise ProblemError(
            f"robot.k must be > 1 (pantograph magnification), got {p['k']!r}", key="k"
        )
    k = float(p["k"])
    if abs(float(p["L_B7"]) - float(p["L_B4"]) / k) > 1e-9:
        raise ProblemError(
            f"robot.L_B7 = {p['L_B7']} must equal robot.L_B4 / robot.k = "
            f"{float(p['L_B4']) / k:.6g} (parallelogram 8-9-4-7); set both",
            key="L_B7",
        )
    if abs(float(p["L_B8"]) - float(p["L_B3"])) > 1e-9:
        raise ProblemError(
            f"robot.L_B8 = {p['L_B8']} must equal robot.L_B3 = {p['L_B3']} (parallelogram "
            "8-9-4-7); set both",
            key="L_B8",
        )
    for key in ("fold_min", "fold_max"):  # radians (SI); they were degrees before
        if float(p[key]) > math.pi + 1e-12:
            raise ProblemError(
                f"robot.{key} = {p[key]!r} is beyond pi: robot.fold_min and robot.fold_max "
                f"are in rad (SI, no longer deg); {float(p[key]):g} deg would be "
                f"{math.radians(float(p[key])):.6g} rad",
                key=key,
            )
    if not 0 <= float(p["fold_min"]) < float(p["fold_max"]) <= math.pi + 1e-12:
        raise ProblemError(
            "robot.fold_min < robot.fold_max must lie in [0, pi] rad, got "
            f"{p['fold_min']!r} and {p['fold_max']!r}",
            key="fold_min",
        )


def leg_points(p: Mapping[str, Any], x) -> list[dict[str, Any]]:
    """Analytic inverse kinematics (thesis 3.1.1 and appendix A), leg by leg.

    Returns, per leg, ``q`` (actuator angle), ``rho``, the leg-plane coordinates
    ``(X, z)`` of points 3, 4, 5, 7, 8, 9 and the world points ``O``, ``C`` (= 6).

    Raises:
        UnreachablePoseError: the leg is at its Type 1 singularity (rho = 0) or the knee
            cannot be assembled (|8 - 5| outside [|L_B4 - L_B8|, L_B4 + L_B8]).
    """
    import numpy as np

    from crossing.errors import UnreachablePoseError

    x = np.asarray(x, dtype=float)
    k, Rb, Rpl, Lc = (float(p[n]) for n in ("k", "Rb", "Rpl", "Lc"))
    L8, L4 = float(p["L_B8"]), float(p["L_B4"])
    out = []
    for i, g in enumerate(GAMMA):
        base = Rb * np.array([np.cos(g), np.sin(g)])
        C = x[:2] + Rpl * np.array([np.cos(x[3] + g), np.sin(x[3] + g)])
        d = C - base
        rho = float(np.hypot(*d))
        if rho < 1e-9:
            raise UnreachablePoseError(
                f"paminsa: leg {i + 1} at its Type 1 singularity (output point on the axis "
                f"of O_{i + 1}, rho = 0) at x = {x.tolist()}",
                x=x,
                limit="rho",
            )
        z5 = x[2] + Lc
        P5 = np.array([rho, z5])
        P8 = np.array([-rho / (k - 1.0), 0.0])
        P3 = np.array([0.0, z5 / k])
        e = P5 - P8
        dist = float(np.hypot(*e))
        if dist > L8 + L4 or dist < abs(L4 - L8):
            raise UnreachablePoseError(
                f"paminsa: knee of leg {i + 1} unreachable: |8-5| = {dist:.4g} m outside "
                f"[{abs(L4 - L8):.4g}, {L8 + L4:.4g}] m (links B8 = {L8:g}, B4 = {L4:g}) at "
                f"x = {x.tolist()}",
                x=x,
                limit="knee",
            )
        along = (dist**2 + L8**2 - L4**2) / (2 * dist)
        h = np.sqrt(max(L8**2 - along**2, 0.0))
        u = e / dist
        nrm = np.array([-u[1], u[0]])
        cands = [P8 + along * u + s * h * nrm for s in (1.0, -1.0)]
        P9 = min(cands, key=lambda c: c[1])  # lower root of eq. A.6
        P4 = P9 + (P5 - P9) / k
        P7 = P8 + (P5 - P9) / k
        out.append(
            dict(
                q=float(np.arctan2(d[1], d[0])),
                rho=rho,
                O=base,
                C=C,
                P3=P3,
                P4=P4,
                P5=P5,
                P7=P7,
                P8=P8,
                P9=P9,
            )
        )
    return out


def _wrap(a: float) -> float:
    import numpy as np

    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _ang(v) -> float:
    """RY angle that turns local +X onto the leg-plane direction v = (dX, dz)."""
    import numpy as np

    return float(np.arctan2(-v[1], v[0]))


def build(params: Mapping[str, Any]):
    """Pinocchio tree + 27 closure rows (see the module docstring)."""
    import numpy as np
    import pinocchio as pin

    from crossing.mechanism import ClosedLoopMechanism, Closure, LinearLimit, TaskCoordinate

    p = dict(params)
    _check_params(p)
    f = {n: float(v) for n, v in p.items()}
    k, Rb, Rpl, Lc = f["k"], f["Rb"], f["Rpl"], f["Lc"]
    L2, L3, L4, L7, L8, L10 = (f[n] for n in ("L_B2", "L_B3", "L_B4", "L_B7", "L_B8", "L_B10"))

    model = pin.Model()
    model.name = "paminsa"
    model.gravity = pin.Motion(np.array([0, 0, -f["gravity"], 0, 0, 0]))
    I3 = np.eye(3)

    def se3(t=(0.0, 0.0, 0.0), yaw=0.0):
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return pin.SE3(R, np.asarray(t, dtype=float))

    def point(jid, m, at):
        if m > 0:
            model.appendBodyToJoint(
                jid, pin.Inertia(m, np.asarray(at, float), np.zeros((3, 3))), pin.SE3.Identity()
            )

    def link(jid, m, length, ixx, iyy, start=0.0):
        """Link along local +X from ``start`` to ``start + length``, COM at mid-link."""
        com = np.array([start + 0.5 * length, 0.0, 0.0])
        model.appendBodyToJoint(
            jid, pin.Inertia(m, com, np.diag([ixx, iyy, iyy])), pin.SE3.Identity()
        )

    def frame(name, jid, at):
        model.addFrame(
            pin.Frame(name, jid, pin.SE3(I3, np.asarray(at, float)), pin.FrameType.OP_FRAME)
        )

    # platform branch ------------------------------------------------------------
    jx = model.addJoint(0, pin.JointModelPX(), se3(), "x")
    jy = model.addJoint(jx, pin.JointModelPY(), se3(), "y")
    jz = model.addJoint(jy, pin.JointModelPZ(), se3(), "z")
    jphi = model.addJoint(jz, pin.JointModelRZ(), se3(), "phi")
    jt1 = model.addJoint(jphi, pin.JointModelRY(), se3(), "tilt_y")
    jpl = model.addJoint(jt1, pin.JointModelRX(), se3(), "tilt_x")
    model.appendBodyToJoint(
        jpl,
        pin.Inertia(f["m_pl"], np.zeros(3), np.diag([0.5 * f["I_pl"], 0.5 * f["I_pl"], f["I_pl"]])),
        pin.SE3.Identity(),
    )
    frame("P", jpl, (0, 0, 0))
    # carriage branch (vertical actuator: altitude of points 3_i)
    jv = model.addJoint(0, pin.JointModelPZ(), se3(), "qv")
    closures = []
    names: dict[str, int] = {}
    for i, g in enumerate(GAMMA):
        n = i + 1
        o_i = np.array([Rb * np.cos(g), Rb * np.sin(g), 0.0])
        # B1: centre of mass half-way to the axis of O_i, L_B2/2 above point 3
        point(jv, f["m_B1"], (0.5 * o_i[0], 0.5 * o_i[1], 0.5 * L2))
        # vertical limb B2 (points 3 at the bottom, 2 at the top), turns about its axis
        jpsi = model.addJoint(jv, pin.JointModelRZ(), se3(o_i, g + np.pi), f"psi{n}")
        model.appendBodyToJoint(
            jpsi,
            pin.Inertia(
                f["m_B2"],
                np.array([0, 0, 0.5 * L2]),
                np.diag([f["m_B2"] * L2**2 / 12, f["m_B2"] * L2**2 / 12, f["I_B2"]]),
            ),
            pin.SE3.Identity(),
        )
        point(jpsi, f["m3"], (0, 0, 0))
        point(jpsi, f["m2"], (0, 0, L2))
        # B3 pivots at 3: 7 at -L3/k, 4 at L3 (k-1)/k along its X axis
        jb = model.addJoint(jpsi, pin.JointModelRY(), se3(), f"b{n}")
        link(jb, f["m_B3"], L3, f["Ixx_B3"], f["Iyy_B3"], start=-L3 / k)
        frame(f"C4a{n}", jb, (L3 * (k - 1) / k, 0, 0))
        # B7 from 7 to 8, counterweight at 7
        jc = model.addJoint(jb, pin.JointModelRY(), se3((-L3 / k, 0, 0)), f"c{n}")
        link(jc, f["m_B7"], L7, f["Ixx_B7"], f["Iyy_B7"])
        point(jc, f["m7"] + f["m_cw"], (0, 0, 0))
        frame(f"C8a{n}", jc, (L7, 0, 0))
        # rotor branch: actuator q_i, slide B10, slider (point 8), B8 from 8 to 9
        jq = model.addJoint(0, pin.JointModelRZ(), se3(o_i), f"q{n}")
        model.appendBodyToJoint(
            jq,
            pin.Inertia(
                f["m_B10"],
                np.array([-0.5 * L10, 0, 0]),
                np.diag([1e-6 * f["I_B10"], f["I_B10"], f["I_B10"]]),
            ),
            pin.SE3.Identity(),
        )
        js = model.addJoint(jq, pin.JointModelPX(), se3(), f"s{n}")
        point(js, f["m8"], (0, 0, 0))
        frame(f"C8b{n}", js, (0, 0, 0))
        ja = model.addJoint(js, pin.JointModelRY(), se3(), f"a{n}")
        link(ja, f["m_B8"], L8, f["Ixx_B8"], f["Iyy_B8"])
        point(ja, f["m9"], (L8, 0, 0))
        frame(f"C9a{n}", ja, (L8, 0, 0))
        # platform side: pivot at 5 (yaw chi_i, then B4's pitch d_i), B4 from 5 to 9
        jchi = model.addJoint(
            jpl,
            pin.JointModelRZ(),
            se3((Rpl * np.cos(g), Rpl * np.sin(g), Lc), g + np.pi),
            f"chi{n}",
        )
        jd = model.addJoint(jchi, pin.JointModelRY(), se3(), f"d{n}")
        link(jd, f["m_B4"], L4, f["Ixx_B4"], f["Iyy_B4"])
        point(jd, f["m5"], (0, 0, 0))
        point(jd, f["m4"], (L4 * (k - 1) / k, 0, 0))
        frame(f"C4b{n}", jd, (L4 * (k - 1) / k, 0, 0))
        frame(f"C9b{n}", jd, (L4, 0, 0))
        closures += [
            Closure(f"8_{n}", f"C8a{n}", f"C8b{n}"),
            Closure(f"9_{n}", f"C9a{n}", f"C9b{n}"),
            Closure(f"4_{n}", f"C4a{n}", f"C4b{n}"),
        ]
        names.update({f"{c}{n}": 0 for c in ("psi", "b", "c", "q", "s", "a", "chi", "d")})

    idx = {
        nm: model.joints[model.getJointId(nm)].idx_q
        for nm in ["x", "y", "z", "phi", "tilt_y", "tilt_x", "qv", *names]
    }

    def ik_guess(x):
        x = np.asarray(x, dtype=float)
        legs = leg_points(p, x)
        q = np.zeros(model.nq)
        for nm, v in zip(("x", "y", "z", "phi"), x, strict=True):
            q[idx[nm]] = v
        q[idx["qv"]] = (x[2] + Lc) / k
        for i, (g, leg) in enumerate(zip(GAMMA, legs, strict=True)):
            n = i + 1
            qi = leg["q"]
            ab = _ang(leg["P9"] - leg["P8"])
            q[idx[f"q{n}"]] = qi
            q[idx[f"s{n}"]] = leg["P8"][0]
            q[idx[f"a{n}"]] = ab
            q[idx[f"psi{n}"]] = _wrap(qi - g - np.pi)
            q[idx[f"b{n}"]] = ab
            q[idx[f"c{n}"]] = _wrap(_ang(leg["P8"] - leg["P7"]) - ab)
            q[idx[f"chi{n}"]] = _wrap(qi - x[3] - g - np.pi)
            q[idx[f"d{n}"]] = _ang(leg["P9"] - leg["P5"])
        return q

    stroke, fold_lo, fold_hi = f["slider_stroke"], f["fold_min"], f["fold_max"]
    legs_iq = [(n, idx[f"s{n}"], idx[f"a{n}"], idx[f"d{n}"]) for n in (1, 2, 3)]

    def workspace_check(q, x):
        # plain floats and `math` (the same IEEE operations as the numpy version it
        # replaced, ~10x cheaper per call; tests/test_paminsa.py compares the decisions)
        for n, i_s, i_a, i_d in legs_iq:
            s = float(q[i_s])
            slide = -s
            if slide <= 0 or slide > stroke + 1e-12:
                return (
                    f"the slider stroke of leg {n}: input point 8 is {slide:.4g} m from the "
                    f"axis of O_{n}, outside (0, robot.slider_stroke = {stroke:g}] m"
                )
            # directions 8->9 (B8) and 5->9 (B4) in the leg plane; fold angle at 9
            a, d = float(q[i_a]), float(q[i_d])
            fold = abs((a - d + math.pi) % (2 * math.pi) - math.pi)
            if not fold_lo - 1e-9 <= fold <= fold_hi + 1e-9:
                return (
                    f"the pantograph fold of leg {n}: angle {fold:.4g} rad between B8 and "
                    f"B4 at the knee, outside [robot.fold_min, robot.fold_max] = "
                    f"[{fold_lo:.4g}, {fold_hi:.4g}] rad"
                )
            # lower root: the knee lies below the line 8 -> 5 (working mode of eq. A.6);
            # P8 = (s, 0), P9 = P8 + L8 (cos a, -sin a), P5 = P9 - L4 (cos d, -sin d)
            p9x, p9z = s + L8 * math.cos(a), 0.0 + L8 * -math.sin(a)
            p5x, p5z = p9x - L4 * math.cos(d), p9z - L4 * -math.sin(d)
            ex, ez = p5x - s, p5z - 0.0
            if ex * (p9z - 0.0) - ez * (p9x - s) > 0:
                return (
                    f"the knee working mode of leg {n}: the knee 9 is on the upper root of "
                    "eq. A.6 (above the line 8-5)"
                )
        return None

    def linear_limits(q_ref):
        out = []
        lo_f, hi_f = float(f["fold_min"]), float(f["fold_max"])
        for n in (1, 2, 3):
            row = np.zeros(model.nq)
            row[idx[f"s{n}"]] = -1.0
            out.append(LinearLimit(f"slider stroke of leg {n}", row, 0.0, f["slider_stroke"]))
            row = np.zeros(model.nq)
            row[idx[f"a{n}"]], row[idx[f"d{n}"]] = 1.0, -1.0
            v = float(row @ q_ref)
            w = _wrap(v)
            lo, hi = (lo_f, hi_f) if w >= 0 else (-hi_f, -lo_f)
            out.append(LinearLimit(f"pantograph fold of leg {n}", row, lo + v - w, hi + v - w))
        return out

    return ClosedLoopMechanism(
        name="paminsa",
        model=model,
        closures=closures,
        actuated=["q1", "q2", "q3", "qv"],
        tasks=[
            TaskCoordinate("x", "P", "x"),
            TaskCoordinate("y", "P", "y"),
            TaskCoordinate("z", "P", "z"),
            TaskCoordinate("phi", "P", "rz"),
        ],
        params=p,
        param_units=UNITS,
        ik_guess=ik_guess,
        workspace_check=workspace_check,
        linear_limits=linear_limits,
        # explicit: the core's guess looks for "Prismatic" in the joint name, which misses
        # pinocchio's JointModelPZ
        effort_units=("N m", "N m", "N m", "N"),
    )


SPEC = RobotSpec(
    name="paminsa",
    description="PAMINSA-4D3L: three pantograph legs, shared vertical actuator "
    "(Briot 2007, 2.1-2.3, 5.3.2)",
    task_names=("x", "y", "z", "phi"),
    actuator_names=("q1", "q2", "q3", "qv"),
    defaults=DEFAULTS,
    units=UNITS,
    build=build,
    notes=NOTES,
)
