"""Reading MJCF and URDF files into a Pinocchio tree, with Pinocchio 4.1's MJCF quirks handled.

``pin.buildModelAndConstraintsFromMJCF`` (measured on 4.1) reads only the first body under
``<worldbody>``, ignores the root body's ``pos``/``quat``, drops sites on the root body
and directly under ``<worldbody>``, does not read ``<option gravity>``, loses the
``connect`` names and computes the second anchor of a ``connect``/``weld`` at q = 0
instead of at MuJoCo's reference configuration ``qpos0`` (the joints' ``ref``). The file
is therefore rewritten before Pinocchio reads it: every root body and the worldbody's
sites go under one fixed wrapper body (so none is lost and every offset is honoured),
gravity and the equality names are read here, and the closure anchors are recomputed at
``qpos0``. What cannot be handled is refused with the fix: a moving body with no
``<inertial>`` (Pinocchio would refuse it or guess from geoms), ``<include>``, equality
constraints other than ``connect``/``weld``, site-based ``connect``. Joint ranges are set
here too: Pinocchio subtracts a joint's ``ref`` from its ``range`` (MuJoCo does not), and
a hinge without ``range`` is unlimited, as in MuJoCo.

Body inertial overrides (``body.<b>.mass|com|inertia``) are written into the file's
``<inertial>`` elements before Pinocchio reads it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crossing import _pin
from crossing.errors import ModelError

__all__ = ["ModelFile", "read_model_file", "WRAPPER", "PARSED_SIZE"]

WRAPPER = "crossing_world"
"""Name of the fixed body that holds every root chain of an MJCF file."""
PARSED_SIZE = 16
"""Parsed model files kept for the process (each plan builds its robot: a sweep over
timing or path re-reads the same file with the same body overrides every case)."""
_PARSED: OrderedDict[tuple, ModelFile] = OrderedDict()


@dataclass
class ModelFile:
    """A parsed model file.

    Attributes:
        kind: "mjcf" or "urdf".
        model: the ``pin.Model`` tree (overrides and gravity applied).
        closures: MJCF equality constraints ``(name, kind, j1, M1, j2, M2)``, anchors at qpos0.
        gravity: (3,) gravity of the file [m/s^2] (before any override).
        qpos0: (nq,) reference configuration of the file (MJCF joint ``ref``) [rad, m].
        actuated: joints driven by the file's actuators, in order (MJCF), else empty.
        bodies: body -> {"mass": kg, "com": (3,) m, "inertia": (6,) kg m^2}, file values.
        body_frames: body names that are frames of the tree.
    """

    kind: str
    model: Any
    closures: list = field(default_factory=list)
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    qpos0: np.ndarray | None = None
    actuated: list[str] = field(default_factory=list)
    bodies: dict[str, dict[str, Any]] = field(default_factory=dict)


def _floats(text: str | None, n: int | None = None, what: str = "") -> np.ndarray:
    try:
        v = np.array([float(t) for t in (text or "").split()])
    except ValueError:
        raise ModelError(f"robot.model: {what} is not a list of numbers: {text!r}") from None
    if n is not None and v.size != n:
        raise ModelError(f"robot.model: {what} needs {n} numbers, got {text!r}")
    return v


def _six(I: np.ndarray) -> list[float]:  # noqa: E741
    return [
        float(I[0, 0]),
        float(I[1, 1]),
        float(I[2, 2]),
        float(I[0, 1]),
        float(I[0, 2]),
        float(I[1, 2]),
    ]


def _mat(v) -> np.ndarray:
    xx, yy, zz, xy, xz, yz = (float(a) for a in v)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _quat_R(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rpy_R(r: np.ndarray) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (
        np.cos(r[0]),
        np.sin(r[0]),
        np.cos(r[1]),
        np.sin(r[1]),
        np.cos(r[2]),
        np.sin(r[2]),
    )
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _parse(path: Path) -> ET.Element:
    if not path.is_file():
        raise ModelError(
            f"robot.model: no file {str(path)!r}; give a path relative to the problem file "
            "or an absolute one",
            key="robot.model",
            value=str(path),
        )
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ModelError(
            f"robot.model: {path.name} is not valid XML ({e}); fix the file",
            key="robot.model",
            value=str(path),
        ) from None


def _check_overrides(overrides: Mapping[str, Any], bodies: Mapping[str, Any]) -> None:
    for b, vals in overrides.items():
        if b not in bodies:
            raise ModelError(
                f"robot.body.{b}: no body {b!r} in the model; bodies: {', '.join(bodies)}",
                key=f"robot.body.{b}",
            )
        for k, v in vals.items():
            n = {"mass": 1, "com": 3, "inertia": 6}.get(k)
            if n is None:
                raise ModelError(
                    f"robot.body.{b}.{k}: unknown; valid: robot.body.{b}.mass, "
                    f"robot.body.{b}.com, robot.body.{b}.inertia",
                    key=f"robot.body.{b}.{k}",
                )
            try:
                arr = np.atleast_1d(np.asarray(v, dtype=float))
            except (TypeError, ValueError):  # a word or a ragged list: refused below
                arr = np.full(n + 1, np.nan)
            if arr.size != n or not np.all(np.isfinite(arr)):
                raise ModelError(
                    f"robot.body.{b}.{k} needs {n} finite number(s), got {v!r}",
                    key=f"robot.body.{b}.{k}",
                    value=v,
                )
            if k == "mass" and not arr[0] > 0:
                raise ModelError(
                    f"robot.body.{b}.mass must be > 0 [kg], got {v!r}",
                    key=f"robot.body.{b}.mass",
                    value=v,
                )


def _with_tempfile(root: ET.Element, suffix: str, reader):
    fd, name = tempfile.mkstemp(suffix=suffix, prefix="crossing_model_")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(ET.tostring(root))
        return reader(name)
    finally:
        os.unlink(name)


# MJCF --------------------------------------------------------------------------------


def _mjcf_bodies(root: ET.Element) -> dict[str, dict[str, Any]]:
    out = {}
    wb = root.find("worldbody")
    for body in wb.iter("body") if wb is not None else []:
        name = body.get("name")
        if name is None or name == WRAPPER:
            continue
        inn = body.find("inertial")
        if inn is None:
            continue
        for attr in ("euler", "axisangle", "xyaxes", "zaxis"):
            if inn.get(attr) is not None:
                raise ModelError(
                    f"robot.model: the <inertial> of body {name!r} is oriented by {attr!r}; "
                    "write it with quat=... or fullinertia=... instead",
                    key="robot.model",
                )
        if inn.get("fullinertia") is not None:
            I = _mat(_floats(inn.get("fullinertia"), 6, f"fullinertia of {name}"))  # noqa: E741
        else:
            I = np.diag(_floats(inn.get("diaginertia"), 3, f"diaginertia of {name}"))  # noqa: E741
        if inn.get("quat") is not None:
            R = _quat_R(_floats(inn.get("quat"), 4, f"inertial quat of {name}"))
            I = R @ I @ R.T  # noqa: E741
        out[name] = {
            "mass": float(_floats(inn.get("mass"), 1, f"mass of {name}")[0]),
            "com": [float(c) for c in _floats(inn.get("pos", "0 0 0"), 3, f"pos of {name}")],
            "inertia": _six(I),
        }
    return out


def _apply_mjcf_overrides(root: ET.Element, overrides: Mapping[str, Mapping[str, Any]]) -> None:
    for body in root.iter("body"):
        vals = overrides.get(body.get("name", ""))
        if not vals:
            continue
        inn = body.find("inertial")
        if "mass" in vals:
            inn.set("mass", repr(float(np.atleast_1d(vals["mass"])[0])))
        if "com" in vals:
            inn.set("pos", " ".join(repr(float(c)) for c in vals["com"]))
        if "inertia" in vals:
            for a in ("quat", "diaginertia"):
                inn.attrib.pop(a, None)
            inn.set("fullinertia", " ".join(repr(float(c)) for c in vals["inertia"]))


def _read_mjcf(path: Path, overrides: Mapping[str, Mapping[str, Any]]) -> ModelFile:
    root = _parse(path)
    if root.tag != "mujoco":
        raise ModelError(f"robot.model: {path.name} is not an MJCF file (root <{root.tag}>)")
    if root.find(".//include") is not None:
        raise ModelError(
            f"robot.model: {path.name} uses <include>; inline the included file", key="robot.model"
        )
    wb = root.find("worldbody")
    if wb is None or wb.find("body") is None:
        raise ModelError(f"robot.model: {path.name} has no <body> under <worldbody>")
    for body in wb.iter("body"):
        moving = body.find("joint") is not None or body.find("freejoint") is not None
        if moving and body.find("inertial") is None:
            raise ModelError(
                f"robot.model: body {body.get('name')!r} of {path.name} has no <inertial>; add "
                '<inertial pos="..." mass="..." diaginertia="..."/> (inertias are not derived '
                "from geoms)",
                key="robot.model",
            )
    bodies = _mjcf_bodies(root)
    _check_overrides(overrides, bodies)
    _apply_mjcf_overrides(root, overrides)
    compiler = root.find("compiler")
    degree = compiler is None or compiler.get("angle", "degree") == "degree"
    opt = root.find("option")
    gravity = _floats(
        opt.get("gravity") if opt is not None and opt.get("gravity") else "0 0 -9.81",
        3,
        "<option gravity>",
    )
    # wrap every root body and the worldbody's sites under one fixed body
    wrap = ET.Element("body", {"name": WRAPPER})
    sites_body = ET.SubElement(wrap, "body", {"name": WRAPPER + "_sites"})
    for child in list(wb):
        if child.tag == "body":
            wb.remove(child)
            wrap.append(child)
        elif child.tag == "site":
            wb.remove(child)
            sites_body.append(child)
    if len(sites_body) == 0:
        wrap.remove(sites_body)
    wb.append(wrap)
    eq = []
    eqel = root.find("equality")
    for i, e in enumerate(list(eqel) if eqel is not None else []):
        if e.tag not in ("connect", "weld"):
            raise ModelError(
                f"robot.model: equality <{e.tag}> of {path.name} is not supported; close "
                "loops with <connect> (or <weld>)",
                key="robot.model",
            )
        if e.get("site1") is not None or e.get("body1") is None:
            raise ModelError(
                f"robot.model: <{e.tag}> number {i + 1} of {path.name} is not given by body1/"
                "body2/anchor; write it that way",
                key="robot.model",
            )
        if e.get("active", "true") == "false":
            raise ModelError(
                f"robot.model: <{e.tag}> {e.get('name', i + 1)!r} is inactive; remove it",
                key="robot.model",
            )
        eq.append((e.get("name") or f"{e.tag}{i + 1}", e.tag))
    refs, ranges = {}, {}
    for j in root.iter("joint"):
        scale = np.pi / 180 if j.get("type", "hinge") == "hinge" and degree else 1.0
        if j.get("name") and j.get("ref") is not None:
            refs[j.get("name")] = float(j.get("ref")) * scale
        if j.get("name") and j.get("range") is not None and j.get("limited") != "false":
            ranges[j.get("name")] = _floats(j.get("range"), 2, f"range of {j.get('name')}") * scale
    act = []
    acts = root.find("actuator")
    for a in list(acts) if acts is not None else []:
        if a.get("joint"):
            act.append(a.get("joint"))
    try:
        model, cons = _with_tempfile(root, ".xml", _pin.build_mjcf)
    except RuntimeError as e:
        raise ModelError(
            f"robot.model: Pinocchio cannot read {path.name}: {str(e).splitlines()[0]}; fix the "
            "file",
            key="robot.model",
        ) from None
    order = [c for c in eq if c[1] == "connect"] + [c for c in eq if c[1] == "weld"]
    if len(order) != len(cons):
        raise ModelError(
            f"robot.model: {path.name} has {len(eq)} equality constraints but Pinocchio read "
            f"{len(cons)}; check their bodies",
            key="robot.model",
        )
    q0 = np.zeros(model.nq)
    lo, up = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
    for name, iq, _, _ in _pin.joint_table(model):
        q0[iq] = refs.get(name, 0.0)
        if name in ranges:
            lo[iq], up[iq] = ranges[name]
    _pin.set_position_limits(model, lo, up)  # Pinocchio shifts ranges by the joint's ref
    oM = _pin.joint_placements(model, model.createData(), q0)
    closures = []
    for (name, kind), (k2, j1, M1, j2, _M2) in zip(order, cons, strict=True):
        assert kind == k2
        M2 = oM[j2].inverse() * oM[j1] * M1  # second anchor where the first is, at qpos0
        closures.append((name, kind, j1, M1, j2, M2))
    return ModelFile(
        kind="mjcf",
        model=model,
        closures=closures,
        gravity=gravity,
        qpos0=q0,
        actuated=act,
        bodies=bodies,
    )


# URDF --------------------------------------------------------------------------------


def _urdf_bodies(root: ET.Element) -> dict[str, dict[str, Any]]:
    out = {}
    for link in root.iter("link"):
        name = link.get("name")
        inn = link.find("inertial")
        if inn is None:
            continue
        org = inn.find("origin")
        xyz = _floats(org.get("xyz", "0 0 0") if org is not None else "0 0 0", 3, f"{name} xyz")
        rpy = _floats(org.get("rpy", "0 0 0") if org is not None else "0 0 0", 3, f"{name} rpy")
        it = inn.find("inertia")
        g = {k: float(it.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        I = _mat([g["ixx"], g["iyy"], g["izz"], g["ixy"], g["ixz"], g["iyz"]])  # noqa: E741
        R = _rpy_R(rpy)
        out[name] = {
            "mass": float(inn.find("mass").get("value")),
            "com": [float(c) for c in xyz],
            "inertia": _six(R @ I @ R.T),
        }
    return out


def _apply_urdf_overrides(root: ET.Element, overrides: Mapping[str, Mapping[str, Any]]) -> None:
    for link in root.iter("link"):
        vals = overrides.get(link.get("name", ""))
        if not vals:
            continue
        inn = link.find("inertial")
        if "mass" in vals:
            inn.find("mass").set("value", repr(float(np.atleast_1d(vals["mass"])[0])))
        org = inn.find("origin")
        if org is None:
            org = ET.SubElement(inn, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
        if "com" in vals:
            org.set("xyz", " ".join(repr(float(c)) for c in vals["com"]))
        if "inertia" in vals:
            org.set("rpy", "0 0 0")
            v = [float(c) for c in vals["inertia"]]
            it = inn.find("inertia")
            for k, x in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), v, strict=True):
                it.set(k, repr(x))


def _read_urdf(path: Path, overrides: Mapping[str, Mapping[str, Any]]) -> ModelFile:
    root = _parse(path)
    if root.tag != "robot":
        raise ModelError(f"robot.model: {path.name} is not a URDF file (root <{root.tag}>)")
    bodies = _urdf_bodies(root)
    _check_overrides(overrides, bodies)
    _apply_urdf_overrides(root, overrides)
    try:
        model = _with_tempfile(root, ".urdf", _pin.build_urdf)
    except (RuntimeError, ValueError) as e:
        raise ModelError(
            f"robot.model: Pinocchio cannot read {path.name}: {str(e).splitlines()[0]}; fix the "
            "file",
            key="robot.model",
        ) from None
    return ModelFile(kind="urdf", model=model, qpos0=np.zeros(model.nq), bodies=bodies)


def read_model_file(
    path: Path, overrides: Mapping[str, Mapping[str, Any]] | None = None
) -> ModelFile:
    """Parse an MJCF (``.xml``) or URDF (``.urdf``) file; see the module docstring.

    Args:
        path: the file.
        overrides: body -> {"mass": kg, "com": (3,) m, "inertia": (6,) kg m^2 about the COM
            [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], body axes}.

    Raises:
        ModelError: missing or unreadable file, unknown body, a quirk that is refused.
    """
    path = Path(path)
    ov = {b: dict(v) for b, v in (overrides or {}).items()}
    key = _file_key(path, ov)
    if key is not None and key in _PARSED:
        _PARSED.move_to_end(key)
        return _fresh(_PARSED[key])
    if path.suffix.lower() == ".urdf":
        mf = _read_urdf(path, ov)
    elif path.suffix.lower() in (".xml", ".mjcf"):
        mf = _read_mjcf(path, ov)
    else:
        raise _not_a_model(path)
    if key is not None:
        _PARSED[key] = _fresh(mf)
        while len(_PARSED) > PARSED_SIZE:
            _PARSED.popitem(last=False)
    return mf


def _file_key(path: Path, ov: Mapping[str, Mapping[str, Any]]) -> tuple | None:
    """What a parse depends on: the file (path and content), the body overrides.

    The content, not the modification time: a file rewritten within the file system's
    time resolution is still a new key. None if the file cannot be read (the parse says
    why).
    """
    try:
        content = hashlib.sha256(path.read_bytes()).digest()
        frozen = tuple(
            (b, tuple((f, np.asarray(v, float).tobytes()) for f, v in sorted(fields.items())))
            for b, fields in sorted(ov.items())
        )
    except (OSError, TypeError, ValueError):
        return None
    return (str(path.resolve()), content, frozen)


def _fresh(mf: ModelFile) -> ModelFile:
    """A copy of a parsed file that its caller may edit (the robot build sets gravity)."""
    rest = {
        f.name: copy.deepcopy(getattr(mf, f.name))
        for f in dataclasses.fields(mf)
        if f.name != "model"
    }
    return ModelFile(model=_pin.copy_model(mf.model), **rest)


def _not_a_model(path: Path) -> ModelError:
    return ModelError(
        f"robot.model: {path.name}: use an MJCF (.xml) or URDF (.urdf) file",
        key="robot.model",
        value=str(path),
    )
