"""The backwards-law remedy search (``forward_timing``) held to the linear scan it replaced.

The scan fitted every crossing time of a 1 % grid in the order of their distance to
``s* tf``, speed after speed; the search bisects. Both are run here on laws that trigger
the remedy (the five-bar's and the PAMINSA's, polynomial and piecewise), and the search's
core on synthetic margins against a brute-force scan.
"""

from __future__ import annotations

import numpy as np
import pytest

import crossing
from crossing.analysis import analyse_crossing
from crossing.errors import CrossingError
from crossing.methods._crossing_law import (
    COARSE_STRIDE,
    CrossingLawOptions,
    _nearest_forward,
    forward_timing,
)
from crossing.path import LinePath
from crossing.timing import eighth_order_crossing_law, piecewise_crossing_law


def _scan(make, ana, o):
    """The former linear scan, verbatim: the reference."""
    tf = o.duration
    cand = np.linspace(0.02 * tf, 0.98 * tf, 97)
    cand = cand[np.argsort(np.abs(cand - ana.s_star * tf))]
    tt = np.linspace(0.0, tf, 2001)
    speeds = [o.crossing_speed] + [k / tf for k in (1.0, 0.75, 1.25, 0.5, 1.5)]
    for sd in speeds:
        sdd = ana.condition.required_acceleration(sd)
        for ts in cand:
            try:
                law = make(0.0, ts, tf, 0.0, ana.s_star, 1.0, sd, sdd)
            except CrossingError:
                continue
            v = law(tt, 1)
            if np.min(v) >= -1e-9 * max(1.0, float(np.max(np.abs(v)))):
                return float(ts), float(sd)
    return None


def _counted(make):
    calls = [0]

    def wrapped(*args):
        calls[0] += 1
        return make(*args)

    return wrapped, calls


# (problem, duration factor, crossing speed x tf, law): each runs backwards at its speed;
# the answers: another speed at s* tf; the given speed one step off s* tf; the PAMINSA
# law whose forward crossing times are two intervals, the far one nearer to s* tf
CASES = [
    ("five_bar_thesis", 1.0, 2.0, piecewise_crossing_law),
    ("five_bar_thesis", 1.0, 3.0, eighth_order_crossing_law),
    ("five_bar_thesis", 1.0, 2.0, eighth_order_crossing_law),
    ("paminsa_thesis", 1.0, 0.05, eighth_order_crossing_law),
    ("paminsa_thesis", 0.5, 1.0, piecewise_crossing_law),
]


@pytest.fixture(scope="module")
def setups():
    out = {}
    for name in {c[0] for c in CASES}:
        p = crossing.load_problem(name)
        mech = crossing.build_mechanism(p)
        path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
        out[name] = (p, mech, path)
    return out


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}-{c[3].__name__}")
def test_search_returns_the_scans_timing_with_fewer_fits(setups, case):
    name, tf_factor, sd_tf, make = case
    p, mech, path = setups[name]
    tf = float(p.duration) * tf_factor
    sd = sd_tf / tf
    ana = analyse_crossing(mech, path, sd)
    o = CrossingLawOptions(tf, 0.5 * tf, sd, 101)
    m_scan, n_scan = _counted(make)
    m_new, n_new = _counted(make)
    ref = _scan(m_scan, ana, o)
    got = forward_timing(m_new, ana, o)
    assert ref is not None and n_scan[0] > 1  # the case triggers a search
    assert got == ref  # the same grid point (the scan's resolution: exactly), same speed
    assert n_new[0] <= n_scan[0]


def test_search_core_matches_a_brute_force_scan_on_synthetic_margins():
    rng = np.random.default_rng(2013)
    n = 97
    for _ in range(400):
        target = rng.uniform(-2.0, n + 1.0)
        order = np.argsort(np.abs(np.arange(n) - target))
        kinds = rng.integers(0, 3)  # none, one or two forward intervals
        feasible = np.zeros(n, bool)
        for _ in range(kinds):
            a = int(rng.integers(0, n))
            w = int(rng.integers(COARSE_STRIDE, 30))
            feasible[a : a + w] = True
        # a margin negative off the intervals (growing with the distance), >= 0 on them
        idx = np.flatnonzero(feasible)
        dist = np.array([np.min(np.abs(idx - k)) if idx.size else 50 for k in range(n)])
        m = np.where(feasible, rng.uniform(0.0, 1e-9, n), -(dist + rng.uniform(0, 0.5, n)))
        calls = []

        def margin(k, m=m, calls=calls):
            calls.append(k)
            return float(m[k])

        brute = next((int(k) for k in order if m[k] >= 0.0), None)
        assert _nearest_forward(margin, order) == brute
        assert len(set(calls)) <= 45
