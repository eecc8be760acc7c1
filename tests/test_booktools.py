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


# ------------------------------------------------------------------ book map


def _book_map_geometry(present):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    from attainment_lite.booktools.diagrams import draw_book_map

    ax = draw_book_map(present)
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = [(t.get_gid(), t.get_text(), t.get_window_extent(renderer)) for t in ax.texts]
    boxes = [p.get_window_extent(renderer) for p in ax.patches if isinstance(p, FancyBboxPatch)]
    arrows = [p.get_path().transformed(p.get_transform()) for p in ax.patches if isinstance(p, FancyArrowPatch)]
    figure_box = fig.bbox
    plt.close(fig)
    return texts, boxes, arrows, figure_box


@pytest.mark.parametrize("present", [{"simulation", "features", "regions", "measured"},
                                     {"simulation", "features", "regions", "measured", "fixes", "mapping"}])
def test_book_map_text_overlaps_nothing_and_stays_in_its_place(present):
    """The book map's labels: inside the figure, box text inside its box, flow labels clear of boxes,
    of each other and of every arrow (the old map's labels sat on crossing arrows)."""
    texts, boxes, arrows, figure_box = _book_map_geometry(present)
    problems = []
    for gid, text, bb in texts:
        if not (figure_box.x0 <= bb.x0 and bb.x1 <= figure_box.x1 and figure_box.y0 <= bb.y0 and bb.y1 <= figure_box.y1):
            problems.append(f"{text!r} leaves the figure")
        if gid in ("title", "detail") and not any(b.x0 <= bb.x0 and bb.x1 <= b.x1 and b.y0 <= bb.y0 and bb.y1 <= b.y1
                                                   for b in boxes):
            problems.append(f"{text!r} overflows its box")
    labels = [(text, bb) for gid, text, bb in texts if gid == "flow"]
    for i, (text, bb) in enumerate(labels):
        if any(bb.overlaps(b) for b in boxes):
            problems.append(f"flow label {text!r} overlaps a box")
        problems += [f"flow labels {text!r} and {other!r} overlap" for other, ob in labels[i + 1:] if bb.overlaps(ob)]
        crossing = sum(bool(bb.count_contains(path.interpolated(50).vertices)) for path in arrows)
        if crossing:
            problems.append(f"flow label {text!r} lies on {crossing} arrow(s)")
    assert not problems, "\n".join(problems)


# ------------------------------------------------------------------ notebook download


def _hook_context(sourcename):
    return {"sourcename": sourcename}


def test_markdown_chapter_offers_its_executed_notebook_for_download(tmp_path):
    from types import SimpleNamespace

    import nbformat

    from attainment_lite.booktools.sphinx_ext import _offer_executed_notebook

    outdir = tmp_path / "_build" / "html"
    executed = tmp_path / "_build" / "jupyter_execute" / "book" / "regions.ipynb"
    executed.parent.mkdir(parents=True)
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 + 1")]), str(executed))
    app = SimpleNamespace(outdir=str(outdir))
    context = _hook_context("book/regions.md.txt")
    _offer_executed_notebook(app, "book/regions", "page.html", context, None)
    assert context["ipynb_source"] == "book/regions.ipynb"
    copied = nbformat.read(str(outdir / "_sources" / "book" / "regions.ipynb"), as_version=4)
    assert copied.cells[0].source == "1 + 1"
    # a page without an executed notebook, and a page built from an .ipynb, are left alone
    for source, page in (("book/plain.md.txt", "book/plain"), ("book/regions.ipynb", "book/regions")):
        context = _hook_context(source)
        _offer_executed_notebook(app, page, "page.html", context, None)
        assert "ipynb_source" not in context


def test_only_the_scorecard_reads_other_chapters_and_a_bad_flag_is_refused(tmp_path):
    reading = [c.stem for c in CHAPTERS if booktools.reads_other_chapters(booktools.read_chapter(c))]
    assert reading == ["reproduction"] and CHAPTERS[-1].stem == "reproduction"  # it runs after all the others
    chapter = _write(tmp_path / "ch.md", HEADER.replace("kernelspec:", "reads_chapters: maybe\nkernelspec:") + "# Ch\n")
    with pytest.raises(booktools.BookError, match="reads_chapters must be true or false"):
        booktools.reads_other_chapters(booktools.read_chapter(chapter))


def _glued_notebook():
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    def glue(name, text):
        return new_output("display_data", data={"text/plain": text},
                          metadata={"scrapbook": {"name": name, "mime_prefix": ""}})

    injected = new_code_cell("n = 10", metadata={"tags": ["injected-parameters"]})
    work = new_code_cell("work()", outputs=[
        new_output("stream", name="stderr", text="sweep:  40%|████      | 4/10 [00:01<00:02]\r"),
        new_output("stream", name="stdout", text="4 trials\n"),
        glue("named_effect", "'angle_bias'"), glue("share", "0.8731"), glue("n_trials", "150")])
    title = new_markdown_cell("(label)=\n# The chapter\n\nIts opening.")
    text = new_markdown_cell("Named {glue:text}`named_effect` in {glue:text}`share:.1%` of "
                             "{glue:text}`n_trials` trials; {glue:text}`never_glued` stays.")
    return new_notebook(cells=[title, injected, work, text])


def test_the_downloaded_notebook_reads_right_in_plain_jupyter():
    """Glue rendered into the text as the page shows it, no frozen progress bar, the injected sizes folded."""
    from attainment_lite.booktools.download import reader_notebook

    nb = _glued_notebook()
    out = reader_notebook(nb, note="*executed for the pages*")
    assert out.cells[0].source == "(label)=\n# The chapter\n\n*executed for the pages*\n\n\nIts opening."
    injected, work, text = out.cells[1:]
    assert "hide-cell" in injected.metadata["tags"] and injected.metadata["jupyter"]["source_hidden"]
    assert text.source == ("Named angle_bias in 87.3% of 150 trials; {glue:text}`never_glued` stays.")
    assert [o.get("name") for o in work.outputs if o.output_type == "stream"] == ["stdout"]
    assert len(nb.cells) == 4 and "{glue:text}`share:.1%`" in nb.cells[3].source  # the input is untouched
