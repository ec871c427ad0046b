"""The repository explains itself: it cites nothing outside it, and its links resolve.

A clone has no research folder next to it, so every citation must point into the
repository (``docs/``), and every relative link in README.md, CONVENTIONS.md and
``docs/*.md`` must name a file that exists.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# CI also runs the tests from a bare copy of tests/ against the installed wheel.
in_checkout = pytest.mark.skipif(
    not (ROOT / "panoconv").is_dir(),
    reason="not a source checkout (tests copied beside an installed wheel): "
           "the repository's own files are checked in the checkout run")

# Built from pieces so that this file does not itself cite what it forbids.
OUTSIDE = ("../" + "shared/", "/work/" + "shared/")
_SKIP_DIRS = {"__pycache__", "build", "dist", "node_modules", "site-packages"}
_LINK = re.compile(r"\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REF_LINK = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.MULTILINE)
_PY_DOCS_CITE = re.compile(r"(?<![\w/.])docs/[\w./-]+\.md")


def _text_files(root: Path) -> Iterator[Path]:
    """Text files of the tree, skipping hidden folders, caches and virtualenvs."""
    for path in sorted(root.iterdir()):
        if path.is_dir():
            if (path.name.startswith(".") or path.name in _SKIP_DIRS
                    or path.name.endswith(".egg-info") or (path / "pyvenv.cfg").exists()):
                continue
            yield from _text_files(path)
        elif path.is_file():
            head = path.read_bytes()[:8192]
            if b"\0" not in head:  # images and other binaries
                yield path


def outside_citations(root: Path) -> list[str]:
    """``file:line`` of every line that cites a path outside the repository."""
    found = []
    for path in _text_files(root):
        text = path.read_bytes().decode("utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            if any(needle in line for needle in OUTSIDE):
                found.append(f"{path.relative_to(root)}:{number}: {line.strip()}")
    return found


def _link_targets(markdown: str) -> list[str]:
    targets = _LINK.findall(markdown) + _REF_LINK.findall(markdown)
    return [t for t in targets if not re.match(r"[a-z][a-z0-9+.-]*:", t, re.IGNORECASE)]


def dead_links(root: Path) -> list[str]:
    """Relative links (Markdown) and ``docs/*.md`` citations (Python) naming no file."""
    pages = [root / "README.md", root / "CONVENTIONS.md", *sorted((root / "docs").glob("*.md"))]
    dead = []
    for page in pages:
        if not page.exists():
            continue
        for target in _link_targets(page.read_text(encoding="utf-8")):
            path = target.split("#", 1)[0]
            if path and not (page.parent / path).exists():
                dead.append(f"{page.relative_to(root)}: {target}")
    for source in _text_files(root):
        if source.suffix != ".py" or source.resolve() == Path(__file__).resolve():
            continue  # this file plants dead links on purpose
        for cite in _PY_DOCS_CITE.findall(source.read_text(encoding="utf-8")):
            if not (root / cite).exists():
                dead.append(f"{source.relative_to(root)}: {cite}")
    return dead


class TestOutsideCitations:
    @in_checkout
    def test_repository_cites_nothing_outside_itself(self) -> None:
        assert outside_citations(ROOT) == []

    def test_finds_a_planted_citation(self, tmp_path: Path) -> None:
        (tmp_path / "ok.md").write_text("See [docs](docs/ods.md).\n", encoding="utf-8")
        (tmp_path / "pkg").mkdir()
        (tmp_path / "pkg" / "mod.py").write_text(
            '"""Evidence: ``' + OUTSIDE[0] + 'reference/ods.md``."""\n', encoding="utf-8")
        (tmp_path / "pkg" / "image.exr").write_bytes(b"v/1\0" + OUTSIDE[0].encode())
        venv = tmp_path / "venv"
        venv.mkdir()
        (venv / "pyvenv.cfg").write_text("home = /usr\n", encoding="utf-8")
        (venv / "lib.py").write_text(OUTSIDE[0] + "\n", encoding="utf-8")
        assert outside_citations(tmp_path) == [
            f"pkg/mod.py:1: \"\"\"Evidence: ``{OUTSIDE[0]}reference/ods.md``.\"\"\""
        ]


class TestDocsLinks:
    @in_checkout
    def test_every_link_resolves(self) -> None:
        assert dead_links(ROOT) == []

    def test_finds_planted_dead_links(self, tmp_path: Path) -> None:
        (tmp_path / "docs").mkdir()
        (tmp_path / "docs" / "ods.md").write_text("# ODS\n", encoding="utf-8")
        (tmp_path / "README.md").write_text(
            "[ok](docs/ods.md#rays) [web](https://example.org/x.md) [gone](docs/gone.md)\n",
            encoding="utf-8")
        (tmp_path / "CONVENTIONS.md").write_text("[up](../README.md)\n[ref]: docs/old.md\n",
                                                 encoding="utf-8")
        (tmp_path / "docs" / "a.md").write_text("[back](../README.md) [b](b.md)\n",
                                                encoding="utf-8")
        (tmp_path / "pkg").mkdir()
        (tmp_path / "pkg" / "m.py").write_text('"""See ``docs/ods.md``, ``docs/x.md``."""\n',
                                               encoding="utf-8")
        assert dead_links(tmp_path) == [
            "README.md: docs/gone.md",
            "CONVENTIONS.md: ../README.md",
            "CONVENTIONS.md: docs/old.md",
            "docs/a.md: b.md",
            "pkg/m.py: docs/x.md",
        ]

    @in_checkout
    def test_index_lists_every_page(self) -> None:
        index = (DOCS / "README.md").read_text(encoding="utf-8")
        pages = {p.name for p in DOCS.glob("*.md")} - {"README.md"}
        assert pages, "docs/ has no pages"
        assert pages <= set(_link_targets(index))
