"""A small Sphinx extension for the book's HTML build.

sphinx-thebe 0.3.1 registers its inline configuration script on every
``env-before-read-docs`` event, and under Jupyter Book that event fires more than
once, so pages declared ``const THEBE_JS_URL`` twice and the browser raised a
JavaScript error. This extension drops exact duplicate scripts from each page.
"""

from __future__ import annotations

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


def setup(app):
    app.connect("html-page-context", _drop_duplicate_scripts, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
