"""A process that imports matplotlib while a plan runs, then draws the plan's figure.

``crossing plan --plot`` starts one before planning: matplotlib's import (about as much
CPU as the plan itself, docs/planning.md) then runs on another core, beside the plan,
instead of after it. The parent hands over the figure's numbers
(:func:`crossing.plotting.figure_data`, the locus traced in the parent) and reads the
image's bytes back. The worker draws with :func:`crossing.plotting.draw_figure`, the
code the parent would run: the same image. It ignores SIGINT (the parent handles
Ctrl-C and kills it), writes nothing to the terminal, and exits at once when its input
closes (the parent ended or did not need it). Any failure (it could not start, died,
timed out, answered something else) returns None: the caller draws in its own process.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

__all__ = ["FigureWorker"]

MAGIC = b"crossing-figure 1\n"
"""The first bytes of the worker's answer (anything else is a failure)."""

TIMEOUT_S = 120.0
"""Wall seconds the parent waits for the image before drawing it itself [s]."""

_CODE = (
    "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "import sys; sys.path.insert(0, sys.argv[1])\n"
    "from crossing.figure_worker import serve; serve()\n"
)


class FigureWorker:
    """One worker process, started at construction; a context manager (kills it on exit)."""

    def __init__(self) -> None:
        root = str(Path(__file__).resolve().parent.parent)
        try:
            self.proc: subprocess.Popen | None = subprocess.Popen(
                [sys.executable, "-c", _CODE, root],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
            )
        except (OSError, ValueError):  # no process to spare: the caller draws
            self.proc = None

    def draw(self, data: dict, fmt: str) -> bytes | None:
        """The image of :func:`crossing.plotting.draw_figure` ``(data, fmt)``, or None.

        Args:
            data: the figure's numbers (:func:`crossing.plotting.figure_data`).
            fmt: image format (png, pdf, svg, jpg).

        Returns:
            The image file's bytes; None if the worker failed in any way (the worker is
            used once: later calls return None).
        """
        proc, self.proc = self.proc, None
        if proc is None:
            return None
        try:
            out, _ = proc.communicate(pickle.dumps((data, fmt)), timeout=TIMEOUT_S)
        except (OSError, ValueError, subprocess.SubprocessError, pickle.PicklingError):
            _kill(proc)
            return None
        if proc.returncode != 0 or not out.startswith(MAGIC):
            return None
        return out[len(MAGIC) :]

    def close(self) -> None:
        """End the worker if it was not used."""
        proc, self.proc = self.proc, None
        if proc is not None:
            _kill(proc)

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _kill(proc: subprocess.Popen) -> None:
    try:
        proc.kill()
        proc.communicate(timeout=10)
    except (OSError, ValueError, subprocess.SubprocessError):
        pass


def serve() -> None:
    """The worker's side: import matplotlib, read ``(data, fmt)``, write the image."""
    from matplotlib import figure  # noqa: F401
    from matplotlib.backends import backend_agg  # noqa: F401 - the import paid ahead

    from crossing.plotting import draw_figure

    payload = sys.stdin.buffer.read()
    if not payload:  # the parent ended or did not need a figure
        return
    data, fmt = pickle.loads(payload)  # noqa: S301 - from the parent process only
    image = draw_figure(data, fmt)
    sys.stdout.buffer.write(MAGIC + image)
    sys.stdout.buffer.flush()
