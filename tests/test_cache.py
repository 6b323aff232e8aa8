"""The timing-independent caches: kinematics shared across masses, never a stale dynamic."""

import numpy as np
import pytest

import crossing
import crossing.analysis as analysis
from crossing import _poses
from crossing.path import LinePath


def _clear():
    _poses._TABLES.clear()
    analysis._CACHE.clear()
    analysis._KIN_CACHE.clear()


def _summary(sol):
    a = sol.analysis
    cond = a.condition
    return a.s_star, np.array([cond.a, cond.b, cond.c]), sol.trajectory.tau


def test_mass_change_serves_no_stale_dynamics(five_bar_problem):
    """A warm plan after a mass change equals a cold plan of the same problem."""
    heavy = five_bar_problem.with_overrides(["robot.m2=3.0", "robot.I3=0.05"])
    _clear()
    crossing.plan(five_bar_problem, "polynomial")  # fills the caches for the thesis masses
    warm = _summary(crossing.plan(heavy, "polynomial"))
    _clear()
    cold = _summary(crossing.plan(heavy, "polynomial"))
    base = _summary(crossing.plan(five_bar_problem, "polynomial"))
    assert warm[0] == pytest.approx(cold[0], abs=1e-12)
    assert np.allclose(warm[1], cold[1], rtol=0, atol=1e-12)
    assert np.allclose(warm[2], cold[2], rtol=0, atol=1e-12)
    # the masses do change the condition and the efforts (else the test could not fail)
    assert warm[0] == base[0]
    assert np.max(np.abs(warm[1] - base[1])) > 1e-3
    assert np.max(np.abs(warm[2] - base[2])) > 1e-3


def test_length_change_resolves(five_bar_problem, monkeypatch):
    """A length is kinematic: the path is scanned again and s* moves."""
    calls = []
    real = analysis.scan_path
    monkeypatch.setattr(analysis, "scan_path", lambda *a, **k: calls.append(1) or real(*a, **k))
    _clear()
    s0 = crossing.plan(five_bar_problem, "polynomial").analysis.s_star
    sol = crossing.plan(five_bar_problem.with_overrides(["robot.L1=0.22"]), "polynomial")
    assert len(calls) == 2
    assert abs(sol.analysis.s_star - s0) > 1e-4


def test_one_scan_across_masses(five_bar_problem, monkeypatch):
    """Five masses of a distal link share one scan; each gets its own condition."""
    calls = []
    real = analysis.scan_path
    monkeypatch.setattr(analysis, "scan_path", lambda *a, **k: calls.append(1) or real(*a, **k))
    _clear()
    path = LinePath(np.asarray(five_bar_problem.path_start), np.asarray(five_bar_problem.path_end))
    conds = []
    for m in (0.5, 1.0, 2.0, 3.0, 4.0):
        mech = crossing.build_mechanism(five_bar_problem.with_overrides([f"robot.m2={m}"]))
        a = analysis.analyse_crossing(mech, path)
        conds.append((a.condition.a, a.condition.b))
    assert len(calls) == 1
    assert len(set(conds)) == 5


def test_inertial_params_from_units(five_bar):
    """The five-bar's kg and kg m^2 parameters, nothing else (its spec's units)."""
    got = _poses.inertial_params(five_bar)
    assert got == {f"m{i}" for i in range(1, 5)} | {f"I{i}" for i in range(1, 5)}


def test_inertial_params_of_a_model_file_robot():
    """A model-file robot's masses and inertias (the loader's units), not its centres of
    mass or gravity."""
    import crossing

    mech = crossing.build_mechanism(crossing.load_problem("three_rrr_line"))
    got = _poses.inertial_params(mech)
    assert got and all(k.endswith((".mass", ".inertia")) for k in got)
    bodies = {k.split(".")[1] for k in mech.params if k.startswith("body.")}
    assert got == {f"body.{b}.{f}" for b in bodies for f in ("mass", "inertia")}
