"""Ctrl-C answered at once during long native calls (CasADi graph builds).

Python runs its SIGINT handler only between bytecodes, so a Ctrl-C during a CasADi
``nlpsol`` build (seconds of C++) used to be answered when the build returned, 8-12 s
late. No output file is open during a build (outputs are written at the end, through
:mod:`crossing.files`), so there is nothing to clean up: inside :func:`native_section`
SIGINT takes its default action and ends the process at once (exit status 130 in a
shell), and the Python handler is back afterwards.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["native_section"]


@contextmanager
def native_section() -> Iterator[None]:
    """SIGINT ends the process at once inside the block (main thread only; else no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN or previous is None:  # ignored (or not ours): leave it
        yield
        return
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
