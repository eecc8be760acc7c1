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


def setup(app):
    app.connect("html-page-context", _drop_duplicate_scripts, priority=900)
    # before sphinx-book-theme's header buttons (priority 501), which read ``ipynb_source``
    app.connect("html-page-context", _offer_executed_notebook, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
