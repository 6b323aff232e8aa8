"""Model-file robots (crossing.loaders): MJCF quirks, URDF + closures, specs, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from crossing import loaders
from crossing.analysis import analyse_crossing
from crossing.dynamics import efforts
from crossing.errors import ModelError, ProblemError, UnreachablePoseError
from crossing.kinematics import motion_state, solve_pose
from crossing.path import LinePath
from robots.five_bar import SPEC as FIVE_BAR

MODELS = Path(__file__).resolve().parents[1] / "robots" / "models"
XY = {"x": {"frame": "C_left", "kind": "x"}, "y": {"frame": "C_left", "kind": "y"}}
FB_MJCF = {"model": "five_bar.xml", "task": XY}
FB_URDF = {
    "model": "five_bar.urdf",
    "actuated": ["q1", "q2"],
    "reference": {"q1": 1.77, "qB": -1.75, "q2": 1.37, "qD": 1.75},
    "closures": [{"frame_a": "C_left", "frame_b": "C_right"}],
    "task": XY,
}
RRR = {
    "model": "three_rrr.xml",
    "task": {k: {"frame": "centre", "kind": k if k != "phi" else "rz"} for k in ("x", "y", "phi")},
}
LINE = LinePath(np.array([0.1, 0.345]), np.array([-0.1, 0.145]))  # five_bar_thesis
RRR_LINE = LinePath(np.array([0.03, 0.02, -0.45]), np.array([-0.03, -0.02, -1.0]))


def build(table, base=MODELS):
    spec = loaders.load_robot(table, base)
    return spec.build(spec.defaults)


@pytest.fixture(scope="module")
def builtin():
    return FIVE_BAR.build(FIVE_BAR.defaults)


@pytest.fixture(scope="module")
def fb_mjcf():
    return build(FB_MJCF)


@pytest.fixture(scope="module")
def fb_urdf():
    return build(FB_URDF)


@pytest.fixture(scope="module")
def rrr():
    return build(RRR)


def states(mech, path, ss):
    out, q = [], None
    for s in ss:
        st = motion_state(mech, path(s), path.tangent(s) * 0.7, path.tangent(s) * -0.3, q)
        q = st.q
        out.append(st)
    return out


# the five-bar three ways -----------------------------------------------------------


def test_five_bar_mjcf_matches_builtin(builtin, fb_mjcf):
    """Same tree numbering, so the same q; same crossing analysis and efforts (1e-9)."""
    assert fb_mjcf.actuator_names == ["q1", "q2"]  # from the file's <actuator>s
    a, b = analyse_crossing(builtin, LINE, 1.0), analyse_crossing(fb_mjcf, LINE, 1.0)
    assert abs(a.s_star - b.s_star) < 1e-9
    assert abs(a.s_dd - b.s_dd) < 1e-9
    np.testing.assert_allclose(b.t_s, a.t_s, atol=1e-9)
    np.testing.assert_allclose(b.kin.q, a.kin.q, atol=1e-9)
    ss = [0.05, 0.3, 0.45, 0.7, 0.95]  # away from the crossing at s ~ 0.5
    for sa, sb in zip(states(builtin, LINE, ss), states(fb_mjcf, LINE, ss), strict=True):
        np.testing.assert_allclose(sb.q, sa.q, atol=1e-10)
        np.testing.assert_allclose(efforts(fb_mjcf, sb).tau, efforts(builtin, sa).tau, atol=1e-9)


def test_five_bar_urdf_agrees_with_mjcf(fb_mjcf, fb_urdf):
    # the z row of the default xyz closure is dropped by rank
    assert [c.axes for c in fb_urdf.closures] == [("x", "y")]
    a, b = analyse_crossing(fb_mjcf, LINE, 1.0), analyse_crossing(fb_urdf, LINE, 1.0)
    assert abs(a.s_star - b.s_star) < 1e-9 and abs(a.s_dd - b.s_dd) < 1e-9
    ss = [0.1, 0.4, 0.8]
    for sa, sb in zip(states(fb_mjcf, LINE, ss), states(fb_urdf, LINE, ss), strict=True):
        np.testing.assert_allclose(sb.q, sa.q, atol=1e-10)
        np.testing.assert_allclose(efforts(fb_urdf, sb).tau, efforts(fb_mjcf, sa).tau, atol=1e-9)


def test_body_override_matches_builtin_parameter(builtin):
    spec = loaders.load_robot({**FB_MJCF, "body": {"link1": {"mass": 3.5}}}, MODELS)
    assert spec.defaults["body.link1.mass"] == 3.5
    m = spec.build(spec.defaults)
    ref = FIVE_BAR.build(FIVE_BAR.params({"m1": 3.5}))
    flat = spec.build({**spec.defaults, "body.link1.mass": 2.81})  # flat keys, as --set
    st_m, st_r, st_f = (states(x, LINE, [0.3])[0] for x in (m, ref, flat))
    np.testing.assert_allclose(efforts(m, st_m).tau, efforts(ref, st_r).tau, atol=1e-9)
    np.testing.assert_allclose(
        efforts(flat, st_f).tau, efforts(builtin, states(builtin, LINE, [0.3])[0]).tau, atol=1e-9
    )
    assert not np.allclose(efforts(m, st_m).tau, efforts(flat, st_f).tau)


def test_lagrange_inverse_dynamics_of_three_rrr(rrr):
    """Efforts of the model-file 3-RRR against Lagrange's equations by finite differences
    of the model's kinetic and potential energies, mapped to the actuators by virtual
    work through a finite-difference forward kinematics (no RNEA, no closure Jacobian)."""
    m, d = rrr.model, rrr.model.createData()

    def T(q, v):
        return pin.computeKineticEnergy(m, d, q, v)

    def V(q):
        return pin.computePotentialEnergy(m, d, q)

    def dT_dv(q, v, h=1e-6):
        return np.array([(T(q, v + h * e) - T(q, v - h * e)) / (2 * h) for e in np.eye(m.nv)])

    def tree_tau(q, v, a, h=1e-5):
        qt = [q + v * t + 0.5 * a * t * t for t in (-h, h)]
        vt = [v + a * t for t in (-h, h)]
        ddt = (dT_dv(qt[1], vt[1]) - dT_dv(qt[0], vt[0])) / (2 * h)
        e = np.eye(m.nv) * 1e-6
        dTq = np.array([(T(q + ei, v) - T(q - ei, v)) / 2e-6 for ei in e])
        dVq = np.array([(V(q + ei) - V(q - ei)) / 2e-6 for ei in e])
        return ddt - dTq + dVq

    act = rrr.actuated_indices

    def fk(qa, q_guess):  # passive joints for given actuated angles: Newton on the closure
        q = q_guess.copy()
        q[act] = qa
        pas = [i for i in range(m.nv) if i not in act]
        for _ in range(30):
            k = rrr.evaluate(q)
            J = np.vstack([k.closure_jacobian])
            q[pas] -= np.linalg.lstsq(J[:, pas], k.closure, rcond=None)[0]
        return q

    for s in (0.1, 0.85):
        st = states(rrr, RRR_LINE, [s])[0]
        G = np.array(
            [
                (fk(st.q[act] + h, st.q) - fk(st.q[act] - h, st.q)) / 2e-6
                for h in np.eye(len(act)) * 1e-6
            ]
        ).T
        ref = G.T @ tree_tau(st.q, st.qd, st.qdd)
        tau = efforts(rrr, st).tau
        np.testing.assert_allclose(tau, ref, rtol=1e-5, atol=1e-5 * np.max(np.abs(ref)))
        assert np.max(np.abs(tau)) > 0.1  # gravity in the plane: real loads


# MJCF quirks of Pinocchio 4.1, one model file each ------------------------------------

CHAIN = """<mujoco><compiler angle="radian"/>{option}<worldbody>{wsite}
<body name="root" pos="{pos}" quat="{quat}"><site name="root_site" pos="0.1 0 0"/>
 <body name="l1" pos="0.3 0 0"><joint name="j1" type="hinge" axis="0 0 1"{rng}/>{inertial}
  <site name="tip" pos="0.5 0 0"/></body></body>{second}
