"""Model files as they come (issue 21/22): inertia as physics, range-less URDF joints,
closures in every form (MJCF site form, Gepetto robot.yaml 3d/6d with name_mot), locked
joints, MJCF compiler options / default classes / keyframes held to MuJoCo, safe reading.

The Gepetto-style files are built here, small, in the form of Gepetto's published ones
(URDF without limits, signed products of inertia, a massless 3R spherical joint, a
robot.yaml); the five-bar they describe is the thesis one, so every mechanism is held to
the shipped robots/models/five_bar.urdf + [[robot.closures]] (a second description).
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crossing import loaders
from crossing.dynamics import efforts
from crossing.errors import ModelError
from crossing.kinematics import motion_state
from crossing.loaders.inertia import ModelWarning, inertia_error
from crossing.loaders.model_bytes import MAX_MODEL_BYTES
from crossing.path import LinePath

MODELS = Path(__file__).resolve().parents[1] / "robots" / "models"
URDF_TEXT = (MODELS / "five_bar.urdf").read_text()
MJCF_TEXT = (MODELS / "five_bar.xml").read_text()
XY = {"x": {"frame": "C_left", "kind": "x"}, "y": {"frame": "C_left", "kind": "y"}}
REF = {"q1": 1.77, "qB": -1.75, "q2": 1.37, "qD": 1.75}
FB_URDF = {
    "model": "five_bar.urdf",
    "actuated": ["q1", "q2"],
    "reference": REF,
    "closures": [{"frame_a": "C_left", "frame_b": "C_right"}],
    "task": XY,
}
LINE = LinePath(np.array([0.1, 0.345]), np.array([-0.1, 0.145]))  # five_bar_thesis


def build(table, base):
    spec = loaders.load_robot(table, base)
    return spec.build(spec.defaults)


@pytest.fixture(scope="module")
def reference():
    return build(FB_URDF, MODELS)


def same_robot(mech, ref, ss=(0.15, 0.5, 0.85)):
    """Same task poses -> same actuated q, velocities and efforts (1e-9)."""
    q = qr = None
    for s in ss:
        x, xd, xdd = LINE(s), LINE.tangent(s) * 0.7, LINE.tangent(s) * -0.3
        st, sr = motion_state(mech, x, xd, xdd, q), motion_state(ref, x, xd, xdd, qr)
        q, qr = st.q, sr.q
        ia = [mech.model.joints[mech.model.getJointId(j)].idx_q for j in ("q1", "q2")]
        ib = [ref.model.joints[ref.model.getJointId(j)].idx_q for j in ("q1", "q2")]
        np.testing.assert_allclose(st.q[ia], sr.q[ib], atol=1e-10)
        np.testing.assert_allclose(efforts(mech, st).tau, efforts(ref, sr).tau, atol=1e-9)


# inertia as physics -----------------------------------------------------------------


def _point_cloud_inertia(rng, n=5):
    """Mass and inertia about the COM of n random point masses (an independent reference)."""
    m = rng.uniform(0.1, 2.0, n)
    r = rng.normal(0, 0.3, (n, 3))
    c = (m[:, None] * r).sum(0) / m.sum()
    d = r - c
    Im = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(m, d, strict=True))
    return m.sum(), [Im[0, 0], Im[1, 1], Im[2, 2], Im[0, 1], Im[0, 2], Im[1, 2]]


def _mujoco_accepts(mass, six):
    mass, six = float(mass), [float(v) for v in six]
    xml = (
        '<mujoco><compiler balanceinertia="false"/><worldbody><body><joint/>'
        f'<inertial pos="0 0 0" mass="{mass!r}" fullinertia="{" ".join(map(repr, six))}"/>'
        "</body></worldbody></mujoco>"
    )
    try:
        mujoco.MjModel.from_xml_string(xml)
    except ValueError:
        return False
    return True


def test_inertia_rules_agree_with_point_masses_and_mujoco():
    rng = np.random.default_rng(3)
    for _ in range(20):  # rigid bodies: signed products, all accepted (MuJoCo too)
        m, six = _point_cloud_inertia(rng)
        assert inertia_error(m, six) is None
        assert _mujoco_accepts(m, six)
    assert any(min(_point_cloud_inertia(rng)[1][3:]) < 0 for _ in range(5))
    bad = [
        (1.0, [1, 1, 100, 0, 0, 0], "triangle inequality"),  # the issue's --set value
        (1.0, [1, 1, 1, 2, 0, 0], "positive semi-definite"),
        (1.0, [0.1, 0.2, 0.4, 0, 0, 0], "triangle inequality"),
    ]
    for m, six, rule in bad:
        assert rule in inertia_error(m, six)
        assert not _mujoco_accepts(m, six)  # MuJoCo refuses them as well
    # rounding noise of CAD exports, massless links, values on the boundary
    assert inertia_error(90.56, [2.3757, 0.57625, 1.9504, 0, 0, -3.18e-16]) is None
    assert inertia_error(24.8, [0.68, 0.0376, 0.708, -1.6e-93, -2.3e-55, 3.1e-55]) is None
    assert inertia_error(0.0, [0, 0, 0, 0, 0, 0]) is None
    assert inertia_error(1.0, [0.5, 0.5, 1.0, 0, 0, 0]) is None  # a thin disc: I3 = I1 + I2
    assert inertia_error(1.0, [0.5, 0.5, 1.0 + 1e-13, 0, 0, 0]) is None  # rounding
    assert "mass 0" in inertia_error(0.0, [1, 1, 1, 0, 0, 0])
    assert "negative" in inertia_error(-1.0, [1, 1, 1, 0, 0, 0])


def _urdf_with_inertials(tmp_path, name="fb.urdf", **links):
    """five_bar.urdf with some links' <inertial> replaced (mass, ixx.. iyz, rpy)."""
    text = URDF_TEXT
    for link, (mass, six, rpy) in links.items():
        new = (
            f'<link name="{link}">\n    <inertial>\n      <origin xyz="0.125 0 0" '
            f'rpy="{" ".join(repr(float(v)) for v in rpy)}"/>\n      <mass value="{mass!r}"/>\n      <inertia '  # noqa: E501
            + " ".join(
                f'{k}="{float(v)!r}"'
                for k, v in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), six, strict=True)
            )
            + "/>\n    </inertial>\n  </link>"
        )
        text = re.sub(rf'<link name="{link}">.*?</link>', new, text, flags=re.S)
    (tmp_path / name).write_text(text)
    return name


