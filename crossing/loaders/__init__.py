"""Robots from outside the built-in registry: model files, Python specs, entry points.

- :func:`load_robot` — a ``[robot]`` table with ``model = "<file>"`` (MJCF with its
  ``<connect>``/``<weld>`` closures, or URDF + ``[[robot.closures]]`` or a Gepetto
  ``robot.yaml``) -> :class:`RobotSpec`;
- :func:`spec_from_module` — ``robot.module = "package.module:SPEC"`` -> its RobotSpec;
- :func:`entry_point_robots` — the robots that installed packages register under the
  entry-point group ``crossing.robots`` (name -> ``"package.module:SPEC"``).

See docs/robots.md.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import Any

from crossing.errors import ModelError
from crossing.loaders.files import ModelFile, read_model_file
from crossing.loaders.model_robot import RESERVED_COLUMNS, TABLE_KEYS, load_robot
from robots.base import RobotSpec

__all__ = [
    "load_robot",
    "read_model_file",
    "ModelFile",
    "spec_from_module",
    "entry_point_robots",
    "ENTRY_POINT_GROUP",
    "TABLE_KEYS",
    "RESERVED_COLUMNS",
    "as_spec",
    "check_start",
    "register_object",
    "runtime_robots",
]

ENTRY_POINT_GROUP = "crossing.robots"


def as_spec(obj: Any, key: str = "robot.module", call: bool = False) -> RobotSpec:
    """The :class:`RobotSpec` ``obj``; with ``call``, what calling ``obj()`` returns.

    A problem or a record is data: the robot it names must BE a RobotSpec, never a
    function run on its say-so (``robot.module = "os:system"`` would run a shell).
    Only an installed package's entry point (``crossing.robots``, a choice of the user
    who installed it) may name a function returning a spec: ``call=True`` is for those.

    Raises:
        ModelError: not a RobotSpec (the message names ``key``).
    """
    if call and callable(obj) and not isinstance(obj, RobotSpec):
        obj = obj()
    if not isinstance(obj, RobotSpec):
        what = "a function" if callable(obj) else f"a {type(obj).__name__}"
        raise ModelError(
            f"{key}: names {what}, not a RobotSpec (robots.base.RobotSpec): name the "
            "module attribute that holds the spec object, e.g. my_pkg.my_robot:SPEC (a "
            "function returning a spec is called only when registered under the "
            f"{ENTRY_POINT_GROUP!r} entry points)",
            key=key,
        )
    return obj


def spec_from_module(ref: str) -> RobotSpec:
    """The RobotSpec named by ``"package.module:ATTRIBUTE"`` (``robot.module``).

    The attribute must be a :class:`RobotSpec` object; nothing it names is called
    (:func:`as_spec`). Importing the module runs its top level, as any ``import`` does:
    name only modules you trust (a record's ``robot.module`` is honoured only when the
    problem given names the same module, :func:`crossing.sim.model.nominal_problem`).

    Raises:
        ProblemError: malformed reference, module not importable, no such attribute, or
            not a RobotSpec.
    """
    if not isinstance(ref, str) or ref.count(":") != 1:
        raise ModelError(
            f'robot.module must read "package.module:SPEC", got {ref!r}', key="robot.module"
        )
    mod, attr = (p.strip() for p in ref.split(":"))
    if not all(p.isidentifier() for p in mod.split(".")) or not attr.isidentifier():
        raise ModelError(
            f'robot.module {ref!r}: expected "package.module:SPEC" (Python names)',
            key="robot.module",
        )
    try:
        m = importlib.import_module(mod)
    except ImportError as e:
        raise ModelError(
            f"robot.module: cannot import {mod!r} ({e}); put it on PYTHONPATH or install it",
            key="robot.module",
        ) from None
    if not hasattr(m, attr):
        raise ModelError(
            f"robot.module: module {mod!r} has no attribute {attr!r}", key="robot.module"
        )
    return as_spec(getattr(m, attr))


_EP_CACHE: dict[str, Any] | None = None


def entry_point_robots(refresh: bool = False) -> dict[str, Any]:
    """Map name -> entry point of every robot registered under ``crossing.robots``.

    Read once per process (a scan of the installed packages costs ~10 ms); ``refresh``
    reads again.
    """
    global _EP_CACHE
    if _EP_CACHE is None or refresh:
        _EP_CACHE = {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return dict(_EP_CACHE)


def check_start(spec: RobotSpec, params: Any, start: Any) -> None:
    """Refuse a ``path.start`` that the seed of a model-file robot cannot reach.

    Raises:
        ProblemError: ``path.start`` is not reachable from the seed by continuation (the
            message gives why: workspace boundary, working-mode change, joint limit).
    """
    import numpy as np

    from crossing.continuation import continue_to
    from crossing.errors import UnreachablePoseError

    mech = spec.build(params)
    try:
        continue_to(mech, np.asarray(start, float), mech.seed)
    except UnreachablePoseError as e:
        raise ModelError(f"path.start: {e}", key="path.start", value=list(start)) from None


_RUNTIME: dict[str, RobotSpec] = {}


def runtime_robots() -> dict[str, RobotSpec]:
    """Map name -> the robots given to ``load_problem`` as Python objects in this process."""
    return dict(_RUNTIME)


def register_object(obj: Any) -> str:
    """Make a :class:`RobotSpec` or a built ``ClosedLoopMechanism`` nameable; its name.

    ``crossing.load_problem`` calls this when a problem's ``robot`` is such an object in
    place of the ``[robot]`` table; the problem then names it (``robot.name``) for the rest
    of the process. A mechanism becomes a spec without parameters whose build returns it.

    Raises:
        ProblemError: not a spec or mechanism, or its name is taken by another robot.
    """
    import robots as _robots
    from crossing.mechanism import ClosedLoopMechanism

    if isinstance(obj, ClosedLoopMechanism):
        mech = obj
        spec = RobotSpec(
            name=mech.name,
            description=f"ClosedLoopMechanism {mech.name} given in Python",
            task_names=tuple(mech.task_names),
            actuator_names=tuple(mech.actuator_names),
            defaults={},
            units={},
            build=lambda params: mech,
        )
    elif isinstance(obj, RobotSpec):
        spec = obj
    else:
        raise ModelError(
            f"robot must be a table [robot], a RobotSpec or a ClosedLoopMechanism, got "
            f"{type(obj).__name__}",
            key="robot",
        )
    taken = _robots.REGISTRY.get(spec.name) or _RUNTIME.get(spec.name)
    if (
        taken is not None
        and taken is not spec
        and not (
            isinstance(obj, ClosedLoopMechanism)
            and spec.name in _RUNTIME
            and spec.name not in _robots.REGISTRY
        )
    ):
        raise ModelError(
            f"robot: a robot named {spec.name!r} is already registered; give yours another name",
            key="robot.name",
            value=spec.name,
        )
    if spec.name not in _robots.REGISTRY:
        _RUNTIME[spec.name] = spec
    return spec.name
