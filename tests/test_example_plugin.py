"""The example package is what docs/plugins.md shows: the same code, under 60 lines of it (issue 13's "done when")."""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "third_party_plugin"
PACKAGE = EXAMPLE / "src" / "modcore_clearance"
DOC = ROOT / "docs" / "plugins.md"


def _code_lines(source: str) -> list[str]:
    """The lines of ``source`` that are code: no docstring, comment-only, blank or ``__future__`` line."""
    tree = ast.parse(source)
    docstrings = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            docstrings.update(range(body[0].lineno, body[0].end_lineno + 1))
    return [line.rstrip() for number, line in enumerate(source.splitlines(), 1)
            if number not in docstrings and line.strip() and not line.strip().startswith("#")
            and line.strip() != "from __future__ import annotations"]


def _doc_block(after: str, language: str) -> str:
    """The first ``language`` code block of docs/plugins.md after the line containing ``after``."""
    text = DOC.read_text(encoding="utf-8")
    start = text.index(after)
    match = re.compile(rf"```{language}\n(.*?)```", re.S).search(text, start)
    assert match, f"docs/plugins.md: no ```{language} block after {after!r}"
    return match.group(1)


def test_the_doc_shows_the_packages_encoding_line_for_line() -> None:
    shown = _code_lines(_doc_block("**The encoding** (`encoding.py`", "python"))
    assert shown == _code_lines((PACKAGE / "encoding.py").read_text(encoding="utf-8"))


def test_the_doc_shows_the_packages_hook() -> None:
    shown = _code_lines(_doc_block("**The hook** (`plugin.py`)", "python"))
    assert sorted(shown) == sorted(_code_lines((PACKAGE / "plugin.py").read_text(encoding="utf-8")))


def test_the_doc_shows_the_packages_entry_point() -> None:
    shown = tomllib.loads(_doc_block("**`pyproject.toml`** names the entry point", "toml"))
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text(encoding="utf-8"))
    assert shown["project"]["entry-points"] == project["project"]["entry-points"] == {
        "modcore": {"clearance": "modcore_clearance.plugin"}}
    assert shown["project"]["name"] == project["project"]["name"]


def test_the_author_code_is_under_60_lines() -> None:
    lines = sum(len(_code_lines(path.read_text(encoding="utf-8"))) for path in PACKAGE.glob("*.py"))
    assert 0 < lines < 60, f"{PACKAGE}: {lines} lines of code"


def test_the_doc_and_readmes_quote_the_line_count() -> None:
    lines = sum(len(_code_lines(path.read_text(encoding="utf-8"))) for path in PACKAGE.glob("*.py"))
    for path in (DOC, ROOT / "README.md", EXAMPLE / "README.md"):
        quoted = re.findall(r"(\d+)\s+lines\s+of\s+code", path.read_text(encoding="utf-8"))
        assert quoted and all(int(n) == lines for n in quoted), f"{path.name}: quotes {quoted}, the package has {lines}"
