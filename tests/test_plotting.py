"""Plan plots: the traced Type 2 locus is singular (checked by fresh pose solves)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crossing
from crossing.kinematics import solve_pose
from crossing.plotting import locus_curve, render_solution
from crossing.singularity import type2_indicator


def test_five_bar_locus_is_singular_and_passes_the_crossing(thesis_solution, five_bar):
    a = thesis_solution.analysis
    curve = locus_curve(five_bar, a.point, a.kin.q, (-0.22, 0.22), (0.03, 0.46))
    assert len(curve) > 20
    # every point, solved afresh from the analytic IK (no warm start), is on the locus
    ind = [type2_indicator(five_bar, solve_pose(five_bar, p)) for p in curve]
    assert np.max(np.abs(ind)) < 1e-5
    # the curve passes through the exact singular point of the thesis line, (0, sqrt(0.06))
    assert np.min(np.linalg.norm(curve - [0.0, np.sqrt(0.06)], axis=1)) < 0.01
    # and spans the window (not a stub)
    assert np.ptp(curve[:, 0]) > 0.3


@pytest.fixture(scope="module")
def paminsa_piecewise():
    problem = crossing.load_problem("paminsa_thesis")
    return crossing.build_mechanism(problem), crossing.plan(problem, "piecewise")


def test_paminsa_slice_through_the_crossing(paminsa_piecewise):
    mech, sol = paminsa_piecewise
    a = sol.analysis
    curve = locus_curve(mech, a.point, a.kin.q, (-0.2, 0.5), (-0.2, 0.2))
    assert len(curve) > 5
    q = a.kin.q
    for p in curve[:: max(1, len(curve) // 8)]:
        pose = np.concatenate([p, a.point[2:]])  # the other coordinates at the crossing
        kin = solve_pose(mech, pose, q)
        assert abs(type2_indicator(mech, kin)) < 1e-5


def test_render_solution_returns_an_image(thesis_solution, five_bar, quintic_solution):
    png = render_solution(thesis_solution, five_bar, "png", title="t")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    svg = render_solution(quintic_solution, five_bar, "svg")
    assert b"<svg" in svg[:500] and b"unbounded near the crossing" in svg


def test_matplotlib_is_imported_only_when_drawing():
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = "import sys, crossing, crossing.plotting; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "False"


@pytest.fixture(scope="module")
def three_rrr():
    problem = crossing.load_problem("three_rrr_line", ["plan.samples=101"])
    return crossing.build_mechanism(problem), crossing.plan(problem)


def test_three_rrr_plot_draws_its_locus(three_rrr):
    """The 3-RRR's line moves mostly in phi: its (x, y) slice at the crossing orientation
    touches the locus in a point (no curve, not a one-point "curve"); the plot draws the
    (x, phi) slice, where the locus is a curve, singular by fresh pose solves."""
    from crossing.plotting import _locus_plane

    mech, sol = three_rrr
    a = sol.analysis
    flat = locus_curve(mech, a.point, a.kin.q, (-0.07, 0.07), (-0.06, 0.06))
    assert flat.shape == (0, 2)
    (i, j), curve, _, _ = _locus_plane(sol.trajectory, mech, a.point, a.kin.q)
    assert (i, j) == (0, 2) and len(curve) > 20
    q = a.kin.q
    for p in curve[:: max(1, len(curve) // 8)]:
        pose = np.array(a.point, float)
        pose[[i, j]] = p
        kin = solve_pose(mech, pose, q)
        q = kin.q
        assert abs(type2_indicator(mech, kin)) < 1e-5
    svg = render_solution(sol, mech, "svg")
    assert b"<!-- Type 2 locus -->" in svg and b"y = " in svg


def test_no_legend_entry_for_a_locus_not_drawn(thesis_solution, five_bar, monkeypatch):
    import crossing.plotting as plotting

    assert b"<!-- Type 2 locus -->" in render_solution(thesis_solution, five_bar, "svg")
    monkeypatch.setattr(plotting, "locus_curve", lambda *a, **k: np.zeros((0, 2)))
    svg = render_solution(thesis_solution, five_bar, "svg")
    assert b"<!-- Type 2 locus -->" not in svg and b"crossing point" in svg


def test_a_plan_plot_does_not_import_pyplot():
    """The plan figure is a bare Figure on an Agg canvas: pyplot's import is not paid by
    ``crossing plan --plot``."""
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = (
        "import sys, crossing\n"
        "from crossing.plotting import render_solution\n"
        "p = crossing.load_problem('five_bar_thesis', ['plan.samples=41'])\n"
        "png = render_solution(crossing.plan(p), crossing.build_mechanism(p), 'png')\n"
        "print(png[:4] == b'\\x89PNG', 'matplotlib.pyplot' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.split() == ["True", "False"], out.stderr[-2000:]


def test_the_locus_does_not_depend_on_the_machine_speed(thesis_solution, five_bar, monkeypatch):
    """The curve ends where the locus does (or at a budget of pose solves), not at a
    wall-clock budget: on a machine 10^4 times slower the same curve is drawn (a loaded
    machine once cut the five-bar's locus short of the window)."""
    import types

    import crossing.plotting as plotting

    a = thesis_solution.analysis
    window = ((-0.22, 0.22), (0.03, 0.46))
    ref = locus_curve(five_bar, a.point, a.kin.q, *window)
    clock = iter(range(0, 10**9, 10))  # every reading 10 s after the last
    monkeypatch.setattr(plotting, "time", types.SimpleNamespace(perf_counter=lambda: next(clock)))
    slow = locus_curve(five_bar, a.point, a.kin.q, *window)
    assert np.ptp(ref[:, 0]) > 0.3 and np.array_equal(slow, ref)


def test_the_figure_worker_draws_the_image_drawn_here(thesis_solution, five_bar):
    """``crossing plan --plot`` draws in a process that imported matplotlib while the plan
    ran: the same bytes as drawn in this process; a worker is used once."""
    from crossing.figure_worker import FigureWorker
    from crossing.plotting import draw_figure, figure_data

    data = figure_data(thesis_solution, five_bar, "t")
    with FigureWorker() as worker:
        image = worker.draw(data, "png")
        assert worker.draw(data, "png") is None
    assert image[:8] == b"\x89PNG\r\n\x1a\n" and image == draw_figure(data, "png")


@pytest.mark.parametrize(
    "code",
    [
        "import sys; sys.stdin.buffer.read(); sys.stdout.write('not an image')",
        "raise SystemExit(3)",
        "import os, signal; os.kill(os.getpid(), signal.SIGKILL)",
    ],
    ids=["wrong answer", "exit 3", "killed"],
)
def test_a_failing_figure_worker_leaves_the_drawing_here(
    thesis_solution, five_bar, monkeypatch, code
):
    import crossing.figure_worker as fw

    here = render_solution(thesis_solution, five_bar, "png", progress=False)
    monkeypatch.setattr(fw, "_CODE", code)
    with fw.FigureWorker() as worker:
        png = render_solution(thesis_solution, five_bar, "png", progress=False, worker=worker)
    assert png == here


def test_an_unused_figure_worker_ends():
    """Closed unused (the plan failed): killed; its input closed (the parent ended): it
    exits by itself, quietly (exit 0, nothing written)."""
    from crossing.figure_worker import FigureWorker

    worker = FigureWorker()
    proc = worker.proc
    worker.close()
    assert proc.poll() is not None and worker.draw({}, "png") is None
    worker = FigureWorker()
    out, _ = worker.proc.communicate(b"", timeout=120)
    assert worker.proc.returncode == 0 and out == b""
