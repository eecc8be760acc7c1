"""Run the book's chapters as regression tests and build the book from them.

The chapters are MyST-markdown notebooks (jupytext). ``make test`` executes each
chapter listed in ``_toc.yml`` with papermill, using the small sizes that the
chapter declares in its front matter under ``ci_parameters``, checks the claims the
chapter records (see :mod:`attainment_lite.booktools.claims`), and then builds the HTML book
from the executed notebooks. ``make book`` builds the book and executes every
chapter at its full sizes. The helpers here are shared by both paths so that the
test runs exactly what the book runs.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys

import yaml

__all__ = [
    "BookError",
    "toc_chapters",
    "read_chapter",
    "ci_parameters",
    "has_code",
    "has_parameters_cell",
    "reads_other_chapters",
    "execute_chapter",
    "stage_executed_book",
    "build_book",
]

#: Seconds a single cell may run when a chapter is executed by the tests.
CI_CELL_TIMEOUT_S = 900


class BookError(RuntimeError):
    """A chapter or the book could not be executed or built."""


def toc_chapters(root: Path | str = ".") -> list[Path]:
    """Return the chapter files listed in ``_toc.yml`` (root first), as paths.

    Each entry's file is looked up with the ``.md`` suffix; an entry whose file
    does not exist raises, so a typo in the table of contents cannot hide a chapter.
    """
    root = Path(root)
    toc = yaml.safe_load((root / "_toc.yml").read_text())
    if not isinstance(toc, dict) or "root" not in toc:
        raise BookError(f"{root / '_toc.yml'} must be a mapping with a 'root' entry")
    entries = [toc["root"]]

    def walk(node):
        if isinstance(node, dict):
            if "file" in node:
                entries.append(node["file"])
            for key in ("chapters", "sections", "parts"):
                for child in node.get(key, []) or []:
                    walk(child)
        elif isinstance(node, list):
            for child in node:
                walk(child)

    walk({k: v for k, v in toc.items() if k != "root"})
    paths = []
    for entry in entries:
        path = root / (entry if entry.endswith(".md") else f"{entry}.md")
        if not path.is_file():
            raise BookError(f"_toc.yml lists {entry!r} but {path} does not exist")
        paths.append(path)
    return paths


def read_chapter(path: Path | str):
    """Read a MyST-markdown chapter into an nbformat notebook with kernel metadata.

    papermill needs ``kernelspec`` in the notebook metadata; the chapters carry it
    in their front matter, and it is added here when missing.
    """
    # deferred: jupytext costs about 2 s at import
    import jupytext

    nb = jupytext.read(str(path))
    nb.metadata.setdefault(
        "kernelspec", {"display_name": "Python 3", "language": "python", "name": "python3"}
    )
    return nb


def ci_parameters(nb) -> dict:
    """The small sizes a chapter declares for CI (front matter ``ci_parameters``)."""
    params = nb.metadata.get("ci_parameters", {}) or {}
    if not isinstance(params, dict):
        raise BookError(f"ci_parameters must be a mapping of names to values, got {params!r}")
    return dict(params)


def reads_other_chapters(nb) -> bool:
    """Whether the chapter reads other chapters' executed notebooks (front matter ``reads_chapters: true``).

    Such a chapter (the reproduction scorecard) must run after every chapter before it in
    ``_toc.yml``; the others are independent and may run at the same time.
    """
    value = nb.metadata.get("reads_chapters", False)
    if not isinstance(value, bool):
        raise BookError(f"reads_chapters must be true or false, got {value!r}")
    return value


def has_code(nb) -> bool:
    """Whether the notebook has at least one non-empty code cell."""
    return any(c.cell_type == "code" and c.source.strip() for c in nb.cells)


def has_parameters_cell(nb) -> bool:
    """Whether the notebook has a code cell tagged ``parameters`` (papermill's convention)."""
    return any(
        c.cell_type == "code" and "parameters" in c.metadata.get("tags", []) for c in nb.cells
    )


def execute_chapter(
    chapter: Path | str,
    out_path: Path | str,
    parameters: dict | None = None,
    *,
    timeout_s: int = CI_CELL_TIMEOUT_S,
    use_ci_parameters: bool = True,
):
    """Execute one chapter with papermill and write the executed ``.ipynb``.

    The chapter runs with its own folder as working directory, as it does in the
    book. ``parameters`` override the chapter's ``ci_parameters``. A chapter with
    code but no ``parameters`` cell is refused: its sizes could not be made small.

    Returns the executed notebook; raises :class:`BookError` naming the chapter and
    the failing cell when any cell errors.
    """
    # deferred: the notebook tools cost seconds at import
    import nbformat
    # deferred: papermill costs about 2.5 s at import
    import papermill

    chapter = Path(chapter)
    out_path = Path(out_path)
    nb = read_chapter(chapter)
    if has_code(nb) and not has_parameters_cell(nb):
        raise BookError(
            f"{chapter} has code but no cell tagged 'parameters'; "
            "add one holding the chapter's sizes so CI can run a small version"
        )
    params = ci_parameters(nb) if use_ci_parameters else {}
    params.update(parameters or {})
    out_path.parent.mkdir(parents=True, exist_ok=True)
    source = out_path.with_suffix(".source.ipynb")
    nbformat.write(nb, str(source))
    try:
        papermill.execute_notebook(
            str(source),
            str(out_path),
            parameters=params,
            cwd=str(chapter.parent.resolve()),
            kernel_name=nb.metadata["kernelspec"]["name"],
            execution_timeout=timeout_s,
            progress_bar=False,
            log_output=False,
        )
    except papermill.PapermillExecutionError as err:
        raise BookError(
            f"chapter {chapter} failed in cell {err.exec_count}: {err.ename}: {err.evalue}"
        ) from err
    finally:
        source.unlink(missing_ok=True)
    return nbformat.read(str(out_path), as_version=4)


#: The first cell of every staged (and downloadable) chapter notebook.
READER_NOTE = ("*This is a chapter of the attainment-lite book as it was executed for these pages: its outputs, and "
               "the numbers written into its text, come from that run. To run it again, open it from the "
               "repository's `book/` folder with the package installed (`make venv`); its first code cell, "
               "tagged `parameters`, holds the sizes.*")


def stage_executed_book(root: Path | str, executed: dict[Path, Path], stage_dir: Path | str) -> Path:
    """Lay out a copy of the book whose chapters are the executed notebooks.

    ``executed`` maps each chapter's ``.md`` path (relative to ``root``) to its
    executed ``.ipynb``. The staged ``_config.yml`` turns execution off, so the HTML
    shows exactly the outputs the tests checked.
    """
    # deferred: the notebook tools cost seconds at import
    import nbformat

    from .download import reader_notebook

    root = Path(root)
    stage = Path(stage_dir)
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    for name in ("_toc.yml", "references.bib"):
        shutil.copy2(root / name, stage / name)
    if (root / "_vendor").is_dir():
        shutil.copytree(root / "_vendor", stage / "_vendor")
    # Non-chapter assets of the book (figures, data the chapters read) come along.
    shutil.copytree(
        root / "book",
        stage / "book",
        ignore=shutil.ignore_patterns("*.md", "*.ipynb", "_build", ".ipynb_checkpoints"),
    )
    for chapter, notebook in executed.items():
        rel = Path(chapter)
        rel = rel.relative_to(root) if rel.is_absolute() else rel
        target = stage / rel.with_suffix(".ipynb")
        target.parent.mkdir(parents=True, exist_ok=True)
        # The page and its download are one notebook: glue rendered into the text, no frozen
        # progress bars, papermill's injected sizes folded away.
        nbformat.write(reader_notebook(nbformat.read(str(notebook), as_version=4), note=READER_NOTE), str(target))
    config = yaml.safe_load((root / "_config.yml").read_text())
    config.setdefault("execute", {})["execute_notebooks"] = "off"
    (stage / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    return stage


def build_book(path: Path | str, *, extra_args: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """Build the HTML book at ``path`` with warnings as errors; raise on failure.

    ``jupyter-book build`` alone exits 0 even when a notebook fails, so the build
    runs with ``-W -n --keep-going`` and the configuration sets
    ``nb_execution_raise_on_error``.
    """
    exe = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(exe), "build", str(path), "--builder", "html", "-W", "-n", "--keep-going", *extra_args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-60:])
        raise BookError(f"jupyter-book build {path} failed (exit {proc.returncode}):\n{tail}")
    return proc
