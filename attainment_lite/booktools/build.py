"""``make book``: every chapter executed at full size in the order of ``_toc.yml``, then the HTML book.

The chapters run one after another with papermill (``make test`` runs them at CI sizes,
the independent ones two at a time), so a chapter that reads others' results -- the reproduction scorecard --
runs after them; the executed notebooks go to ``_build/executed/``, the HTML is
built from them with execution off (:func:`~attainment_lite.booktools.chapters.stage_executed_book`)
and lands in ``_build/html/``. ``--chapter STEM`` re-executes only those chapters and
reuses the others' executed notebooks.

    python -m attainment_lite.booktools.build [--chapter mapping ...]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time

from ..paths import REPO_ROOT
from .chapters import BookError, build_book, execute_chapter, stage_executed_book, toc_chapters

ROOT = REPO_ROOT
EXECUTED = ROOT / "_build" / "executed"
STAGE = ROOT / "_build" / "stage"
HTML = ROOT / "_build" / "html"
#: A full-size chapter's slowest cell fits in 30 minutes (as in _config.yml).
FULL_CELL_TIMEOUT_S = 1800


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m attainment_lite.booktools.build", description=__doc__.splitlines()[0])
    parser.add_argument("--chapter", action="append", default=None,
                        help="re-execute only this chapter (file stem; repeatable); the others' executed notebooks are reused")
    args = parser.parse_args(argv)
    chapters = toc_chapters(ROOT)
    stems = {c.stem for c in chapters}
    unknown = sorted(set(args.chapter or ()) - stems)
    if unknown:
        print(f"error: no chapter {', '.join(unknown)} in _toc.yml (chapters: {', '.join(sorted(stems))})", file=sys.stderr)
        return 2
    executed = {}
    for chapter in chapters:
        out = EXECUTED / chapter.relative_to(ROOT).with_suffix(".ipynb")
        if args.chapter is None or chapter.stem in args.chapter or not out.is_file():
            start = time.perf_counter()
            print(f"executing {chapter.relative_to(ROOT)} at full size ...", flush=True)
            try:
                execute_chapter(chapter, out, use_ci_parameters=False, timeout_s=FULL_CELL_TIMEOUT_S)
            except BookError as err:
                print(f"error: {err}", file=sys.stderr)
                return 1
            print(f"  done in {time.perf_counter() - start:.0f} s", flush=True)
        executed[chapter.relative_to(ROOT)] = out
    stage = stage_executed_book(ROOT, executed, STAGE)
    try:
        build_book(stage)
    except BookError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if HTML.exists():
        shutil.rmtree(HTML)
    shutil.copytree(stage / "_build" / "html", HTML)
    print(f"book: {HTML / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
