"""The design figure: the objective against the varied key (matplotlib, lazily)."""

from __future__ import annotations

import io

__all__ = ["render_design"]


def render_design(result, fmt: str = "png") -> bytes:
    """The figure of a :class:`crossing.design.DesignResult` as image bytes.

    One varied key: the objective of every valid plan against the key, grey lines where
    no valid crossing exists, the optimum in red. Several keys: the valid objectives in
    the order of the plans.

    Args:
        result: the design result (its ``history``).
        fmt: image format (png, pdf, svg, jpg).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(result.varied)
    fig, ax = plt.subplots(figsize=(6, 4))
    try:
        ok = [h for h in result.history if h["objective"] is not None]
        bad = [h for h in result.history if h["objective"] is None]
        if len(keys) == 1:
            k = keys[0]
            ok.sort(key=lambda h: h["values"][k])
            ax.plot([h["values"][k] for h in ok], [h["objective"] for h in ok], "o-", label="valid")
            for h in bad:
                ax.axvline(h["values"][k], color="0.85", lw=1)
            ax.set_xlabel(k)
            if result.found:
                ax.axvline(result.optimum[k], color="C3", label="optimum")
        else:
            ax.plot([h["objective"] for h in ok], "o", label="valid plans, in order")
            ax.set_xlabel("plan")
        ax.set_ylabel(result.objective)
        ax.set_yscale("log" if ok and min(h["objective"] for h in ok) > 0 else "linear")
        ax.set_title(f"design: {result.objective} (grey: no valid crossing)")
        ax.legend()
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt)
        return buf.getvalue()
    finally:
        plt.close(fig)
