"""Plot of a simulation (matplotlib, lazily imported, Agg backend).

Left: planned and applied efforts against time (like thesis figs 5.4/5.5), with the
saturation limit and the planned crossing. Middle: planned vs simulated path over the
task plane with the Type 2 locus through the planned crossing, traced as a curve by
:func:`crossing.plotting.locus_curve` (the other task coordinates held at the crossing
pose). Right: the task-space tracking error against time (log scale).
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_simulation", "render_simulation"]


def plot_simulation(res, path_png: str | os.PathLike, title: str | None = None) -> None:
    """Write :func:`render_simulation` to ``path_png`` atomically (format from the suffix).

    Raises:
        CrossingError: not a result of :func:`crossing.sim.simulate`, or ``path_png``
            cannot be written (:mod:`crossing.files`; nothing is written then).
    """
    from crossing import files

    fmt = os.path.splitext(os.fspath(path_png))[1].lower().lstrip(".") or "png"
    files.write_bytes(path_png, render_simulation(res, fmt, title))


def _locus_seed(res, plan):
    """(pose (nt,), q (nq,)) at the planned crossing (else the simulated one), or None."""
    from crossing.kinematics import solve_pose

    for t, x, z in ((plan.t, plan.x, plan.type2), (res.t, res.x, res.type2)):
        z = np.asarray(z, float)
        ks = np.where(np.sign(z[:-1]) * np.sign(z[1:]) < 0)[0]
        if len(ks) == 0:
            continue
        k = int(ks[0])
        lam = z[k] / (z[k] - z[k + 1])
        pose = x[k] + lam * (x[k + 1] - x[k])
        tk = t[k] + lam * (t[k + 1] - t[k])
        j = int(np.argmin(np.abs(res.t - tk)))  # the simulated joints nearest in time
        kin = solve_pose(res.extra["mechanism"], pose, res.q_full[j], check_workspace=False)
        return pose, kin.q
    return None


def render_simulation(res, fmt: str = "png", title: str | None = None) -> bytes:
    """The figure of a :class:`crossing.sim.SimulationResult` as image bytes.

    Args:
        res: the result of :func:`crossing.sim.simulate`.
        fmt: image format (png, pdf, svg, jpg).
        title: figure title.

    Returns:
        The image file's bytes (nothing is written).

    Raises:
        CrossingError: ``res`` is not a result of :func:`crossing.sim.simulate`.
    """
    from crossing.errors import CrossingError

    # duck-typed: importing SimulationResult here would make result <-> plot a cycle
    extra = getattr(res, "extra", None)
    if not isinstance(extra, dict) or "plan" not in extra or not hasattr(res, "x"):
        raise CrossingError(
            f"plot_simulation: expected the SimulationResult of simulate(), got "
            f"{type(res).__name__}",
            argument="res",
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = res.extra["plan"]
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(16, 4.8))
    units = list(res.effort_units) or ["N m or N"] * len(res.actuator_names)
    axes = {units[0]: ax1}
    for u in units:  # N and N m on separate y axes (the PAMINSA's slider carries ~310 N)
        if u not in axes:
            axes[u] = ax1.twinx()
            axes[u].set_ylabel(f"effort [{u}]")
    for j, name in enumerate(res.actuator_names):
        ax, c = axes[units[j]], f"C{j}"
        ax.plot(plan.t, plan.tau[:, j], color=c, ls="--", lw=1, label=f"planned tau_{name}")
        ax.plot(res.t, res.tau[:, j], color=c, lw=1.5, label=f"applied tau_{name}")
    if res.saturation is not None:
        for ax in axes.values():
            for s in (-res.saturation, res.saturation):
                ax.axhline(s, color="r", lw=0.8, ls=":")
    k = np.where(np.diff(np.sign(plan.type2)) != 0)[0]
    for i in k:
        ax1.axvline(plan.t[i + 1], color="k", lw=0.8, ls="--")
    for u, ax in axes.items():
        cols = [j for j in range(len(units)) if units[j] == u]
        peak = max(float(np.max(np.abs(res.tau[:, cols]))), 1e-12)
        if np.max(np.abs(plan.tau[:, cols])) > 10 * peak:  # unbounded plan: applied in view
            ax.set_ylim(-2 * peak, 2 * peak)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel(f"effort [{units[0]}]")
    handles = [h for ax in axes.values() for h in ax.get_legend_handles_labels()[0]]
    ax1.legend(handles, [h.get_label() for h in handles], fontsize=7)
    ax1.set_title(f"efforts ({res.controller})")

    ax2.plot(plan.x[:, 0], plan.x[:, 1], "k--", lw=1, label="planned")
    ax2.plot(res.x[:, 0], res.x[:, 1], "b", lw=1.2, label="simulated")
    lo = np.minimum(plan.x.min(0), res.x.min(0))[:2]
    hi = np.maximum(plan.x.max(0), res.x.max(0))[:2]
    pad = 0.15 * max(float(np.max(hi - lo)), 0.05)
    try:  # the locus through the crossing, the other task coordinates as there (decoration)
        from crossing.plotting import locus_curve

        seed = _locus_seed(res, plan)
        if seed is not None:
            curve = locus_curve(
                res.extra["mechanism"],
                seed[0],
                seed[1],
                (lo[0] - pad, hi[0] + pad),
                (lo[1] - pad, hi[1] + pad),
            )
            if len(curve):
                ax2.plot(curve[:, 0], curve[:, 1], "r", lw=1, label="Type 2 locus")
    except (CrossingError, ValueError, ArithmeticError):  # unreachable pose: no locus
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
    from crossing.plotting import figure_bytes

    return figure_bytes(fig, fmt)
