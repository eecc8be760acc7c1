"""A small Sphinx extension for the book's HTML build.

sphinx-thebe 0.3.1 registers its inline configuration script on every
``env-before-read-docs`` event, and under Jupyter Book that event fires more than
once, so pages declared ``const THEBE_JS_URL`` twice and the browser raised a
JavaScript error. This extension drops exact duplicate scripts from each page.

It also offers each chapter as a plain ``.ipynb`` (the executed notebook, outputs
included, which opens in Jupyter without jupytext) from the page's download menu.
sphinx-book-theme adds that button only for pages built from notebooks or when
launch buttons are configured; for the book's MyST-markdown chapters this hook
copies the executed notebook next to the page sources and tells the theme.

And it adds the book's stylesheet (``static/attainment.css``): the scorecard's rows
stack into cards on a phone, and wide output tables scroll inside their cell; and it
gives every image an alt text in words (its figure's caption) instead of its file path.
"""

from __future__ import annotations

from pathlib import Path
import shutil

__all__ = ["setup"]


def _script_key(script):
    filename = getattr(script, "filename", script) or ""  # inline scripts: None or ""
    attributes = tuple(sorted((getattr(script, "attributes", {}) or {}).items()))
    return (str(filename), attributes)


def _drop_duplicate_scripts(app, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, unique = set(), []
    for script in scripts:
        key = _script_key(script)
        if key not in seen:
            seen.add(key)
            unique.append(script)
    context["script_files"] = unique


def _offer_executed_notebook(app, pagename, templatename, context, doctree):
    """For a markdown chapter, put its executed notebook in ``_sources`` and let the theme link it."""
    if not str(context.get("sourcename", "")).endswith((".md", ".md.txt")):
        return  # a page built from an .ipynb already offers it as its source
    executed = Path(app.outdir).parent / "jupyter_execute" / f"{pagename}.ipynb"
    if not executed.is_file():
        return  # not a notebook page (no code cells were executed)
    target = Path(app.outdir) / "_sources" / f"{pagename}.ipynb"
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(executed, target)
    context["ipynb_source"] = f"{pagename}.ipynb"


#: The book's own stylesheet (tables on phones), shipped with the package.
STATIC = Path(__file__).with_name("static")


def _add_stylesheet(app):
    app.config.html_static_path.append(str(STATIC))
    app.add_css_file("attainment.css")


def _alt_text(app, doctree, docname):
    """Every image gets words for its alt text: its figure's caption, else what it is and where.

    myst-nb gives a code cell's picture its file path as ``alt`` (which a screen reader
    reads out); a figure's caption says what it shows.
    """
    from docutils import nodes

    title = next(iter(doctree.findall(nodes.title)), None)
    chapter = title.astext() if title is not None else docname
    for image in doctree.findall(nodes.image):
        alt = image.get("alt", "").strip()
        looks_like_a_path = not any(c.isspace() for c in alt) and ("/" in alt or alt.endswith((".png", ".svg", ".jpg")))
        if alt and alt != image.get("uri") and not looks_like_a_path:
            continue  # the author's own words
        figure = image.parent if isinstance(image.parent, nodes.figure) else None
        if figure is None and image.parent is not None and isinstance(image.parent.parent, nodes.figure):
            figure = image.parent.parent
        caption = next(iter(figure.findall(nodes.caption)), None) if figure is not None else None
        image["alt"] = caption.astext() if caption is not None else f"A figure computed in the chapter '{chapter}'"


def setup(app):
    app.connect("builder-inited", _add_stylesheet)
    app.connect("doctree-resolved", _alt_text)
    app.connect("html-page-context", _drop_duplicate_scripts, priority=900)
    # before sphinx-book-theme's header buttons (priority 501), which read ``ipynb_source``
    app.connect("html-page-context", _offer_executed_notebook, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
