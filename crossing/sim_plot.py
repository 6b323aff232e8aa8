"""Plot of a simulation (matplotlib, lazily imported, Agg backend).

Left: planned and applied efforts against time (like thesis figs 5.4/5.5), with the
saturation limit and the planned crossing. Middle: planned vs simulated path over the
task plane with the Type 2 locus (zero contour of the indicator). Right: the task-space
tracking error against time (log scale).
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_simulation"]


def _locus(mech, xlim, ylim, n: int = 61):
    from crossing.errors import CrossingError
    from crossing.kinematics import solve_pose
    from crossing.singularity import type2_indicator

    xs, ys = np.linspace(*xlim, n), np.linspace(*ylim, n)
    Z = np.full((n, n), np.nan)
    for i, y in enumerate(ys):
        q = None
        for j, x in enumerate(xs):
            try:
                kin = solve_pose(mech, np.array([x, y]), q)
            except CrossingError:
                q = None
                continue
            q = kin.q
            Z[i, j] = type2_indicator(mech, kin)
    return xs, ys, Z


def plot_simulation(res, path_png: str | os.PathLike, title: str | None = None) -> None:
    """Write the figure of a :class:`crossing.simulate.SimulationResult` to ``path_png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = res.extra["plan"]
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(16, 4.8))
    for j, name in enumerate(res.actuator_names):
        (line,) = ax1.plot(plan.t, plan.tau[:, j], ls="--", lw=1, label=f"planned tau_{name}")
        ax1.plot(res.t, res.tau[:, j], color=line.get_color(), lw=1.5, label=f"applied tau_{name}")
    if res.saturation is not None:
        for s in (-res.saturation, res.saturation):
            ax1.axhline(s, color="r", lw=0.8, ls=":")
    k = np.where(np.diff(np.sign(plan.type2)) != 0)[0]
    for i in k:
        ax1.axvline(plan.t[i + 1], color="k", lw=0.8, ls="--")
    peak = max(float(np.max(np.abs(res.tau))), 1e-12)
    if np.max(np.abs(plan.tau)) > 10 * peak:  # unbounded plan: keep the applied in view
        ax1.set_ylim(-2 * peak, 2 * peak)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("effort [N m or N]")
    ax1.legend(fontsize=7)
    ax1.set_title(f"efforts ({res.controller})")

    ax2.plot(plan.x[:, 0], plan.x[:, 1], "k--", lw=1, label="planned")
    ax2.plot(res.x[:, 0], res.x[:, 1], "b", lw=1.2, label="simulated")
    if len(res.task_names) == 2:
        lo = np.minimum(plan.x.min(0), res.x.min(0))
        hi = np.maximum(plan.x.max(0), res.x.max(0))
        pad = 0.15 * np.maximum(hi - lo, 1e-3)
        try:
            xs, ys, Z = _locus(
                res.extra["mechanism"],
                (lo[0] - pad[0], hi[0] + pad[0]),
                (lo[1] - pad[1], hi[1] + pad[1]),
            )
            if np.nanmin(Z) < 0 < np.nanmax(Z):
                ax2.contour(xs, ys, Z, levels=[0.0], colors="r", linewidths=1)
                ax2.plot([], [], "r", label="Type 2 locus")
        except Exception:  # the locus is decoration only
            pass
    ax2.set_xlabel(f"{res.task_names[0]} [m]")
    if len(res.task_names) > 1:
        ax2.set_ylabel(f"{res.task_names[1]} [m]")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.legend(fontsize=7)
    ax2.set_title("path")

    ax3.semilogy(res.t, np.maximum(res.err_task, 1e-16))
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("task error [m]")
    ax3.set_title(f"tracking error (max {res.max_err_task:.2e} m)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)
    plt.close(fig)
