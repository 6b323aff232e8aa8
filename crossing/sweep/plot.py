"""Figures of a sweep (matplotlib imported lazily, Agg backend).

One grid key: the peak efforts per actuator against it (a curve per actuator and
method; failed cases leave gaps) and the status of each case against it. Two grid keys:
a map of the status and one map per chosen metric (default: the peak efforts), one row
of maps per method, failed cases (no trajectory) marked with a cross.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from crossing.errors import CrossingError
from crossing.sweep.grid import value_text

__all__ = ["plot_sweep", "check_plottable", "effort_units"]


def check_plottable(grid_keys: Sequence[str]) -> None:
    """Refuse a plot of a grid that is not one or two keys (before the sweep runs)."""
    if not 1 <= len(grid_keys) <= 2:
        raise CrossingError(
            f"--plot draws sweeps of one or two grid keys, this one has {len(grid_keys)} "
            f"({', '.join(grid_keys)}); drop --plot or plot the CSV yourself",
            keys=list(grid_keys),
        )


def _axis(values: Sequence[Any]) -> tuple[list[Any], np.ndarray | None]:
    """Distinct values in order (numbers sorted), and their numbers (None if not numeric)."""
    uniq = list(dict.fromkeys(value_text(v) for v in values))
    try:
        nums = np.array([float(t) for t in uniq])
    except ValueError:
        return uniq, None
    order = np.argsort(nums)
    return [uniq[i] for i in order], nums[order]


def _ticks(ax, which: str, labels: Sequence[str]) -> None:
    step = max(1, len(labels) // 8)
    pos = list(range(0, len(labels), step))
    getattr(ax, f"set_{which}ticks")(pos)
    getattr(ax, f"set_{which}ticklabels")([_short(labels[i]) for i in pos])


def _short(text: str) -> str:
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text


def plot_sweep(
    table,
    grid_keys: Sequence[str],
    path: str | os.PathLike[str],
    metrics: Sequence[str] | None = None,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> None:
    """Write the figure of a sweep.

    Args:
        table: the DataFrame of :func:`crossing.sweep.sweep`.
        grid_keys: the grid keys (one or two).
        path: image file (``.png``, ``.pdf``, ``.svg`` ...).
        metrics: columns to map for two keys (default: every ``peak_tau_*`` column).
        title: figure title.
        units: actuator -> effort unit (``"N m"`` or ``"N"``; :func:`effort_units`), for
            the axis and colour-bar labels; one key: one effort panel per unit. Without
            it efforts are labelled "N m or N".
    """
    check_plottable(grid_keys)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    peaks = [c for c in table.columns if c.startswith("peak_tau_")]
    methods = list(dict.fromkeys(table["method"]))
    statuses = sorted(set(table["status"]), key=lambda s: (s != "ok", s))
    if len(grid_keys) == 1:
        fig = _plot_1d(plt, table, grid_keys[0], peaks, methods, statuses, units or {})
    else:
        fig = _plot_2d(plt, table, grid_keys, metrics or peaks, methods, statuses, units or {})
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    from crossing.files import write_bytes

    fmt = os.path.splitext(os.fspath(path))[1].lower().lstrip(".") or "png"
    try:  # all or nothing: never a partial image
        write_bytes(path, lambda fh: fig.savefig(fh, format=fmt, dpi=110))
    finally:
        plt.close(fig)


def effort_units(problem) -> dict[str, str]:
    """Actuator -> effort unit of a problem's robot: ``"N m"`` revolute, ``"N"`` prismatic.

    The units come from the Pinocchio joints (the problem's mechanism is built).
    """
    from crossing.planning import build_mechanism

    mech = build_mechanism(problem)
    return dict(zip(mech.actuator_names, mech.effort_units, strict=True))


def _plot_1d(plt, table, key, peaks, methods, statuses, units):
    labels, nums = _axis(table[key])
    pos = {t: (nums[i] if nums is not None else i) for i, t in enumerate(labels)}
    groups: dict[str | None, list[str]] = {}  # unit -> its peak columns (one panel each)
    for col in peaks:
        groups.setdefault(units.get(col.removeprefix("peak_tau_")), []).append(col)
    fig, axes = plt.subplots(
        len(groups) + 1,
        1,
        figsize=(8, 2.6 + 3.2 * len(groups)),
        sharex=True,
        gridspec_kw={"height_ratios": [3] * len(groups) + [1.3]},
    )
    ax2 = axes[-1]
    markers = "os^vD<>"
    for k, m in enumerate(methods):
        rows = table[table["method"] == m]
        x = np.array([pos[value_text(v)] for v in rows[key]], float)
        order = np.argsort(x)
        for ax1, cols in zip(axes, groups.values(), strict=False):
            for col in cols:
                y = np.where(rows["found"], rows[col], np.nan)[order]
                name = col.removeprefix("peak_")
                label = name if len(methods) == 1 else f"{name} ({m})"
                ax1.plot(x[order], y, marker=markers[k % len(markers)], ms=4, label=label)
        ys = [statuses.index(s) for s in rows["status"]]
        ax2.scatter(x, ys, marker=markers[k % len(markers)], label=m)
    drawn = table["found"].to_numpy(bool)
    for ax1, (unit, cols) in zip(axes, groups.items(), strict=False):
        ax1.set_ylabel(f"peak |effort| [{unit or 'N m or N'}]")
        ax1.grid(alpha=0.3)
        values = table.loc[drawn, cols].to_numpy(float)
        if np.isfinite(values).any():
            ax1.legend(fontsize=8)
        else:  # not an empty axis whose ticks look like efforts
            ax1.set_yticks([])
            ax1.text(
                0.5,
                0.5,
                "no case with a trajectory",
                transform=ax1.transAxes,
                ha="center",
                va="center",
                color="0.4",
            )
    ax2.set_yticks(range(len(statuses)))
    ax2.set_yticklabels(statuses, fontsize=8)
    ax2.set_ylim(-0.5, len(statuses) - 0.5)
    ax2.grid(alpha=0.3)
    if len(methods) > 1:
        ax2.legend(fontsize=8)
    if nums is None:
        _ticks(ax2, "x", labels)
    ax2.set_xlabel(key)
    return fig


_UNITS = {
    "effort_integral": "N^2 m^2 s",
    "duration": "s",
    "crossing_time": "s",
    "solve_time": "s",
    "crossing_residual": "N m or N",
    "max_limit_violation": "N m, N, rad/s or m/s",
}
"""Units of the numeric result columns (``peak_tau_*``: N m or N)."""


def _unit(column: str, units: Mapping[str, str] | None = None) -> str:
    """The colour-bar label of a mapped result column: its unit, or '' if unknown.

    ``peak_tau_<actuator>``: the actuator's unit in ``units``, else "N m or N".
    """
    if column.startswith("peak_tau_"):
        unit = (units or {}).get(column.removeprefix("peak_tau_"), "N m or N")
    else:
        unit = _UNITS.get(column)
    return f"[{unit}]" if unit else ""


def _plot_2d(plt, table, keys, metrics, methods, statuses, units):
    (kx, ky) = keys[1], keys[0]  # the last key varies fastest: along x
    xl, _ = _axis(table[kx])
    yl, _ = _axis(table[ky])
    ncol = 1 + len(metrics)
    fig, axes = plt.subplots(
        len(methods), ncol, figsize=(4.2 * ncol, 3.6 * len(methods)), squeeze=False
    )
    cmap = plt.get_cmap("tab10")
    for r, m in enumerate(methods):
        rows = table[table["method"] == m]
        ix = np.array([xl.index(value_text(v)) for v in rows[kx]])
        iy = np.array([yl.index(value_text(v)) for v in rows[ky]])
        failed = ~rows["found"].to_numpy(bool)
        st = np.full((len(yl), len(xl)), np.nan)
        st[iy, ix] = [statuses.index(s) for s in rows["status"]]
        ax = axes[r, 0]
        colors = matplotlib_colors(cmap, statuses)
        ax.imshow(
            st,
            origin="lower",
            aspect="auto",
            cmap=colors,
            vmin=-0.5,
            vmax=len(statuses) - 0.5,
            interpolation="nearest",
        )
        handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i % 10)) for i in range(len(statuses))]
        ax.legend(  # beside the map, not over it
            handles, statuses, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0)
        )
        ax.set_title(f"status ({m})", fontsize=9)
        for c, col in enumerate(metrics, start=1):
            z = np.full((len(yl), len(xl)), np.nan)
            vals = rows[col].to_numpy(float)
            z[iy, ix] = np.where(failed, np.nan, vals)
            ax = axes[r, c]
            im = ax.imshow(z, origin="lower", aspect="auto", interpolation="nearest")
            if np.isfinite(z).any():
                fig.colorbar(im, ax=ax, label=_unit(col, units))
            else:  # no colour bar whose range would look like values
                ax.text(
                    0.5,
                    0.5,
                    "no case with a trajectory",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                    color="0.4",
                    fontsize=8,
                )
            ax.set_title(f"{col} ({m})", fontsize=9)
        for ax in axes[r]:
            ax.scatter(ix[failed], iy[failed], marker="x", color="k", s=18)
            _ticks(ax, "x", xl)
            _ticks(ax, "y", yl)
            ax.set_xlabel(kx, fontsize=8)
            ax.set_ylabel(ky, fontsize=8)
    return fig


def matplotlib_colors(cmap, statuses):
    """A listed colormap: one tab10 colour per status."""
    from matplotlib.colors import ListedColormap

    return ListedColormap([cmap(i % 10) for i in range(len(statuses))])