</worldbody></mujoco>"""
INERTIAL = '<inertial pos="0.25 0 0" mass="1" diaginertia="1e-4 0.02 0.02"/>'
SECOND = """<body name="r2" pos="1 1 0"><joint name="j2" type="hinge" axis="0 0 1"/>
 <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><site name="tip2" pos="0 0.5 0"/></body>"""


_CHAIN_DEFAULTS = dict(
    option="", wsite="", pos="0 0 0", quat="1 0 0 0", rng="", inertial=INERTIAL, second=""
)


def chain_file(tmp_path, **kw):
    fmt = {**_CHAIN_DEFAULTS, **kw}
    p = tmp_path / "chain.xml"
    p.write_text(CHAIN.format(**fmt))
    return p


def frame_pos(mf, name, q=None):
    m = mf.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, np.zeros(m.nq) if q is None else q)
    return d.oMf[m.getFrameId(name)].translation


def test_second_root_chain_is_kept(tmp_path):
    p = chain_file(tmp_path, second=SECOND)
    assert pin.buildModelAndConstraintsFromMJCF(str(p))[0].nq == 1  # the quirk itself
    mf = loaders.read_model_file(p)
    assert list(mf.model.names)[1:] == ["j1", "j2"]
    np.testing.assert_allclose(frame_pos(mf, "tip2"), [1, 1.5, 0], atol=1e-15)


def test_root_pos_quat_and_sites_are_honoured(tmp_path):
    c = np.cos(np.pi / 4)
    p = chain_file(tmp_path, pos="1 2 0", quat=f"{c} 0 0 {c}", wsite='<site name="w" pos="0 3 0"/>')
    mf = loaders.read_model_file(p)
    # root rotated 90 deg about z at (1, 2): l1 at (1, 2.3), tip at (1, 2.8)
    np.testing.assert_allclose(frame_pos(mf, "tip"), [1, 2.8, 0], atol=1e-12)
    np.testing.assert_allclose(frame_pos(mf, "root_site"), [1, 2.1, 0], atol=1e-12)
    np.testing.assert_allclose(frame_pos(mf, "w"), [0, 3, 0], atol=1e-12)
    np.testing.assert_allclose(
        frame_pos(mf, "tip", np.array([np.pi / 2])), [0.5, 2.3, 0], atol=1e-12
    )


def test_gravity_is_read_and_overridable(tmp_path):
    p = chain_file(tmp_path, option='<option gravity="0 -9.81 0"/>')
    assert loaders.read_model_file(p).gravity.tolist() == [0, -9.81, 0]
    assert np.allclose(
        pin.buildModelAndConstraintsFromMJCF(str(p))[0].gravity.linear, [0, 0, -9.81]
    )  # the quirk: Pinocchio keeps its default
    m = build(RRR)
    np.testing.assert_allclose(m.model.gravity.linear, [0, -9.81, 0])
    m = build({**RRR, "gravity": [0.0, 0.0, -9.81]})
    np.testing.assert_allclose(m.model.gravity.linear, [0, 0, -9.81])


def test_connect_names_and_anchor_at_qpos0(fb_mjcf, rrr):
    assert [c.name for c in rrr.closures] == ["C2", "C3"]
    assert [c.name for c in fb_mjcf.closures] == ["C"]
    for m in (rrr, fb_mjcf):  # the file is written assembled at the joints' ref
        k = m.evaluate(m.seed)
        assert np.max(np.abs(k.closure)) < 1e-12
    # the seed of the five-bar file is its written pose C = (0, 0.25)
    np.testing.assert_allclose(fb_mjcf.evaluate(fb_mjcf.seed).task, [0, 0.25], atol=1e-12)


def test_body_without_inertial_is_refused(tmp_path):
    p = chain_file(tmp_path, inertial='<geom type="sphere" size="0.1"/>')
    with pytest.raises(ProblemError, match=r"body 'l1'.*no <inertial>.*add"):
        loaders.read_model_file(p)


def test_hinge_range_is_a_limit_and_no_range_is_unlimited(tmp_path):
    mf = loaders.read_model_file(chain_file(tmp_path, rng=' range="-0.5 0.5"'))
    assert mf.model.upperPositionLimit[0] == 0.5
    mf = loaders.read_model_file(chain_file(tmp_path))
    assert mf.model.upperPositionLimit[0] == np.inf


def test_pose_beyond_joint_range_is_refused():
    text = (
        (MODELS / "five_bar.xml")
        .read_text()
        .replace(
            'name="q1" type="hinge" axis="0 0 1"',
            'name="q1" type="hinge" axis="0 0 1" range="1.6 2.2"',
        )
    )
    d = Path(__import__("tempfile").mkdtemp())
    (d / "fb.xml").write_text(text)
    m = build({**FB_MJCF, "model": "fb.xml"}, d)
    solve_pose(m, np.array([0.0, 0.25]))
    with pytest.raises(UnreachablePoseError, match=r"joint q1 = .* limit 1\.6"):
        solve_pose(m, np.array([0.15, 0.3]))  # q1 ~ 1.43


# bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({**FB_MJCF, "model": "nope.xml"}, r"robot.model: no file"),
        ({**FB_MJCF, "name": "five_bar"}, r"robot.name.*robot.model.*not both"),
        (
            {**FB_MJCF, "task": {"x": {"frame": "nowhere", "kind": "x"}}},
            r"robot.task.x.frame: no frame 'nowhere'.*C_left",
        ),
        ({**FB_MJCF, "actuated": ["q1", "qq"]}, r"robot.actuated: no joint 'qq'.*qB"),
        (
            {**FB_MJCF, "actuated": ["q1"]},
            r"nv = 4 joint velocities less 2 independent closure rows of 3\), so 2 to control "
            r"with 1 actuated joints",
        ),
        ({**FB_MJCF, "task": {"x": XY["x"]}}, r"2 actuated joints and 1 task coordinates"),
        (
            {**FB_MJCF, "closures": [{"frame_a": "C_left", "frame_b": "C_right"}]},
            r"robot.closures: an MJCF file brings its own",
        ),
        ({**FB_MJCF, "reference": {"zz": 1.0}}, r"robot.reference: no joint 'zz'"),
        ({**FB_MJCF, "body": {"link9": {"mass": 1.0}}}, r"robot.body.link9: no body.*link1"),
        ({**FB_MJCF, "body": {"link1": {"mass": -1.0}}}, r"robot.body.link1.mass must be >= 0"),
        ({**FB_MJCF, "body": {"link1": {"com": [0, 1]}}}, r"robot.body.link1.com needs 3"),
        ({**FB_MJCF, "task": {"s": XY["x"], "y": XY["y"]}}, r"'s' clashes with the reserved"),
        ({**FB_MJCF, "task": {"q1_d": XY["x"], "y": XY["y"]}}, r"'q1_d'.*clashes with the task"),
        ({**FB_MJCF, "colour": 1}, r"robot.colour: unknown key"),
        ({k: v for k, v in FB_URDF.items() if k != "closures"}, r"robot.closures: a URDF"),
        (
            {**FB_URDF, "closures": [{"frame_a": "C_left", "frame_b": "C_rite"}]},
            r"frame_b: no frame 'C_rite'",
        ),
        (
            {**FB_URDF, "closures": [{"frame_a": "C_left", "frame_b": "C_right", "axes": ["w"]}]},
            r"axes must be a list",
        ),
    ],
)
def test_bad_tables_are_refused(table, match):
    with pytest.raises(ModelError, match=match) as e:  # a ProblemError: the table changes
        loaders.load_robot(table, MODELS)
    assert isinstance(e.value, ProblemError)
    assert "\n" not in str(e.value) and e.value.data


def test_unparsable_model_is_refused(tmp_path):
    (tmp_path / "bad.xml").write_text("<mujoco><worldbody><body")
    with pytest.raises(ProblemError, match=r"robot.model: bad.xml is not valid XML"):
        loaders.load_robot({**FB_MJCF, "model": "bad.xml"}, tmp_path)
    (tmp_path / "m.txt").write_text("x")
    with pytest.raises(ProblemError, match=r"MJCF \(.xml\) or URDF \(.urdf\)"):
        loaders.load_robot({**FB_MJCF, "model": "m.txt"}, tmp_path)


def test_seed_on_a_singularity_is_moved_off(builtin):
    # the five-bar's exact Type 2 point C = (0, sqrt(0.06)): B, C, D aligned; the
    # assembly moves the start off it (crossing.assembly) and reports by how much
    from crossing.assembly import SINGULAR_TOL
    from crossing.singularity import type2_indicator

    q = builtin.ik_guess(np.array([0.0, np.sqrt(0.06)]))
    ref = dict(zip(["q1", "qB", "q2", "qD"], (float(v) for v in q), strict=True))
    m = build({**FB_MJCF, "reference": ref})
    assert m.assembly.perturbation > 0
    assert abs(type2_indicator(m, m.evaluate(m.seed))) > SINGULAR_TOL
    assert np.max(np.abs(m.evaluate(m.seed).closure)) < 1e-9


# Python specs and entry points --------------------------------------------------------


def test_spec_from_module():
    assert loaders.spec_from_module("robots.five_bar:SPEC") is FIVE_BAR
    for ref, match in [
        ("robots.five_bar", "package.module:SPEC"),
        ("no_such_mod:X", "cannot import"),
        ("robots.five_bar:NOPE", "no attribute 'NOPE'"),
        ("robots.five_bar:DEFAULTS", "not a RobotSpec"),
    ]:
        with pytest.raises(ProblemError, match=match):
            loaders.spec_from_module(ref)


def test_entry_point_group(monkeypatch):
    class EP:
        name = "my_bar"

        def load(self):
            return FIVE_BAR

    monkeypatch.setattr(
        loaders, "entry_points", lambda group: [EP()] if group == "crossing.robots" else []
    )
    eps = loaders.entry_point_robots(refresh=True)
    try:
        assert list(eps) == ["my_bar"] and loaders.as_spec(eps["my_bar"].load()) is FIVE_BAR
        from crossing.problem.robot import get_robot

        assert get_robot("my_bar") is FIVE_BAR  # robot.name finds entry-point robots
    finally:
        monkeypatch.undo()
        loaders.entry_point_robots(refresh=True)


# through the problem and the CLI ------------------------------------------------------

THESIS_TOML = (MODELS.parents[1] / "problems" / "five_bar_thesis.toml").read_text()
MODEL_ROBOT = f"""[robot]
model = "{(MODELS / "five_bar.xml").as_posix()}"

