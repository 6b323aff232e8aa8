"""Planar five-bar (5R) parallel manipulator of Briot's thesis, section 5.3.1.

Geometry (thesis fig. 5.1): actuated revolute joints at A = (-a, 0) and E = (a, 0);
leg 1 is A-B-C (links 1 = AB, 2 = BC), leg 2 is E-D-C (links 4 = ED, 3 = DC); the
output point C closes the loop. The plane of motion is x-y; gravity is along -z
(normal to the plane), so only inertia loads act (thesis 5.3.1.1).

Conventions: ``q1``, ``q2`` are the absolute angles of links AB and ED from +x [rad];
efforts ``tau_q1``, ``tau_q2`` are torques about +z [N m]; task coordinates ``x``, ``y``
of C [m].
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from robots.base import RobotSpec

DEFAULTS: dict[str, Any] = {
    "L1": 0.25,
    "L2": 0.25,
    "L3": 0.25,
    "L4": 0.25,
    "r1": 0.5,
    "r2": 0.5,
    "r3": 0.5,
    "r4": 0.5,
    "a": 0.2,
    "m1": 2.81,
    "m2": 1.41,
    "m3": 1.41,
    "m4": 2.81,
    "I1": 0.02,
    "I2": 0.01,
    "I3": 0.01,
    "I4": 0.02,
    "mode_1": 1,
    "mode_2": -1,
    "gravity": 9.81,
}

UNITS: dict[str, str] = {
    **{f"L{i}": "m" for i in range(1, 5)},
    **{f"r{i}": "-" for i in range(1, 5)},
    "a": "m",
    **{f"m{i}": "kg" for i in range(1, 5)},
    **{f"I{i}": "kg m^2" for i in range(1, 5)},
    "mode_1": "+1/-1",
    "mode_2": "+1/-1",
    "gravity": "m/s^2",
}


def _link_inertia(m: float, length: float, r: float, izz: float):
    """Spatial inertia of a planar link along local +x.

    Mass m [kg], COM at r*length, inertia izz [kg m^2] about the COM and the z axis
    (x and y inertias of a thin rod).
    """
    import numpy as np
    import pinocchio as pin

    com = np.array([r * length, 0.0, 0.0])
    inertia = np.diag([1e-6 * izz, izz, izz])
    return pin.Inertia(m, com, inertia)


def _circle_ik(base, c, l_in: float, l_out: float, mode: int):
    """Elbow point of a two-link leg base -> elbow -> c; ``mode`` picks the side."""
    import numpy as np

    from crossing.errors import UnreachablePoseError

    d = c - base
    dist = float(np.hypot(*d))
    if dist > l_in + l_out or dist < abs(l_in - l_out) or dist == 0.0:
        raise UnreachablePoseError(
            f"five_bar: C=({c[0]:.6g}, {c[1]:.6g}) is {dist:.4g} m from the base joint at "
            f"({base[0]:.4g}, {base[1]:.4g}); a leg of {l_in:.4g} + {l_out:.4g} m reaches "
            f"[{abs(l_in - l_out):.4g}, {l_in + l_out:.4g}] m: move the pose inside",
            x=c,
        )
    along = (dist**2 + l_in**2 - l_out**2) / (2 * dist)
    h = np.sqrt(max(l_in**2 - along**2, 0.0))
    u = d / dist
    nrm = np.array([-u[1], u[0]])  # left of base -> C
    return base + along * u + mode * h * nrm


def build(params: Mapping[str, Any]):
    """Pinocchio tree of the five-bar + the closure at C. See the module docstring.

    Tree: universe -> q1 (RZ at A) -> qB (RZ at B) -> frame C_left;
    universe -> q2 (RZ at E) -> qD (RZ at D) -> frame C_right. Closure: C_left and
    C_right coincide in x and y (the z row and the rotations are identically satisfied
    in the plane, so they are not listed). Joint coordinates: q = (q1, qB, q2, qD), where
    qB, qD are relative angles of links BC and DC with respect to AB and ED.
    """
    import numpy as np
    import pinocchio as pin

    from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate

    p = dict(params)
    for k in ("mode_1", "mode_2"):
        if p[k] not in (1, -1):
            from crossing.errors import ProblemError

            raise ProblemError(f"robot.{k} must be 1 or -1, got {p[k]!r}", key=k)
    from crossing.errors import ProblemError

    positive = ("L1", "L2", "L3", "L4", "a", "m1", "m2", "m3", "m4", "I1", "I2", "I3", "I4")
    for k in positive:
        if not float(p[k]) > 0:
            raise ProblemError(
                f"robot.{k} must be > 0 [{UNITS[k]}], got {p[k]!r} (lengths, masses and "
                "inertias of the five-bar are positive)",
                key=k,
            )
    for k in ("r1", "r2", "r3", "r4"):
        if not 0 <= float(p[k]) <= 1:
            raise ProblemError(
                f"robot.{k} must lie in [0, 1] (centre of mass along the link), got {p[k]!r}",
                key=k,
            )
    L1, L2, L3, L4, a = (float(p[k]) for k in ("L1", "L2", "L3", "L4", "a"))
    model = pin.Model()
    model.name = "five_bar"
    model.gravity = pin.Motion(np.array([0, 0, -float(p["gravity"]), 0, 0, 0]))

    def place(x):
        return pin.SE3(np.eye(3), np.array([x[0], x[1], 0.0]))

    j1 = model.addJoint(0, pin.JointModelRZ(), place((-a, 0.0)), "q1")
    model.appendBodyToJoint(j1, _link_inertia(p["m1"], L1, p["r1"], p["I1"]), pin.SE3.Identity())
    jB = model.addJoint(j1, pin.JointModelRZ(), place((L1, 0.0)), "qB")
    model.appendBodyToJoint(jB, _link_inertia(p["m2"], L2, p["r2"], p["I2"]), pin.SE3.Identity())
    model.addFrame(pin.Frame("C_left", jB, place((L2, 0.0)), pin.FrameType.OP_FRAME))
    j2 = model.addJoint(0, pin.JointModelRZ(), place((a, 0.0)), "q2")
    model.appendBodyToJoint(j2, _link_inertia(p["m4"], L4, p["r4"], p["I4"]), pin.SE3.Identity())
    jD = model.addJoint(j2, pin.JointModelRZ(), place((L4, 0.0)), "qD")
    model.appendBodyToJoint(jD, _link_inertia(p["m3"], L3, p["r3"], p["I3"]), pin.SE3.Identity())
    model.addFrame(pin.Frame("C_right", jD, place((L3, 0.0)), pin.FrameType.OP_FRAME))
    for name, j in (("B", jB), ("D", jD)):
        model.addFrame(pin.Frame(name, j, pin.SE3.Identity(), pin.FrameType.OP_FRAME))

    A = np.array([-a, 0.0])
    E = np.array([a, 0.0])

    def ik_guess(x):
        c = np.asarray(x, dtype=float)[:2]
        B = _circle_ik(A, c, L1, L2, p["mode_1"])
        D = _circle_ik(E, c, L4, L3, p["mode_2"])
        q1 = np.arctan2(B[1] - A[1], B[0] - A[0])
        q2 = np.arctan2(D[1] - E[1], D[0] - E[0])
        qB = np.arctan2(c[1] - B[1], c[0] - B[0]) - q1
        qD = np.arctan2(c[1] - D[1], c[0] - D[0]) - q2
        return np.array([q1, qB, q2, qD])

    def workspace_check(q, x):
        # the closure solve may converge to the other working mode: reject that
        for mode, qrel, key in ((p["mode_1"], q[1], "mode_1"), (p["mode_2"], q[3], "mode_2")):
            s = np.sin(qrel)
            # B left of A->C  <=> relative angle of BC w.r.t. AB is negative (clockwise)
            if abs(s) > 1e-9 and np.sign(-s) != mode:
                return f"working mode robot.{key}={mode} (the leg is folded the other way)"
        return None

    return ClosedLoopMechanism(
        name="five_bar",
        model=model,
        closures=[Closure("C", "C_left", "C_right", axes=("x", "y"))],
        actuated=["q1", "q2"],
        tasks=[TaskCoordinate("x", "C_left", "x"), TaskCoordinate("y", "C_left", "y")],
        params=p,
        param_units=UNITS,
        ik_guess=ik_guess,
        workspace_check=workspace_check,
    )


SPEC = RobotSpec(
    name="five_bar",
    description="planar 5R parallel manipulator (Briot 2007, section 5.3.1)",
    task_names=("x", "y"),
    actuator_names=("q1", "q2"),
    defaults=DEFAULTS,
    units=UNITS,
    build=build,
    notes={
        "mode_1": "working mode of leg A-B-C: +1 puts B on the left of A->C (thesis: B outside)",
        "mode_2": "working mode of leg E-D-C: -1 puts D on the right of E->C (thesis: D outside)",
        "gravity": "magnitude [m/s^2] along -z, normal to the plane: does no work",
    },
)
