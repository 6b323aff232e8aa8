"""The interface every planning method implements (a leaf of :mod:`crossing.methods`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from crossing.solution import Solution

__all__ = ["Method"]


@dataclass(frozen=True)
class Method:
    """A planning method.

    Attributes:
        name: the ``plan.method`` value.
        summary: one line for listings.
        options: ``options(problem) -> dataclass``: the method's typed options, read from
            the problem (raises ``ProblemError`` naming the key when one is missing).
        plan: ``plan(problem, mech, path) -> Solution``; raises only on misuse.
        plans_limits: the method plans against ``limits.*`` (else they are only checked
            on its samples and reported as warnings).
    """

    name: str
    summary: str
    options: Callable[[Any], Any]
    plan: Callable[[Any, Any, Any], Solution]
    plans_limits: bool = False
