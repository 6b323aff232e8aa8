"""crossing.roots.brentq against scipy.optimize.brentq (the reference implementation)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq

from crossing.roots import brentq, brentq_many

CASES = [
    (lambda x: x**3 - 2.0 * x - 5.0, 2.0, 3.0),
    (lambda x: np.cos(x) - x, 0.0, 1.0),
    (lambda x: np.tanh(50.0 * (x - 0.3)), 0.0, 1.0),  # nearly a step
    (lambda x: (x - 0.7) ** 3, 0.0, 1.0),  # triple root
    (lambda x: np.exp(x) - 1e4, 0.0, 20.0),
    (lambda x: np.sin(x), 3.0, 3.3),
    (lambda x: np.sin(30 * x), 0.01, 1.0),  # several roots in the bracket
    (lambda x: 1e-12 * (x - 0.123456789), 0.0, 1.0),  # tiny values
]


@pytest.mark.parametrize("k", range(len(CASES)))
@pytest.mark.parametrize("xtol", [1e-13, 1e-14, 1e-8])
def test_same_root_as_scipy_bit_for_bit(k, xtol):
    f, a, b = CASES[k]
    for lo, hi in ((a, b), (b, a)):
        try:
            ref = scipy_brentq(f, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps)
        except RuntimeError:  # scipy did not converge in 100 iterations: ours returns
            ref = None
        ours = brentq(f, lo, hi, xtol=xtol)
        if ref is not None:
            assert ours == ref
        assert abs(f(ours)) <= max(abs(f(a)), abs(f(b)))


def test_random_functions_bit_for_bit():
    rng = np.random.default_rng(7)
    for _ in range(300):
        r, c, w = rng.uniform(-1, 1), rng.uniform(0.01, 3), rng.uniform(0.5, 20)

        def f(x, r=r, c=c, w=w):
            return (x - r) * (x * x + c) + 0.1 * np.sin(w * x) * (x - r)

        assert brentq(f, -1.5, 1.5, xtol=1e-13) == scipy_brentq(
            f, -1.5, 1.5, xtol=1e-13, rtol=4 * np.finfo(float).eps
        )


def test_ends_and_not_a_bracket():
    assert brentq(lambda x: x - 1.0, 1.0, 2.0) == 1.0
    assert brentq(lambda x: x - 2.0, 1.0, 2.0) == 2.0
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)


def test_brentq_many_is_brentq_on_each_bracket():
    """The batched driver: per bracket brentq's root (or its ValueError), bit for bit."""
    fs = [f for f, _, _ in CASES] + [lambda x: x * x + 1.0]  # the last one: no bracket
    brackets = [(a, b) for _, a, b in CASES] + [(0.0, 1.0)]
    calls = []

    def many(keys, xs):
        calls.append(len(keys))
        return [fs[k](x) for k, x in zip(keys, xs, strict=True)]

    got = brentq_many(many, brackets, xtol=1e-13)
    for k, (a, b) in enumerate(brackets[:-1]):
        assert got[k] == brentq(fs[k], a, b, xtol=1e-13)
    assert isinstance(got[-1], ValueError)
    assert calls[0] == len(brackets) and max(calls) == len(brackets)  # evaluations batched