def test_signed_products_in_a_rotated_frame_are_the_same_body(tmp_path, reference):
    """link1's inertia written in a rotated inertial frame (rpy): signed products, and the
    same physical body, so the same efforts as the shipped file (1e-9)."""
    rpy = np.array([0.3, -0.5, 0.9])
    cr, sr, cp, sp, cy, sy = np.cos(rpy[0]), np.sin(rpy[0]), np.cos(rpy[1]), np.sin(rpy[1]), np.cos(rpy[2]), np.sin(rpy[2])  # fmt: skip  # noqa: E501
    R = (
        np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    )
    Iw = np.diag([2e-08, 0.02, 0.02])
    Il = R.T @ Iw @ R  # the same tensor in the rotated frame
    six = [Il[0, 0], Il[1, 1], Il[2, 2], Il[0, 1], Il[0, 2], Il[1, 2]]
    assert min(six[3:]) < 0
    name = _urdf_with_inertials(tmp_path, link1=(2.81, six, rpy))
    same_robot(build({**FB_URDF, "model": name}, tmp_path), reference)


def test_impossible_inertia_is_refused_naming_the_body_file_and_set(tmp_path):
    name = _urdf_with_inertials(tmp_path, link2=(1.41, [0.01, 0.01, 0.05, 0, 0, 0], [0, 0, 0]))
    with pytest.raises(ModelError, match=r"robot.body.link2.inertia breaks the triangle.*fb.urdf"):
        loaders.load_robot({**FB_URDF, "model": name}, tmp_path)
    bad = {**FB_URDF, "body.link1.inertia": [1, 1, 100, 0, 0, 0]}  # as --set gives it
    with pytest.raises(ModelError, match=r"robot.body.link1.inertia breaks the triangle"):
        loaders.load_robot(bad, MODELS)


def test_fixed_base_is_not_checked_and_heavy_bodies_warn(tmp_path, reference):
    text = URDF_TEXT.replace(
        '<link name="world"/>',
        '<link name="world"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>'
        '<inertia ixx="-1" iyy="0" izz="5" ixy="0" ixz="0" iyz="0"/></inertial></link>',
    )
    heavy = re.sub(r'(<link name="C_left")/>', r'\1><inertial><mass value="654498.47"/><inertia ixx="163.6" iyy="163.6" izz="163.6"/></inertial></link>', text)  # fmt: skip  # noqa: E501
    (tmp_path / "h.urdf").write_text(heavy)
    with pytest.warns(ModelWarning, match=r"body 'C_left' of h.urdf: mass 654498 kg .* above"):
        spec = loaders.load_robot({**FB_URDF, "model": "h.urdf"}, tmp_path)
    assert spec.defaults["body.C_left.mass"] == 654498.47  # read, not refused
    (tmp_path / "w.urdf").write_text(text)  # the base's odd inertia: never used
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same_robot(build({**FB_URDF, "model": "w.urdf"}, tmp_path), reference, ss=(0.4,))


# URDF ranges, Gepetto robot.yaml, 3R spherical joint of massless links --------------


def _no_limits(text):
    return re.sub(r' lower="[^"]*" upper="[^"]*"', "", text)


def test_urdf_joint_without_lower_upper_and_continuous_are_unlimited(tmp_path, reference):
    text = _no_limits(URDF_TEXT)
    assert "lower=" not in text
    (tmp_path / "n.urdf").write_text(text)
    m = build({**FB_URDF, "model": "n.urdf"}, tmp_path)
    assert np.all(np.isinf(m.model.lowerPositionLimit)) and np.all(
        m.model.upperPositionLimit > 1e300
    )
    assert m.linear_limits is None
    same_robot(m, reference, ss=(0.3,))
    cont = text.replace('<joint name="qB" type="revolute">', '<joint name="qB" type="continuous">')
    (tmp_path / "c.urdf").write_text(cont)
    mf = loaders.read_model_file(tmp_path / "c.urdf")
    assert mf.model.nq == 5 and np.all(np.isinf(mf.model.lowerPositionLimit))
    half = URDF_TEXT.replace('lower="-6.3" upper="6.3"', 'upper="1.5"', 1)  # q1: lower unset
    (tmp_path / "h.urdf").write_text(half)
    mf = loaders.read_model_file(tmp_path / "h.urdf")
    assert mf.model.lowerPositionLimit[0] == -np.inf and mf.model.upperPositionLimit[0] == 1.5