[robot.task]
x = {{ frame = "C_left", kind = "x" }}
y = {{ frame = "C_left", kind = "y" }}
"""


def thesis_with(tmp_path, robot_block, name="p.toml"):
    text = THESIS_TOML.replace('[robot]\nname = "five_bar"\n', robot_block)
    p = tmp_path / name
    p.write_text(text)
    return p


def test_thesis_problem_with_the_model_file(tmp_path, thesis_solution):
    import crossing

    p = crossing.load_problem(str(thesis_with(tmp_path, MODEL_ROBOT)))
    assert p.robot == "five_bar" and p.robot_spec().actuator_names == ("q1", "q2")
    sol = crossing.plan(p, "polynomial")
    a, b = thesis_solution.trajectory, sol.trajectory
    assert sol.found
    ca, cb = thesis_solution.analysis, sol.analysis
    assert abs(ca.s_star - cb.s_star) < 1e-9 and abs(ca.s_dd - cb.s_dd) < 1e-9
    np.testing.assert_allclose(cb.t_s, ca.t_s, atol=1e-9)
    np.testing.assert_allclose(b.t, a.t, atol=0)
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, atol=1e-9)
    np.testing.assert_allclose(b.type2, a.type2, atol=1e-9)
    assert crossing.load_problem(p.data) == p  # the data (absolute model path) reloads
    q = p.with_overrides(["robot.body.link1.mass=3.5"])
    assert q.robot_params["body.link1.mass"] == 3.5


def test_three_rrr_problem_columns_and_efforts(tmp_path):
    import crossing
    from crossing.cli import main

    out = tmp_path / "r.csv"
    assert main(["plan", "three_rrr_line", "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0]
    assert header == (
        "t,x,y,phi,x_d,y_d,phi_d,x_dd,y_dd,phi_dd,a1,a1_d,a1_dd,a2,a2_d,a2_dd,a3,a3_d,a3_dd,"
        "tau_a1,tau_a2,tau_a3,type2,s,s_d,s_dd"
    )
    p = crossing.load_problem("three_rrr_line")
    assert p.robot_spec().task_names == ("x", "y", "phi")


@pytest.mark.parametrize(
    ("block", "match"),
    [
        ('[robot]\nname = "five_bar"\nmodel = "x.xml"\n', r"robot.name and robot.model"),
        ('[robot]\nmodel = "missing.xml"\n', r"robot.model: no file .*missing.xml"),
        (
            MODEL_ROBOT.replace('"C_left", kind = "y"', '"C_lft", kind = "y"'),
            r"robot.task.y.frame: no frame 'C_lft' in the model; frames: .*C_left",
        ),
        (
            MODEL_ROBOT.replace("[robot.task]", 'actuated = ["q1"]\n\n[robot.task]'),
            r"closure rows of 3\), so 2 to control with 1 actuated",
        ),
        (MODEL_ROBOT.replace('y = { frame = "C_left", kind = "y" }\n', ""), r"1 task coordinates"),
        (
            MODEL_ROBOT.replace(
                'kind = "y" }', 'kind = "y" }\nz = { frame = "C_left", kind = "z" }'
            ),
            r"task coordinate z \(kind z of frame C_left\) cannot move",
        ),
        (
            MODEL_ROBOT.replace("[robot.task]", 'module = "robots.five_bar:SPEC"\n\n[robot.task]'),
            r"robot.name, robot.model, robot.module, not robot.model and robot.module",
        ),
    ],
)
def test_cli_bad_robot_input(tmp_path, capsys, block, match):
    import re

    from crossing.cli import main

    out = tmp_path / "o.csv"
    p = thesis_with(tmp_path, block)
    assert main(["plan", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err
    assert not out.exists()


def test_cli_path_start_unreachable_and_body_override(tmp_path, capsys):
    from crossing.cli import main

    text = (
        thesis_with(tmp_path, MODEL_ROBOT)
        .read_text()
        .replace("start = [0.1, 0.345]", "start = [0.1, 0.6]")
    )
    p = tmp_path / "far.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "path.start" in err, err
    p = thesis_with(tmp_path, MODEL_ROBOT)
    assert main(["check", str(p), "--set", "robot.body.link7.mass=2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "robot.body.link7: no body" in err and "link1" in err, err


def test_load_problem_takes_a_spec_or_a_mechanism(thesis_solution):
    import crossing

    raw = crossing.load_problem("five_bar_thesis").data
    rrr_spec = loaders.load_robot(RRR, MODELS)
    mech = FIVE_BAR.build(FIVE_BAR.defaults)
    mech.name = "my_five_bar"
    p = crossing.load_problem({**raw, "robot": mech})
    assert p.robot == "my_five_bar" and p.robot_spec().build({}) is mech
    sol = crossing.plan(p, "polynomial")
    np.testing.assert_allclose(sol.trajectory.tau, thesis_solution.trajectory.tau, atol=1e-12)
    p = crossing.load_problem({**raw, "robot": FIVE_BAR})
    assert p == crossing.load_problem("five_bar_thesis")
    with pytest.raises(ProblemError, match=r"robot: a robot named 'five_bar' is already"):
        crossing.load_problem({**raw, "robot": loaders.load_robot(FB_MJCF, MODELS)})
    with pytest.raises(ProblemError, match=r"a RobotSpec or a ClosedLoopMechanism, got int"):
        crossing.load_problem({**raw, "robot": 3})
    p = crossing.load_problem(
        {
            **raw,
            "robot": rrr_spec,
            "path": {"kind": "line", "start": [0.03, 0.02, -0.45], "end": [-0.03, -0.02, -1.0]},
        }
    )
    assert p.robot == "three_rrr" and "body.platform.mass" in p.robot_params


def test_cli_module_robot_and_path_of_other_task_coordinates(tmp_path, capsys):
    from crossing.cli import main

    p = thesis_with(tmp_path, '[robot]\nmodule = "robots.five_bar:SPEC"\n')
    assert main(["check", str(p)]) == 0
    assert "s* = 0.5002551561" in capsys.readouterr().out
    text = thesis_with(tmp_path, MODEL_ROBOT).read_text()
    p.write_text(text.replace("start = [0.1, 0.345]", "start = [0.1, 0.345, 0.0]"))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "path.start" in err and "(x, y)" in err, err


WELD = """<mujoco><worldbody>
<body name="a"><joint name="j1" type="hinge" axis="0 0 1" ref="{ref}" range="-90 90"/>
 <inertial pos="0.5 0 0" mass="1" diaginertia="1e-4 0.1 0.1"/><site name="tip" pos="1 0 0"/></body>
