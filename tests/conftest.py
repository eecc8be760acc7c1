"""Shared fixtures and helpers: test order (units → chapters → book), executed chapters,
the fake trial runner of the sweep tests and the stand-in model of the plot tests."""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from attainment_lite import booktools

ROOT = Path(__file__).resolve().parents[1]
CI_BUILD = ROOT / "_build" / "ci"
#: The chapters of _toc.yml, in order: a new chapter is tested without editing a test.
CHAPTERS = booktools.toc_chapters(ROOT)


def executed_path(chapter: Path) -> Path:
    """Where the chapter tests write a chapter's executed notebook."""
    return CI_BUILD / "executed" / chapter.relative_to(ROOT).with_suffix(".ipynb")


#: Chapters executed at once by the chapter tests (each in its own kernel): most of a
#: chapter's time is one busy thread, so two at a time use both of CI's cores.
CHAPTER_WORKERS = int(os.environ.get("ATTAINMENT_CHAPTER_WORKERS", "2"))


def _execute(chapter: Path) -> Path:
    """Execute one chapter at its CI sizes (a worker process's task)."""
    out = executed_path(chapter)
    booktools.execute_chapter(chapter, out)
    return out


class ChapterRuns:
    """The chapters of _toc.yml executed ``CHAPTER_WORKERS`` at a time, started with the session (or on first use).

    Every independent chapter is submitted at once, in TOC order; a chapter that reads the
    others' notebooks (``reads_chapters: true``, the scorecard) is submitted only when every
    chapter before it has finished. Each chapter test waits for its own.
    """

    def __init__(self, wanted, workers: int = CHAPTER_WORKERS):
        self.wanted = [c for c in CHAPTERS if c in set(wanted)]
        self.workers = workers
        self.pool = None
        self.futures: dict = {}

    def start(self):
        """Submit the chapters now (once): :func:`_chapters_start_with_the_session` calls it."""
        if self.pool is None and self.wanted:
            self._start()

    def _start(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))
        for chapter in self.wanted:
            if not booktools.reads_other_chapters(booktools.read_chapter(chapter)):
                self.futures[chapter] = self.pool.submit(_execute, chapter)

    def executed(self, chapter: Path) -> Path:
        """The chapter's executed notebook, once it has run (its error if it failed)."""
        if self.pool is None:
            self._start()
        if chapter not in self.futures:
            for before in CHAPTERS[:CHAPTERS.index(chapter)]:
                if before in self.futures:
                    self.futures[before].exception()  # wait; its own test reports its failure
            self.futures[chapter] = self.pool.submit(_execute, chapter)
        return self.futures[chapter].result()

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)


_WANTED = pytest.StashKey[set]()


def pytest_collection_finish(session):
    """Note the chapters this session will execute: those of the selected chapter tests, all for a book test."""
    wanted = set()
    for item in session.items:
        if item.get_closest_marker("book"):
            wanted.update(CHAPTERS)
        elif item.get_closest_marker("chapter") and hasattr(item, "callspec"):
            wanted.add(item.callspec.params.get("chapter"))
    session.config.stash[_WANTED] = wanted


@pytest.fixture(scope="session")
def chapter_runs(pytestconfig):
    runs = ChapterRuns(pytestconfig.stash.get(_WANTED, set()))
    yield runs
    runs.close()


@pytest.fixture(scope="session", autouse=True)
def _chapters_start_with_the_session(chapter_runs):
    """The chapters execute beside the unit tests, not after them.

    The unit tests keep about one of CI's two cores busy (``make test`` used 118 % of a
    core, 2026-12-25), so the chapters, started with the session, run on the other; their
    tests still come after the unit tests and wait for their own chapter.
    """
    chapter_runs.start()


def run_chapter(chapter: Path, executed_chapters: dict, chapter_runs: ChapterRuns):
    """Execute a chapter at its CI sizes (or wait for it) and record the notebook for the book test."""
    import nbformat

    out = chapter_runs.executed(chapter)
    executed_chapters[chapter] = out
    return nbformat.read(str(out), as_version=4)


