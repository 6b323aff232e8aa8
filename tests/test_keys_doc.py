"""docs/keys.md is the text generated from the schema (crossing.problem.keys_doc)."""

from __future__ import annotations

import re
from pathlib import Path

import robots
from crossing.problem import valid_keys
from crossing.problem.keys_doc import main, markdown

DOC = Path(__file__).resolve().parent.parent / "docs" / "keys.md"


def test_committed_reference_is_the_generated_one():
    assert DOC.read_text(encoding="utf-8") == markdown(), (
        "docs/keys.md is stale: run python -m crossing.problem.keys_doc docs/keys.md"
    )


def test_every_valid_key_of_every_robot_is_documented():
    """A second path to the keys: the problem module's valid_keys lists."""
    documented = set(re.findall(r"^\| `([^`]+)` \|", DOC.read_text(encoding="utf-8"), re.M))
    for name in robots.REGISTRY:
        keys = {line.split(":", 1)[0] for line in valid_keys(name)}
        assert keys <= documented, sorted(keys - documented)
    assert {"robot.model", "robot.task", "robot.closures", "robot.module"} <= documented


def test_main_writes_atomically(tmp_path, capsys):
    out = tmp_path / "keys.md"
    assert main([str(out)]) == 0
    assert out.read_text(encoding="utf-8") == markdown()
    assert main([]) == 0
    assert capsys.readouterr().out.endswith(markdown())


def test_index_lists_every_page_once():
    docs = DOC.parent
    text = (docs / "index.md").read_text(encoding="utf-8")
    links = re.findall(r"^- \[([^\]]+)\]\(([^)]+)\):", text, re.M)
    pages = sorted(p.name for p in docs.glob("*.md") if p.name != "index.md")
    assert sorted(target for _, target in links) == pages
    assert all(name == target for name, target in links)