<body name="b"><joint name="j2" type="hinge" axis="0 0 1" ref="{ref}"/>
 <inertial pos="0.5 0 0" mass="2" diaginertia="1e-4 0.2 0.2"/></body>
</worldbody><equality><weld name="W" body1="a" body2="b"/></equality></mujoco>"""


def test_weld_and_degrees(tmp_path):
    """A weld (6 rows, 1 independent here), angles in MuJoCo's default degrees."""
    (tmp_path / "w.xml").write_text(WELD.format(ref=30))
    mf = loaders.read_model_file(tmp_path / "w.xml")
    np.testing.assert_allclose(mf.qpos0, np.deg2rad([30, 30]), atol=1e-15)
    np.testing.assert_allclose(mf.model.upperPositionLimit, [np.pi / 2, np.inf])
    assert [c[:2] for c in mf.closures] == [("W", "weld")]
    spec = loaders.load_robot(
        {"model": "w.xml", "actuated": ["j1"], "task": {"th": {"frame": "tip", "kind": "rz"}}},
        tmp_path,
    )
    m = spec.build(spec.defaults)
    assert [(c.name, c.axes, c.rot_axes) for c in m.closures] == [("W", (), ("z",))]
    # the file's pose is the pose at qpos = ref (MuJoCo): the body angle is q - 30 deg
    q = solve_pose(m, np.array([0.3])).q
    np.testing.assert_allclose(q, [0.3 + np.pi / 6] * 2, atol=1e-12)
    with pytest.raises(UnreachablePoseError, match=r"joint j1 = .* upper limit 1\.5708"):
        solve_pose(m, np.array([1.1]))  # q1 = 1.62 rad


