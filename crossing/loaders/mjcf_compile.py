"""An MJCF tree brought to what MuJoCo's compiler would read, before Pinocchio reads it.

Pinocchio 4.1's MJCF reader and this toolkit's own reading of joint ranges and
references do not follow every compiler option and default class the way MuJoCo does.
So the file is first rewritten here:

- **default classes** (``<default class=...>``, ``class=``, ``childclass=``) are
  resolved into every element's attributes (MuJoCo's inheritance: the main default,
  then the nested classes down to the element's class, then the element's own
  attributes); the ``<default>`` section is then removed;
- ``<compiler angle>`` (degree by default) and ``autolimits`` (true by default: a
  ``range`` limits its joint; false: only with ``limited="true"``) are read into
  :class:`CompilerOptions`;
- every ``euler`` and ``axisangle`` attribute becomes the ``quat`` MuJoCo would compute,
  in the file's ``eulerseq`` (lower case: rotating axes, upper case: fixed axes) and
  ``angle`` (:func:`euler_to_quat`): Pinocchio 4.1 reads a fixed-axes sequence (``XYZ``)
  as the rotating one and a non-unit ``axisangle`` axis as it is, placing bodies and
  sites wrongly;
- ``inertiafromgeom="false"`` (use the ``<inertial>`` elements only) becomes ``auto``
  (Pinocchio's reader fails on a body without one, such as the fixed wrapper body);
  ``inertiafromgeom="true"`` (inertias from the geoms, ``<inertial>`` ignored) is
  refused with the fix: this toolkit takes inertias from ``<inertial>`` only;
- the first ``<keyframe><key qpos=...>`` is read as a configuration by joint name
  (:func:`keyframe`): MuJoCo's qpos order (hinge/slide 1, ball 4 as w x y z, free 7).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from crossing.errors import ModelError

__all__ = ["CompilerOptions", "compile_options", "resolve_defaults", "keyframe", "euler_to_quat"]


@dataclass(frozen=True)
class CompilerOptions:
    """What ``<compiler>`` says, MuJoCo's defaults otherwise.

    Attributes:
        degree: angles of the file (hinge ``ref``/``range``, ``euler``) in degrees.
        autolimits: a ``range`` alone limits its joint (MuJoCo >= 2.3.3 default).
    """

    degree: bool = True
    autolimits: bool = True
    eulerseq: str = "xyz"


def _bool(el: ET.Element, attr: str, default: bool, name: str) -> bool:
    v = el.get(attr)
    if v is None:
        return default
    if v not in ("true", "false"):
        raise ModelError(
            f'robot.model: <compiler {attr}="{v}"> of {name} must be "true" or "false"',
            key="robot.model",
        )
    return v == "true"


def compile_options(root: ET.Element, name: str) -> CompilerOptions:
    """Read ``<compiler>`` (and rewrite ``inertiafromgeom``, see the module docstring).

    Raises:
        ModelError: an unknown ``angle``, ``inertiafromgeom="true"``.
    """
    degree, auto, seq = True, True, "xyz"
    for c in root.iter("compiler"):
        if c.get("eulerseq") is not None:
            seq = c.get("eulerseq")
            if len(seq) != 3 or any(a not in "xyzXYZ" for a in seq):
                raise ModelError(
                    f'robot.model: <compiler eulerseq="{seq}"> of {name} must be 3 of x, y, z '
                    "(rotating axes) or X, Y, Z (fixed axes)",
                    key="robot.model",
                )
        angle = c.get("angle")
        if angle is not None:
            if angle not in ("degree", "radian"):
                raise ModelError(
                    f'robot.model: <compiler angle="{angle}"> of {name} must be "degree" or '
                    '"radian"',
                    key="robot.model",
                )
            degree = angle == "degree"
        auto = _bool(c, "autolimits", auto, name)
        ifg = c.get("inertiafromgeom")
        if ifg == "true":
            raise ModelError(
                f'robot.model: <compiler inertiafromgeom="true"> of {name} takes every '
                "inertia from the geoms, which this toolkit does not read; set "
                'inertiafromgeom="auto" and give each moving body an <inertial pos=... '
                "mass=... diaginertia=...> (MuJoCo's compiled body_inertia, body_ipos)",
                key="robot.model",
            )
        if ifg == "false":
            c.set("inertiafromgeom", "auto")  # same for bodies with <inertial> (all moving)
        elif ifg not in (None, "auto"):
            raise ModelError(
                f'robot.model: <compiler inertiafromgeom="{ifg}"> of {name} must be "false", '
                '"auto" or "true"',
                key="robot.model",
            )
    return CompilerOptions(degree=degree, autolimits=auto, eulerseq=seq)


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def euler_to_quat(root: ET.Element, opts: CompilerOptions, name: str) -> None:
    """Rewrite every ``euler`` and ``axisangle`` of the worldbody as MuJoCo's ``quat``.

    MuJoCo: ``eulerseq`` lower case composes rotations about the rotating axes
    (``xyz``: ``q = qx qy qz``), upper case about the fixed axes (``XYZ``: ``q = qz qy qx``);
    an ``axisangle`` axis need not be unit. Both take ``<compiler angle>``. (Pinocchio 4.1
    reads ``XYZ`` as ``xyz`` and does not normalise the axis: measured 0.2-0.8 m and 250 m
    off on test files.)

    Raises:
        ModelError: an ``euler`` not 3 finite numbers, an ``axisangle`` not 4 (axis != 0).
    """
    wb = root.find("worldbody")
    scale = np.pi / 180 if opts.degree else 1.0
    seq = opts.eulerseq
    for el in wb.iter() if wb is not None else []:
        for attr, n in (("euler", 3), ("axisangle", 4)):
            text = el.get(attr)
            if text is None:
                continue
            try:
                v = np.array([float(t) for t in text.split()])
            except ValueError:
                v = np.array([np.nan])
            bad = v.size != n or not np.all(np.isfinite(v))
            if not bad and attr == "axisangle":
                bad = not np.linalg.norm(v[:3]) > 0
            if bad:
                raise ModelError(
                    f"robot.model: {attr} of <{el.tag} {el.get('name', '')!r}> in {name} must "
                    f"be {n} finite numbers{' (a non-zero axis)' if n == 4 else ''}, got "
                    f"{text!r}; fix the file",
                    key="robot.model",
                )
            if attr == "euler":
                quat = np.array([1.0, 0.0, 0.0, 0.0])
                for a, axis in zip(v * scale, seq, strict=True):  # MuJoCo's rule, by axis
                    q = np.zeros(4)
                    q[0] = np.cos(a / 2)
                    q[1 + "xyz".index(axis.lower())] = np.sin(a / 2)
                    quat = _qmul(q, quat) if axis.isupper() else _qmul(quat, q)
            else:  # the axis need not be unit (MuJoCo normalises it)
                a = v[3] * scale
                u = v[:3] / np.linalg.norm(v[:3])
                quat = np.concatenate([[np.cos(a / 2)], np.sin(a / 2) * u])
            del el.attrib[attr]
            el.set("quat", " ".join(repr(float(x)) for x in quat))
    for c in root.iter("compiler"):
        c.attrib.pop("eulerseq", None)


def _classes(root: ET.Element) -> dict[str, dict[str, dict[str, str]]]:
    """Class -> tag -> attributes, each class with its ancestors' attributes merged."""
    out: dict[str, dict[str, dict[str, str]]] = {}

    def walk(d: ET.Element, inherited: dict[str, dict[str, str]], top: bool) -> None:
        cls = d.get("class", "main" if top else None)
        if cls is None:
            raise ModelError(
                "robot.model: a nested <default> has no class name; add class=...",
                key="robot.model",
            )
        mine = {t: dict(a) for t, a in inherited.items()}
        for child in d:
            if child.tag != "default":
                mine.setdefault(child.tag, {}).update(child.attrib)
        out[cls] = mine
        for child in d:
            if child.tag == "default":
                walk(child, mine, False)

    for d in root.findall("default"):
        walk(d, {}, True)
    return out


