"""Reading MJCF and URDF files into a Pinocchio tree, with Pinocchio 4.1's MJCF quirks handled.

``pin.buildModelAndConstraintsFromMJCF`` (measured on 4.1) reads only the first body under
``<worldbody>``, ignores the root body's ``pos``/``quat``, drops sites on the root body
and directly under ``<worldbody>``, does not read ``<option gravity>``, loses the
``connect`` names and computes the second anchor of a ``connect``/``weld`` at q = 0
instead of at MuJoCo's reference configuration ``qpos0`` (the joints' ``ref``). The file
is therefore rewritten before Pinocchio reads it: every root body and the worldbody's
sites go under one fixed wrapper body (so none is lost and every offset is honoured),
gravity and the equality names are read here, and the closure anchors are recomputed at
``qpos0``; a site-form ``connect``/``weld`` (``site1``/``site2``) closes the two sites
(as MuJoCo does), and ``body2`` omitted or ``world`` is the world. Default classes,
compiler options and the first keyframe are resolved first
(:mod:`crossing.loaders.mjcf_compile`). What cannot be handled is refused with the fix: a
moving body with no ``<inertial>``, ``<include>``, equality constraints other than
``connect``/``weld``. Joint ranges are set here too: Pinocchio subtracts a joint's ``ref``
from its ``range`` (MuJoCo does not), and a hinge without ``range`` is unlimited, as in
MuJoCo; a URDF ``continuous`` joint, or a ``revolute``/``prismatic`` one whose ``<limit>``
has no ``lower``/``upper``, is unlimited on that side (Pinocchio reads it as 0).

Every file is read by :func:`crossing.loaders.model_bytes.read_model_bytes` (a regular
file of at most 50 MiB), the C++ parsers run with their stderr captured into the message,
and every number of the file this module reads is checked finite, so bad content is a
:class:`ModelError` naming the file, the element and the fix. Inertias are checked as
physics (:mod:`crossing.loaders.inertia`) on the bodies that move.

Body inertial overrides (``body.<b>.mass|com|inertia``) are written into the file's
``<inertial>`` elements before Pinocchio reads it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crossing import _pin
from crossing.errors import ModelError
from crossing.loaders.inertia import ModelWarning, implausible, inertia_error
from crossing.loaders.mjcf_compile import (
    compile_options,
    euler_to_quat,
    keyframe,
    resolve_defaults,
)
from crossing.loaders.model_bytes import quiet_c_stderr, read_model_bytes

__all__ = ["ModelFile", "read_model_file", "WRAPPER", "PARSED_SIZE", "check_bodies"]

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
        qpos0: (nq,) reference configuration of the file (MJCF joint ``ref``, URDF
            ``pin.neutral``) [rad, m].
        actuated: joints driven by the file's actuators, in order (MJCF), else empty.
        bodies: body -> {"mass": kg, "com": (3,) m, "inertia": (6,) kg m^2}, file values.
        fixed_bodies: the bodies of ``bodies`` fixed to the world (not checked as moving).
        keyframe: (nq,) the first MJCF ``<key qpos>`` as Pinocchio's q, or None.
        keyframe_name: its name.
        path: the file.
    """

    kind: str
    model: Any
    closures: list = field(default_factory=list)
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    qpos0: np.ndarray | None = None
    actuated: list[str] = field(default_factory=list)
    bodies: dict[str, dict[str, Any]] = field(default_factory=dict)
    fixed_bodies: frozenset = frozenset()
    keyframe: np.ndarray | None = None
    keyframe_name: str | None = None
    path: str = ""


def _floats(text: str | None, n: int | None = None, what: str = "") -> np.ndarray:
    try:
        v = np.array([float(t) for t in (text or "").split()])
    except ValueError:
        raise ModelError(
            f"robot.model: {what} is not a list of numbers: {text!r}; fix the file",
            key="robot.model",
        ) from None
    if n is not None and v.size != n:
        raise ModelError(
            f"robot.model: {what} needs {n} numbers, got {text!r}; fix the file",
            key="robot.model",
        )
    if not np.all(np.isfinite(v)):
        raise ModelError(
            f"robot.model: {what} must be finite numbers, got {text!r}; fix the file",
            key="robot.model",
        )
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


