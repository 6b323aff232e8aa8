"""Registered planning problems: every ``*.toml`` file of this package folder.

A problem is registered under its file stem, e.g. ``five_bar_thesis.toml`` is
``"five_bar_thesis"``. Load one with :func:`crossing.problem.load_problem`.
"""

from __future__ import annotations

from pathlib import Path

from crossing.errors import ProblemError

FOLDER: Path = Path(__file__).resolve().parent
"""The folder scanned for problem files."""

REGISTRY: dict[str, Path] = {p.stem: p for p in sorted(FOLDER.glob("*.toml")) if p.is_file()}
"""Problem name (file stem) -> path of its TOML file."""

__all__ = ["FOLDER", "REGISTRY", "list_problems", "problem_path"]


def list_problems() -> list[str]:
    """Return the names of the registered problems, sorted."""
    return sorted(REGISTRY)


def problem_path(name: str) -> Path:
    """Return the TOML file of a registered problem.

    Args:
        name: registered problem name (file stem), e.g. ``"five_bar_thesis"``.

    Returns:
        Absolute path of the problem file.

    Raises:
        ProblemError: if ``name`` is not registered (the message lists the registered
            problems).
    """
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ProblemError(
            f"unknown problem {_short(name)}; registered problems: "
            + (", ".join(list_problems()) or "(none)"),
            problem=name,
        ) from None


def _short(value: object) -> str:
    """``repr(value)`` cut to 60 characters; never raises (huge integers, broken reprs)."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - e.g. an integer of more than 4300 digits
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:55] + " ..."
