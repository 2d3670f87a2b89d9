"""The user docs name only things that exist: every repository path and every ``scoopjax.*`` name.

README.md, CONTRIBUTING.md and docs/*.md are checked: a path in backticks (``docs/…``, ``scoopjax/…``,
``benchmarks/…``, ``tests/…``, ``models/…``, ``notebooks/…``, ``.ci/…``; ``{a,b}`` expanded) must exist
in the repository, and a dotted name ``scoopjax.a.b`` must import (module prefix) and resolve
(attributes after it). A code move that leaves a doc pointing nowhere fails here.
"""

from __future__ import annotations

import importlib
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
NOT_NAMES = {"scoopjax.trajectory"}
"""Dotted strings in the docs that are not Python names (the trajectory file's ``schema`` value)."""

_PATH = re.compile(r"(?<![\w/.])((?:scoopjax|docs|benchmarks|tests|models|notebooks|\.ci)/[\w./{},-]*)")
_NAME = re.compile(r"(?<![\w.])(scoopjax(?:\.\w+)+)")


def _expand(p: str) -> list[str]:
    m = re.search(r"\{([^}]*)\}", p)
    if not m:
        return [p]
    return [x for alt in m.group(1).split(",") for x in _expand(p[: m.start()] + alt + p[m.end():])]


def _code_spans(page: pathlib.Path) -> list[str]:
    return re.findall(r"`([^`\n]+)`", page.read_text(encoding="utf-8"))


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_the_pages_exist():
    names = {p.name for p in PAGES}
    for page in ("model.md", "simulation.md", "perception.md", "security.md", "syngrasp.md", "ga.md", "results.md"):
        assert page in names, page


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_path_in_the_docs_exists(page):
    missing = set()
    for span in _code_spans(page):
        for word in _PATH.findall(span):
            for p in _expand(word.rstrip(".,")):
                if not (ROOT / p).exists():
                    missing.add(p)
    assert not missing, sorted(missing)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_scoopjax_name_in_the_docs_resolves(page):
    names = {n for span in _code_spans(page) for n in _NAME.findall(span)} - NOT_NAMES
    unresolved = sorted(n for n in names if not _resolves(n))
    assert not unresolved, unresolved


def test_the_checks_can_fail(tmp_path):
    # The two scans find what they must: a missing path and a name that does not resolve.
    page = tmp_path / "x.md"
    page.write_text("see `docs/nowhere.md` and `scoopjax.model.hand.NoSuchThing`, `docs/{model,ga}.md`\n")
    spans = _code_spans(page)
    paths = [p for s in spans for w in _PATH.findall(s) for p in _expand(w)]
    assert paths == ["docs/nowhere.md", "docs/model.md", "docs/ga.md"]
    assert not (ROOT / paths[0]).exists() and (ROOT / paths[1]).exists()
    assert not _resolves("scoopjax.model.hand.NoSuchThing") and _resolves("scoopjax.model.hand.HandParams")