MAX_DEPTH = 500
"""Deepest element nesting of a model file read (a robot's tree is tens of levels)."""


def _parse(path: Path, data: bytes) -> ET.Element:
    """The XML tree of ``data``, nesting at most :data:`MAX_DEPTH` (counted while parsing)."""
    parser = ET.XMLPullParser(events=("start", "end"))
    depth, root = 0, None
    try:
        for k in range(0, len(data), 1 << 16):
            parser.feed(data[k : k + (1 << 16)])
            for event, el in parser.read_events():
                if event == "start":
                    depth += 1
                    root = el if root is None else root
                    if depth > MAX_DEPTH:
                        raise ModelError(
                            f"robot.model: {path.name} nests elements deeper than {MAX_DEPTH} "
                            "levels; a robot model is tens of levels deep: fix the file",
                            key="robot.model",
                            value=str(path),
                        )
                else:
                    depth -= 1
        parser.close()
    except ET.ParseError as e:
        raise ModelError(
            f"robot.model: {path.name} is not valid XML ({e}); fix the file",
            key="robot.model",
            value=str(path),
        ) from None
    if root is None:
        raise ModelError(
            f"robot.model: {path.name} is empty; name an MJCF or URDF file",
            key="robot.model",
            value=str(path),
        )
    return root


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
            if k == "mass" and not arr[0] >= 0:
                raise ModelError(
                    f"robot.body.{b}.mass must be >= 0 [kg], got {v!r}",
                    key=f"robot.body.{b}.mass",
                    value=v,
                )


def check_bodies(
    bodies: Mapping[str, Mapping[str, Any]],
    fixed: frozenset | set = frozenset(),
    overridden: frozenset | set = frozenset(),
    where: str = "",
) -> list[str]:
    """Refuse a moving body whose mass and inertia are not physics; the warnings.

    Args:
        bodies: body -> {"mass", "inertia"} (values in use: file, then overrides).
        fixed: bodies fixed to the world (not checked).
        overridden: bodies whose values come from ``robot.body.<b>`` (named so).
        where: the file name, for messages about its own values.

    Returns:
        Warnings (implausible values), one per body, naming it.

    Raises:
        ModelError: a moving body's inertia breaks a rule of
            :func:`crossing.loaders.inertia.inertia_error` (the body and the rule).
    """
    notes = []
    for b, vals in bodies.items():
        if b in fixed:
            continue
        err = inertia_error(vals["mass"], vals["inertia"])
        if err:
            src = (
                "as given (robot.body)"
                if b in overridden
                else f"in {where}; fix the file or set robot.body.{b}.inertia"
            )
            raise ModelError(
                f"robot.body.{b}.inertia {err} ({src})", key=f"robot.body.{b}.inertia", body=b
            )
        odd = implausible(vals["mass"], vals["inertia"], b)
        if odd:
            notes.append(f"body {b!r}{'' if b in overridden else f' of {where}'}: {odd}")
    return notes


