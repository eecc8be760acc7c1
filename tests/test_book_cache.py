"""``make book`` reuses an executed chapter only when nothing it depends on changed, and never a stale one."""

from __future__ import annotations

import nbformat
import pytest

from attainment_lite.booktools import build as build_module
from attainment_lite.booktools import cache

HEADER = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
{extra}---

# {title}

Some prose.
"""


@pytest.fixture
def book(tmp_path, monkeypatch):
    """A tiny book: two chapters and a scorecard that reads them; execution and the HTML build faked."""
    root = tmp_path / "repo"
    (root / "book").mkdir(parents=True)
    (root / "_toc.yml").write_text("format: jb-book\nroot: book/intro\nchapters:\n  - file: book/sim\n"
                                   "  - file: book/score\n")
    for stem, extra in (("intro", ""), ("sim", ""), ("score", "reads_chapters: true\n")):
        (root / "book" / f"{stem}.md").write_text(HEADER.format(extra=extra, title=stem))
    (root / "attainment_lite").mkdir()
    (root / "attainment_lite" / "space.py").write_text("AXES = 5\n")
    (root / "data" / "cache").mkdir(parents=True)
    (root / "data" / "sweep.parquet").write_bytes(b"trials")
    (root / "requirements.txt").write_text("numpy==2.1\n")
    (root / "pyproject.toml").write_text("[project]\n")
    runs = []

    def fake_execute(chapter, out, **kw):
        runs.append(chapter.stem)
        if chapter.stem in book.failing:
            raise build_module.BookError(f"{chapter} failed")
        out.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nbformat.v4.new_notebook(), str(out))

    def fake_stage(root_, executed, stage_dir):
        (stage_dir / "_build" / "html").mkdir(parents=True, exist_ok=True)
        (stage_dir / "_build" / "html" / "index.html").write_text("<html></html>")
        return stage_dir

    monkeypatch.setattr(build_module, "execute_chapter", fake_execute)
    monkeypatch.setattr(build_module, "stage_executed_book", fake_stage)
    monkeypatch.setattr(build_module, "build_book", lambda stage: None)
    book.root, book.runs, book.failing = root, runs, set()
    return book


def _build(book, **kw):
    book.runs.clear()
    return build_module.build(book.root, log=lambda m: None, **kw)


def test_a_second_build_with_nothing_changed_runs_nothing_and_keeps_the_html(book):
    first = _build(book)
    assert first["ran"] == ["intro", "sim", "score"] and first["html"] == "built"
    second = _build(book)
    assert second["ran"] == [] and second["cached"] == ["intro", "sim", "score"] and second["html"] == "unchanged"


def test_editing_one_chapters_prose_reruns_it_and_the_scorecard_only(book):
    _build(book)
    path = book.root / "book" / "sim.md"
    path.write_text(path.read_text().replace("Some prose.", "Some better prose."))
    again = _build(book)
    assert again["ran"] == ["sim", "score"] and again["html"] == "built"


@pytest.mark.parametrize("change", [
    lambda r: (r / "attainment_lite" / "space.py").write_text("AXES = 6\n"),
    lambda r: (r / "attainment_lite" / "runs").mkdir() or (r / "attainment_lite" / "runs" / "new.py").write_text(""),
    lambda r: (r / "data" / "sweep.parquet").write_bytes(b"other trials"),
    lambda r: (r / "data" / "sweep.parquet.provenance.json").write_text("{}"),
    lambda r: (r / "requirements.txt").write_text("numpy==2.2\n"),
], ids=["package file", "new module", "data", "sidecar", "pins"])
def test_a_change_in_what_every_chapter_reads_reruns_all(book, change):
    _build(book)
    change(book.root)
    assert _build(book)["ran"] == ["intro", "sim", "score"]


def test_what_no_chapter_reads_changes_nothing(book):
    _build(book)
    (book.root / "data" / "cache" / "emulators.npz").write_bytes(b"a cache")
    (book.root / "attainment_lite" / "__pycache__").mkdir()
    (book.root / "attainment_lite" / "__pycache__" / "space.cpython-311.pyc").write_bytes(b"bytecode")
    assert _build(book)["ran"] == []


def test_a_failed_chapter_is_never_served_from_the_cache(book):
    _build(book)
    path = book.root / "book" / "sim.md"
    original = path.read_text()
    path.write_text(original + "\nbroken\n")
    book.failing.add("sim")
    with pytest.raises(build_module.BookError):
        _build(book)
    book.failing.clear()
    path.write_text(original)  # back to the inputs of the notebook on disk, but its key was dropped
    assert _build(book)["ran"][:1] == ["sim"]


def test_forcing_a_chapter_reruns_it_and_what_reads_it(book):
    _build(book)
    assert _build(book, force={"intro"})["ran"] == ["intro", "score"]  # the scorecard reads the new notebook
    assert _build(book, force_all=True)["ran"] == ["intro", "sim", "score"]


def test_the_key_is_the_digest_of_the_chapter_and_what_it_reads(tmp_path):
    chapter = tmp_path / "c.md"
    chapter.write_text("# c\n")
    key = cache.chapter_key(chapter, "shared")
    assert key == cache.chapter_key(chapter, "shared")
    assert key != cache.chapter_key(chapter, "other shared")
    assert cache.chapter_key(chapter, "s", {"a": "1"}) != cache.chapter_key(chapter, "s", {"a": "2"})
