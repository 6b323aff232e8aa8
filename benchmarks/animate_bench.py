"""``crossing animate`` of the five-bar: the wall time of a fresh process against 10 s.

Plans ``five_bar_thesis`` once (401 samples), then times ``crossing animate
five_bar_thesis T.csv --out T.gif`` (60 frames, 20 fps, 80 dpi: the defaults) in fresh
processes, start-up and matplotlib's import included. Run it with
``python -m benchmarks.animate_bench [REPEATS]``; the figures quoted in docs/animate.md
were measured with ``farm-bench`` (the machine and its load are stated there).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

GIF_TARGET_S = 10.0
"""Largest wall time of the five-bar's GIF, the whole process [s]."""


def run(repeats: int = 3) -> dict:
    """Median wall time of the five-bar's GIF over ``repeats`` fresh processes."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "t.csv")
        gif = os.path.join(tmp, "t.gif")
        subprocess.run(
            [py, "-m", "crossing", "plan", "five_bar_thesis", "--out", csv],
            env=env,
            capture_output=True,
            check=True,
        )
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(
                [py, "-m", "crossing", "animate", "five_bar_thesis", csv, "--out", gif],
                env=env,
                capture_output=True,
                check=True,
            )
            walls.append(time.perf_counter() - t0)
        size = os.path.getsize(gif)
    wall = statistics.median(walls)
    return {
        "repeats": repeats,
        "wall_s_median": wall,
        "wall_s": walls,
        "gif_bytes": size,
        "target_s": GIF_TARGET_S,
        "met": wall <= GIF_TARGET_S,
    }


if __name__ == "__main__":
    res = run(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
    print(
        f"crossing animate five_bar_thesis (60 frames): median {res['wall_s_median']:.2f} s "
        f"over {res['repeats']} processes (target <= {GIF_TARGET_S:g} s: "
        f"{'met' if res['met'] else 'NOT met'}), GIF {res['gif_bytes'] / 1e3:.0f} kB"
    )
