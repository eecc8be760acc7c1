"""Each chapter's run time, in course mode (its ``ci_parameters``) and at full size.

What a teacher planning a lab needs: how long a chapter takes with the small sizes a
student can run on a laptop, and at the book's sizes. Each chapter of ``_toc.yml`` is
executed with papermill as ``make test`` and ``make book`` execute it
(:func:`attainment_lite.booktools.execute_chapter`), one at a time. Course mode runs by
default; ``ATTAINMENT_BENCH_FULL=1`` adds the full sizes (tens of minutes: the
measured-data chapter alone takes about twenty), and ``ATTAINMENT_BENCH_CHAPTERS=a,b``
runs only the chapters named (file stems; the scorecard, which reads the others, is then
not timed). The chapters quote these figures in their *Course mode* paragraph.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from attainment_lite import booktools

ROOT = Path(__file__).resolve().parents[1]
FULL = os.environ.get("ATTAINMENT_BENCH_FULL") == "1"
ONLY = [c for c in os.environ.get("ATTAINMENT_BENCH_CHAPTERS", "").split(",") if c]


def _minutes(chapter: Path, out_dir: Path, *, course: bool) -> float | None:
    """Minutes to execute ``chapter`` into ``out_dir``; a chapter that reads the others' executed
    notebooks (the scorecard: an ``executed_dir`` parameter) reads those of this run, and is not
    timed (None) when they did not all run."""
    params = {}
    if "executed_dir" in booktools.ci_parameters(booktools.read_chapter(chapter)):
        if ONLY:
            return None
        params["executed_dir"] = str(out_dir)
    t = time.perf_counter()
    booktools.execute_chapter(chapter, out_dir / f"{chapter.stem}.ipynb", params, use_ci_parameters=course,
                              timeout_s=3600)
    return round((time.perf_counter() - t) / 60, 2)


def run() -> list:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        course_dir, full_dir = Path(tmp) / "course", Path(tmp) / "full"
        for chapter in booktools.toc_chapters(ROOT):
            if ONLY and chapter.stem not in ONLY:
                continue
            row = {"chapter": chapter.stem, "course_min": _minutes(chapter, course_dir, course=True)}
            if FULL:
                row["full_min"] = _minutes(chapter, full_dir, course=False)
            print(row, flush=True)
            rows.append(row)
    return rows
