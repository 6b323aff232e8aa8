"""The figure of a robustness run: task error per trial, by status, and the statuses.

Left: the largest task error of every trial [m] (log scale) against its trial number,
one colour per status, the tolerance dashed; right: trials per status.
"""

from __future__ import annotations

import io

import numpy as np

from crossing.sim.result import STATUSES

__all__ = ["render_robust"]

COLOURS = {
    "ok": "tab:green",
    "off_plan": "tab:orange",
    "extra_crossings": "tab:purple",
    "wrong_assembly_mode": "tab:red",
    "diverged": "black",
}


def render_robust(result, fmt: str = "png", tolerance: float = 1e-3) -> bytes:
    """The figure of a :class:`~crossing.sim.robust.RobustResult` as ``fmt`` bytes.

    Args:
        result: the run.
        fmt: image format (png, pdf, svg, jpg).
        tolerance: the position tolerance drawn [m].
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [3, 1]})
    idx = np.array([t.index for t in result.trials])
    err = np.array([max(t.max_err_task, 1e-12) for t in result.trials])
    for s in STATUSES:
        sel = np.array([t.status == s for t in result.trials])
        if np.any(sel):
            ax.semilogy(idx[sel], err[sel], "o", ms=4, color=COLOURS[s], label=s)
    ax.axhline(tolerance, ls="--", color="gray", lw=1, label="tolerance")
    ax.set_xlabel("trial")
    ax.set_ylabel("max task error [m]")
    ax.legend(fontsize=8)
    lp = result.loop
    ax.set_title(
        f"{result.controller}: {result.ok}/{len(result.trials)} ok, "
        + ("continuous" if lp.continuous else f"{lp.rate:g} Hz"),
        fontsize=10,
    )
    counts = result.statuses
    bx.barh(list(counts), list(counts.values()), color=[COLOURS[s] for s in counts])
    bx.set_xlabel("trials")
    bx.invert_yaxis()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=100)
    plt.close(fig)
    return buf.getvalue()
