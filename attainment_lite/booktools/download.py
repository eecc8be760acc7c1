"""The chapter as a reader downloads it: an executed notebook that reads right in plain Jupyter.

The executed chapter's markdown holds MyST roles such as ``{glue:text}`named_effect```,
which only the book's build fills in; plain Jupyter (or JupyterLab without
jupyterlab-myst) shows them raw. :func:`reader_notebook` writes each glued value into the
text, as the page shows it, drops the frozen progress bars that tqdm left in the
outputs (a bar is a moment of a run, not a result), folds away the cell papermill
injects with the run's sizes (kept: it made the outputs), and puts a note under the
chapter's title saying whose numbers these are.
"""

from __future__ import annotations

import ast
import copy
import re

from .claims import _glued_outputs

__all__ = ["GLUE_ROLE", "reader_notebook", "render_glue"]

#: A ``{glue:text}`` role: the glued name and an optional format spec (``name:.2f``).
GLUE_ROLE = re.compile(r"\{glue:text\}`([A-Za-z0-9_]+)(?::([^`]*))?`")
_PROGRESS = re.compile(r"\d+%\|")  # tqdm's "42%|████" bar


def _value(text: str | None):
    if text is None:
        return None
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def render_glue(markdown: str, glued: dict) -> str:
    """``markdown`` with every ``{glue:text}`` role replaced by its glued value (formatted as the role asks).

    A role whose name the notebook never glued is left as it is: the build would refuse
    it, so it is a bug to see, not a value to invent.
    """
    def replace(match):
        name, spec = match.group(1), match.group(2)
        if name not in glued:
            return match.group(0)
        value = _value(glued[name])
        if spec:
            try:
                return format(float(value), spec)
            except (TypeError, ValueError):
                return format(value, spec)
        return str(value)

    return GLUE_ROLE.sub(replace, markdown)


def _is_progress_bar(output) -> bool:
    return output.get("output_type") == "stream" and output.get("name") == "stderr" \
        and bool(_PROGRESS.search(output.get("text", "")))


def reader_notebook(nb, *, note: str | None = None):
    """A copy of the executed notebook ``nb`` for a reader (see the module docstring)."""
    out = copy.deepcopy(nb)
    glued = dict(_glued_outputs(out))
    cells = []
    for cell in out.cells:
        tags = cell.get("metadata", {}).get("tags", [])
        if "injected-parameters" in tags:  # papermill's sizes: kept (they made the outputs), folded away
            if "hide-cell" not in tags:
                cell.metadata["tags"] = [*tags, "hide-cell"]
            cell.metadata.setdefault("jupyter", {})["source_hidden"] = True
        if cell.cell_type == "markdown":
            cell.source = render_glue(cell.source, glued)
        elif cell.cell_type == "code":
            cell.outputs = [o for o in cell.get("outputs", []) if not _is_progress_bar(o)]
        cells.append(cell)
    if note:
        _add_note(cells, note)
    out.cells = cells
    return out


def _add_note(cells, note: str) -> None:
    """Put ``note`` just under the chapter's title (its first ``# `` line), or first when it has none."""
    for cell in cells:
        if cell.cell_type != "markdown":
            continue
        lines = cell.source.split("\n")
        for i, line in enumerate(lines):
            if line.startswith("# "):
                cell.source = "\n".join([*lines[: i + 1], "", note, "", *lines[i + 1:]])
                return
    from nbformat.v4 import new_markdown_cell

    cells.insert(0, new_markdown_cell(note))