def gepetto_five_bar(tmp_path, kind="3d"):
    """The five-bar in Gepetto's form: no limits, closure frames, a robot.yaml.

    3d: frames closedloop3D_1A/B at C (fixed joints), type 3d. 6d: a 3R spherical joint of
    two massless links (x, y, z revolutes) between link2 and the frame closedloop6D_1A,
    whose frame must coincide with closedloop6D_1B on link3 (type 6d). 6d_joints
    (5bar_linkage's form): the closure frames are massless revolutes closedloop1_A/B at C,
    about z, under a 6d closure (their common rotation is an idle motion).
    """
    text = _no_limits(URDF_TEXT)
    if kind == "6d_joints":
        pass
    elif kind == "3d":
        extra = (
            '<link name="closedloop3D_1A"/><joint name="closedloop3D_1A_frame" type="fixed">'
            '<parent link="link2"/><child link="closedloop3D_1A"/><origin xyz="0.25 0 0"/></joint>'
            '<link name="closedloop3D_1B"/><joint name="closedloop3D_1B_frame" type="fixed">'
            '<parent link="link3"/><child link="closedloop3D_1B"/><origin xyz="0.25 0 0"/></joint>'
        )
        pair = "['closedloop3D_1B', 'closedloop3D_1A']"
    else:
        zero = '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'  # noqa: E501
        extra = f'<link name="s1">{zero}</link><link name="s2">{zero}</link><link name="s3"/>'
        for i, (par, ch, ax) in enumerate(
            (("link2", "s1", "1 0 0"), ("s1", "s2", "0 1 0"), ("s2", "s3", "0 0 1"))
        ):  # noqa: E501
            org = ' xyz="0.25 0 0"' if i == 0 else ""
            extra += (
                f'<joint name="sph{i}" type="revolute"><parent link="{par}"/><child link="{ch}"/>'
                f'<origin{org}/><axis xyz="{ax}"/><limit effort="1" velocity="20"/></joint>'
            )
        extra += (
            '<link name="closedloop6D_1A"/><joint name="closedloop6D_1A_frame" type="fixed">'
            '<parent link="s3"/><child link="closedloop6D_1A"/></joint>'
            '<link name="closedloop6D_1B"/><joint name="closedloop6D_1B_frame" type="fixed">'
            '<parent link="link3"/><child link="closedloop6D_1B"/><origin xyz="0.25 0 0"/></joint>'
        )
        pair = "['closedloop6D_1B', 'closedloop6D_1A']"
    if kind == "6d_joints":  # 5bar_linkage's form: the closure frames are revolute joints
        zero = '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'  # noqa: E501
        extra = ""
        for side, par in (("A", "link2"), ("B", "link3")):
            extra += (
                f'<link name="c{side}">{zero}</link><joint name="closedloop1_{side}" '
                f'type="revolute"><parent link="{par}"/><child link="c{side}"/><origin '
                'xyz="0.25 0 0"/><axis xyz="0 0 1"/><limit effort="1" velocity="20"/></joint>'
            )
        pair, kind = "['closedloop1_A', 'closedloop1_B']", "6d"
        d = tmp_path / "g6d_joints"
    else:
        d = tmp_path / f"g{kind}"
    d.mkdir()
    (d / "robot.urdf").write_text(text.replace("</robot>", extra + "</robot>"))
    (d / "robot.yaml").write_text(
        f"closed_loop: [{pair}]\ntype: ['{kind}']\nname_mot: ['q1', 'q2']\n"
    )
    return d


@pytest.mark.parametrize("kind", ["3d", "6d", "6d_joints"])
def test_gepetto_robot_yaml(tmp_path, reference, kind):
    d = gepetto_five_bar(tmp_path, kind)
    (tmp_path / "p").mkdir()
    table = {  # paths relative to the problem's folder (tmp_path / "p")
        "model": f"../g{kind}/robot.urdf",
        "closures": f"../g{kind}/robot.yaml",
        "reference": REF,
        "task": XY,
    }
    spec = loaders.load_robot(table, tmp_path / "p")
    assert spec.actuator_names == ("q1", "q2")  # name_mot
    m = spec.build(spec.defaults)
    rows = [(c.axes, c.rot_axes) for c in m.closures]
    assert (
        rows
        == {
            "3d": [(("x", "y"), ())],
            "6d": [(("x", "y"), ("x", "y", "z"))],
            "6d_joints": [(("x", "y"), ("z",))],  # the closing pair's free rotation: idle
        }[kind]
    )
    assert m.n_idle == (1 if kind == "6d_joints" else 0)
    same_robot(m, reference)
    assert d.exists()


def test_robot_yaml_misuse(tmp_path):
    d = gepetto_five_bar(tmp_path, "3d")
    base = {"model": "robot.urdf", "closures": "robot.yaml", "reference": REF, "task": XY}
    for text, match in [
        ("closed_loop: [['closedloop3D_1B', 'nowhere']]\n", r"closed_loop\[0\]: no frame 'nowhere'"),  # noqa: E501
        ("closed_loop: [['a']]\n", r"closed_loop of robot.yaml must be a non-empty list"),
        ("closed_loop: [['closedloop3D_1B', 'closedloop3D_1A']]\ntype: ['2d']\n", r"'2d'.*not 3d or 6d"),  # noqa: E501
        ("closed_loop: [['a', 'b']]\njoint_name: ['x']\njoint_type: ['SPHERICAL']\n", r"joint_name.*robot.locked"),  # noqa: E501
        ("closed_loop: [[\n", r"robot.yaml is not a YAML file"),
        ("closed_loop: " + "[" * 100_000 + "]" * 100_000, r"not a YAML file \(nested too deep"),
    ]:  # fmt: skip
        (d / "robot.yaml").write_text(text)
        with pytest.raises(ModelError, match=match):
            loaders.load_robot(base, d)
    with pytest.raises(ModelError, match=r"robot.closures: no file"):
        loaders.load_robot({**base, "closures": "none.yaml"}, d)