def test_joint_ranges_are_the_linear_limits(rrr):
    lims = rrr.linear_limits(rrr.seed)
    assert [lim.name for lim in lims] == [f"range of joint b{i}" for i in (1, 2, 3)]
    for lim in lims:
        assert (lim.lower, lim.upper) == (-2.94, -0.2)
        q = rrr.seed.copy()
        k = int(np.argmax(lim.row))
        assert lim.lower <= lim.row @ q <= lim.upper and rrr.check_workspace(q, None) is None
        q[k] = -0.1  # beyond the range: the linear limit and the numeric check agree
        assert lim.row @ q > lim.upper
        assert lim.name.split()[-1] in rrr.check_workspace(q, None)
    assert build(FB_MJCF).linear_limits is None  # no range in the file


def test_shipped_urdf_problem_plans_as_the_built_in_robot(tmp_path):
    """problems/five_bar_urdf.toml (URDF + closure) through the CLI: the same CSV as the
    built-in five-bar's problem to 1e-9 (columns, times, efforts, type2)."""
    from crossing.cli import main
    from crossing.trajectory import read_csv

    out = {}
    for name in ("five_bar_urdf", "five_bar_thesis"):
        assert main(["plan", name, "--out", str(tmp_path / f"{name}.csv")]) == 0
        out[name] = read_csv(tmp_path / f"{name}.csv")
    a, b = out["five_bar_urdf"], out["five_bar_thesis"]
    assert list(a) == list(b)
    for col in a:
        np.testing.assert_allclose(a[col], b[col], rtol=0, atol=1e-9, err_msg=col)


