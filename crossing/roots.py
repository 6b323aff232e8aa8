"""Brent's bracketed root finder, without importing scipy.optimize.

``scipy.optimize`` takes 0.25-0.45 s to import (with the scipy.linalg it pulls in), half
of a short ``crossing plan``; every plan roots the Type 2 indicator along its path, so
the root finder lives here. It is Brent's method (R. P. Brent, *Algorithms for
Minimization without Derivatives*, 1973, ch. 4) in the arrangement of scipy's
``brentq``; tests/test_roots.py holds it to ``scipy.optimize.brentq``: the same roots,
bit for bit, on the test functions. No plan hinges on that bit pattern: another correct
root finder moves the PAMINSA's s* by 1.6e-14 and the free path still converges
(tests/test_root_choice.py, docs/roots.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence

__all__ = ["brentq", "brentq_many", "brent_steps"]

EPS = 2.220446049250313e-16


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    xtol: float = 2e-12,
    rtol: float = 4 * EPS,
    maxiter: int = 100,
) -> float:
    """A root of ``f`` in ``[a, b]`` where ``f(a)`` and ``f(b)`` differ in sign.

    Args:
        f: scalar function of one float.
        a: one end of the bracket.
        b: the other end.
        xtol: absolute tolerance: the root is returned once the bracket's half-width is
            below ``(xtol + rtol * |x|) / 2``.
        rtol: relative tolerance (see ``xtol``).
        maxiter: iteration cap; the last iterate is returned when it is reached.

    Returns:
        The abscissa of the root.

    Raises:
        ValueError: ``f(a)`` and ``f(b)`` have the same sign (not a bracket).
    """
    steps = brent_steps(a, b, xtol, rtol, maxiter)
    try:
        x = next(steps)
        while True:
            x = steps.send(float(f(x)))
    except StopIteration as done:
        return done.value


def brentq_many(
    f: Callable[[list[int], list[float]], Sequence[float | Exception]],
    brackets: Sequence[tuple[float, float]],
    xtol: float = 2e-12,
    rtol: float = 4 * EPS,
    maxiter: int = 100,
) -> list[float | Exception]:
    """:func:`brentq` on N functions at once, their evaluations batched.

    ``f(indices, xs)`` returns the values of the functions ``indices`` at the abscissae
    ``xs`` (one each), or for a function that cannot be evaluated there an exception
    (its search ends with it); each function's iterates are exactly :func:`brentq`'s.
    Returns per bracket its root, the ValueError :func:`brentq` raises on it, or the
    exception ``f`` gave.
    """
    gens = {k: brent_steps(a, b, xtol, rtol, maxiter) for k, (a, b) in enumerate(brackets)}
    out: list = [None] * len(brackets)
    want = {k: next(g) for k, g in gens.items()}
    while want:
        keys = list(want)
        vals = f(keys, [want[k] for k in keys])
        want = {}
        for k, v in zip(keys, vals, strict=True):
            if isinstance(v, Exception):
                gens[k].close()
                out[k] = v
                continue
            try:
                want[k] = gens[k].send(float(v))
            except StopIteration as done:
                out[k] = done.value
            except ValueError as e:
                out[k] = e
    return out


def brent_steps(
    a: float, b: float, xtol: float = 2e-12, rtol: float = 4 * EPS, maxiter: int = 100
) -> Generator[float, float, float]:
    """:func:`brentq`'s iteration as a generator: yields an abscissa, is sent ``f`` there.

    Returns (``StopIteration.value``) the root; raises ValueError when ``f(a)`` and
    ``f(b)`` (the first two values sent) have the same sign.
    """
    xpre, xcur = float(a), float(b)
    fpre = float((yield xpre))
    fcur = float((yield xcur))
    if fpre * fcur > 0:
        raise ValueError(
            f"f(a) and f(b) must have different signs: f({a}) = {fpre}, f({b}) = {fcur}"
        )
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    xblk = fblk = spre = scur = 0.0
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre, scur = scur, stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = float((yield xcur))
    return xcur
