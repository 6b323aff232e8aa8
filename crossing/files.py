"""Atomic output files: every file written together through unique temporaries, or none.

Each output is first written to a unique temporary file in its target's folder
(``tempfile.mkstemp``), then, once every output has been written, each temporary is moved
over its target with ``os.replace`` (atomic on one file system). So:

- two writers on one target never interleave: the reader sees one whole file or the other;
  the replacement of a set of files holds a lock on their folder (POSIX ``flock``), so
  two writers of the same CSV and record leave a pair from one of them;
- a failure while producing any output (a plot that cannot be rendered, a full disk)
  leaves every target as it was;
- an interruption (Ctrl-C, SIGTERM turned into ``KeyboardInterrupt`` by the CLI) removes
  the temporaries in a ``finally`` block: no ``.tmp`` file is left behind.

Targets must be regular files or not exist yet: a symbolic link, a directory, a device
node (``/dev/null``), a read-only file or a file that is also an input is refused with
a :class:`~crossing.errors.CrossingError` that names the path (``data["path"]``).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import BinaryIO

from crossing.errors import CrossingError

__all__ = ["Content", "check_target", "write_outputs", "write_bytes"]

Content = bytes | str | Callable[[BinaryIO], None]
"""What to write: bytes, text (written as UTF-8) or a function writing to a binary file."""

_TMP_PREFIX = "."
_TMP_SUFFIX = ".crossing-tmp"


_UMASK: int | None = None


def _umask() -> int:
    """The process umask, read once (reading it means setting it for an instant)."""
    global _UMASK
    if _UMASK is None:
        mask = os.umask(0o022)
        os.umask(mask)
        _UMASK = mask
    return _UMASK


def check_target(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Refuse an output path that cannot be replaced safely; return it as a Path.

    Args:
        path: the file to (over)write.
        inputs: files read by the same command; a target that is one of them is refused.

    Raises:
        CrossingError: empty path, missing or unwritable folder, a target that is a
            symbolic link, a directory, not a regular file, read-only, or an input.
    """
    text = os.fspath(path) if isinstance(path, str | os.PathLike) else None
    if not isinstance(text, str):
        raise CrossingError(f"an output path must be a str or path, got {path!r}", path=path)
    if not text.strip():
        raise CrossingError("empty output path; give a file name", path=text)
    if text.endswith(("/", os.sep)):
        raise CrossingError(f"{text} ends with a path separator; give a file name", path=text)
    p = Path(text)
    if p.is_symlink():
        raise CrossingError(
            f"{text} is a symbolic link; give the path of a regular file (it would be "
            "replaced, not followed)",
            path=text,
        )
    if p.is_dir():
        raise CrossingError(f"{text} is a directory; give a file name inside it", path=text)
    if p.exists():
        mode = p.stat().st_mode
        if not stat.S_ISREG(mode):
            raise CrossingError(
                f"{text} is not a regular file (device, pipe or socket); give a file path",
                path=text,
            )
        if not os.access(p, os.W_OK) or not mode & 0o222:  # 0o222: root bypasses access()
            raise CrossingError(
                f"{text} is read-only; make it writable or choose another file", path=text
            )
        for other in inputs:
            try:
                same = os.path.samefile(p, other)
            except OSError:
                same = False
            if same:
                raise CrossingError(
                    f"{text} is also an input of this command"
                    + ("" if os.fspath(other) == text else f" ({os.fspath(other)})")
                    + "; write to another file",
                    path=text,
                )
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise CrossingError(
            f"{text}: folder {folder.absolute()} does not exist; create it first", path=text
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CrossingError(f"{text}: folder {folder.absolute()} is not writable", path=text)
    return p


def _write_content(fh: BinaryIO, content: Content, target: str) -> None:
    if isinstance(content, bytes):
        fh.write(content)
    elif isinstance(content, str):
        fh.write(content.encode("utf-8"))
    elif callable(content):
        content(fh)
    else:
        raise CrossingError(
            f"content for {target} must be bytes, str or a function of a binary file, "
            f"got {type(content).__name__}",
            path=target,
        )


def write_outputs(
    outputs: Mapping[str | os.PathLike[str], Content],
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> list[Path]:
    """Write every output, all or none (see the module docstring).

    Args:
        outputs: target path -> content (bytes, str, or ``f(binary_file)``).
        inputs: files the caller reads; none of them may be a target.

    Returns:
        The target paths, in the given order.

    Raises:
        CrossingError: a refused target (see :func:`check_target`), twice the same target,
            or an OS error while writing (the message names the file; ``data["path"]``,
            ``data["reason"]``). Nothing is replaced then.
        Exception: whatever a content function raises (nothing is replaced then either).
    """
    if not isinstance(outputs, Mapping):
        raise CrossingError(
            f"write_outputs: give a mapping path -> content (bytes, str or f(binary_file)), "
            f"not {type(outputs).__name__}",
            argument="outputs",
        )
    if isinstance(inputs, str | bytes | os.PathLike) or not isinstance(inputs, Iterable):
        raise CrossingError(
            f"write_outputs: inputs must be a list of paths, not {type(inputs).__name__}",
            argument="inputs",
        )
    inputs = list(inputs)
    targets: list[tuple[Path, Content]] = []
    seen: set[str] = set()
    for path, content in outputs.items():
        p = check_target(path, inputs)
        key = os.path.normcase(os.path.abspath(p))
        if key in seen:
            raise CrossingError(f"{p} is given twice as an output; use distinct files", path=str(p))
        seen.add(key)
        targets.append((p, content))
    temps: list[tuple[str, Path]] = []
    try:
        for p, content in targets:
            folder = str(p.parent) if str(p.parent) else "."
            try:
                fd, tmp = tempfile.mkstemp(
                    prefix=_TMP_PREFIX + p.name + ".", suffix=_TMP_SUFFIX, dir=folder
                )
            except OSError as e:
                raise CrossingError(
                    f"cannot write {p}: {e.strerror or e}", path=str(p), reason=e.strerror
                ) from None
            temps.append((tmp, p))
            try:
                with os.fdopen(fd, "wb") as fh:
                    _write_content(fh, content, str(p))
                    fh.flush()
                    os.fsync(fh.fileno())
                mode = p.stat().st_mode & 0o7777 if p.exists() else 0o666 & ~_umask()
                os.chmod(tmp, mode)
            except OSError as e:
                raise CrossingError(
                    f"cannot write {p}: {e.strerror or e}", path=str(p), reason=e.strerror
                ) from None
        with _folders_locked([p.parent for _, p in temps]):
            for tmp, p in temps:
                try:
                    os.replace(tmp, p)
                except OSError as e:
                    raise CrossingError(
                        f"cannot replace {p}: {e.strerror or e}", path=str(p), reason=e.strerror
                    ) from None
        temps = []
    finally:
        for tmp, _ in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return [p for p, _ in targets]


@contextlib.contextmanager
def _folders_locked(folders: Iterable[Path]):
    """Hold an exclusive ``flock`` on each folder while a set of files is replaced.

    So that two writers of the same set (a CSV and its record) replace it one after the
    other: the files on disk always come from one writer. Best effort: where ``flock`` or
    opening a folder is not possible (another OS, a file system without locks), it only
    renames.
    """
    fds = []
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        fcntl = None
    try:
        if fcntl is not None:
            for folder in sorted({os.path.abspath(f if str(f) else ".") for f in folders}):
                try:
                    fd = os.open(folder, os.O_RDONLY)
                except OSError:
                    continue
                fds.append(fd)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX)
                except OSError:
                    pass
        yield
    finally:
        for fd in fds:
            os.close(fd)  # closing releases the lock


def write_bytes(path: str | os.PathLike[str], content: Content) -> Path:
    """Write one file atomically (:func:`write_outputs` with one entry)."""
    return write_outputs({path: content})[0]
