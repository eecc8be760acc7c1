"""Every chapter in _toc.yml, executed by papermill at its CI sizes, must hold its claims.

Chapters are discovered from the table of contents, so a new chapter is tested
without editing this file.
"""

import pytest

from attainment_lite import booktools
from attainment_lite.booktools.claims import check_claims, read_claims

from conftest import CHAPTERS, run_chapter


@pytest.mark.chapter
@pytest.mark.parametrize("chapter", CHAPTERS, ids=[c.stem for c in CHAPTERS])
def test_chapter_runs_and_its_claims_hold(chapter, executed_chapters, chapter_runs):
    nb = run_chapter(chapter, executed_chapters, chapter_runs)
    claims = read_claims(nb)
    if booktools.has_code(nb):
        assert claims, f"{chapter.name} has code but records no claim (attainment_lite.booktools.claims.claim)"
    failures = check_claims(claims)
    assert not failures, f"{chapter.name}: " + "; ".join(failures)