def _with_tempfile(root: ET.Element, suffix: str, reader, path: Path):
    """``reader(tmpname)`` on ``root`` written out, its C-level stderr in the message."""
    fd, name = tempfile.mkstemp(suffix=suffix, prefix="crossing_model_")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(ET.tostring(root))
        with quiet_c_stderr() as lines:
            try:
                return reader(name)
            except (RuntimeError, ValueError, IndexError, KeyError) as e:
                err = e
        said = "; ".join(lines[:3]).replace(name, path.name)
        first = (str(err).strip().splitlines() or [type(err).__name__])[-1].strip()
        first = first.replace(name, path.name)
        raise ModelError(
            f"robot.model: Pinocchio cannot read {path.name}: {first}"
            + (f" (parser: {said})" if said else "")
            + "; fix the file",
            key="robot.model",
            value=str(path),
        )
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
        for attr in ("xyaxes", "zaxis"):  # euler, axisangle: already made quat
            if inn.get(attr) is not None:
                raise ModelError(
                    f"robot.model: the <inertial> of body {name!r} is oriented by {attr!r}; "
                    "write it with quat=..., euler=... or fullinertia=... instead",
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


_NUMERIC = ("pos", "quat", "euler", "axis", "axisangle", "xyaxes", "zaxis", "ref", "range")


def _check_numbers(wb: ET.Element, path: Path) -> None:
    """Refuse a placement or joint attribute of the worldbody that is not finite numbers."""
    for el in wb.iter():
        for a in _NUMERIC:
            if el.get(a) is not None:
                label = f"<{el.tag} {el.get('name')!r}>" if el.get("name") else f"a <{el.tag}>"
                _floats(el.get(a), None, f"{a} of {label} in {path.name}")


def _fixed_bodies(model, names) -> frozenset:
    parents = _pin.frame_parent_joints(model)
    return frozenset(b for b in names if parents.get(b, 0) == 0)


def _mjcf_equalities(root, wb, path: Path) -> list[tuple]:
    """(name, kind, (site1, site2) or None, weld relpose or None) of each equality.

    Body-form names are rewritten (``world`` or no ``body2``: the wrapper body); a weld's
    ``relpose`` with a non-zero quaternion is ``(body1, body2, pos, R)``.

    A site-form constraint is given to Pinocchio as the body form on the sites' bodies
    (so it reads one constraint there); its anchors are the sites (set after the read).
    """
    bodies = {b.get("name") for b in wb.iter("body") if b.get("name")}
    site_body = {}
    for b in wb.iter("body"):
        for s in b.findall("site"):
            if s.get("name"):
                site_body[s.get("name")] = b
    eq = []
    eqel = root.find("equality")
    for i, e in enumerate(list(eqel) if eqel is not None else []):
        label = f"<{e.tag} {e.get('name')!r}>" if e.get("name") else f"<{e.tag}> number {i + 1}"
        if e.tag not in ("connect", "weld"):
            raise ModelError(
                f"robot.model: equality <{e.tag}> of {path.name} is not supported; close "
                "loops with <connect> (or <weld>)",
                key="robot.model",
            )
        if e.get("active", "true") == "false":
            raise ModelError(
                f"robot.model: {label} of {path.name} is inactive; remove it",
                key="robot.model",
            )
        sites = None
        if e.get("site1") is not None or e.get("site2") is not None:
            s1, s2 = e.get("site1"), e.get("site2")
            for s in (s1, s2):
                if s not in site_body:
                    raise ModelError(
                        f"robot.model: {label} of {path.name} names site {s!r}, which is no "
                        f"site of a body; name two sites (site1, site2) of the file, or use "
                        "body1/body2/anchor",
                        key="robot.model",
                    )
            if e.get("body1") is not None or e.get("anchor") is not None:
                raise ModelError(
                    f"robot.model: {label} of {path.name} mixes site1/site2 with body1/anchor; "
                    "give one form",
                    key="robot.model",
                )
            sites = (s1, s2)
            anchor = site_body[s1].find(f"site[@name='{s1}']").get("pos", "0 0 0")
            for a in ("site1", "site2"):
                e.attrib.pop(a)
            e.set("body1", site_body[s1].get("name"))
            e.set("body2", site_body[s2].get("name"))
            if e.tag == "connect":
                e.set("anchor", anchor)
        if e.get("body1") is None:
            raise ModelError(
                f"robot.model: {label} of {path.name} names no body; give body1 (and body2, "
                "anchor) or site1 and site2",
                key="robot.model",
            )
        if e.get("body2") in (None, "world"):
            e.set("body2", WRAPPER)
        for side in ("body1", "body2"):
            if e.get(side) not in bodies:
                raise ModelError(
                    f"robot.model: {label} of {path.name} names {side}={e.get(side)!r}, which "
                    f"is no body of the file; bodies: {', '.join(sorted(bodies - {WRAPPER}))}",
                    key="robot.model",
                )
        if e.tag == "connect" and sites is None:
            _floats(e.get("anchor"), 3, f"anchor of {label}")
        rel = None
        if e.tag == "weld" and sites is None and e.get("relpose") is not None:
            rp = _floats(e.get("relpose"), 7, f"relpose of {label} in {path.name}")
            if np.any(rp[3:] != 0):  # MuJoCo: a zero quaternion means "as at qpos0"
                rel = (e.get("body1"), e.get("body2"), rp[:3], _quat_R(rp[3:]))
        eq.append((e.get("name") or f"{e.tag}{i + 1}", e.tag, sites, rel))
    return eq


def _read_mjcf(path: Path, data: bytes, overrides: Mapping[str, Mapping[str, Any]]) -> ModelFile:
    root = _parse(path, data)
    if root.tag != "mujoco":
        raise ModelError(f"robot.model: {path.name} is not an MJCF file (root <{root.tag}>)")
    if root.find(".//include") is not None:
        raise ModelError(
            f"robot.model: {path.name} uses <include>; inline the included file", key="robot.model"
        )
    opts = compile_options(root, path.name)
    resolve_defaults(root, path.name)
    euler_to_quat(root, opts, path.name)
    wb = root.find("worldbody")
    if wb is None or wb.find("body") is None:
        raise ModelError(f"robot.model: {path.name} has no <body> under <worldbody>")
    kf = keyframe(root, path.name)
    for body in wb.iter("body"):
        moving = body.find("joint") is not None or body.find("freejoint") is not None
        if moving and body.find("inertial") is None:
            raise ModelError(
                f"robot.model: body {body.get('name')!r} of {path.name} has no <inertial>; add "
                '<inertial pos="..." mass="..." diaginertia="..."/> (inertias are not derived '
                "from geoms)",
                key="robot.model",
            )
    _check_numbers(wb, path)
    bodies = _mjcf_bodies(root)
    _check_overrides(overrides, bodies)
    _apply_mjcf_overrides(root, overrides)
    degree = opts.degree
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
    eq = _mjcf_equalities(root, wb, path)
    refs, ranges = {}, {}
    for j in wb.iter("joint"):
        jn = j.get("name")
        scale = np.pi / 180 if j.get("type", "hinge") == "hinge" and degree else 1.0
        if jn and j.get("ref") is not None:
            refs[jn] = float(_floats(j.get("ref"), 1, f"ref of joint {jn}")[0]) * scale
        limited = j.get("limited", "auto")
        if j.get("range") is not None and limited == "auto" and not opts.autolimits:
            raise ModelError(
                f"robot.model: joint {jn!r} of {path.name} has a range but no limited, with "
                '<compiler autolimits="false">: MuJoCo refuses it; add limited="true" or '
                '"false", or set autolimits="true"',
                key="robot.model",
            )
        if jn and j.get("range") is not None and limited != "false":
            r = _floats(j.get("range"), 2, f"range of joint {jn}") * scale
            if r[0] > r[1]:
                raise ModelError(
                    f"robot.model: range of joint {jn!r} of {path.name} is {j.get('range')!r}, "
                    "lower above upper; fix the file",
                    key="robot.model",
                )
            ranges[jn] = r
    act = []
    acts = root.find("actuator")
    for a in list(acts) if acts is not None else []:
        if a.get("joint"):
            act.append(a.get("joint"))
    model, cons = _with_tempfile(root, ".xml", _pin.build_mjcf, path)
    order = [c for c in eq if c[1] == "connect"] + [c for c in eq if c[1] == "weld"]
    if len(order) != len(cons):
        raise ModelError(
            f"robot.model: {path.name} has {len(eq)} equality constraints but Pinocchio read "
            f"{len(cons)}; check their bodies",
            key="robot.model",
        )
    q0 = _pin.neutral_configuration(model)
    lo, up = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
    for name, iq, nq in _pin.joint_coordinates(model):
        if nq == 1:
            q0[iq] = refs.get(name, 0.0)
        if name in ranges and nq == 1:
            lo[iq], up[iq] = ranges[name]
    _pin.set_position_limits(model, lo, up)  # Pinocchio shifts ranges by the joint's ref
    oM = _pin.joint_placements(model, model.createData(), q0)
    closures = []
    for (name, kind, sites, rel), (k2, j1, M1, j2, _M2) in zip(order, cons, strict=True):
        assert kind == k2
        if sites is not None:  # the two sites coincide (MuJoCo's site form)
            j1, M1 = _pin.frame_in_joint(model, sites[0])
            j2, M2 = _pin.frame_in_joint(model, sites[1])
        elif rel is not None:  # body2's pose in body1's frame is relpose
            j1, M1 = _pin.frame_in_joint(model, rel[0])
            j2, P2 = _pin.frame_in_joint(model, rel[1])
            M2 = P2 * _pin.se3(rel[3], rel[2]).inverse()
        else:
            M2 = oM[j2].inverse() * oM[j1] * M1  # second anchor where the first is, at qpos0
        closures.append((name, kind, j1, M1, j2, M2))
    kq, kname = None, None
    if kf is not None:
        kname, by_joint = kf
        kq = _keyframe_q(model, by_joint)
    return ModelFile(
        kind="mjcf",
        model=model,
        closures=closures,
        gravity=gravity,
        qpos0=q0,
        actuated=act,
        bodies=bodies,
        fixed_bodies=_fixed_bodies(model, bodies),
        keyframe=kq,
        keyframe_name=kname,
        path=str(path),
    )


def _keyframe_q(model, by_joint: Mapping[str, np.ndarray]) -> np.ndarray:
    """(nq,) Pinocchio's q of a MuJoCo qpos by joint (quaternions w x y z -> x y z w)."""
    q = _pin.neutral_configuration(model)
    for name, iq, nq in _pin.joint_coordinates(model):
        v = np.asarray(by_joint.get(name, q[iq : iq + nq]), float)
        if nq == 4 and v.size == 4:
            v = np.array([v[1], v[2], v[3], v[0]])
        elif nq == 7 and v.size == 7:
            v = np.concatenate([v[:3], v[4:], v[3:4]])
        if v.size == nq:
            q[iq : iq + nq] = v
    return q


# URDF --------------------------------------------------------------------------------


def _urdf_float(el: ET.Element | None, attr: str, what: str, default: float | None = 0.0):
    text = el.get(attr) if el is not None else None
    if text is None:
        if default is None:
            raise ModelError(f"robot.model: {what} has no {attr}=; add it", key="robot.model")
        return default
    return float(_floats(text, 1, f"{attr} of {what}")[0])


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
        what = f"the <inertia> of link {name!r}"
        g = {k: _urdf_float(it, k, what) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        I = _mat([g["ixx"], g["iyy"], g["izz"], g["ixy"], g["ixz"], g["iyz"]])  # noqa: E741
        R = _rpy_R(rpy)
        mass_el = inn.find("mass")
        if mass_el is None:
            raise ModelError(
                f"robot.model: the <inertial> of link {name!r} has no <mass value=...>; add it",
                key="robot.model",
            )
        out[name] = {
            "mass": _urdf_float(mass_el, "value", f"the <mass> of link {name!r}", None),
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
            if it is None:
                it = ET.SubElement(inn, "inertia")
            for k, x in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), v, strict=True):
                it.set(k, repr(x))


def _urdf_ranges(root: ET.Element) -> dict[str, tuple[float, float]]:
    """Joint -> (lower, upper) as URDF means them [rad, m]; a missing side is unlimited."""
    out = {}
    for j in root.iter("joint"):
        name, kind = j.get("name"), j.get("type")
        if kind == "continuous":
            out[name] = (-math.inf, math.inf)
        elif kind in ("revolute", "prismatic"):
            lim = j.find("limit")
            what = f"the <limit> of joint {name!r}"
            lo = _urdf_float(lim, "lower", what, -math.inf)
            up = _urdf_float(lim, "upper", what, math.inf)
            if lo > up:
                raise ModelError(
                    f"robot.model: {what} has lower {lo:g} above upper {up:g}; fix the file",
                    key="robot.model",
                )
            out[name] = (lo, up)
    return out


def _read_urdf(path: Path, data: bytes, overrides: Mapping[str, Mapping[str, Any]]) -> ModelFile:
    root = _parse(path, data)
    if root.tag != "robot":
        raise ModelError(f"robot.model: {path.name} is not a URDF file (root <{root.tag}>)")
    bodies = _urdf_bodies(root)
    ranges = _urdf_ranges(root)
    for j in root.iter("joint"):  # urdfdom refuses a revolute without <limit>: unlimited
        if j.get("type") in ("revolute", "prismatic") and j.find("limit") is None:
            ET.SubElement(j, "limit", {"effort": "0", "velocity": "0"})
    _check_overrides(overrides, bodies)
    _apply_urdf_overrides(root, overrides)
    model = _with_tempfile(root, ".urdf", _pin.build_urdf, path)
    lo, up = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
    for name, iq, nq in _pin.joint_coordinates(model):
        if name in ranges and nq == 1:
            lo[iq], up[iq] = ranges[name]
    _pin.set_position_limits(model, lo, up)
    return ModelFile(
        kind="urdf",
        model=model,
        qpos0=_pin.neutral_configuration(model),
        bodies=bodies,
        fixed_bodies=_fixed_bodies(model, bodies),
        path=str(path),
    )


def read_model_file(
    path: Path, overrides: Mapping[str, Mapping[str, Any]] | None = None
) -> ModelFile:
    """Parse an MJCF (``.xml``) or URDF (``.urdf``) file; see the module docstring.

    The first read of a file (without overrides) warns (:class:`ModelWarning`, the file
    named) about implausible masses and inertias; a moving body whose inertia is not
    physics is refused.

    Args:
        path: the file.
        overrides: body -> {"mass": kg, "com": (3,) m, "inertia": (6,) kg m^2 about the COM
            [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], body axes}.

    Raises:
        ModelError: missing, special or too large file, bad content, unknown body, a quirk
            that is refused.
    """
    path = Path(path)
    if path.suffix.lower() not in (".urdf", ".xml", ".mjcf"):
        raise _not_a_model(path)
    data = read_model_bytes(path)
    ov = {b: dict(v) for b, v in (overrides or {}).items()}
    key = _file_key(path, data, ov)
    if key is not None and key in _PARSED:
        _PARSED.move_to_end(key)
        return _fresh(_PARSED[key])
    if path.suffix.lower() == ".urdf":
        mf = _read_urdf(path, data, ov)
    else:
        mf = _read_mjcf(path, data, ov)
    used = {b: {**v, **{k: x for k, x in ov.get(b, {}).items()}} for b, v in mf.bodies.items()}
    notes = check_bodies(used, mf.fixed_bodies, set(ov), path.name)
    if not ov:
        for n in notes:
            warnings.warn_explicit(n, ModelWarning, str(path), 0)
    if key is not None:
        _PARSED[key] = _fresh(mf)
        while len(_PARSED) > PARSED_SIZE:
            _PARSED.popitem(last=False)
    return mf


def _file_key(path: Path, data: bytes, ov: Mapping[str, Mapping[str, Any]]) -> tuple | None:
    """What a parse depends on: the file (path and content), the body overrides.

    The content, not the modification time: a file rewritten within the file system's
    time resolution is still a new key. None if the overrides cannot be frozen (the
    parse says why).
    """
    try:
        content = hashlib.sha256(data).digest()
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
