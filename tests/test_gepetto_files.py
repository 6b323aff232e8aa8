"""Gepetto's published five-bars (example-parallel-robots), unmodified, through a crossing.

The files are not part of the project: the test reads a fetched copy of the repository's
``robots`` folder at ``$GEPETTO_ROBOTS`` (default /tmp/gepetto/robots, see docs/robots.md
"Files as they come") and skips when it is absent. The problems are those of the docs.
Reference: the simulation integrates the forward dynamics driven by the planned efforts,
independently of the planner, and must follow the plan through the crossing.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import crossing
from crossing.sim import simulate

ROOT = Path(os.environ.get("GEPETTO_ROBOTS", "/tmp/gepetto/robots"))

CASES = {
    "5bar_linkage": (("y", "z"), [0.022, -0.5], [0.022, -0.15], (0.5, 0.225, 3.5), ""),
    "5bar_linkage_iso3d": (("x", "z"), [0.09, -0.3], [0.09, 0.1], (1.0, 0.5, 1.0), ""),
    "5bar_linkage_iso6d": (
        ("x", "z"),
        [-0.45, 0.116],
        [-0.05, 0.116],
        (0.2, 0.11, 1.0),
        "reference = { mot1 = 0.8606, mot2 = -1.4465, free1 = -2.8841, free2 = -3.0377 }\n",
    ),
}


def _problem_file(tmp_path: Path, name: str) -> Path:
    (a, b), start, end, (tf, ts, sd), extra = CASES[name]
    d = ROOT / name
    text = (
        f'name = "gepetto_{name}"\n[robot]\nmodel = "{d / "robot.urdf"}"\n'
        f'closures = "{d / "robot.yaml"}"\n{extra}[robot.task]\n'
        f'{a} = {{ frame = "effector_frame", kind = "{a}" }}\n'
        f'{b} = {{ frame = "effector_frame", kind = "{b}" }}\n'
        f'[path]\nkind = "line"\nstart = {start}\nend = {end}\n'
        f"[timing]\nduration = {tf}\ncrossing_time = {ts}\ncrossing_speed = {sd}\n"
        "[plan]\nsamples = 101\n"
    )
    out = tmp_path / f"{name}.toml"
    out.write_text(text)
    return out


@pytest.mark.skipif(not ROOT.is_dir(), reason=f"no fetched Gepetto robots at {ROOT}")
@pytest.mark.filterwarnings("ignore::crossing.loaders.inertia.ModelWarning")  # 654,498 kg bodies
@pytest.mark.parametrize("name", sorted(CASES))
def test_gepetto_five_bar_plans_and_simulates_through_its_crossing(name, tmp_path):
    p = crossing.load_problem(str(_problem_file(tmp_path, name)))
    sol = crossing.plan(p, "polynomial")
    assert sol.found and sol.status == "ok", sol.message
    assert sol.locus_times == pytest.approx([p.crossing_time], abs=1e-9)
    res = simulate(p, sol.trajectory)
    assert res.status == "ok", res.status
    assert res.crossings == res.crossings_planned == 1  # the simulated motion crosses once
    assert res.final_mode == res.planned_mode
    assert float(np.max(res.err_task)) < 1e-4  # [m]
