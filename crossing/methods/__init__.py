"""The planning methods: one module per method, this package is their registry.

A method is a :class:`~crossing.methods.base.Method` (name, typed options read from the
problem, ``plan(problem, mech, path) -> Solution``), defined as ``METHOD`` in the module
``crossing.methods.<name>``. Modules are imported on first use, so that listing the
methods imports nothing heavy (the ``nlp`` method imports CasADi). A new method is one
module here plus its name in :data:`NAMES` (and its test).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from crossing.errors import ProblemError

if TYPE_CHECKING:
    from crossing.methods.base import Method

__all__ = ["NAMES", "get"]

NAMES: tuple[str, ...] = ("polynomial", "piecewise", "quintic", "nlp")
"""Registered method names (the problem's ``plan.method`` choices)."""


def get(name: str) -> Method:
    """The :class:`~crossing.methods.base.Method` called ``name`` (imported on first use).

    Raises:
        ProblemError: ``name`` is not registered (the message lists :data:`NAMES`;
            the key is ``plan.method``).
    """
    if not isinstance(name, str) or name not in NAMES:
        raise ProblemError(
            f"unknown method {name!r} (plan.method); choose one of: {', '.join(sorted(NAMES))}",
            key="plan.method",
            value=name,
            method=name,
        )
    return importlib.import_module(f"crossing.methods.{name}").METHOD
