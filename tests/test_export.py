"""``crossing export``: the plan at a drive's rate (issue 26).

Reference: the plan's own interpolation rebuilt here from its CSV columns with SciPy
(cubic Hermite positions and velocities with the planned slopes, cubic-spline efforts),
and the plan's samples themselves where a tick falls on one.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from crossing.cli import main
from crossing.problem import load_problem
from crossing.record import record_path
from crossing.sim import read_plan
from crossing.sim.export import export_plan
from crossing.trajectory import read_csv


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    pb = load_problem("five_bar_thesis")
    path = tmp_path_factory.mktemp("export") / "plan.csv"
    assert main(["plan", "five_bar_thesis", "--out", str(path)]) == 0  # CSV and record
    mech = pb.robot_spec().build(pb.robot_params)
    return path, mech


def test_export_matches_the_plans_interpolation(planned):
    path, mech = planned
    ref = export_plan(read_plan(path, mech), mech, 1000.0)
    cols = read_csv(path)
    t = cols["t"]
    assert ref.t[0] == 0 and ref.t[-1] == pytest.approx(2.0) and len(ref.t) == 2001
    assert np.allclose(np.diff(ref.t), 1e-3, rtol=0, atol=1e-12)
    for i, n in enumerate(mech.actuator_names):
        q = CubicHermiteSpline(t, cols[n], cols[f"{n}_d"])
        qd = CubicHermiteSpline(t, cols[f"{n}_d"], cols[f"{n}_dd"])
        tau = CubicSpline(t, cols[f"tau_{n}"])
        assert np.allclose(ref.q[:, i], q(ref.t), rtol=0, atol=1e-12)
        assert np.allclose(ref.qd[:, i], qd(ref.t), rtol=0, atol=1e-12)
        assert np.allclose(ref.qdd[:, i], qd(ref.t, 1), rtol=0, atol=1e-9)
        assert np.allclose(ref.tau[:, i], tau(ref.t), rtol=0, atol=1e-12)
        # every 5th tick is a plan sample (5 ms grid): the plan's own values there
        on = np.arange(0, 2001, 5)
        assert np.allclose(ref.q[on, i], cols[n], rtol=0, atol=1e-12)
        assert np.allclose(ref.qdd[on, i], cols[f"{n}_dd"], rtol=0, atol=1e-8)
        assert np.allclose(ref.tau[on, i], cols[f"tau_{n}"], rtol=0, atol=1e-12)


def test_cli_export_writes_csv_and_record(planned, tmp_path, capsys):
    path, mech = planned
    out = tmp_path / "drive.csv"
    assert main(["export", str(path), "--rate", "250", "--out", str(out)]) == 0
    cols = read_csv(out)
    assert list(cols)[:5] == ["t", "q1", "q1_d", "q1_dd", "tau_q1"]
    assert len(cols["t"]) == 501  # 2 s at 250 Hz, both ends
    rec = json.loads(record_path(out).read_text())
    assert rec["rate"] == 250.0 and rec["rate_unit"] == "Hz" and rec["rows"] == 501
    assert rec["units"]["q1"] == "rad" and rec["units"]["tau_q1"] == "N m"
    assert rec["units"]["q1_dd"] == "rad/s^2"
    assert main(["export", str(path), "--rate", "-1", "--out", str(tmp_path / "x.csv")]) == 2
    assert "--rate" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
