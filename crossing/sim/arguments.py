"""Checks of the simulator's numeric arguments (one rule, one message form).

A number argument must be a real number (not a bool, not a string), finite, and > 0 (or
>= 0); an integer beyond the float range counts as infinite. Misuse raises
:class:`~crossing.errors.ProblemError` naming the argument (``argument=...``): the CLI
swaps the name for its flag.
"""

from __future__ import annotations

import math

import numpy as np

from crossing.errors import ProblemError

__all__ = ["number"]


def number(
    name: str,
    value: object,
    *,
    positive: bool = True,
    optional: bool = False,
    unit: str = "",
    example: str = "",
) -> float | None:
    """``value`` as a float, or a ProblemError naming ``name``.

    Args:
        name: the argument's name (``step``, ``tolerance``, ...), for the message.
        value: what was given.
        positive: > 0 (else >= 0).
        optional: None passes (and is returned).
        unit: unit for the message, e.g. ``"s"``.
        example: a valid value for the message, e.g. ``"1e-3"``.
    """
    if value is None and optional:
        return None
    hint = f", e.g. {example}" if example else ""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ProblemError(
            f"{name} {value!r}: must be a number{hint}", argument=name, value=repr(value)
        )
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the float range
        v = math.inf
    if not math.isfinite(v) or (v <= 0 if positive else v < 0):
        bound = "> 0" if positive else ">= 0"
        units = f" [{unit}]" if unit else ""
        raise ProblemError(
            f"{name} {v:g}: must be finite and {bound}{units}{hint}", argument=name, value=v
        )
    return v
