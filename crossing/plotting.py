"""Plots (matplotlib, imported lazily, Agg backend) of a plan.

:func:`render_solution` draws three panels: the efforts per actuator against time (one
y axis per unit), the Type 2 indicator against the path parameter ``s`` with the crossing
marked, and the path over the Type 2 locus in the plane of the first two task
coordinates, the other task coordinates held at the crossing pose (the slice through
the crossing); when that slice touches the locus in a point only (the 3-RRR's line,
which moves mostly in ``phi``), the first pair of task coordinates whose slice cuts it
along a curve. The locus is traced as a curve from the crossing point (predictor along
the secant, corrector along the normal, every pose solve warm-started from the previous
point), a few hundred pose solves at most instead of a grid.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

__all__ = [
    "draw_figure",
    "figure_bytes",
    "figure_data",
    "locus_curve",
    "plot_solution",
    "render_solution",
]


def locus_curve(
    mech,
    point: np.ndarray,
    q_seed: np.ndarray,
    xlim: tuple[float, float],
    ylim: tuple[float, float],
    *,
    steps: int = 45,
    budget_s: float | None = None,
    axes: tuple[int, int] = (0, 1),
    max_solves: int = 1000,
) -> np.ndarray:
    """The Type 2 locus through ``point`` in the plane of two task coordinates.

    The plane of task coordinates ``axes`` (default: the first two); the other task
    coordinates are held at their values in ``point``. Traced in both directions from
    ``point`` until it leaves the window, closes on itself, meets an unreachable pose, or
    ``max_solves`` pose solves are spent (the same curve on any machine and load: the
    five-bar's thesis slice takes 290, 77 points).

    Args:
        mech: the mechanism.
        point: (nt,) a pose on (or within round-off of) the locus [m, rad].
        q_seed: (nq,) joint positions at ``point`` (the warm start).
        xlim: the window in task coordinate ``axes[0]`` (low, high) [m or rad].
        ylim: the window in task coordinate ``axes[1]`` (low, high) [m or rad].
        steps: points per window diagonal (step length = diagonal / steps).
        budget_s: an optional wall-time budget [s] over both directions (None: none; the
            curve then depends on the machine's speed).
        axes: the indices of the two task coordinates of the plane.
        max_solves: the budget of pose solves over both directions.

    Returns:
        (M, 2) points of the curve in order, M >= 2; empty (0, 2) if there is no curve
        (``point`` is not on the locus, or the plane touches the locus in a point).
    """
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    base = np.asarray(point, float).copy()
    ij = list(axes)
    span = np.array([xlim[1] - xlim[0], ylim[1] - ylim[0]], float)
    span[span <= 0] = 1.0  # work in coordinates normalised by the window: u in [0, 1]^2
    ds = 1.0 / steps
    t_end = None if budget_s is None else time.perf_counter() + budget_s
    solves = [0]

    def within_budget() -> bool:
        return solves[0] < max_solves and (t_end is None or time.perf_counter() < t_end)

    def to_xy(u):
        return np.array([xlim[0], ylim[0]]) + u * span

    def f(u, q):
        solves[0] += 1
        pose = base.copy()
        pose[ij] = to_xy(u)
        kin = solve_pose(mech, pose, q, tol=1e-10)
        return type2_indicator(mech, kin), kin.q

    def correct(u, normal, q, slope):
        """Secant along ``normal`` from ``u`` to f = 0; returns (u, q, slope) or None."""
        try:
            f0, q0 = f(u, q)
        except CrossingError:
            return None
        a0, a1 = 0.0, -f0 / slope
        for _ in range(6):
            if abs(a1) > 3 * ds:  # jumped to another branch or diverged
                return None
            try:
                f1, q1 = f(u + a1 * normal, q0)
            except CrossingError:
                return None
            if abs(f1) < 1e-7:
                return u + a1 * normal, q1, slope
            if f1 == f0:
                return None
            slope_new = (f1 - f0) / (a1 - a0)
            if slope_new != 0 and np.isfinite(slope_new):
                slope = slope_new
            a0, f0, q0, a1 = a1, f1, q1, a1 - f1 / slope
        return None

    u0 = (base[ij] - np.array([xlim[0], ylim[0]])) / span
    # the gradient at the seed (two warm pose solves)
    try:
        g0, q0 = f(u0, q_seed)
        h = 1e-5
        gx = (f(u0 + [h, 0.0], q0)[0] - g0) / h
        gy = (f(u0 + [0.0, h], q0)[0] - g0) / h
    except CrossingError:
        return np.zeros((0, 2))
    grad = np.array([gx, gy])
    gn = float(np.linalg.norm(grad))
    if not np.isfinite(gn) or gn == 0:
        return np.zeros((0, 2))
    first = correct(u0, grad / gn, q0, gn)
    if first is None:
        return np.zeros((0, 2))
    u_start, q_start, slope0 = first
    tangent0 = np.array([-grad[1], grad[0]]) / gn
    branches = []
    for sign in (1.0, -1.0):
        pts, q, slope, d = [u_start], q_start, slope0, sign * tangent0
        while within_budget() and len(pts) < 8 * steps:
            normal = np.array([d[1], -d[0]])
            got = correct(pts[-1] + ds * d, normal, q, slope)
            if got is None:
                break
            u, q, slope = got
            step = u - pts[-1]
            if np.linalg.norm(step) < 0.2 * ds:
                break
            d = step / np.linalg.norm(step)
            pts.append(u)
            if np.any(u < -0.05) or np.any(u > 1.05):
                break
            if len(pts) > 4 and np.linalg.norm(u - u_start) < 0.6 * ds:  # closed loop
                pts.append(u_start)
                sign = 0.0
                break
        branches.append(pts)
        if sign == 0.0:
            break
    back = branches[1][::-1] if len(branches) > 1 else []
    uv = np.array(back[:-1] + branches[0]) if back else np.array(branches[0])
    if len(uv) < 2:  # the plane touches the locus in a point: no curve to draw
        return np.zeros((0, 2))
    return np.array([to_xy(u) for u in uv])


def _window(v: np.ndarray, pad_min: float = 0.05) -> tuple[float, float]:
    pad = 0.6 * max(float(np.ptp(v)), pad_min)
    return float(v.min() - pad), float(v.max() + pad)


def _locus_plane(traj, mech, point, q):
    """The plane of the path panel: ``(axes, curve, xlim, ylim)``.

    The first two task coordinates if the locus crosses their slice at the crossing pose
    as a curve; else the first pair of task coordinates (in order) whose slice does (the
    3-RRR's line moves mostly in ``phi``: its (x, y) slice at the crossing orientation
    touches the locus in a point, its (x, phi) slice cuts it along a curve); else the
    first two with no curve.
    """
    import itertools

    nt = traj.x.shape[1]
    first = None
    for ij in itertools.combinations(range(nt), 2):
        xlim, ylim = _window(traj.x[:, ij[0]]), _window(traj.x[:, ij[1]])
        curve = (
            np.zeros((0, 2)) if point is None else locus_curve(mech, point, q, xlim, ylim, axes=ij)
        )
        if first is None:
            first = (ij, curve, xlim, ylim)
        if len(curve) or point is None:
            return ij, curve, xlim, ylim
    return first


def _locus_seed(sol, mech):
    """(pose, q) on the locus: the planned crossing, else the first sign change of type2."""
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    if sol.analysis is not None:
        return np.asarray(sol.analysis.point, float), np.asarray(sol.analysis.kin.q, float)
    traj = sol.trajectory
    z = np.asarray(traj.type2)
    ks = np.where(np.sign(z[:-1]) * np.sign(z[1:]) < 0)[0]
    if len(ks) == 0 or traj.q_full is None:
        return None
    k = int(ks[0])
    x0, x1, z0, z1 = traj.x[k], traj.x[k + 1], z[k], z[k + 1]
    lam = z0 / (z0 - z1)
    try:
        kin = solve_pose(mech, x0 + lam * (x1 - x0), traj.q_full[k], check_workspace=False)
        type2_indicator(mech, kin)
    except CrossingError:
        return None
    return x0 + lam * (x1 - x0), kin.q


def plot_solution(sol, mech, path_png: str | os.PathLike, title: str | None = None) -> None:
    """Write :func:`render_solution` to ``path_png`` atomically (format from the suffix)."""
    from crossing import files

    fmt = os.path.splitext(os.fspath(path_png))[1].lower().lstrip(".") or "png"
    files.write_bytes(path_png, render_solution(sol, mech, fmt, title))


def _task_unit(name: str) -> str:
    return "rad" if name.lower() in ("phi", "theta", "psi", "rz", "rx", "ry", "alpha") else "m"


def render_solution(
    sol,
    mech,
    fmt: str = "png",
    title: str | None = None,
    progress: bool = True,
    worker=None,
) -> bytes:
    """The plan's figure: efforts, Type 2 indicator against s, path over the locus slice.

    Args:
        sol: a :class:`crossing.solution.Solution` with a trajectory.
        mech: the mechanism (for the locus).
        fmt: image format (png, pdf, svg, jpg).
        title: figure title.
        progress: a line on stderr when the figure takes more than 1 s.
        worker: a :class:`crossing.figure_worker.FigureWorker` that draws it (matplotlib
            imported there while the plan ran); None, or a worker that fails: drawn here.

    Returns:
        The image file's bytes (nothing is written).
    """
    import threading

    t_start = time.perf_counter()
    notice = threading.Timer(
        1.0, lambda: print("crossing: drawing the plot (locus, figure) ...", file=sys.stderr)
    )
    notice.daemon = True
    if progress:
        notice.start()
    try:
        data = figure_data(sol, mech, title)
        image = worker.draw(data, fmt) if worker is not None else None
        return image if image is not None else draw_figure(data, fmt)
    finally:
        notice.cancel()
        elapsed = time.perf_counter() - t_start
        if progress and elapsed > 1.0:
            print(f"crossing: plot drawn in {elapsed:.1f} s", file=sys.stderr)


def figure_data(sol, mech, title: str | None = None) -> dict:
    """What the plan's figure draws, as plain numbers and strings (no matplotlib).

    Args:
        sol: a :class:`crossing.solution.Solution` with a trajectory.
        mech: the mechanism (the locus is traced here: pose solves).
        title: figure title.

    Returns:
        A dict of numpy arrays, floats, strings and lists (picklable) for
        :func:`draw_figure`: ``t`` (N,) [s], ``tau`` (N, na) [N or N m], ``units``,
        ``actuators``, ``s`` (N,) [-], ``type2`` (N,) [-], ``path`` (N, 2) in the plane of
        ``axes`` (task coordinate names), the locus ``curve`` (M, 2), ``point`` (2,) or
        None, ``xlim``/``ylim``, ``plane_units``, the slice text, the crossing's ``ts``
        [s] and ``s_star`` [-] (or None), ``method``, ``status``, ``free``, ``title``.
    """
    traj = sol.trajectory
    s_star = None
    if sol.analysis is not None:
        s_star = float(sol.analysis.s_star)
    elif traj.crossing_index is not None:
        s_star = float(traj.s[traj.crossing_index])
    seed = _locus_seed(sol, mech)
    point, q = seed if seed is not None else (None, None)
    (i, j), curve, xlim, ylim = _locus_plane(traj, mech, point, q)
    names = list(traj.task_names)
    slice_text = ""
    if point is not None:
        slice_text = ", ".join(
            f"{n} = {point[k]:.4g} {_task_unit(n)}" for k, n in enumerate(names) if k not in (i, j)
        )
    return {
        "t": np.asarray(traj.t, float),
        "tau": np.asarray(traj.tau, float),
        "units": list(traj.effort_units),
        "actuators": list(traj.actuator_names),
        "s": np.asarray(traj.s, float),
        "type2": np.asarray(traj.type2, float),
        "path": np.asarray(traj.x[:, [i, j]], float),
        "axes": [names[i], names[j]],
        "plane_units": [_task_unit(names[i]), _task_unit(names[j])],
        "curve": np.asarray(curve, float),
        "point": None if point is None else np.asarray(point, float)[[i, j]],
        "xlim": tuple(map(float, xlim)),
        "ylim": tuple(map(float, ylim)),
        "slice": slice_text,
        "ts": None if sol.crossing_time is None else float(sol.crossing_time),
        "s_star": s_star,
        "method": str(sol.method),
        "status": str(sol.status),
        "free": (sol.extra or {}).get("path") == "free",
        "title": title,
    }


def draw_figure(data: dict, fmt: str = "png") -> bytes:
    """The plan's figure from :func:`figure_data`: three panels, the image's bytes."""
    # a bare Figure on an Agg canvas: no pyplot import (docs/planning.md, the plot's cost)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(16, 4.8))
    FigureCanvasAgg(fig)
    ax1, ax2, ax3 = fig.subplots(1, 3)
    t, tau, eff_units = data["t"], data["tau"], data["units"]

    # 1. efforts per actuator, one y axis per unit
    units = list(dict.fromkeys(eff_units))
    axes = {units[0]: ax1}
    if len(units) > 1:  # N and N m on separate y axes
        axes[units[1]] = ax1.twinx()
        axes[units[1]].set_ylabel(f"effort [{units[1]}]")
    for j, name in enumerate(data["actuators"]):
        u = eff_units[j]
        axes[u].plot(t, tau[:, j], color=f"C{j}", label=f"tau_{name} [{u}]")
    if data["ts"] is not None:
        ax1.axvline(data["ts"], color="k", ls="--", lw=0.8, label="crossing")
    if data["status"] == "crossing_violated":  # the quintic: unbounded near the crossing
        for u, ax in axes.items():
            cols = [j for j, uj in enumerate(eff_units) if uj == u]
            lim = 5 * np.percentile(np.abs(tau[:, cols]), 90)
            ax.set_ylim(-lim, lim)
        ax1.text(
            0.5,
            0.02,
            "efforts unbounded near the crossing (clipped)",
            transform=ax1.transAxes,
            ha="center",
            fontsize=8,
            color="firebrick",
            bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
        )
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel(f"effort [{units[0]}]")
    ax1.set_title(f"efforts ({data['method']}: {data['status']})", y=1.0)
    ax1.grid(True, alpha=0.3)
    handles = [h for a in axes.values() for h in a.get_legend_handles_labels()[0]]
    ax1.legend(handles, [h.get_label() for h in handles], fontsize=8)

    # 2. Type 2 indicator against s
    ax2.plot(data["s"], data["type2"], "C0-", lw=1.5, label="type2 indicator")
    ax2.axhline(0.0, color="r", lw=0.8)
    s_star = data["s_star"]
    if s_star is not None:
        ax2.axvline(s_star, color="k", ls="--", lw=0.8, label=f"crossing s* = {s_star:.4g}")
    ax2.set_xlabel("s = t/tf (free path) [-]" if data["free"] else "s (path parameter) [-]")
    ax2.set_ylabel("signed Type 2 indicator [-]")
    ax2.set_title("distance to the Type 2 locus along the path", y=1.0)
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)

    # 3. path over the locus, in the slice through the crossing
    curve, point = data["curve"], data["point"]
    x, y = data["path"][:, 0], data["path"][:, 1]
    if point is not None:
        if len(curve):  # never a legend entry for a curve that is not drawn
            ax3.plot(curve[:, 0], curve[:, 1], "r-", lw=1.2, label="Type 2 locus")
        ax3.plot(point[0], point[1], "ko", label="crossing point")
    sign = np.sign(data["type2"])
    for sg, color, label in ((1, "C0", "path, type2 > 0"), (-1, "C2", "path, type2 < 0")):
        m = np.where(sign == sg, 1.0, np.nan)
        if np.any(sign == sg):
            ax3.plot(x * m, y * m, color=color, lw=2, label=label)
    ax3.set_xlim(*data["xlim"])
    ax3.set_ylim(*data["ylim"])
    (nx, ny), (ux, uy) = data["axes"], data["plane_units"]
    if ux == uy:
        ax3.set_aspect("equal")
    ax3.set_xlabel(f"{nx} [{ux}]")
    ax3.set_ylabel(f"{ny} [{uy}]")
    ax3.set_title(
        "path over the Type 2 locus"
        + (f"\n(slice at the crossing: {data['slice']})" if data["slice"] else ""),
        fontsize=10,
        y=1.0,
    )
    ax3.grid(True, alpha=0.3)
    ax3.legend(fontsize=8)
    if data["title"]:
        fig.suptitle(data["title"])
    for ax in fig.axes:  # at most 6 ticks an axis: every tick is artists to build and draw
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
    # fixed margins: tight_layout measures every label (docs/planning.md, the plot's cost)
    fig.subplots_adjust(left=0.05, right=0.95, bottom=0.11, top=0.86, wspace=0.45)
    return figure_bytes(fig, fmt)


def figure_bytes(fig, fmt: str, dpi: int = 110) -> bytes:
    """The image file of a matplotlib figure in format ``fmt`` (the figure is closed)."""
    import io

    buf = io.BytesIO()
    try:
        # PNG at zlib level 1: a third of the default's encoding time, ~15 % larger
        kw = {"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}
        fig.savefig(buf, format=fmt, dpi=dpi, **kw)
    finally:
        plt = sys.modules.get("matplotlib.pyplot")  # a pyplot figure is released there
        if plt is not None and getattr(fig.canvas, "manager", None) is not None:
            plt.close(fig)
    return buf.getvalue()