def test_locked_joint_is_as_if_fixed(tmp_path, reference):
    """A serial wrist on C_left: locked at its reference value, the task frame it carries
    sits where the fixed joint would put it, and the robot is the five-bar (unlocked,
    the wrist is the mechanism's one idle motion)."""
    wrist = (
        '<link name="tool"><inertial><mass value="0.2"/><inertia ixx="1e-4" iyy="1e-4" '
        'izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="wrist" type="revolute"><parent link="C_left"/><child link="tool"/>'
        '<axis xyz="0 0 1"/></joint><link name="tip"/><joint name="tip_fixed" type="fixed">'
        '<parent link="tool"/><child link="tip"/><origin xyz="0.05 0 0"/></joint>'
    )
    (tmp_path / "w.urdf").write_text(URDF_TEXT.replace("</robot>", wrist + "</robot>"))
    table = {**FB_URDF, "model": "w.urdf", "locked": ["wrist"]}
    free = build({**table, "locked": []}, tmp_path)  # unlocked: an idle motion
    assert free.n_idle == 1 and free.idle.joints == ("wrist",)
    m = build({**table, "reference": {**REF, "wrist": 0.7}}, tmp_path)
    assert "wrist" not in list(m.model.names) and m.model.nv == 4
    # efforts differ from the reference by the tool's mass only: check the kinematics
    # exactly and the tool frame's pose
    st = motion_state(m, LINE(0.3), LINE.tangent(0.3), 0 * LINE.tangent(0.3))
    data = m.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(m.model, data, st.q)
    c = data.oMf[m.model.getFrameId("C_left")]
    tip = data.oMf[m.model.getFrameId("tip")].translation
    expect = c.translation + c.rotation @ np.array([0.05 * np.cos(0.7), 0.05 * np.sin(0.7), 0])
    np.testing.assert_allclose(tip, expect, atol=1e-12)
    light = build({**table, "body": {"tool": {"mass": 0.0, "inertia": [0] * 6}}}, tmp_path)
    same_robot(light, reference, ss=(0.3,))
    for bad, match in [
        (["q1"], r"robot.locked: joint q1 is also in robot.actuated"),
        (["nope"], r"robot.locked: no joint 'nope'"),
        ("wrist", r"robot.locked must be a list"),
    ]:
        with pytest.raises(ModelError, match=match):
            loaders.load_robot({**table, "locked": bad}, tmp_path)


# MJCF: site form, compiler options, default classes, keyframes (MuJoCo as reference) --


def test_site_form_connect_is_the_body_form(tmp_path, reference):
    text = MJCF_TEXT.replace(
        '<connect name="C" body1="link2" body2="link3" anchor="0.25 0 0"/>',
        '<connect name="C" site1="C_left" site2="C_right"/>',
    )
    assert "site1" in text
    (tmp_path / "s.xml").write_text(text)
    m = build({"model": "s.xml", "task": XY}, tmp_path)
    same_robot(m, reference)
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "s.xml"))  # MuJoCo reads it too
    assert mj.neq == 1


WELD_SITES = """<mujoco><compiler angle="radian"/><worldbody>
<body name="a"><joint name="j1" axis="0 0 1"/><inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/>
 <site name="sa" pos="1 0 0"/></body>
<body name="b"><joint name="j2" axis="0 0 1"/><inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/>
 <body name="b2" pos="1 0 0"><joint name="j3" axis="0 0 1"/>
  <inertial pos="0.1 0 0" mass="0.2" diaginertia="0.001 0.001 0.001"/>
  <site name="sb" pos="0 0 0" quat="{qb}"/></body></body></worldbody>
<equality><weld name="W" site1="sa" site2="sb"/></equality>
<actuator><motor joint="j1"/></actuator></mujoco>"""  # noqa: E501


def test_site_form_weld_closes_the_sites_frames(tmp_path):
    """sa (on a) and sb (on b2, turned 0.4 rad about z) coincide as frames: j1 = j2 for
    the origins and j1 = j2 + j3 + 0.4 for the axes, so j3 = -0.4; MuJoCo agrees."""
    qb = [np.cos(0.2), 0, 0, np.sin(0.2)]
    (tmp_path / "w.xml").write_text(WELD_SITES.format(qb=" ".join(repr(float(v)) for v in qb)))
    m = build({"model": "w.xml", "task": {"th": {"frame": "sa", "kind": "rz"}}}, tmp_path)
    q = m.seed
    assert np.max(np.abs(m.evaluate(q).closure)) < 1e-10
    assert abs(q[2] + 0.4) < 1e-9 and abs(q[0] - q[1]) < 1e-9
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "w.xml"))
    d = mujoco.MjData(mj)
    for qq, holds in ((q, True), (q + [0, 0, 0.1], False)):
        d.qpos[:] = qq
        mujoco.mj_forward(mj, d)
        assert (np.max(np.abs(d.efc_pos[: d.nefc])) < 1e-9) == holds  # MuJoCo's weld


