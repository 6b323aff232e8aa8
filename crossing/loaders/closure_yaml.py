"""Loop closures from a Gepetto ``robot.yaml`` (example-parallel-robots' format).

A problem names it in place of the ``[[robot.closures]]`` tables::

    [robot]
    model = "robot.urdf"
    closures = "robot.yaml"      # relative to the problem file

The file, as Gepetto's ``loader_tools.completeRobotLoader`` reads it::

    closed_loop: [['closedloop1_A', 'closedloop1_B'], ...]   # pairs of frames
    type: ['6d', ...]        # per pair: 3d (the frames' origins coincide) or 6d (the
                             # frames coincide: origin and orientation)
    name_mot: ['mot1', 'mot2']   # the actuated joints (default robot.actuated)

A pair missing from ``type`` is 6-D, as in Gepetto's loader. The optional
``joint_name``/``joint_type`` lists (joints Gepetto's loader turns into spherical,
universal or fixed ones) are refused with the fix (edit the URDF, or ``robot.locked``
for ``FIXED``). The file is read as a model file is (a regular file of bounded size,
:func:`crossing.loaders.model_bytes.read_model_bytes`) with YAML's safe loader.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crossing.errors import ModelError
from crossing.loaders.model_bytes import read_model_bytes

__all__ = ["ClosureFile", "read_closure_yaml", "KEY"]

KEY = "robot.closures"
_KNOWN = ("closed_loop", "type", "name_mot")


@dataclass(frozen=True)
class ClosureFile:
    """What a ``robot.yaml`` says.

    Attributes:
        pairs: ((frame_a, frame_b, kind), ...), kind "3d" or "6d".
        actuated: the ``name_mot`` joints, in order (empty if absent).
    """

    pairs: tuple[tuple[str, str, str], ...]
    actuated: tuple[str, ...]


def _strings(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) for x in v)


def read_closure_yaml(path: Path) -> ClosureFile:
    """Read a Gepetto ``robot.yaml``; see the module docstring.

    Raises:
        ModelError: not a regular bounded file, not YAML, or not of the format above
            (the message names the file, the entry and the fix).
    """
    import yaml

    path = Path(path)
    data = read_model_bytes(path, KEY)
    try:
        doc = yaml.safe_load(data.decode("utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as e:
        first = (
            "nested too deep"
            if isinstance(e, RecursionError)
            else str(e).splitlines()[0]
            if str(e)
            else type(e).__name__
        )
        raise ModelError(
            f"{KEY}: {path.name} is not a YAML file ({first}); fix it", key=KEY, value=str(path)
        ) from None
    if not isinstance(doc, dict) or "closed_loop" not in doc:
        raise ModelError(
            f"{KEY}: {path.name} has no closed_loop list; write closed_loop: "
            "[['frame_a', 'frame_b'], ...] (Gepetto's robot.yaml)",
            key=KEY,
            value=str(path),
        )
    extra = [k for k in doc if k not in _KNOWN]
    if extra:
        fix = (
            "make those joints spherical/universal in the URDF, or list FIXED ones in robot.locked"
            if {"joint_name", "joint_type"} & set(extra)
            else f"remove it; known entries: {', '.join(_KNOWN)}"
        )
        raise ModelError(
            f"{KEY}: {path.name} has the entry {extra[0]!r}, not read here; {fix}",
            key=KEY,
            value=str(path),
        )
    loops = doc["closed_loop"]
    if (
        not isinstance(loops, list)
        or not loops
        or not all(_strings(p) and len(p) == 2 for p in loops)
    ):
        raise ModelError(
            f"{KEY}: closed_loop of {path.name} must be a non-empty list of frame pairs "
            f"[['frame_a', 'frame_b'], ...], got {str(loops)[:80]}",
            key=KEY,
            value=str(path),
        )
    kinds = doc.get("type", [])
    if not _strings(kinds) or len(kinds) > len(loops):
        raise ModelError(
            f"{KEY}: type of {path.name} must list '3d' or '6d' per closed_loop pair "
            f"({len(loops)}), got {str(kinds)[:80]}",
            key=KEY,
            value=str(path),
        )
    kinds = [k.lower() for k in kinds] + ["6d"] * (len(loops) - len(kinds))
    bad = [k for k in kinds if k not in ("3d", "6d")]
    if bad:
        raise ModelError(
            f"{KEY}: type {bad[0]!r} of {path.name} is not 3d or 6d; write '3d' (origins "
            "coincide) or '6d' (frames coincide)",
            key=KEY,
            value=str(path),
        )
    mot = doc.get("name_mot", [])
    if mot is None:
        mot = []
    if not _strings(mot):
        raise ModelError(
            f"{KEY}: name_mot of {path.name} must be a list of joint names, got {str(mot)[:80]}",
            key=KEY,
            value=str(path),
        )
    return ClosureFile(
        pairs=tuple((a, b, k) for (a, b), k in zip(loops, kinds, strict=True)),
        actuated=tuple(mot),
    )
