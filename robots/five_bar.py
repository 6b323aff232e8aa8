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


def build(params: Mapping[str, Any]):  # noqa: D103  (filled below)
    from robots._five_bar_model import build_five_bar

    return build_five_bar(params)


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
