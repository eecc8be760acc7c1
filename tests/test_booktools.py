import pytest

from attainment_lite import booktools

from conftest import CHAPTERS, ROOT


def _write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


HEADER = "---\njupytext: {text_representation: {extension: .md, format_name: myst}}\nkernelspec: {display_name: Python 3, language: python, name: python3}\n---\n"


def test_toc_lists_the_root_first_and_every_file_exists():
    chapters = booktools.toc_chapters(ROOT)
    assert chapters[0] == ROOT / "book" / "intro.md"
    assert all(c.is_file() for c in chapters)


def test_toc_entry_without_a_file_is_refused(tmp_path):
    _write(tmp_path / "_toc.yml", "format: jb-book\nroot: book/intro\nchapters:\n- file: book/missing\n")
    _write(tmp_path / "book" / "intro.md", HEADER + "# Intro\n")
    with pytest.raises(booktools.BookError, match="book/missing"):
        booktools.toc_chapters(tmp_path)


def test_chapter_with_code_but_no_parameters_cell_is_refused(tmp_path):
    chapter = _write(tmp_path / "ch.md", HEADER + "# Ch\n\n```{code-cell} ipython3\nx = 1\n```\n")
    with pytest.raises(booktools.BookError, match="no cell tagged 'parameters'"):
        booktools.execute_chapter(chapter, tmp_path / "out.ipynb")


def test_ci_parameters_override_the_parameters_cell(tmp_path):
    chapter = _write(
        tmp_path / "ch.md",
        HEADER.replace("---\n#", "#").replace("kernelspec:", "ci_parameters: {n: 3}\nkernelspec:")
        + "# Ch\n\n```{code-cell} ipython3\n:tags: [parameters]\nn = 1000\n```\n\n"
        "```{code-cell} ipython3\nassert n == 3, n\n```\n",
    )
    nb = booktools.execute_chapter(chapter, tmp_path / "out.ipynb")
    assert booktools.ci_parameters(booktools.read_chapter(chapter)) == {"n": 3}
    assert nb.cells[-1].outputs == []


@pytest.mark.parametrize("chapter", CHAPTERS, ids=[c.stem for c in CHAPTERS])
def test_bookkeeping_calls_stay_out_of_the_readers_way(chapter):
    """claim(...) and glue(...) are bookkeeping: in a removed cell or one whose input is folded away."""
    import re

    text = chapter.read_text()
    for cell in re.findall(r"```\{code-cell\}[^\n]*\n(.*?)```", text, re.S):
        tags = re.search(r"tags: \[(.*?)\]", cell)
        folded = tags and any(t.strip() in ("remove-cell", "remove-input", "hide-input", "hide-cell")
                              for t in tags.group(1).split(","))
        if not folded:
            assert not re.search(r"^\s*(claim|glue)\(", cell, re.M), f"{chapter.name}: a visible cell records\n{cell}"
