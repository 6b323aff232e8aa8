"""``crossing check --timing``: the (ts, s_d) plane of the problem's crossing law.

Every law of the automatic timing's search (:mod:`crossing.auto_timing`) is listed by
outcome; the best one and the problem's own timing are printed; ``--plot`` draws the
validity map (outcome per law, the peak effort of the valid ones).
"""

from __future__ import annotations

from crossing.cli.outputs import plot_format, write


def print_timing_map(problem, mech, path, ana, plot: str | None) -> int:
    """Search and print the (ts, s_d) plane; write the figure to ``plot``; exit code 0."""
    import numpy as np

    from crossing.auto_timing import AUTO, CODES, search_timing
    from crossing.timing import eighth_order_crossing_law, piecewise_crossing_law

    method = problem.method if problem.method in ("polynomial", "piecewise") else "polynomial"
    make = eighth_order_crossing_law if method == "polynomial" else piecewise_crossing_law
    auto = problem.with_overrides({"timing.crossing_time": AUTO, "timing.crossing_speed": AUTO})
    res = search_timing(auto, mech, path, method, make, ana)
    print(f"timing ({method}) {res.summary()}")
    if res.found:
        print(
            f"  best         timing.crossing_time = {res.crossing_time:.6g} s, "
            f"timing.crossing_speed = {res.crossing_speed:.6g} 1/s (least peak "
            f"{np.nanmin(res.peak):.4g}{'' if problem.effort_limit is None else ' of the limit'})"
        )
    else:
        print("  best         none: no valid law in the plane")
    if plot is not None:
        write({plot: _figure(res, problem, plot_format(plot), CODES)})
        print(f"wrote {plot}")
    return 0


def _figure(res, problem, fmt: str, codes) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from crossing.plotting import figure_bytes

    colours = ["#ffffff", "#7f7f7f", "#c9c9c9", "#9ecae1", "#f2c48d", "#f0a0a0"]
    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
    ts, sd = res.times, res.speeds
    ax.pcolormesh(
        ts, sd, res.code.T, cmap=ListedColormap(colours), vmin=-0.5, vmax=5.5, shading="nearest"
    )
    if np.any(res.code == 0):
        from matplotlib.colors import LogNorm

        m = ax.pcolormesh(ts, sd, res.peak.T, cmap="viridis", shading="nearest", norm=LogNorm())
        fig.colorbar(m, ax=ax, label="peak max|tau_i| / w_i of the valid laws")
    ax.set_yscale("log")
    ax.set_xlabel("timing.crossing_time ts [s]")
    ax.set_ylabel("timing.crossing_speed s_d(ts) [1/s]")
    if res.found:
        ax.plot(res.crossing_time, res.crossing_speed, "r*", ms=12, label="least peak")
    ts0, sd0 = problem.crossing_time, problem.crossing_speed
    if isinstance(ts0, float) and isinstance(sd0, float):
        ax.plot(ts0, sd0, "kx", ms=10, mew=2, label="the problem's timing")
    handles = [
        Patch(color=colours[k], label=codes[k])
        for k in range(1, len(codes))
        if np.any(res.code == k)
    ]
    handles += ax.get_legend_handles_labels()[0]
    ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.85)
    ax.set_title(f"{problem.name}: valid laws of the (ts, s_d) plane ({res.method})", fontsize=9)
    return figure_bytes(fig, fmt)
