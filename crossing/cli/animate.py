"""``crossing animate``: a GIF or MP4 of a planned or simulated motion (:mod:`crossing.animation`).

Exit 0 written; 2 misuse (unsupported format, ffmpeg missing for .mp4, a CSV missing or
of another robot, an output that is an input). Progress on stderr; Ctrl-C leaves no
partial file (the file is written at the end, atomically).
"""

from __future__ import annotations

import sys
import time

from crossing.errors import CrossingError

_FLAGS = {"frames": "--frames", "fps": "--fps", "dpi": "--dpi"}


def _stderr_progress():
    """``progress(done, total)`` printing a line about every tenth of the frames."""
    start = time.monotonic()
    last = [-1]

    def progress(done: int, total: int) -> None:
        tenth = 10 * done // total
        if tenth != last[0] or done == total:
            last[0] = tenth
            print(
                f"crossing: animate {done}/{total} frames ({time.monotonic() - start:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    return progress


def cmd_animate(args) -> int:
    """Run ``crossing animate`` from its parsed arguments; returns the exit code."""
    from crossing.animation import animate

    given = {k: getattr(args, k) for k in _FLAGS if getattr(args, k) is not None}
    try:
        res = animate(
            args.problem,
            args.trajectory,
            args.out,
            plan=args.plan,
            overrides=args.overrides,
            progress=_stderr_progress(),
            **given,
        )
    except CrossingError as e:  # the library names its arguments; the CLI its flags
        name = e.data.get("argument")
        flag = _FLAGS.get(name) if isinstance(name, str) else None
        if flag and str(e).startswith(name):
            raise type(e)(flag + str(e)[len(name) :], **e.data) from None
        raise
    for w in res.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    cross = "" if res.crossing_time is None else f", crossing at t = {res.crossing_time:.6g} s"
    view = "in its plane" if res.plane is not None else "in 3-D"
    print(f"wrote {args.out} ({res.frames} frames at {res.fps:g} fps, drawn {view}{cross})")
    return 0
