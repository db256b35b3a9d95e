"""Conventions as tests: small modules and classes, no comments pointing outside the repository."""

from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dvc_pin"
MAX_FILE_LINES = 420  # "under ~400"
MAX_CLASS_LINES = 320  # "under ~300"


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_modules_and_classes_stay_small():
    too_long = []
    for path in _sources():
        text = path.read_text()
        if text.count("\n") > MAX_FILE_LINES:
            too_long.append(f"{path.relative_to(PACKAGE)}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno > MAX_CLASS_LINES:
                too_long.append(f"{path.relative_to(PACKAGE)}: class {node.name} "
                                f"{node.end_lineno - node.lineno} lines")
    assert not too_long, too_long


def test_no_comment_cites_an_issue_or_a_file_outside_the_repository():
    pattern = re.compile(r"\bissue\s*#?\d+|\.\./shared|bounds\.md|occlusion\.md|irb6600\.md", re.I)
    hits = [f"{p.relative_to(PACKAGE)}:{i}" for p in _sources()
            for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not hits, hits
