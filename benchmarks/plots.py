"""The bench run's plots: peak effort per actuator and method, NLP scaling, free path."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot(results: dict, out: Path) -> list[str]:
    files = []
    for name, rows in results["methods"].items():
        f = plot_methods(name, rows, out)
        if f:
            files.append(f)
    if results.get("nlp_scaling"):
        from benchmarks import scaling

        f = out / "nlp_scaling.png"
        scaling.plot(results["nlp_scaling"], f)
        files.append(f.name)
    free = (results.get("sections") or {}).get("free_path") or {}
    if "error" not in free:
        from benchmarks.sections import plot_free

        f = out / "free_intervals.png"
        if plot_free(free, f):
            files.append(f.name)
    return files


def plot_methods(name: str, rows: list[dict], out: Path) -> str | None:
    """Peak effort per actuator and method, one panel per effort unit (N m, N).

    A method whose efforts are unbounded near the crossing (status crossing_violated:
    the quintic) is drawn as a hatched bar at the top of the axis, labelled, so that its
    sampled peak (which only says how close a sample came to the pole) does not set the
    scale of the others.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("peak")]
    if not ok:
        return None
    actuators = ok[0].get("actuators") or [f"#{j + 1}" for j in range(len(ok[0]["peak"]))]
    units = ok[0].get("effort_units") or ["N m or N"] * len(actuators)
    groups = list(dict.fromkeys(units))
    fig, axes = plt.subplots(
        len(groups),
        1,
        figsize=(max(6.0, 2.5 + 1.4 * len(ok)), 1.0 + 3.2 * len(groups)),
        squeeze=False,
    )
    for ax, unit in zip(axes[:, 0], groups, strict=True):
        cols = [j for j, u in enumerate(units) if u == unit]
        bounded = [r for r in ok if r.get("status") != "crossing_violated"]
        top = max((max(r["peak"][j] for j in cols) for r in bounded), default=1.0) * 1.25
        width = 0.8 / len(cols)
        flags = [r.get("status") == "crossing_violated" for r in ok]
        legend_at = flags.index(False) if False in flags else 0  # a plain bar in the legend
        for k, j in enumerate(cols):
            xs = np.arange(len(ok)) + (k - (len(cols) - 1) / 2) * width
            for i, r in enumerate(ok):
                unbounded = r.get("status") == "crossing_violated"
                h = top * 0.97 if unbounded else r["peak"][j]
                ax.bar(
                    xs[i],
                    h,
                    width,
                    color=f"C{j}",
                    hatch="//" if unbounded else None,
                    alpha=0.45 if unbounded else 1.0,
                    label=f"tau_{actuators[j]}" if i == legend_at else None,
                )
        for i, r in enumerate(ok):
            if r.get("status") == "crossing_violated":
                ax.text(
                    i,
                    top * 0.5,
                    "unbounded\nnear the\ncrossing",
                    ha="center",
                    fontsize=8,
                    bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
                )
        ax.set_ylim(0, top)
        ax.set_xticks(np.arange(len(ok)))
        ax.set_xticklabels([r["method"] for r in ok], rotation=25, ha="right", fontsize=9)
        ax.set_ylabel(f"peak |tau| [{unit}]")
        ax.set_title(f"actuators in {unit}", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{name}: peak effort per actuator and method")
    fig.tight_layout()
    f = out / f"{name}_methods.png"
    from benchmarks.scaling import _save

    _save(fig, f)
    plt.close(fig)
    return f.name
