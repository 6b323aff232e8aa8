"""The output files of the verbs: refused before any work, written all or none.

:func:`check_outputs` runs before every verb (:func:`crossing.cli.run.run_verb`): an
output path that cannot be written, a plot format matplotlib does not write, two flags
naming one file, an output that is the verb's input: all are misuse (exit 2) before the
first solve. :func:`write` writes a verb's outputs atomically (:mod:`crossing.files`).
"""

from __future__ import annotations

import os
from pathlib import Path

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
    "robust": ("out", "plot"),
    "export": ("out",),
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


RECORD_BESIDE = {
    "plan": "out",
    "simulate": "out",
    "design": "csv",
    "sweep": "out",
    "map": "out",
    "cycle": "out",
}
"""Per verb, the flag whose CSV gets a JSON record beside it (same stem, ``.json``)."""

EXTENSIONS = {("design", "out"): ".json"}
"""Flags whose file must have this extension (what is written into it)."""


MODEL_KEYS = ("robot.model", "robot.closures")
"""Problem keys that name a file the robot is read from (a model, a Gepetto robot.yaml)."""


def _model_files(robot, folder: str) -> list[str]:
    """The files a problem's ``[robot]`` table names (relative to ``folder``)."""
    if not isinstance(robot, dict):
        return []
    names = [robot.get(k.split(".")[1]) for k in MODEL_KEYS]
    return [os.path.join(folder, os.path.expanduser(n)) for n in names if isinstance(n, str)]


def _problem_files(args) -> list[str]:
    """The problem file and the model file it names (or a ``--set robot.model`` names).

    Best effort and cheap (TOML only, no model is read): what cannot be read here is
    refused by the verb itself with its own message.
    """
    source = getattr(args, "problem", None)
    if not isinstance(source, str) or not source:
        return []
    out: list[str] = []
    folder = None
    try:
        import problems

        path = problems.REGISTRY.get(source) or source
        if os.path.isfile(path):
            out.append(str(path))
            folder = os.path.dirname(os.path.abspath(path))
            from crossing.problem.source import read_toml

            out += _model_files(read_toml(Path(path)).get("robot"), folder)
    except (CrossingError, OSError, ValueError, ImportError):
        pass
    for item in getattr(args, "overrides", None) or ():
        key, sep, value = str(item).partition("=")
        if sep and key.strip() in MODEL_KEYS:
            text = value.strip().strip("\"'")
            out.append(os.path.expanduser(text))
            if folder:
                out.append(os.path.join(folder, os.path.expanduser(text)))
    return out


def verb_inputs(args) -> list[str]:
    """Every file the verb of ``args`` reads: problem, model, trajectory and its record.

    The model files (``robot.model``, a ``robot.closures`` robot.yaml) named by the
    problem file, by a ``--set`` and by the trajectory's record are inputs too.
    """
    inputs = _problem_files(args)
    traj = getattr(args, "trajectory", None)
    if isinstance(traj, str) and traj:
        from crossing.record import record_path

        inputs += [traj, str(record_path(traj))]
        try:  # the record's problem names its model file (absolute): read for simulate
            from crossing.record import read_record

            data = (read_record(traj) or {}).get("problem")
            robot = data.get("robot") if isinstance(data, dict) else None
            inputs += _model_files(robot, os.path.dirname(os.path.abspath(traj)))
        except (CrossingError, OSError, ValueError):
            pass
    return inputs


def _same(a: str, b: str) -> bool:
    """The same file: the same resolved path, or the same inode (a hard link)."""
    try:
        if os.path.realpath(a) == os.path.realpath(b):
            return True
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def check_outputs(args) -> None:
    """Refuse output paths that cannot be written, before any work is done.

    Refused (misuse, exit 2): a path :func:`crossing.files.check_target` refuses; a plot
    format matplotlib does not write; a wrong extension (:data:`EXTENSIONS`); two flags
    naming one file; an output (or the record written beside it) that is one of the
    verb's inputs: the problem file, its model file, the trajectory or its record
    (:func:`verb_inputs`; same resolved path or same inode).
    """
    from crossing import files

    targets = []
    for flag in OUTPUT_FILES.get(args.verb, ()):
        path = getattr(args, flag, None)
        if path is None:
            continue
        targets.append((f"--{flag}", path))
        want = EXTENSIONS.get((args.verb, flag))
        if want and path.strip() and os.path.splitext(path)[1].lower() != want:
            what = "a JSON result" if want == ".json" else "a CSV trajectory"
            beside = " (its record goes beside it as <stem>.json)" if want == ".csv" else ""
            raise CrossingError(
                f"--{flag} {path}: {args.verb} writes {what} there{beside}; give a {want} name",
                path=path,
            )
        if RECORD_BESIDE.get(args.verb) == flag and path.strip():
            from crossing.record import record_path

            if os.path.splitext(path)[1].lower() == ".json":
                raise CrossingError(
                    f"--{flag} {path}: the CSV's record goes beside it as <stem>.json; give "
                    "a .csv name",
                    path=path,
                )
            what = "its sweep record" if args.verb == "sweep" else "its record"
            targets.append((f"--{flag} ({what})", str(record_path(path))))
        if flag == "plot" and path.strip() and plot_format(path) not in PLOT_FORMATS:
            raise CrossingError(
                f"--plot {path}: unsupported image format {plot_format(path)!r}; use one of: "
                + ", ".join(PLOT_FORMATS),
                path=path,
            )
    inputs = verb_inputs(args)
    seen: list[tuple[str, str]] = []
    for flag, path in targets:
        try:
            files.check_target(path, inputs)
        except CrossingError as e:
            where = flag if path and str(path) in str(e) else f"{flag} {path!r}"
            raise CrossingError(f"{where}: {e}", **e.data) from None
        for other in inputs:
            if _same(path, other):
                raise CrossingError(
                    f"{flag} {path}: is also an input of this command ({other}); write to "
                    "another file",
                    path=path,
                )
        for other_path, other_flag in seen:
            if _same(path, other_path) or os.path.abspath(path) == os.path.abspath(other_path):
                record, named = (flag, other_flag) if "(its" in flag else (other_flag, flag)
                if "(its" in record:  # a flag's file is the record beside another's CSV
                    raise CrossingError(
                        f"{named} {path}: is the record of {record.split(' (')[0]} (written "
                        f"beside its CSV); give {named} another name",
                        path=path,
                    )
                raise CrossingError(
                    f"{flag} {path}: the same file as {other_flag}; use distinct files",
                    path=path,
                )
        seen.append((path, flag))
