"""A deliberately broken cell must fail both paths: papermill (make test) and the
executing book build (make book, same _config.yml)."""

import shutil
import textwrap

import pytest

from attainment_lite import booktools

from conftest import ROOT

BROKEN_CELL = textwrap.dedent(
    """
    ```{code-cell} ipython3
    raise RuntimeError("deliberately broken cell")
    ```
    """
)


@pytest.fixture()
def broken_book(tmp_path):
    """A copy of the book whose only chapter is the introduction plus a failing cell."""
    for name in ("_config.yml", "references.bib"):
        shutil.copy2(ROOT / name, tmp_path / name)
    if (ROOT / "_vendor").is_dir():
        shutil.copytree(ROOT / "_vendor", tmp_path / "_vendor")
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: book/intro\n")
    (tmp_path / "book").mkdir()
    text = (ROOT / "book" / "intro.md").read_text()
    # The intro's pointer to the scorecard names a chapter this one-chapter copy lacks.
    start = text.index(":::{tip}")
    text = text[:start] + text[text.index(":::\n", start + 8) + 4:]
    (tmp_path / "book" / "intro.md").write_text(text.replace("## Summary", BROKEN_CELL + "\n## Summary", 1))
    return tmp_path


@pytest.mark.book
def test_broken_cell_fails_the_papermill_run(broken_book, tmp_path):
    with pytest.raises(booktools.BookError, match="deliberately broken cell"):
        booktools.execute_chapter(broken_book / "book" / "intro.md", tmp_path / "out" / "intro.ipynb")


@pytest.mark.book
def test_broken_cell_fails_the_executing_book_build(broken_book):
    with pytest.raises(booktools.BookError, match="failed"):
        booktools.build_book(broken_book)


@pytest.mark.book
def test_unbroken_copy_builds(broken_book):
    """Negative control: the same copy without the failing cell builds."""
    intro = broken_book / "book" / "intro.md"
    intro.write_text(intro.read_text().replace(BROKEN_CELL, ""))
    booktools.build_book(broken_book)
    assert (broken_book / "_build" / "html" / "index.html").is_file()
