"""Plots (matplotlib, imported lazily, Agg backend): efforts and the path over the locus."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_solution", "render_solution"]


def _locus_points(mech, xlim, ylim, rest=None, n: int = 81):
    """Type 2 indicator on a grid of the first two task coordinates (others = ``rest``)."""
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    xs = np.linspace(*xlim, n)
    ys = np.linspace(*ylim, n)
    Z = np.full((n, n), np.nan)
    base = None if rest is None or len(rest) == 0 else np.asarray(rest, float)
    for i, y in enumerate(ys):
        q = None
        for j, x in enumerate(xs):
            pose = np.array([x, y]) if base is None else np.concatenate([[x, y], base])
            try:
                kin = solve_pose(mech, pose, q)
            except CrossingError:
                try:
                    kin = solve_pose(mech, pose)
                except CrossingError:
                    q = None
                    continue
            q = kin.q
            Z[i, j] = type2_indicator(mech, kin)
    return xs, ys, Z


def plot_solution(sol, mech, path_png: str | os.PathLike, title: str | None = None) -> None:
    """Write :func:`render_solution` to ``path_png`` atomically (format from the suffix)."""
    from crossing import files

    fmt = os.path.splitext(os.fspath(path_png))[1].lower().lstrip(".") or "png"
    files.write_bytes(path_png, render_solution(sol, mech, fmt, title))


def render_solution(sol, mech, fmt: str = "png", title: str | None = None) -> bytes:
    """Efforts against time with the crossing marked, and the path over the Type 2 locus.

    Args:
        sol: a :class:`crossing.planning.Solution` with a trajectory.
        mech: the mechanism (for the locus).
        fmt: image format (png, pdf, svg, jpg).
        title: figure title.

    Returns:
        The image file's bytes (nothing is written).
    """
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj = sol.trajectory
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    units = sorted(set(traj.effort_units))
    axes = {units[0]: ax1}
    if len(units) > 1:  # N and N m on separate y axes
        axes[units[1]] = ax1.twinx()
        axes[units[1]].set_ylabel(f"effort [{units[1]}]")
    for j, name in enumerate(traj.actuator_names):
        u = traj.effort_units[j]
        axes[u].plot(traj.t, traj.tau[:, j], color=f"C{j}", label=f"tau_{name} [{u}]")
    if sol.crossing_time is not None:
        ax1.axvline(sol.crossing_time, color="k", ls="--", lw=0.8, label="crossing")
    if sol.status == "crossing_violated":
        lim = 5 * np.percentile(np.abs(traj.tau), 90)
        ax1.set_ylim(-lim, lim)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel(f"effort [{units[0]}]")
    ax1.set_title(f"efforts ({sol.method}: {sol.status})")
    ax1.grid(True, alpha=0.3)
    handles = [h for a in axes.values() for h in a.get_legend_handles_labels()[0]]
    ax1.legend(handles, [h.get_label() for h in handles], fontsize=8)

    x, y = traj.x[:, 0], traj.x[:, 1]
    pad = 0.6 * max(np.ptp(x), np.ptp(y), 0.05)
    xlim = (x.min() - pad, x.max() + pad)
    ylim = (y.min() - pad, y.max() + pad)
    xs, ys, Z = _locus_points(mech, xlim, ylim, traj.x[0, 2:])
    if np.any(np.isfinite(Z)):
        ax2.contourf(xs, ys, np.sign(Z), levels=[-1.5, 0, 1.5], colors=["#e8eef8", "#f8efe8"])
        ax2.contour(xs, ys, Z, levels=[0.0], colors="r", linewidths=1.2)
    ax2.plot(x, y, "b-", lw=2, label="planned path")
    if sol.analysis is not None:
        p = sol.analysis.point
        ax2.plot(p[0], p[1], "ko", label="crossing point")
    ax2.plot([], [], "r-", label="Type 2 locus")
    ax2.set_aspect("equal")
    ax2.set_xlabel(f"{traj.task_names[0]} [m]")
    ax2.set_ylabel(f"{traj.task_names[1]} [m]")
    ax2.set_title("path over the singular locus")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=fmt, dpi=110)
    finally:
        plt.close(fig)
    return buf.getvalue()