OPTIONS = """<mujoco>
<compiler angle="{angle}" inertiafromgeom="false" autolimits="{auto}" eulerseq="zyx"/>
<default><joint axis="0 0 1" damping="0.1"/>
 <default class="lim"><joint range="{r0} {r1}" {limited}/></default></default>
<worldbody>
<body name="l1" euler="{e} 0 0" childclass="lim"><joint name="j1"/>
 <inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/>
 <geom type="capsule" fromto="0 0 0 1 0 0" size="0.05"/>
 <body name="l2" pos="1 0 0"><joint name="j2" class="main"/>
  <inertial pos="0.5 0 0" mass="0.5" diaginertia="0.005 0.05 0.05"/>
  <site name="tip" pos="1 0 0"/></body></body>
<body name="l3" pos="1.2 0 0"><joint name="j3" class="lim" ref="{ref}"/>
 <inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.1 0.1"/><site name="tip3" pos="0.8 0 0"/></body>
</worldbody>
<equality><connect name="C" site1="tip" site2="tip3"/></equality>
<keyframe><key name="home" qpos="0.1 0.2 0.3"/></keyframe>
</mujoco>"""  # noqa: E501


@pytest.mark.parametrize(
    ("angle", "scale", "auto", "limited"),
    [("degree", np.pi / 180, "true", ""), ("radian", 1.0, "false", 'limited="true"')],
)
def test_compiler_defaults_and_keyframe_as_mujoco_reads_them(tmp_path, angle, scale, auto, limited):
    r0, r1, e, ref = (-60, 60, 30, 10) if angle == "degree" else (-1.0, 1.0, 0.5, 0.2)
    text = OPTIONS.format(angle=angle, auto=auto, limited=limited, r0=r0, r1=r1, e=e, ref=ref)
    (tmp_path / "o.xml").write_text(text)
    mf = loaders.read_model_file(tmp_path / "o.xml")  # inertiafromgeom="false" reads
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "o.xml"))
    model = mf.model
    for j in range(mj.njnt):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j)
        iq = model.joints[model.getJointId(name)].idx_q
        lo, up = mj.jnt_range[j] if mj.jnt_limited[j] else (-np.inf, np.inf)
        assert (model.lowerPositionLimit[iq], model.upperPositionLimit[iq]) == pytest.approx(
            (lo, up)
        )
        assert mf.qpos0[iq] == pytest.approx(mj.qpos0[mj.jnt_qposadr[j]], abs=1e-12)
        assert mf.keyframe[iq] == pytest.approx(mj.key_qpos[0][mj.jnt_qposadr[j]])
    for b in ("l1", "l2", "l3"):
        i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b)
        fr = model.frames[model.getFrameId(b)]
        assert model.inertias[fr.parentJoint].mass == pytest.approx(mj.body_mass[i])
    # frame positions at the keyframe: MuJoCo's site positions
    data = mujoco.MjData(mj)
    data.qpos[:] = mj.key_qpos[0]
    mujoco.mj_kinematics(mj, data)
    import pinocchio as pin

    pd = model.createData()
    pin.framesForwardKinematics(model, pd, mf.keyframe)
    for s in ("tip", "tip3"):
        i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s)
        np.testing.assert_allclose(
            pd.oMf[model.getFrameId(s)].translation, data.site_xpos[i], atol=1e-12
        )  # noqa: E501
    spec = loaders.load_robot(
        {"model": "o.xml", "actuated": ["j1"], "task": {"x": {"frame": "tip", "kind": "y"}}},
        tmp_path,
    )
    m = spec.build(spec.defaults)
    np.testing.assert_allclose(m.assembly_start, mf.keyframe)  # the keyframe starts it


def test_compiler_options_refused_with_the_fix(tmp_path):
    base = OPTIONS.format(angle="radian", auto="false", limited="", r0=-1, r1=1, e=0, ref=0)
    (tmp_path / "a.xml").write_text(base)
    with pytest.raises(ModelError, match=r"range but no limited.*autolimits"):
        loaders.read_model_file(tmp_path / "a.xml")
    (tmp_path / "b.xml").write_text(
        base.replace('inertiafromgeom="false"', 'inertiafromgeom="true"').replace(
            'autolimits="false"', ""
        )
    )  # noqa: E501
    with pytest.raises(ModelError, match=r'inertiafromgeom="auto"'):
        loaders.read_model_file(tmp_path / "b.xml")
    (tmp_path / "c.xml").write_text(
        base.replace('class="main"', 'class="nope"').replace('autolimits="false"', "")
    )  # noqa: E501
    with pytest.raises(ModelError, match=r"class 'nope'.*not defined"):
        loaders.read_model_file(tmp_path / "c.xml")


def test_unassembled_file_pose_is_assembled(tmp_path, reference):
    """All refs 0 (C apart), no reference: the assembly moves every joint (min-norm)."""
    text = re.sub(r' ref="[^"]*"', "", MJCF_TEXT)
    (tmp_path / "u.xml").write_text(text)
    m = build({"model": "u.xml", "task": XY}, tmp_path)
    assert np.max(np.abs(m.evaluate(m.seed).closure)) < 1e-9
    np.testing.assert_allclose(m.assembly_start, 0.0)


# safe reading, bad content: one-line ModelError naming file, element, fix -----------


