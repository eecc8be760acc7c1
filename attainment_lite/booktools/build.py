"""``make book``: every chapter executed at full size in the order of ``_toc.yml``, then the HTML book.

The chapters run one after another with papermill (``make test`` runs them at CI sizes,
the independent ones two at a time), so a chapter that reads others' results -- the reproduction scorecard --
runs after them; the executed notebooks go to ``_build/executed/``, the HTML is
built from them with execution off (:func:`~attainment_lite.booktools.chapters.stage_executed_book`)
and lands in ``_build/html/``.

A chapter whose inputs are unchanged since its last run is not run again
(:mod:`~attainment_lite.booktools.cache`: its source, the package, the data, the pins and,
for the scorecard, the chapters it reads); when no chapter ran and the book's own files are
unchanged, the HTML is not rebuilt either. ``--chapter STEM`` re-executes that chapter
whatever its key; ``--all`` every chapter.

    python -m attainment_lite.booktools.build [--chapter mapping ...] [--all]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shutil
import sys
import time

from ..paths import REPO_ROOT
from .cache import chapter_key, forget_key, html_key, is_fresh, shared_digest, store_key, stored_key
from .chapters import (BookError, build_book, execute_chapter, read_chapter, reads_other_chapters,
                       stage_executed_book, toc_chapters)

ROOT = REPO_ROOT
#: A full-size chapter's slowest cell fits in 30 minutes (as in _config.yml).
FULL_CELL_TIMEOUT_S = 1800


def build(root: Path = ROOT, *, force: set[str] | frozenset = frozenset(), force_all: bool = False,
          log=print) -> dict:
    """Execute what is stale (or forced) at full size, then the HTML if anything changed.

    Returns ``{"ran": [stems], "cached": [stems], "html": "built" or "unchanged", "seconds": float}``;
    raises :class:`~attainment_lite.booktools.chapters.BookError` on a failing chapter or build.
    """
    start = time.perf_counter()
    root = Path(root)
    executed_dir, stage_dir, html_dir = root / "_build" / "executed", root / "_build" / "stage", root / "_build" / "html"
    shared = shared_digest(root)
    keys, ran, cached, executed = {}, [], [], {}
    for chapter in toc_chapters(root):
        out = executed_dir / chapter.relative_to(root).with_suffix(".ipynb")
        upstream = dict(keys) if reads_other_chapters(read_chapter(chapter)) else None
        key = keys[chapter.stem] = chapter_key(chapter, shared, upstream)
        # a chapter that reads others reads their notebooks: if one of them ran now, so does it
        reread = upstream is not None and bool(ran)
        if not force_all and chapter.stem not in force and not reread and is_fresh(out, key):
            cached.append(chapter.stem)
            log(f"{chapter.relative_to(root)}: unchanged since its last run (cached)")
        else:
            t0 = time.perf_counter()
            log(f"executing {chapter.relative_to(root)} at full size ...")
            forget_key(out)  # a run that fails leaves no key: its notebook is never served
            execute_chapter(chapter, out, use_ci_parameters=False, timeout_s=FULL_CELL_TIMEOUT_S)
            store_key(out, key)
            ran.append(chapter.stem)
            log(f"  done in {time.perf_counter() - t0:.0f} s")
        executed[chapter.relative_to(root)] = out
    book_key = html_key(root, keys)
    marker = html_dir / ".book"
    if not ran and (html_dir / "index.html").is_file() and stored_key(marker) == book_key:
        html = "unchanged"
        log(f"book: {html_dir / 'index.html'} (unchanged)")
    else:
        stage = stage_executed_book(root, executed, stage_dir)
        build_book(stage)
        if html_dir.exists():
            shutil.rmtree(html_dir)
        shutil.copytree(stage / "_build" / "html", html_dir)
        store_key(marker, book_key)
        html = "built"
        log(f"book: {html_dir / 'index.html'}")
    return {"ran": ran, "cached": cached, "html": html, "seconds": time.perf_counter() - start}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m attainment_lite.booktools.build", description=__doc__.splitlines()[0])
    parser.add_argument("--chapter", action="append", default=None,
                        help="re-execute this chapter whatever its key (file stem; repeatable)")
    parser.add_argument("--all", action="store_true", help="re-execute every chapter")
    args = parser.parse_args(argv)
    stems = {c.stem for c in toc_chapters(ROOT)}
    unknown = sorted(set(args.chapter or ()) - stems)
    if unknown:
        print(f"error: no chapter {', '.join(unknown)} in _toc.yml (chapters: {', '.join(sorted(stems))})", file=sys.stderr)
        return 2
    try:
        build(ROOT, force=set(args.chapter or ()), force_all=args.all, log=lambda m: print(m, flush=True))
    except BookError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
