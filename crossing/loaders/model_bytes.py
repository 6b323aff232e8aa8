"""A model file's bytes, read only once it is known to be a regular file of bounded size.

A model file is named by a problem (``robot.model``, ``--set``), a record or a Gepetto
``robot.yaml`` beside it: ``/dev/zero``, a symlink to ``/dev/urandom``, a FIFO or a huge
file must be refused before any byte is read, not read until the memory runs out or
for ever. The path is resolved (symlinks followed), must be a regular file of at most
:data:`MAX_MODEL_BYTES` bytes, and is opened without blocking; at most that many bytes
plus one are read (a file that grows in between is still refused).

:func:`quiet_c_stderr` runs a C++ parser (urdfdom, Pinocchio's MJCF reader) with the
process's C-level stderr captured, so its ``Error: ... at line 380 in link.cpp`` lines
become part of the one-line refusal instead of preceding it.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from crossing.errors import ModelError

__all__ = ["MAX_MODEL_BYTES", "read_model_bytes", "quiet_c_stderr"]

MAX_MODEL_BYTES = 50 * 2**20
"""Largest model file read [bytes] (50 MiB; published robot files are < 1 MiB)."""
_FD2 = threading.Lock()  # one redirection of fd 2 at a time (threads share it)


def read_model_bytes(path: Path, key: str = "robot.model") -> bytes:
    """The content of the model file ``path`` after the checks above.

    Args:
        path: the file (absolute or relative to the working directory).
        key: the problem key that named it (for the messages).

    Raises:
        ModelError: no such file, not a regular file (device, FIFO, directory, a symlink
            to one), larger than :data:`MAX_MODEL_BYTES`, unreadable.
    """
    path = Path(path)
    try:
        real = path.resolve(strict=True)
        st = os.stat(real)
    except (OSError, RuntimeError):  # missing, dangling symlink, symlink loop
        raise ModelError(
            f"{key}: no file {str(path)!r}; give a path relative to the problem file or an "
            "absolute one",
            key=key,
            value=str(path),
        ) from None
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a directory"
            if stat.S_ISDIR(st.st_mode)
            else "a FIFO"
            if stat.S_ISFIFO(st.st_mode)
            else "a device"
            if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
            else "not a regular file"
        )
        via = f" (via the symlink {str(path)!r})" if real != path.absolute() else ""
        raise ModelError(
            f"{key}: {str(real)!r}{via} is {kind}; name a regular MJCF or URDF file",
            key=key,
            value=str(path),
        )
    if st.st_size > MAX_MODEL_BYTES:
        raise ModelError(
            f"{key}: {path.name} holds {st.st_size:,} bytes, more than {MAX_MODEL_BYTES:,} "
            "(50 MiB); a model file is text of less than 1 MiB: name the right file",
            key=key,
            value=str(path),
        )
    try:
        fd = os.open(real, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):  # replaced in between
                raise OSError("not a regular file")
            data = f.read(MAX_MODEL_BYTES + 1)
    except OSError as e:
        raise ModelError(
            f"{key}: cannot read {str(path)!r} ({e.strerror or e}); check its permissions",
            key=key,
            value=str(path),
        ) from None
    if len(data) > MAX_MODEL_BYTES:
        raise ModelError(
            f"{key}: {path.name} grew beyond {MAX_MODEL_BYTES:,} bytes while read; name a "
            "regular model file",
            key=key,
            value=str(path),
        )
    return data


@contextlib.contextmanager
def quiet_c_stderr() -> Iterator[list[str]]:
    """Capture the C-level stderr (fd 2) for the block; the list gets its lines after it.

    Python's ``sys.stderr`` is flushed first; the captured text goes nowhere else (the
    caller puts it in its message). If fd 2 cannot be redirected, the block runs as is.
    Threads take turns (a lock): fd 2 is the process's, so another thread's C-level
    stderr during the block is captured too.
    """
    lines: list[str] = []
    with _FD2:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError, AttributeError):
            yield lines
            return
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield lines
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                text = tmp.read(64 * 1024).decode("utf-8", "replace")
                lines.extend(s.strip() for s in text.splitlines() if s.strip())