def _old_model_workspace_check(mech, signs, groups, q):
    """The model-file workspace check as it was (a second evaluation per pose; reference)."""
    from crossing.continuation import leg_indicators, limit_violation

    msg = limit_violation(mech, q)
    if msg:
        return msg
    ind = leg_indicators(mech, mech.evaluate(q), groups)
    bad = np.flatnonzero(np.sign(ind) != signs)
    if bad.size:
        i = bad[0]
        what = groups[i].label if i < len(groups) else "[Jc; Jt]"
        return f"the working mode of the seed (Type 1 indicator of {what} changed sign)"
    return None


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the NaN pose
def test_batched_model_workspace_check_decides_as_the_per_pose_one(rrr):
    """workspace_check_states (the states' own Jacobians, batched) = the old per-pose check."""
    from crossing.continuation import leg_groups, leg_indicators

    groups = leg_groups(rrr)
    signs = np.sign(leg_indicators(rrr, rrr.evaluate(rrr.seed), groups))
    rng = np.random.default_rng(13)
    qs = [
        rrr.seed + rng.normal(0.0, sc, rrr.nq) for sc in (0.05, 0.4, 1.5, 4.0) for _ in range(500)
    ]
    lo, up = rrr.model.lowerPositionLimit, rrr.model.upperPositionLimit
    for j in np.flatnonzero(np.isfinite(lo) | np.isfinite(up)):  # one ulp around each range
        for edge in (lo[j] - 1e-12, up[j] + 1e-12):
            if np.isfinite(edge):
                for v in (np.nextafter(edge, -np.inf), edge, np.nextafter(edge, np.inf)):
                    q = rrr.seed.copy()
                    q[j] = v
                    qs.append(q)
    qs.append(np.full(rrr.nq, np.nan))
    kins = [rrr.evaluate(q) for q in qs]
    X = np.array([k.task for k in kins])
    batch = rrr.workspace_check_states(kins, X)
    kinds = set()
    for q, x, got in zip(qs, X, batch, strict=True):
        want = _old_model_workspace_check(rrr, signs, groups, q)
        assert got == want, q
        assert rrr.check_workspace(q, x) == want, q
        kinds.add(None if want is None else want.split(" ")[0])
    assert kinds == {None, "joint", "the"}  # inside, a range, a working-mode change