def _stage(item) -> int:
    if item.get_closest_marker("book"):
        return 2
    if item.get_closest_marker("chapter"):
        return 1
    return 0


def pytest_collection_modifyitems(config, items):
    """Run unit tests first, then the chapters, then the book built from them."""
    items.sort(key=_stage)  # stable: keeps file order within a stage


@pytest.fixture(scope="session")
def executed_chapters():
    """Map of chapter path → executed notebook path, filled by the chapter tests.

    The book test executes any chapter that has not run yet in this session, so it
    also works on its own (``pytest -m book``).
    """
    return {}


# ------------------------------------------------------------------ fake runner


@dataclass(frozen=True)
class FakeResult:
    success: bool
    failure_reason: str
    time_s: float
    progress_m: float
    progress_fraction: float
    lateral_m: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class FakeRunner:
    """A stand-in for run_trial: deterministic in its inputs and seed.

    Success has probability logistic((midpoint - angle) / 2), the midpoint
    20 degrees without ice and 10 with; a failure on ice slips off the side,
    otherwise it slides back. Each call appends its seed to ``log_path`` (when
    given) so tests can count calls made in any process, and sleeps
    ``sleep_s``. If ``fail_after`` is set, the call after that many logged
    calls raises.
    """

    # Instrumentation, not part of what the runner computes (compare=False: the same identity).
    log_path: str | None = field(default=None, compare=False)
    sleep_s: float = field(default=0.0, compare=False)
    fail_after: int | None = field(default=None, compare=False)

    def __call__(self, ice, angle_deg, kp, ki, kd, seed):
        if self.log_path is not None:
            if self.fail_after is not None and count_lines(self.log_path) >= self.fail_after:
                raise RuntimeError("fake runner told to fail")
            with open(self.log_path, "a") as fh:
                fh.write(f"{seed}\n")
        if self.sleep_s:
            time.sleep(self.sleep_s)
        rng = np.random.default_rng(seed)
        midpoint = 10.0 if ice else 20.0
        p = 1.0 / (1.0 + math.exp((angle_deg - midpoint) / 2.0))
        success = bool(rng.random() < p)
        frac = 1.0 if success else float(rng.uniform(0.0, 0.9))
        reason = "none" if success else ("slipped_off_side" if ice else "slid_back")
        return FakeResult(success, reason, float(5.0 + 10 * rng.random()), 4.0 * frac, frac,
                          float(rng.normal(0, 0.1)))


def dict_runner(ice, angle_deg, kp, ki, kd, seed):
    """A runner returning a plain mapping."""
    return FakeRunner()(ice, angle_deg, kp, ki, kd, seed).to_dict()


def count_lines(path) -> int:
    try:
        with open(path) as fh:
            return sum(1 for _ in fh)
    except FileNotFoundError:
        return 0


# ------------------------------------------------------------- stand-in model


class LogisticModel:
    """A stand-in with the performance model's prediction API: success falls with angle."""

    def predict_success(self, X):
        return 1 / (1 + np.exp(-(20 - X["angle_deg"].to_numpy() - 10 * X["ice"].to_numpy())))

    def prob_above(self, X, eta=0.8):
        return (self.predict_success(X) > eta).astype(float) * 0.99

    def in_region(self, X, eta=0.8, reading="mean", confidence=0.95):
        return self.predict_success(X) >= eta


# ------------------------------------------------------------- synthetic latents


def synthetic_latents(n=1500, d=8, seed=0, informative=True):
    """Latents of n images: z5 carries ice, z2 the angle (linearly), z6 is collapsed, the rest noise."""
    rng = np.random.default_rng(seed)
    factors = pd.DataFrame({"ice": rng.integers(0, 2, n), "angle_deg": rng.uniform(0, 30, n)})
    z = rng.normal(size=(n, d))
    z[:, 6] *= 1e-3  # a collapsed latent
    if informative:
        z[:, 5] = 2.0 * factors["ice"] - 1.0 + 0.3 * rng.normal(size=n)
        z[:, 2] = (factors["angle_deg"] - 15.0) / 8.0 + 0.1 * rng.normal(size=n)
    return z, factors