def resolve_defaults(root: ET.Element, name: str) -> None:
    """Write the default classes into the elements' attributes; drop ``<default>``.

    Raises:
        ModelError: an element naming an unknown class.
    """
    classes = _classes(root)
    if not classes:
        return

    def attrs(tag: str, cls: str) -> dict[str, str]:
        if cls not in classes:
            raise ModelError(
                f"robot.model: class {cls!r} of a <{tag}> in {name} is not defined; "
                f"classes: {', '.join(classes)}",
                key="robot.model",
            )
        return classes[cls].get(tag, {})

    def walk(el: ET.Element, childclass: str) -> None:
        for child in el:
            cls = child.get("class", childclass)
            if child.tag not in ("body", "inertial"):
                merged = {**attrs(child.tag, cls), **child.attrib}
                child.attrib.clear()
                child.attrib.update(merged)
            child.attrib.pop("class", None)
            nxt = child.attrib.pop("childclass", None) or cls
            if child.tag == "body" and nxt != childclass:
                attrs("body", nxt)  # known class
            walk(child, nxt)

    for section in ("worldbody", "actuator", "equality", "tendon", "sensor"):
        for el in root.findall(section):
            walk(el, el.attrib.pop("childclass", "main"))
    for d in root.findall("default"):
        root.remove(d)


_QPOS_SIZE = {"hinge": 1, "slide": 1, "ball": 4, "free": 7}


def keyframe(root: ET.Element, name: str) -> tuple[str, dict[str, np.ndarray]] | None:
    """(key name, joint -> MuJoCo qpos slice) of the first ``<key>`` with a qpos, or None.

    Joints in MuJoCo's qpos order: the worldbody's bodies depth first, each body's
    joints in order.

    Raises:
        ModelError: a qpos of the wrong length or with a non-finite number.
    """
    keys = [k for kf in root.findall("keyframe") for k in kf.findall("key")]
    keys = [k for k in keys if k.get("qpos") is not None]
    if not keys:
        return None
    key = keys[0]
    label = key.get("name") or "1"
    try:
        qpos = np.array([float(t) for t in key.get("qpos", "").split()])
    except ValueError:
        qpos = np.array([np.nan])
    joints: list[tuple[str, int]] = []
    wb = root.find("worldbody")
    for el in wb.iter() if wb is not None else []:
        if el.tag == "freejoint":
            joints.append((el.get("name", ""), 7))
        elif el.tag == "joint":
            joints.append((el.get("name", ""), _QPOS_SIZE.get(el.get("type", "hinge"), 1)))
    n = sum(k for _, k in joints)
    if qpos.size != n or not np.all(np.isfinite(qpos)):
        raise ModelError(
            f"robot.model: <key {label!r}> of {name} needs qpos of {n} finite numbers (one per "
            f"hinge or slide, 4 per ball, 7 per free joint), got {key.get('qpos')!r}",
            key="robot.model",
        )
    out, i = {}, 0
    for jn, k in joints:
        out[jn] = qpos[i : i + k]
        i += k
    return label, out
