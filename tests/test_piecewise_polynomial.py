"""Tests of crossing.piecewise_polynomial (segments joined end to end) against each segment
evaluated alone; the single-polynomial module below it knows nothing of it (no re-export,
no import)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crossing.errors import BoundaryConditionError
from crossing.piecewise_polynomial import PiecewisePolynomial, fit_piecewise
from crossing.polynomial import Condition

ROOT = Path(__file__).resolve().parents[1]


def _two_piece():
    shared = [Condition(1.0, 0, 0.5), Condition(1.0, 1, 0.8), Condition(1.0, 2, -0.3)]
    return fit_piecewise(
        [
            (0.0, 1.0, [Condition(0.0, 0, 0.0), Condition(0.0, 1, 0.0), *shared]),
            (1.0, 3.0, [*shared, Condition(3.0, 0, 1.0), Condition(3.0, 1, 0.0)]),
        ]
    )


def test_piecewise_evaluation_and_breakpoints():
    pp = _two_piece()
    assert isinstance(pp, PiecewisePolynomial)
    np.testing.assert_array_equal(pp.breakpoints, [0.0, 1.0, 3.0])
    assert pp.interval == (0.0, 3.0)
    assert len(pp.segments) == 2
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    expected = np.array(
        [
            pp.segments[0](0.0),
            pp.segments[0](0.5),
            pp.segments[1](1.0),
            pp.segments[1](2.0),
            pp.segments[1](3.0),
        ]
    )
    np.testing.assert_allclose(pp(t), expected)
    assert pp(3.0) == pytest.approx(1.0)
    assert pp(3.0, 1) == pytest.approx(0.0, abs=1e-12)
    assert pp(t.reshape(5, 1)).shape == (5, 1)


def test_piecewise_continuity_order():
    pp = _two_piece()
    assert pp.continuity_at(1.0, 4) == 2
    jumps = pp.jumps_at(1, 3)
    np.testing.assert_allclose(jumps[:3], 0.0, atol=1e-10)
    assert abs(jumps[3]) > 1e-3
    with pytest.raises(BoundaryConditionError, match="not an interior breakpoint"):
        pp.continuity_at(2.0, 2)


def test_piecewise_value_jump_reports_minus_one():
    pp = fit_piecewise(
        [(0.0, 1.0, [(0.0, 0, 0.0), (1.0, 0, 1.0)]), (1.0, 2.0, [(1.0, 0, 2.0), (2.0, 0, 0.0)])]
    )
    assert pp.continuity_at(1.0, 2) == -1


def test_piecewise_rejects_gap_and_decreasing():
    with pytest.raises(BoundaryConditionError, match="contiguous"):
        fit_piecewise(
            [(0.0, 1.0, [(0.0, 0, 0.0), (1.0, 0, 1.0)]), (1.5, 2.0, [(1.5, 0, 0.0), (2.0, 0, 1.0)])]
        )
    with pytest.raises(BoundaryConditionError, match="t_end > t_start"):
        fit_piecewise([(1.0, 0.0, [(0.0, 0, 0.0), (1.0, 0, 1.0)])])
    with pytest.raises(BoundaryConditionError, match="no segments"):
        fit_piecewise([])


def test_piecewise_segment_error_names_segment():
    with pytest.raises(BoundaryConditionError, match=r"segment 1: .*cannot be met") as info:
        fit_piecewise(
            [(0.0, 1.0, [(0.0, 0, 0.0), (1.0, 0, 1.0)]), (1.0, 2.0, [(1.0, 1, 0.0), (2.0, 1, 1.0)])]
        )
    assert info.value.data["index"] == 1


# --- one concept, one place ------------------------------------------------------------------


def test_the_piecewise_names_live_only_in_their_module():
    import crossing.polynomial as polynomial

    for name in ("PiecewisePolynomial", "fit_piecewise"):
        assert name not in polynomial.__all__ and name not in dir(polynomial)
        with pytest.raises(AttributeError):
            getattr(polynomial, name)


def test_single_polynomial_module_does_not_load_the_piecewise_one():
    """The lower module stays below: importing crossing.polynomial and fitting with it
    leaves crossing.piecewise_polynomial unimported."""
    code = (
        "import sys, crossing.polynomial as p; p.fit_polynomial([(0, 0, 0.0), (1, 0, 1.0)]); "
        "print('crossing.piecewise_polynomial' in sys.modules)"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.split() == ["False"]