def test_special_and_huge_files_are_refused_before_reading(tmp_path):
    (tmp_path / "z.xml").symlink_to("/dev/zero")
    (tmp_path / "u.urdf").symlink_to("/dev/urandom")
    os.mkfifo(tmp_path / "f.xml")
    (tmp_path / "d.xml").mkdir()
    with open(tmp_path / "big.xml", "wb") as f:
        f.truncate(MAX_MODEL_BYTES + 1)  # sparse: no disk used
    for name, match in [
        ("z.xml", r"'/dev/zero' \(via the symlink .*\) is a device"),
        ("u.urdf", r"is a device"),
        ("f.xml", r"is a FIFO"),
        ("d.xml", r"is a directory"),
        ("big.xml", r"52,428,801 bytes, more than 52,428,800"),
    ]:
        with pytest.raises(ModelError, match=match):
            loaders.load_robot({"model": name, "task": XY}, tmp_path)
    with pytest.raises(ModelError, match=r"use an MJCF"):
        loaders.load_robot({"model": "/dev/zero", "task": XY}, tmp_path)
    n = 200_000  # nesting that would overflow the recursion of any tree walk
    (tmp_path / "deep.xml").write_text(
        "<mujoco><worldbody>" + "<body>" * n + "</body>" * n + "</worldbody></mujoco>"
    )  # noqa: E501
    with pytest.raises(ModelError, match=r"deep.xml nests elements deeper than 500 levels"):
        loaders.load_robot({"model": "deep.xml", "task": XY}, tmp_path)
    (tmp_path / "robot.yaml").symlink_to("/dev/zero")
    with pytest.raises(ModelError, match=r"robot.closures: .* is a device"):
        loaders.load_robot(
            {**FB_URDF, "model": str(MODELS / "five_bar.urdf"), "closures": "robot.yaml"}, tmp_path
        )  # noqa: E501


@pytest.mark.parametrize(
    ("file", "old", "new", "match"),
    [
        (
            "five_bar.xml",
            'body2="link3"',
            'body2="link9"',
            r"names body2='link9', which is no body",
        ),
        ("five_bar.xml", 'body1="link2" ', "", r"<connect 'C'> of m.xml names no body"),
        (
            "five_bar.xml",
            '<equality><connect name="C" body1="link2" body2="link3" anchor="0.25 0 0"/></equality>',  # noqa: E501
            "",
            r"has no loop closure",
        ),  # noqa: E501
        (
            "five_bar.xml",
            'ref="1.771946773592066"',
            'ref="nan"',
            r"ref of <joint 'q1'> in m.xml must be finite",
        ),
        (
            "five_bar.xml",
            'diaginertia="2e-08 0.02 0.02"',
            'diaginertia="a b c"',
            r"diaginertia of link1 is not a list",
        ),  # noqa: E501
        (
            "five_bar.urdf",
            '<mass value="2.81"/>',
            '<mass value="abc"/>',
            r"value of the <mass> of link 'link1' is not a list of numbers",
        ),  # noqa: E501
        (
            "five_bar.urdf",
            '<parent link="link1"/>',
            '<parent link="nolink"/>',
            r"Pinocchio cannot read m.urdf",
        ),  # noqa: E501
    ],
)
def test_bad_model_content_is_a_model_error(tmp_path, capfd, file, old, new, match):
    text = (MODELS / file).read_text()
    assert old in text
    suffix = Path(file).suffix
    (tmp_path / f"m{suffix}").write_text(text.replace(old, new))
    table = {"model": f"m{suffix}", "task": XY}
    if suffix == ".urdf":
        table = {**FB_URDF, "model": "m.urdf"}
    capfd.readouterr()
    with pytest.raises(ModelError, match=match) as e:
        loaders.load_robot(table, tmp_path)
    assert "\n" not in str(e.value)
    assert capfd.readouterr().err == ""  # no C++ parser line before the message


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"reference": {**REF, "q1": float("nan")}}, r"robot.reference.q1 must be a finite number"),
        ({"closures": [{"frame_a": "C_left", "frame_b": "C_right", "axes": []}]}, r"no row"),
    ],
)
def test_bad_table_values_are_model_errors(change, match):
    with pytest.raises(ModelError, match=match):
        loaders.load_robot({**FB_URDF, **change}, MODELS)


