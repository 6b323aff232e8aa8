"""The figure of a workspace map (matplotlib, imported lazily, Agg backend).

One panel per slice: the reachable region shaded by its transmission, the poses
reached only through a Type 1 singularity, beyond a joint range or a workspace limit,
and the unreachable ones, each in its own flat colour; the Type 2 locus of the reachable
region (the zero contour of the indicator); the locus cells coloured by their
crossability (the peak finite-limit effort at the problem's crossing speed, or the least
one), crosses where no speed keeps the efforts within ``limits.effort``; the problem's
path and the seed's pose.
"""

from __future__ import annotations

import numpy as np

__all__ = ["render_map"]

_FLAT = {1: "#c9c9c9", 2: "#ffffff", 3: "#f2c48d", 4: "#f0a0a0"}
"""Colours of the statuses other than ``ok`` (type1, unreachable, joint_range, workspace)."""


def render_map(wm, fmt: str = "png", title: str | None = None, path=None) -> bytes:
    """The image of the map ``wm`` (:class:`crossing.workspace_map.WorkspaceMap`).

    Args:
        wm: the map.
        fmt: image format (png, pdf, svg).
        title: figure title.
        path: optional ((nt,) start, (nt,) end) of the problem's path, drawn projected.

    Returns:
        The image file's bytes.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from crossing.plotting import figure_bytes
    from crossing.workspace_map import STATUSES

    ns = wm.status.shape[0]
    ncol = min(ns, 3)
    nrow = (ns + ncol - 1) // ncol
    fig, axs = plt.subplots(
        nrow, ncol, figsize=(5.2 * ncol + 1.0, 5.4 * nrow), squeeze=False, layout="constrained"
    )
    ax0, ax1 = wm.axes
    v0, v1 = ax0.values, ax1.values
    ext = [v0[0], v0[-1], v1[0], v1[-1]]
    crossability = wm.peak_at_speed if wm.speed is not None else wm.least_peak
    finite = crossability[np.isfinite(crossability) & wm.locus]
    vmax = float(np.percentile(finite, 95)) if finite.size else 1.0
    vmin = float(np.percentile(finite, 5)) if finite.size else 0.0
    vmin = vmin if vmin < vmax else 0.0
    from matplotlib.colors import LogNorm, Normalize

    log = finite.size and vmin > 0 and vmax > 10 * vmin  # a wide range: log colours
    norm = LogNorm(vmin, vmax) if log else Normalize(vmin, vmax)
    sc = None
    for k in range(nrow * ncol):
        ax = axs[k // ncol][k % ncol]
        if k >= ns:
            ax.axis("off")
            continue
        st = wm.status[k]
        flat = np.full(st.shape, np.nan)
        for code in _FLAT:
            flat[st == code] = code
        ax.imshow(
            flat.T,
            origin="lower",
            extent=ext,
            aspect="auto",
            cmap=ListedColormap([_FLAT[c] for c in sorted(_FLAT)]),
            vmin=0.5,
            vmax=4.5,
            interpolation="nearest",
        )
        tr = np.where(st == 0, wm.transmission[k], np.nan)
        im = ax.imshow(
            tr.T,
            origin="lower",
            extent=ext,
            aspect="auto",
            cmap="Blues",
            vmin=0.0,
            vmax=max(float(np.nanmax(tr)) if np.any(np.isfinite(tr)) else 1.0, 1e-12),
            interpolation="nearest",
        )
        t2 = np.where(st == 0, wm.type2[k], np.nan)
        if np.any(np.isfinite(t2)) and np.nanmin(t2) < 0 < np.nanmax(t2):
            ax.contour(v0, v1, t2.T, levels=[0.0], colors="crimson", linewidths=1.6)
        cells = np.argwhere(wm.locus[k])
        if len(cells):
            val = crossability[k][wm.locus[k]]
            ok = np.isfinite(val)
            xs, ys = v0[cells[:, 0]], v1[cells[:, 1]]
            sc = ax.scatter(xs[ok], ys[ok], c=val[ok], cmap="autumn_r", norm=norm, s=14, zorder=3)
            if wm.effort_limit is not None:
                bad = ~np.isfinite(wm.speed_min[k][wm.locus[k]])
                ax.scatter(xs[bad], ys[bad], marker="x", color="k", s=14, zorder=4)
        if path is not None:
            s0, s1 = np.asarray(path[0], float), np.asarray(path[1], float)
            ax.plot([s0[ax0.index], s1[ax0.index]], [s0[ax1.index], s1[ax1.index]], "k-", lw=1.2)
        i0, j0 = wm.seed_cells[k]
        ax.plot(v0[i0], v1[j0], "k*", ms=9)
        ax.set_xlabel(f"{ax0.name}")
        ax.set_ylabel(f"{ax1.name}")
        held = ", ".join(
            f"{n} = {v:.3g}"
            for i, (n, v) in enumerate(zip(wm.task_names, wm.held, strict=True))
            if i not in (ax0.index, ax1.index) and (wm.slices is None or i != wm.slices.index)
        )
        label = "" if wm.slices is None else f"{wm.slices.name} = {wm.slices.values[k]:.4g}"
        ax.set_title(", ".join(t for t in (label, held) if t), fontsize=9)
        if k == 0:
            fig.colorbar(
                im,
                ax=axs[-1, :].tolist(),
                location="bottom",
                shrink=0.6,
                aspect=40,
                label="transmission (rcond of dq_act/dx)",
            )
    handles = [
        Patch(color=_FLAT[c], label=STATUSES[c]) for c in sorted(_FLAT) if np.any(wm.status == c)
    ]
    handles.append(Patch(color="crimson", label="Type 2 locus"))
    axs[0][0].legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.8)
    if sc is not None:
        what = (
            f"peak |tau*| at s_d = {wm.speed:g} 1/s"
            if wm.speed is not None
            else "least peak |tau*|"
        )
        fig.colorbar(sc, ax=axs[:, -1].tolist(), label=f"crossability: {what}", shrink=0.8)
    import textwrap

    text = (title + ": " if title else "") + wm.message
    fig.suptitle("\n".join(textwrap.wrap(text, 50 * ncol + 30)[:5]), fontsize=8)
    return figure_bytes(fig, fmt)
