"""``crossing robust`` and :func:`crossing.robust` (issue 26): Monte Carlo of a crossing.

The trials are checked against direct :func:`crossing.sim.simulate` runs with the drawn
factors, and the same seed must give the same trials (CLI and API alike).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import crossing
from crossing.cli import main
from crossing.errors import ProblemError
from crossing.problem import load_problem
from crossing.sim import simulate
from crossing.sim.robust import draw_factors, parse_spread

STEP = 2.5e-3


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    pb = load_problem("five_bar_thesis")
    path = tmp_path_factory.mktemp("robust") / "plan.csv"
    assert main(["plan", "five_bar_thesis", "--out", str(path)]) == 0  # CSV and record
    return pb, path


def test_spread_globs_and_errors(setup):
    pb, _ = setup
    assert parse_spread(["robot.m*=10%"], pb) == {f"m{i}": 0.1 for i in range(1, 5)}
    assert parse_spread({"robot.I2": 0.05, "robot.m1": "2%"}, pb) == {"I2": 0.05, "m1": 0.02}
    with pytest.raises(ProblemError, match="matches no scalable"):
        parse_spread(["robot.zz*=1%"], pb)
    with pytest.raises(ProblemError, match="below 100"):
        parse_spread(["robot.m1=150%"], pb)


def test_draws_are_uniform_in_the_box_and_seeded():
    f1, s1 = draw_factors({"m1": 0.1, "I1": 0.05}, 500, 7)
    f2, s2 = draw_factors({"m1": 0.1, "I1": 0.05}, 500, 7)
    assert f1 == f2 and s1 == s2
    m1 = np.array([f["m1"] for f in f1])
    assert np.all(np.abs(m1 - 1) <= 0.1) and abs(np.mean(m1) - 1) < 0.01
    assert np.std(m1) == pytest.approx(0.1 / np.sqrt(3), rel=0.1)  # uniform on +-0.1
    assert draw_factors({"m1": 0.1}, 3, 8)[0] != draw_factors({"m1": 0.1}, 3, 7)[0]


def test_same_seed_same_trials_cli_and_api(setup, tmp_path):
    pb, path = setup
    out = tmp_path / "r.json"
    argv = [
        "robust",
        "five_bar_thesis",
        str(path),
        "--controller",
        "feedforward",
        "--trials",
        "2",
        "--spread",
        "robot.m*=20%",
        "--seed",
        "5",
        "--step",
        str(STEP),
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    rec = json.loads(out.read_text())
    for key in ("trials", "ok", "success_fraction", "controller", "rate"):
        assert key in rec
    assert rec["trials"] == 2 and rec["controller"] == "feedforward" and rec["rate"] is None
    res = crossing.robust(pb, path, "feedforward", 2, ["robot.m*=20%"], seed=5, step=STEP)
    assert [t.factors for t in res.trials] == [r["factors"] for r in rec["runs"]]
    assert [t.max_err_task for t in res.trials] == [r["max_err_task"] for r in rec["runs"]]
    assert rec["ok"] == res.ok == sum(r["status"] == "ok" for r in rec["runs"])
    assert rec["success_fraction"] == res.ok / 2
    # each trial is the simulation of its drawn robot
    t0 = res.trials[0]
    direct = simulate(pb, path, "feedforward", mismatch=t0.factors, step=STEP)
    assert direct.max_err_task == t0.max_err_task and direct.status == t0.status
    assert t0.factors == draw_factors({f"m{i}": 0.2 for i in range(1, 5)}, 2, 5)[0][0]


def test_cli_robust_misuse_exits_2(setup, tmp_path, capsys):
    _, path = setup
    base = ["robust", "five_bar_thesis", str(path)]
    assert main([*base, "--spread", "robot.nope=5%", "--trials", "1"]) == 2
    assert "--spread" in capsys.readouterr().err
    assert main([*base, "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err
