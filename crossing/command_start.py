"""A Ctrl-C while the ``crossing`` command starts up: one line, never a traceback.

The command's :func:`crossing.cli.main` answers Ctrl-C with one line, but its modules
must be imported first (``crossing``, ``crossing.cli``, argparse ...: 50-150 ms on a
loaded machine), and a KeyboardInterrupt in those imports reached Python's top level as
a traceback. :func:`guard_the_command` is the first statement of ``crossing/__init__``:
when this process *is* the command (``crossing ...``, the console script, or
``python -m crossing`` / ``python -m crossing.cli``), it sets ``sys.excepthook`` so that a
KeyboardInterrupt reaching the top level prints ``crossing: interrupted`` (the process
still ends by SIGINT, status 130 in a shell). A program that imports ``crossing`` as a
library is left alone: its Ctrl-C is its own.

Not covered, because no code of this package has run yet: a Ctrl-C while Python itself
starts (its ``site`` module, the editable-install finder) or while it looks up the
``crossing`` package.

Only ``sys`` and ``os`` are used (both loaded before any user code): the module adds no
import time before the guard is in place.
"""

from __future__ import annotations

import os
import sys

__all__ = ["COMMAND_SCRIPTS", "guard_the_command", "is_the_command"]

COMMAND_SCRIPTS = ("crossing", "crossing.exe", "crossing-script.py")
"""File names of the console script that pip installs for the command."""

_MODULES = ("crossing", "crossing.cli")
"""Modules whose ``python -m`` is the command."""

_OPTIONS_WITH_VALUE = ("-X", "-W", "-Q")


def is_the_command(argv: list[str] | None = None) -> bool:
    """Whether this process runs the ``crossing`` command (not a program importing it).

    Args:
        argv: the interpreter's command line (default ``sys.orig_argv``).
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if isinstance(path, str) and os.path.basename(path).lower() in COMMAND_SCRIPTS:
        return True
    argv = list(getattr(sys, "orig_argv", []) if argv is None else argv)
    skip = False
    for i, arg in enumerate(argv[1:], start=1):
        if skip:
            skip = False
            continue
        if arg == "-m":
            return i + 1 < len(argv) and argv[i + 1] in _MODULES
        if arg.startswith("-m"):
            return arg[2:] in _MODULES
        if arg in _OPTIONS_WITH_VALUE:
            skip = True
            continue
        if arg == "-c" or not arg.startswith("-"):
            return False
    return False


def _excepthook(previous):
    def hook(kind, value, tb):
        if isinstance(kind, type) and issubclass(kind, KeyboardInterrupt):
            try:
                sys.stderr.write("crossing: interrupted\n")
                sys.stderr.flush()
            except (OSError, ValueError, KeyboardInterrupt):
                pass
            return
        previous(kind, value, tb)

    hook.crossing_guard = True
    return hook


def guard_the_command() -> None:
    """In the ``crossing`` command, a top-level KeyboardInterrupt prints one line."""
    if getattr(sys.excepthook, "crossing_guard", False) or not is_the_command():
        return
    sys.excepthook = _excepthook(sys.excepthook)