@pytest.mark.parametrize("value", ["heavy", [1.0, "x", 2.0], [[1.0], [2.0, 3.0]]])
def test_body_override_of_the_wrong_type_is_a_model_error(value):
    key = "com" if isinstance(value, list) else "mass"
    with pytest.raises(ModelError, match=rf"robot\.body\.link1\.{key} needs"):
        loaders.load_robot({**FB_MJCF, "body": {"link1": {key: value}}}, MODELS)


def test_parsed_files_are_kept_but_never_shared_or_stale(tmp_path):
    """read_model_file keeps parses (a sweep builds its robot every case): a second read
    is an equal, independent model; new content or other overrides are parsed again."""
    from crossing.loaders import files

    p = chain_file(tmp_path)
    a = loaders.read_model_file(p)
    b = loaders.read_model_file(p)
    assert a.model is not b.model and a.model == b.model
    a.model.gravity = pin.Motion(np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0]))  # the build does so
    a.bodies.clear()
    c = loaders.read_model_file(p)
    np.testing.assert_allclose(c.model.gravity.linear, [0, 0, -9.81])
    assert c.bodies == b.bodies != {}
    heavy = loaders.read_model_file(p, {"l1": {"mass": 7.0}})
    assert heavy.model.inertias[1].mass == 7.0 != c.model.inertias[1].mass
    p.write_text(CHAIN.format(**{**_CHAIN_DEFAULTS, "pos": "1 2 0"}))  # same name, new text
    moved = loaders.read_model_file(p)
    np.testing.assert_allclose(frame_pos(moved, "tip") - frame_pos(c, "tip"), [1, 2, 0])
    assert len(files._PARSED) <= files.PARSED_SIZE


def test_seed_continuations_are_kept_and_equal_a_fresh_one(fb_mjcf):
    from crossing.continuation import continue_to

    x = np.array([0.05, 0.3])
    first = fb_mjcf.ik_guess(x)
    again = fb_mjcf.ik_guess(x)
    assert again is not first
    np.testing.assert_array_equal(again, first)
    np.testing.assert_allclose(first, continue_to(fb_mjcf, x, fb_mjcf.seed).q, atol=1e-13)
