"""The plot of a planned cycle (:mod:`crossing.cycle`).

Efforts, joint accelerations and the Type 2 indicator against time, with the waypoints,
crossings and payload changes marked (matplotlib, a bare Agg figure: no pyplot).
"""

from __future__ import annotations

import numpy as np

from crossing.cycle import CyclePlan
from crossing.plotting import figure_bytes

__all__ = ["render_cycle"]


def render_cycle(plan: CyclePlan, fmt: str = "png", title: str | None = None) -> bytes:
    """The image file of the cycle's figure in format ``fmt`` (``png``, ``svg``, ``pdf``).

    Three panels against the cycle's time [s]: efforts per actuator, actuated joint
    accelerations (with ``limits.acceleration`` when set, dashed), the Type 2 indicator.
    Vertical lines: each waypoint's arrival and departure (grey, named), each crossing
    (black, dashed), each payload change (green, with the new value).

    Raises:
        ProblemError: the cycle has no trajectory (not planned).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from crossing.errors import ProblemError

    sol = plan.solution
    tr = sol.trajectory
    if tr is None:
        raise ProblemError(f"the cycle was not planned ({sol.status}): nothing to plot")
    fig = Figure(figsize=(16, 4.8))
    FigureCanvasAgg(fig)
    ax1, ax2, ax3 = fig.subplots(1, 3, sharex=True)
    for j, name in enumerate(tr.actuator_names):
        ax1.plot(tr.t, tr.tau[:, j], color=f"C{j}", label=f"tau_{name} [{tr.effort_units[j]}]")
        ax2.plot(tr.t, tr.qdd[:, j], color=f"C{j}", label=f"{name}_dd")
    lim = plan.segments[0].problem.acceleration_limit
    if lim is not None:
        for j, v in enumerate(np.asarray(lim, float)):
            for sgn in (1.0, -1.0):
                ax2.axhline(sgn * v, color=f"C{j}", ls=":", lw=0.8)
    ax3.plot(tr.t, tr.type2, "C0-", lw=1.2, label="type2 indicator")
    ax3.axhline(0.0, color="r", lw=0.8)
    marks = []
    for sp in plan.segments:
        tr_k = sp.solution.trajectory
        t_end = sp.t0 + float(tr_k.t[-1] - tr_k.t[0])
        marks.append((sp.t0, sp.segment.start.name))
        marks.append((t_end, sp.segment.end.name))
        if sp.segment.payload is not None and (
            sp.segment.index == 0
            or plan.segments[sp.segment.index - 1].segment.payload != sp.segment.payload
        ):
            for ax in (ax1, ax2, ax3):
                ax.axvline(sp.t0, color="g", lw=1.2)
            ax1.text(
                sp.t0,
                1.0,
                f" payload {sp.segment.payload:g}",
                transform=ax1.get_xaxis_transform(),
                color="g",
                fontsize=8,
                va="top",
            )
    for t, name in marks:
        for ax in (ax1, ax2, ax3):
            ax.axvline(t, color="0.6", lw=0.8)
        ax3.text(t, 0.02, f" {name}", transform=ax3.get_xaxis_transform(), fontsize=8)
    for tc in sol.locus_times:
        for ax in (ax1, ax2, ax3):
            ax.axvline(tc, color="k", ls="--", lw=0.8)
    ax1.plot([], [], "k--", lw=0.8, label="crossing")
    ax1.plot([], [], color="0.6", lw=0.8, label="waypoint")
    for ax, lab in (
        (ax1, "effort"),
        (ax2, "joint acceleration [rad/s^2 or m/s^2]"),
        (ax3, "type2"),
    ):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    ax1.set_title(f"efforts ({sol.method}: {sol.status})")
    ax2.set_title("actuated joint accelerations")
    ax3.set_title("Type 2 indicator")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return figure_bytes(fig, fmt)
