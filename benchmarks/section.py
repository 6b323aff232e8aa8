"""A section of the bench report: what it measures, how it is reported.

The type shared by the suite (which runs the sections), the report (which renders them)
and the section definitions (:mod:`benchmarks.sections`); it imports none of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Section"]


@dataclass(frozen=True)
class Section:
    """An extra section of the report, run after the built-in ones.

    Attributes:
        key: key under ``results["sections"]`` (and in results.json).
        title: the report's heading.
        run: ``run(quick) -> dict`` of JSON-able results (its own progress on stderr).
        report: ``report(data) -> list[str]`` of Markdown lines (tables, notes).
        readme: optional ``readme(data) -> list[str]`` of README bullet lines.
        thesis_rows: ``data["rows"]`` are thesis-table rows (:func:`benchmarks.thesis.row`):
            they are added to the thesis table (the design rows).
        full_only: why the section runs in the full run only (empty: it runs in a quick
            run too); a quick run reports it as skipped, with this reason.
    """

    key: str
    title: str
    run: Callable[[bool], dict]
    report: Callable[[dict], list[str]]
    readme: Callable[[dict], list[str]] | None = None
    thesis_rows: bool = False
    full_only: str = ""