def test_cli_refuses_impossible_inertia_and_checks_the_end_as_plan(tmp_path, capsys):
    from crossing.cli import main

    p = Path(__file__).resolve().parents[1] / "problems" / "five_bar_mjcf.toml"
    args = ["check", str(p), "--set", "robot.body.link1.inertia=[1,1,100,0,0,0]"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "link1" in err and "triangle inequality" in err, err
    assert (
        main(["check", str(p), "--set", "robot.body.link1.inertia=[2e-8,0.02,0.02,-1e-9,0,0]"]) == 0
    )  # noqa: E501
    out = capsys.readouterr().out
    assert re.search(r"^assembly +assembled \(residual .*; assembly mode: Type 2", out, re.M), out
    # an end that plan refuses from the seed: check refuses it with plan's message
    assert main(["check", str(p), "--set", "path.end=[0.0,0.6]"]) == 2
    err_check = capsys.readouterr().err.strip()
    assert (
        main(["plan", str(p), "--set", "path.end=[0.0,0.6]", "--out", str(tmp_path / "o.csv")]) == 2
    )  # noqa: E501
    err_plan = capsys.readouterr().err.strip()
    assert err_check.startswith("crossing: error: path.end: ") and err_check == err_plan


def test_problem_with_robot_yaml_and_a_record_naming_a_special_file(tmp_path, monkeypatch):
    """The yaml path is relative to the TOML and absolute in the problem's data (what a
    record holds); a record naming a FIFO as its model is refused before reading it."""
    import crossing

    d = gepetto_five_bar(tmp_path, "3d")
    text = (Path(__file__).resolve().parents[1] / "problems" / "five_bar_mjcf.toml").read_text()
    text = re.sub(
        r'model = "[^"]*"',
        'model = "g3d/robot.urdf"\nclosures = "g3d/robot.yaml"\n'
        "reference = { q1 = 1.77, qB = -1.75, q2 = 1.37, qD = 1.75 }",
        text,
    )
    (tmp_path / "p.toml").write_text(text)
    monkeypatch.chdir(d)  # another folder: paths are the TOML's
    problem = crossing.load_problem(str(tmp_path / "p.toml"))
    data = crossing.record.jsonable(problem.data)
    assert data["robot"]["closures"] == str(d / "robot.yaml")
    assert crossing.load_problem(data).robot_spec().actuator_names == ("q1", "q2")
    os.mkfifo(tmp_path / "fifo.urdf")
    data["robot"]["model"] = str(tmp_path / "fifo.urdf")
    with pytest.raises(ModelError, match=r"fifo.urdf' is a FIFO"):
        crossing.load_problem(data)


def test_locked_mjcf_wrist_keeps_the_connect(tmp_path, reference):
    """A massless wrist (mass 0, zero inertia) on link2 of the MJCF five-bar, locked: the
    connect's frames survive the reduction and the robot is the five-bar."""
    wrist = (
        '<site name="C_left" pos="0.25 0 0"/><body name="tool" pos="0.25 0 0"><joint '
        'name="wrist" type="hinge" axis="0 0 1"/><inertial pos="0.05 0 0" mass="0" '
        'diaginertia="0 0 0"/><site name="tip" pos="0.05 0 0"/></body></body></body>'
    )
    old = '<site name="C_left" pos="0.25 0 0"/></body></body>'
    assert old in MJCF_TEXT
    (tmp_path / "w.xml").write_text(MJCF_TEXT.replace(old, wrist))
    m = build({"model": "w.xml", "task": XY, "locked": ["wrist"]}, tmp_path)
    assert m.model.nq == 4 and [c.name for c in m.closures] == ["C"]
    same_robot(m, reference)


def test_weld_relpose_is_body2_in_body1(tmp_path):
    """relpose (1 0 0, turned -0.4 rad about z): b2 sits at a's x = 1 with j2 + j3 - j1 =
    -0.4, so j1 = j2 and j3 = -0.4; MuJoCo's weld holds there and not elsewhere."""
    qz = " ".join(repr(float(v)) for v in (np.cos(-0.2), 0, 0, np.sin(-0.2)))
    text = WELD_SITES.format(qb="1 0 0 0").replace(
        '<weld name="W" site1="sa" site2="sb"/>',
        f'<weld name="W" body1="a" body2="b2" relpose="1 0 0 {qz}"/>',
    )
    (tmp_path / "r.xml").write_text(text)
    m = build({"model": "r.xml", "task": {"th": {"frame": "sa", "kind": "rz"}}}, tmp_path)
    q = m.seed
    assert abs(q[2] + 0.4) < 1e-9 and abs(q[0] - q[1]) < 1e-9
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "r.xml"))
    d = mujoco.MjData(mj)
    for qq, holds in ((q, True), (q + [0, 0, 0.1], False)):
        d.qpos[:] = qq
        mujoco.mj_forward(mj, d)
        assert (np.max(np.abs(d.efc_pos[: d.nefc])) < 1e-9) == holds


@pytest.mark.parametrize("name", ["five_bar.xml", "three_rrr.xml"])
def test_shipped_mjcf_inertias_and_ranges_are_mujocos(name):
    """What Pinocchio holds after crossing's read equals what MuJoCo compiles: each moving
    body's mass, COM and principal moments, each joint's range and qpos0."""
    mf = loaders.read_model_file(MODELS / name)
    mj = mujoco.MjModel.from_xml_path(str(MODELS / name))
    model = mf.model
    for i in range(1, mj.nbody):
        b = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, i)
        jid = model.frames[model.getFrameId(b)].parentJoint
        inertia = model.inertias[jid]  # one body per joint in these files
        assert inertia.mass == pytest.approx(mj.body_mass[i], rel=1e-12)
        np.testing.assert_allclose(inertia.lever, mj.body_ipos[i], atol=1e-12)
        np.testing.assert_allclose(
            np.sort(np.linalg.eigvalsh(inertia.inertia)), np.sort(mj.body_inertia[i]), rtol=1e-9
        )
    for j in range(mj.njnt):
        jn = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j)
        iq = model.joints[model.getJointId(jn)].idx_q
        lo, up = mj.jnt_range[j] if mj.jnt_limited[j] else (-np.inf, np.inf)
        assert model.lowerPositionLimit[iq] == pytest.approx(lo)
        assert model.upperPositionLimit[iq] == pytest.approx(up)
        assert mf.qpos0[iq] == pytest.approx(mj.qpos0[mj.jnt_qposadr[j]], abs=1e-14)


