"""``make book`` from cold, again with nothing changed, and after one chapter's prose changed (issue #28).

The build runs on a copy of the repository's book inputs in a temporary folder (the
chapters, the package's source, the data, the pins; the chapters import the installed
package), so the bench never edits the checkout: a full build at the book's sizes, a
second one with nothing changed, then one after a sentence is added to the intro's
prose. Targets, written before the first run:
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from attainment_lite.booktools.build import build

ROOT = Path(__file__).resolve().parents[1]
#: What `make book` reads, copied into the bench's folder.
COPIED = ("book", "attainment_lite", "data", "_toc.yml", "_config.yml", "references.bib", "requirements.txt",
          "pyproject.toml", "_vendor")
EDITED = "intro"
TARGETS = {
    "rebuild_unchanged_s": "<= 60",                 # a second `make book` with nothing changed
    "rebuild_one_chapter_ran": "== [intro, reproduction]",  # prose edited: that chapter and the scorecard only
}


def _copy(dest: Path) -> None:
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("cache", "__pycache__", "_build",
                                                                           "*.ipynb", ".ipynb_checkpoints"))
        elif src.is_file():
            shutil.copy2(src, dest / name)


def run() -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-book-") as tmp:
        root = Path(tmp)
        _copy(root)
        log = lambda m: print(f"  {m}", flush=True)  # noqa: E731
        t = time.perf_counter()
        first = build(root, log=log)
        build_s = time.perf_counter() - t
        t = time.perf_counter()
        second = build(root, log=log)
        unchanged_s = time.perf_counter() - t
        chapter = root / "book" / f"{EDITED}.md"
        chapter.write_text(chapter.read_text() + "\nA sentence added by the book benchmark.\n")
        t = time.perf_counter()
        third = build(root, log=log)
        one_s = time.perf_counter() - t
    return {"build_s": round(build_s, 1), "build_ran": len(first["ran"]),
            "rebuild_unchanged_s": round(unchanged_s, 1), "rebuild_unchanged_ran": second["ran"],
            "rebuild_unchanged_html": second["html"],
            "rebuild_one_chapter_s": round(one_s, 1), "rebuild_one_chapter_ran": third["ran"],
            "targets": TARGETS,
            "rebuild_unchanged_met": unchanged_s <= 60,
            "rebuild_one_chapter_met": third["ran"] == [EDITED, "reproduction"]}
