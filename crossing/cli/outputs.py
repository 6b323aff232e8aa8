"""The output files of the verbs: refused before any work, written all or none.

:func:`check_outputs` runs before every verb (:func:`crossing.cli.run.run_verb`): an
output path that cannot be written, a plot format matplotlib does not write, two flags
naming one file, an output that is the verb's input: all are misuse (exit 2) before the
first solve. :func:`write` writes a verb's outputs atomically (:mod:`crossing.files`).
"""

from __future__ import annotations

import os

from crossing.errors import CrossingError

PLOT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg")
"""Image formats ``--plot`` accepts (the file name's extension)."""

OUTPUT_FILES = {
    "plan": ("out", "plot"),
    "simulate": ("out", "plot"),
    "design": ("out", "plot", "csv"),
    "sweep": ("out", "plot"),
    "map": ("out", "plot"),
    "check": ("plot",),
    "animate": ("out",),
    "cycle": ("out", "plot"),
}
"""Per verb, the flags that name output FILES (checked before any work; a new verb that
writes files adds its entry; folders such as ``bench --out`` are not listed)."""


def plot_format(path: str) -> str:
    """The image format of a ``--plot`` path: its extension, lower case, no dot."""
    return os.path.splitext(path)[1].lower().lstrip(".")


def write(outputs: dict) -> None:
    """Write every output or none (crossing.files)."""
    if outputs:
        from crossing import files

        files.write_outputs(outputs)


def check_outputs(args) -> None:
    """Refuse output paths that cannot be written, before any work is done."""
    from crossing import files

    targets = []
    for flag in OUTPUT_FILES.get(args.verb, ()):
        path = getattr(args, flag, None)
        if path is None:
            continue
        targets.append((f"--{flag}", path))
        if flag == "out" and args.verb in ("plan", "cycle"):
            from crossing.record import record_path

            if str(path).lower().endswith(".json"):
                raise CrossingError(
                    f"--out {path}: the trajectory is a CSV and its record goes beside it as "
                    "<stem>.json; give a .csv name",
                    path=path,
                )
            if path.strip():
                targets.append(("--out (its record)", str(record_path(path))))
        if flag == "plot" and path.strip() and plot_format(path) not in PLOT_FORMATS:
            raise CrossingError(
                f"--plot {path}: unsupported image format {plot_format(path)!r}; use one of: "
                + ", ".join(PLOT_FORMATS),
                path=path,
            )
    inputs = [getattr(args, "trajectory", None)] if getattr(args, "trajectory", None) else []
    seen = {}
    for flag, path in targets:
        try:
            files.check_target(path, inputs)
        except CrossingError as e:
            where = flag if path and str(path) in str(e) else f"{flag} {path!r}"
            raise CrossingError(f"{where}: {e}", **e.data) from None
        key = os.path.abspath(path)
        if key in seen:
            raise CrossingError(
                f"{flag} {path}: the same file as {seen[key]}; use distinct files", path=path
            )
        seen[key] = flag