def test_with_values_refuses_an_unreachable_start_as_load_problem():
    """A sweep's fast path checks a model file's path.start from the seed too."""
    import crossing

    problem = crossing.load_problem("three_rrr_line")
    bad = {"path.start": [0.0, 1.0, 0.0]}
    with pytest.raises(ModelError) as slow:
        crossing.load_problem(problem.data, bad)
    with pytest.raises(ModelError) as fast:
        problem.with_values(bad)
    assert str(fast.value) == str(slow.value) and "not reachable from the seed" in str(fast.value)
    assert problem.with_values({"path.start": [0.02, 0.01, -0.4]}).path_start[2] == -0.4


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        (['robot.model="/dev/zero"'], r"robot.model: zero: use an MJCF"),
        (['robot.model="zero.urdf"'], r"is a device; name a regular"),
        (['robot.model="abc.urdf"'], r"value of the <mass> of link 'link1' is not a list"),
        (
            ["robot.reference={q1=nan,qB=-1.75,q2=1.37,qD=1.75}"],
            r"robot.reference.q1 must be a finite number",
        ),
        (['robot.closures=[{frame_a="C_left",frame_b="C_right",axes=[]}]'], r"no row"),
    ],
)
def test_cli_bad_model_input_is_one_line_exit_2(tmp_path, capfd, sets, match):
    from crossing.cli import main

    problems = Path(__file__).resolve().parents[1] / "problems"
    text = (problems / "five_bar_urdf.toml").read_text()
    (tmp_path / "p.toml").write_text(text.replace("../robots/models/", str(MODELS) + "/"))
    (tmp_path / "zero.urdf").symlink_to("/dev/zero")
    (tmp_path / "abc.urdf").write_text(
        URDF_TEXT.replace('<mass value="2.81"/>', '<mass value="abc"/>', 1)
    )  # noqa: E501
    args = ["check", str(tmp_path / "p.toml")]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err


ORIENTED = """<mujoco><compiler angle="{angle}" {seq}/><worldbody>
<body name="a" pos="0.1 0.2 0.3" {o}><joint name="j" axis="0 1 0"/>
 <inertial pos="0.1 0 0" mass="1" diaginertia="0.1 0.2 0.25" {o}/>
 <site name="s" pos="1 0.5 0.2" {o}/>
 <body name="b" pos="0.3 0 0" {o}><joint name="j2" axis="1 0 0"/>
  <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><site name="t" pos="0.2 0.1 0"/></body>
</body></worldbody><equality><connect body1="b" body2="a" anchor="0 0 0"/></equality></mujoco>"""


@pytest.mark.parametrize(
    ("angle", "seq", "orient"),
    [
        ("radian", "", 'euler="0.3 -0.5 0.9"'),
        ("degree", 'eulerseq="zyx"', 'euler="30 -50 90"'),
        ("radian", 'eulerseq="XYZ"', 'euler="0.3 -0.5 0.9"'),  # fixed axes
        ("degree", 'eulerseq="ZXZ"', 'euler="30 -50 90"'),
        ("degree", 'eulerseq="xYz"', 'euler="30 -50 90"'),  # mixed
        ("radian", "", 'axisangle="1 2 3 0.7"'),  # a non-unit axis
        ("degree", "", 'axisangle="1 2 3 40"'),
        ("radian", "", 'xyaxes="1 1 0 -1 1 0.5"'),
        ("radian", "", 'zaxis="1 2 3"'),
    ],
)
def test_orientations_place_frames_and_inertias_as_mujoco(tmp_path, angle, seq, orient):
    import pinocchio as pin

    o_inertial = orient if "euler" in orient or "axisangle" in orient else ""
    text = ORIENTED.format(angle=angle, seq=seq, o=orient).replace(
        f'diaginertia="0.1 0.2 0.25" {orient}', f'diaginertia="0.1 0.2 0.25" {o_inertial}'
    )
    (tmp_path / "o.xml").write_text(text)
    mf = loaders.read_model_file(tmp_path / "o.xml")
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "o.xml"))
    q = np.array([0.4, -0.2])
    model, data = mf.model, mf.model.createData()
    pin.framesForwardKinematics(model, data, q)
    d = mujoco.MjData(mj)
    d.qpos[:] = q
    mujoco.mj_kinematics(mj, d)
    for i, s in enumerate(("s", "t")):
        pose = data.oMf[model.getFrameId(s)]
        np.testing.assert_allclose(pose.translation, d.site_xpos[i], atol=1e-12)
        np.testing.assert_allclose(pose.rotation, d.site_xmat[i].reshape(3, 3), atol=1e-12)
    ia = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "a")
    Iw_mj = d.ximat[ia].reshape(3, 3) @ np.diag(mj.body_inertia[ia]) @ d.ximat[ia].reshape(3, 3).T
    Y = data.oMi[model.getJointId("j")]
    Iw_pin = Y.rotation @ model.inertias[model.getJointId("j")].inertia @ Y.rotation.T
    np.testing.assert_allclose(Iw_pin, Iw_mj, atol=1e-12)  # the inertia, in world axes


def test_assembly_from_the_start_and_its_refusal(tmp_path):
    """An unassembled reference is assembled (every joint moved, reported); closure sites
    that no configuration brings together are refused naming the start."""
    m = build({"model": "five_bar.xml", "task": XY, "reference": {"q1": np.pi, "q2": 0.0}}, MODELS)
    assert m.assembly.moved == "all" and m.assembly.residual < 1e-9
    assert np.max(np.abs(m.evaluate(m.seed).closure)) < 1e-9
    far = MJCF_TEXT.replace(
        '<site name="C_right" pos="0.25 0 0"/>', '<site name="C_right" pos="3 0 0"/>'
    )  # noqa: E501
    far = far.replace(
        '<connect name="C" body1="link2" body2="link3" anchor="0.25 0 0"/>',
        '<connect name="C" site1="C_left" site2="C_right"/>',
    )
    (tmp_path / "far.xml").write_text(far)
    with pytest.raises(ModelError, match=r"does not assemble.*best residual.*\(start: the file's"):
        loaders.load_robot({"model": "far.xml", "task": XY}, tmp_path)
