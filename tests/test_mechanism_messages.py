"""Diagnostics of the mechanism core: continuation messages in the path parameter s on
[0, 1], ``crossing check``'s mobility and idle-motion lines."""

import re
from pathlib import Path

import numpy as np
import pytest

from crossing import loaders
from crossing._poses import path_poses
from crossing.cli import main
from crossing.errors import UnreachablePoseError

MODELS = Path(__file__).resolve().parents[1] / "robots" / "models"


def test_continuation_message_speaks_of_s_on_unit_interval():
    spec = loaders.load_robot(
        {"model": "five_bar.xml", "task": {k: {"frame": "C_left", "kind": k} for k in "xy"}},
        MODELS,
    )
    mech = spec.build(spec.defaults)
    X = np.linspace([0.1, 0.345], [0.1, 0.95], 41)  # leaves the workspace on the way up
    with pytest.raises(UnreachablePoseError) as e:
        path_poses(mech, X)
    values = [float(v) for v in re.findall(r"\bs = ([-0-9.e+]+)", str(e.value))]
    assert values and all(0.0 <= v <= 1.0 for v in values), str(e.value)


def test_check_prints_mobility_and_idle_motions(capsys):
    assert main(["check", "five_bar_thesis"]) == 0
    out = capsys.readouterr().out
    assert "mobility       2 (nv = 4 less 2 independent closure rows of 2)" in out
    assert "idle motions   none" in out


def test_task_that_cannot_move_is_named_not_called_a_singular_seed():
    """The MJCF five-bar moves in the x-y plane: a z task coordinate cannot move."""
    from crossing.errors import ModelError

    table = {
        "model": "five_bar.xml",
        "task": {"x": {"frame": "C_left", "kind": "x"}, "z": {"frame": "C_left", "kind": "z"}},
    }
    with pytest.raises(ModelError, match=r"task coordinate z .*cannot move") as e:
        loaders.load_robot(table, MODELS)
    assert "singularity" not in str(e.value)


@pytest.mark.parametrize(
    ("actuated", "tasks", "axes", "says"),
    [
        (["crank", "rocker"], ["roll"], "xyz", r"actuated joints \(2\) and task coordinates \(1\)"),
        (["crank"], ["roll"], "xy", r"mobility less idle motions \(2\) is off: a closure missing"),
    ],
)
def test_count_rule_says_which_term_is_off(actuated, tasks, axes, says):
    from mechanism_models import rssr

    from crossing.errors import ModelError
    from crossing.mechanism import ClosedLoopMechanism, Closure, TaskCoordinate

    mech, q0 = rssr()
    with pytest.raises(ModelError, match=says):
        ClosedLoopMechanism(
            name="rssr",
            model=mech.model,
            closures=[Closure("S2", "rod_end", "rocker_tip", tuple(axes))],
            actuated=actuated,
            tasks=[TaskCoordinate(t, "rocker_frame", "rx") for t in tasks],
            seed=q0,
        )
