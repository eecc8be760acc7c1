"""Parallel sweeps over a design, and the resumable store they write to.

:func:`run_sweep` runs the rows of a design (:mod:`attainment_lite.runs.designs`) that a
:class:`SweepStore` does not hold yet, in local processes (joblib/loky) or on a
``dask.distributed`` cluster, and writes each finished chunk to the store as its
own Parquet part, atomically; a sweep killed at any moment resumes where it
stopped, without recomputing or duplicating a trial.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from pathlib import Path
import time
from typing import Callable, Iterator, Mapping
import uuid

from joblib import Parallel, delayed, effective_n_jobs
import numpy as np
from tqdm import tqdm

from .. import __version__
from ..atomic import TEMP_PREFIX, atomic_write_text
from ..lazy import LazyModule
from ..space import AXES
from ..trials_table import OUTCOME_COLUMNS, TRIALS_SCHEMA, atomic_write_parquet, save_trials, validate_trials
from ..validation import check_n_jobs, check_positive_int
from .designs import check_design
from .provenance import utc_timestamp
from .runner import default_runner, runner_identity
from .worker_watchdog import exit_with_parent

# Worker processes import this module to run chunks; pandas is loaded only by
# the functions that build and join tables, so workers never pay for it.
pd = LazyModule("pandas")

__all__ = ["TrialError", "run_sweep", "SweepStore"]

_MANIFEST_FORMAT = 2  # 2: the runner recorded by runners.runner_identity (1: by its class only)
_RESULT_COLUMNS: tuple[str, ...] = ("trial_id",) + OUTCOME_COLUMNS + ("wall_s",)

# Automatic chunks hold at most this many trials: ~0.3 s trials give ~2.4 s tasks,
# long enough that process overhead is negligible, short enough that a killed
# sweep loses little and the store's parts stay small.
_MAX_AUTO_CHUNK = 8
# ... and there are at least this many chunks per worker, so that uneven trial
# times still balance across workers.
_CHUNKS_PER_WORKER = 16


class TrialError(RuntimeError):
    """A runner raised on one trial; the message names the trial and its inputs."""


def _design_hash(design: pd.DataFrame) -> str:
    """SHA-256 of the design's sorted trial ids: which trials, not their order."""
    h = hashlib.sha256()
    for tid in sorted(design["trial_id"]):
        h.update(tid.encode())
        h.update(b"\n")
    return h.hexdigest()

# ------------------------------------------------------------------------ runs


def _outcome_dict(result, trial_id: str) -> dict:
    d = result.to_dict() if hasattr(result, "to_dict") else result
    if not isinstance(d, Mapping):
        raise TypeError(
            f"runner must return an object with to_dict() or a mapping; trial {trial_id} "
            f"returned {type(result).__name__}"
        )
    missing = [c for c in OUTCOME_COLUMNS if c not in d]
    if missing:
        raise ValueError(f"runner result for trial {trial_id} lacks key(s) {', '.join(missing)}")
    return d


def _run_chunk(runner: Callable, rows: list[tuple]) -> dict[str, list]:
    """Run one chunk of trials in a worker; return outcome columns as lists.

    Module-level so that it pickles by reference: a worker imports this module
    (and the runner's) once and reuses it for every chunk it is sent.
    """
    out: dict[str, list] = {c: [] for c in _RESULT_COLUMNS}
    for trial_id, ice, angle_deg, kp, ki, kd, seed in rows:
        start = time.perf_counter()
        try:
            result = runner(ice, angle_deg, kp, ki, kd, seed)
        except Exception as exc:
            raise TrialError(
                f"trial {trial_id} (ice={ice}, angle_deg={angle_deg!r}, kp={kp!r}, "
                f"ki={ki!r}, kd={kd!r}, seed={seed}) raised {type(exc).__name__}: {exc}"
            ) from exc
        wall_s = time.perf_counter() - start
        d = _outcome_dict(result, trial_id)
        out["trial_id"].append(trial_id)
        for c in OUTCOME_COLUMNS:
            v = d[c]
            out[c].append(v.item() if isinstance(v, np.generic) else v)
        out["wall_s"].append(wall_s)
    return out


def _run_chunk_in_worker(runner: Callable, rows: list[tuple], parent_pid: int) -> dict[str, list]:
    """:func:`_run_chunk` in a local worker that exits if ``parent_pid`` dies (a killed command leaves none)."""
    exit_with_parent(parent_pid)
    return _run_chunk(runner, rows)


def _chunks(todo: pd.DataFrame, chunk_size: int) -> list[list[tuple]]:
    rows = list(zip(
        todo["trial_id"].tolist(),
        todo["ice"].astype(int).tolist(),
        *(todo[c].astype(float).tolist() for c in AXES[1:]),
        todo["seed"].astype(int).tolist(),
    ))
    return [rows[i:i + chunk_size] for i in range(0, len(rows), chunk_size)]


def _auto_chunk_size(n_todo: int, n_workers: int) -> int:
    return max(1, min(_MAX_AUTO_CHUNK, math.ceil(n_todo / (_CHUNKS_PER_WORKER * n_workers))))


def _execute_local(runner, chunks, n_jobs: int) -> Iterator[dict]:
    if n_jobs == 1:
        for chunk in chunks:
            yield _run_chunk(runner, chunk)
        return

    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered", batch_size=1)
    gen = parallel(delayed(_run_chunk_in_worker)(runner, chunk, os.getpid()) for chunk in chunks)
    try:
        yield from gen
    finally:
        gen.close()  # stops and cleans the workers' queue if we leave early


def _execute_dask(runner, chunks, client) -> Iterator[dict]:
    # deferred: dask.distributed costs about 0.7 s at import
    from distributed import as_completed

    futures = client.map(_run_chunk, [runner] * len(chunks), chunks, pure=False)
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)


def _empty_trials() -> pd.DataFrame:
    """A trials table with every schema column and no rows."""
    kinds = {"str": "str", "category": "str", "bool": "bool"}
    return validate_trials(pd.DataFrame(
        {c: pd.Series(dtype=kinds.get(s.dtype, s.dtype)) for c, s in TRIALS_SCHEMA.items()}
    ))


def _assemble(design: pd.DataFrame, outcomes: pd.DataFrame) -> pd.DataFrame:
    """The design joined with its outcomes, in design order, typed."""
    res = design.reset_index(drop=True).merge(
        outcomes[list(_RESULT_COLUMNS)], on="trial_id", how="left", validate="one_to_one"
    )
    missing = res["success"].isna().to_numpy()
    if missing.any():  # every design row was run or found in the store
        raise AssertionError(f"no outcome for trial {res['trial_id'].iloc[int(np.argmax(missing))]}")
    res.index = design.index
    return validate_trials(res)


def run_sweep(
    design: pd.DataFrame,
    store: SweepStore | str | os.PathLike | None = None,
    *,
    runner: Callable | None = None,
    n_jobs: int = 2,
    client=None,
    chunk_size: int | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run every trial of a design that the store does not hold yet.

    Trials are grouped in chunks; each chunk runs as one task in a worker
    process and, when it finishes, the parent writes it to the store as one
    Parquet part. Killing the sweep loses at most the chunks in flight;
    calling ``run_sweep`` again with the same design and store runs only the
    rest.

    Parameters
    ----------
    design : pandas.DataFrame
        A design (:func:`grid_design`, :func:`sobol_design`, ...): columns
        :data:`DESIGN_COLUMNS`, plus any extra columns, which are carried along.
    store : SweepStore or path, optional
        Where finished trials are kept; without one, nothing is written and
        nothing can be resumed.
    runner : callable, optional
        ``runner(ice, angle_deg, kp, ki, kd, seed)`` returning an object with
        ``to_dict()`` (or a mapping) with the outcome keys of the trials
        schema; other keys are ignored. Must pickle. Default
        ``functools.partial(attainment_lite.sim.trial.run_trial)``; bind a world or
        config with ``functools.partial(run_trial, config=...)``.
    n_jobs : int, default 2
        Local worker processes (joblib, loky backend); 1 runs in this process,
        -1 uses every core. Ignored when ``client`` is given.
    client : distributed.Client, optional
        Run the chunks on this dask cluster instead.
    chunk_size : int, optional
        Trials per task. Default: at most 8, and small enough for 16 tasks
        per worker (trial times vary several-fold across X).
    progress : bool, default True
        Show a tqdm progress bar over trials.

    Returns
    -------
    pandas.DataFrame
        The design's columns and index, in its order, joined with the outcome
        columns (``success`` bool, ``failure_reason`` Categorical, floats) and
        ``wall_s``, the seconds each trial took to compute.

    Raises
    ------
    TrialError
        If the runner raises; the chunks already written stay in the store.
    ValueError
        If the store was made for another design or runner.
    """
    design = check_design(design)
    runner = default_runner() if runner is None else runner
    if not callable(runner):
        raise TypeError(f"runner must be callable; got {type(runner).__name__}")
    if client is None:
        n_jobs = int(effective_n_jobs(check_n_jobs(n_jobs)))
        n_workers = n_jobs
    else:
        n_workers = max(1, sum(client.nthreads().values()))
    if chunk_size is not None:
        chunk_size = check_positive_int(chunk_size, "chunk_size")
    if store is not None and not isinstance(store, SweepStore):
        store = SweepStore(store)

    identity = None
    if store is not None:
        identity = runner_identity(runner)
        if identity is None:
            raise ValueError(
                f"runner {runner!r} cannot be described stably (a lambda, a local function, or an object "
                "whose repr holds a memory address), so a store could not tell it from another runner on "
                "resume; use a module-level function, a functools.partial of one, or a dataclass instance "
                "such as effects.Twin -- or run without a store"
            )

    with store._lock() if store is not None else contextlib.nullcontext(True) as writable:
        if store is not None:
            if writable:
                store.clean_temp()
                store._bind(design, identity)
            else:
                store._check_binding(design, identity)
            done = store.done_ids()
        else:
            done = set()
        todo = design[~design["trial_id"].isin(done)]
        if len(todo) and not writable:
            raise ValueError(f"store {store.path} is read-only and lacks {len(todo)} of the design's "
                             f"{len(design)} trials; make it writable or use a new store")
        size = chunk_size or _auto_chunk_size(len(todo), n_workers)
        chunks = _chunks(todo, size)
        by_id = design.set_index("trial_id", drop=False)
        parts = []

        with tqdm(total=len(design), initial=len(design) - len(todo), unit="trial",
                  desc="sweep", disable=not progress) as bar:
            results = (_execute_dask(runner, chunks, client) if client is not None
                       else _execute_local(runner, chunks, n_jobs))
            for result in results:
                outcome = pd.DataFrame(result)
                part = by_id.loc[outcome["trial_id"]].reset_index(drop=True)
                part = pd.concat([part, outcome.drop(columns="trial_id")], axis=1)
                if store is not None:
                    store.write_part(part)
                else:
                    parts.append(validate_trials(part))
                bar.update(len(outcome))
        if store is not None:
            outcomes = store.read()
            outcomes = outcomes[outcomes["trial_id"].isin(design["trial_id"])]
        elif parts:
            outcomes = pd.concat(parts, ignore_index=True)
        else:
            outcomes = _empty_trials()
    return _assemble(design, outcomes)

# ----------------------------------------------------------------------- store


class SweepStore:
    """A directory of Parquet parts holding a sweep's finished trials.

    Each part is one finished chunk, written by the sweep's parent process
    under a temporary name (``.tmp-*``), fsynced and renamed into place, so a
    part is either whole or absent whatever moment the sweep is killed at.
    ``manifest.json`` records the design (a hash of its trial ids) and the
    runner, so that resuming with another design is refused. A lock file
    keeps two sweeps from writing the same store at once; with that, a trial
    is written at most once, and :meth:`read` checks so.

    Parameters
    ----------
    path : path-like
        The store's directory; created on the first write.
    """

    MANIFEST = "manifest.json"
    _PART_GLOB = "part-*.parquet"

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"SweepStore({str(self.path)!r})"

    # -- contents
    def part_paths(self) -> list[Path]:
        """The finished parts, oldest first."""
        if not self.path.is_dir():
            return []
        return sorted(self.path.glob(self._PART_GLOB))

    def done_ids(self) -> set[str]:
        """Ids of the trials the store holds."""
        ids: set[str] = set()
        for p in self.part_paths():
            try:
                ids.update(pd.read_parquet(p, columns=["trial_id"])["trial_id"].tolist())
            except Exception as exc:  # pyarrow raises several types for a corrupt or foreign file
                raise ValueError(f"cannot read store part {p} ({type(exc).__name__}: {exc}); it is not a part "
                                 "written by run_sweep; remove it or use a new store") from exc
        return ids

    def read(self) -> pd.DataFrame:
        """All finished trials, validated, in the order they were written.

        Raises
        ------
        ValueError
            If two parts hold the same trial with different outcomes.
        AssertionError
            If two parts hold the same trial with the same outcomes, which the
            lock and the resume logic rule out; the store was written around
            them.
        """
        parts = self.part_paths()
        if not parts:
            return _empty_trials()
        frames = []
        for p in parts:
            try:
                frame = pd.read_parquet(p)
            except Exception as exc:
                raise ValueError(f"cannot read store part {p}: {exc}") from exc
            frames.append(frame.assign(_part=p.name))
        df = pd.concat(frames, ignore_index=True)
        dup = df["trial_id"].duplicated(keep=False).to_numpy()
        if dup.any():
            tid = df["trial_id"].iloc[int(np.argmax(dup))]
            rows = df[df["trial_id"] == tid]
            files = ", ".join(rows["_part"])
            first = rows[list(OUTCOME_COLUMNS)].astype(object).iloc[0]
            if any(not rows[list(OUTCOME_COLUMNS)].astype(object).iloc[i].equals(first)
                   for i in range(1, len(rows))):
                raise ValueError(
                    f"store {self.path} holds trial {tid} twice with different outcomes "
                    f"(parts {files}); remove the wrong part"
                )
            raise AssertionError(
                f"store {self.path} holds trial {tid} twice (parts {files}); it was written "
                "outside run_sweep or without its lock"
            )
        return validate_trials(df.drop(columns="_part"))

    def write_part(self, trials: pd.DataFrame) -> Path:
        """Validate finished trials and write them as a new part, atomically."""
        table = validate_trials(trials)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        path = self.path / name
        atomic_write_parquet(table, path)
        return path

    def clean_temp(self) -> list[Path]:
        """Delete temporary files a killed writer left; return their paths."""
        if not self.path.is_dir():
            return []
        removed = []
        for p in self.path.glob(f"{TEMP_PREFIX}*"):
            p.unlink(missing_ok=True)
            removed.append(p)
        return removed

    def consolidate(self, out_path: str | os.PathLike, *, design: pd.DataFrame | None = None) -> Path:
        """Write every finished trial to one Parquet file (atomically).

        Parameters
        ----------
        out_path : path-like
            Destination ``.parquet`` file.
        design : pandas.DataFrame, optional
            If given, the rows are ordered like it and every one of its
            trials must be in the store.

        Returns
        -------
        pathlib.Path
        """
        df = self.read()
        if design is not None:
            design = check_design(design)
            df = _assemble(design, df)
        return save_trials(df.reset_index(drop=True), out_path)

    # -- manifest and lock
    @property
    def manifest(self) -> dict | None:
        """The manifest, or None for a store not yet used."""
        p = self.path / self.MANIFEST
        if not p.exists():
            return None
        try:
            record = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"store manifest {p} is not valid JSON ({exc}); it was truncated or edited; "
                             "use a new store") from None
        if not isinstance(record, dict) or not {"design_sha256", "runner"} <= set(record):
            raise ValueError(f"store manifest {p} must be a JSON object with design_sha256 and runner; "
                             f"got {type(record).__name__}; use a new store")
        return record

    def _bind(self, design: pd.DataFrame, runner: str) -> None:
        """Record the design and runner in a new store, or check them against the record."""
        if self.manifest is None:
            if self.part_paths():
                raise ValueError(f"store {self.path} has parts but no {self.MANIFEST}; it is not a sweep store")
            atomic_write_text(self.path / self.MANIFEST, json.dumps({
                "format": _MANIFEST_FORMAT,
                "design_sha256": _design_hash(design),
                "n_trials": int(len(design)),
                "runner": runner,
                "package_version": __version__,
                "created_utc": utc_timestamp(),
            }, indent=2) + "\n")
            return
        self._check_binding(design, runner)

    def _check_binding(self, design: pd.DataFrame, runner: str) -> None:
        """Refuse a design or runner other than the ones the manifest records."""
        manifest = self.manifest
        if manifest is None:
            if self.part_paths():
                raise ValueError(f"store {self.path} has parts but no {self.MANIFEST}; it is not a sweep store")
            return  # an empty store: nothing to mix
        digest = _design_hash(design)
        if manifest.get("format") != _MANIFEST_FORMAT:
            raise ValueError(
                f"store {self.path} has manifest format {manifest.get('format')!r} (this version writes "
                f"{_MANIFEST_FORMAT}); an earlier version recorded the runner by its class only "
                f"({manifest.get('runner')!r}), so it cannot tell whether this sweep runs the same world; "
                "use a new store"
            )
        if manifest.get("design_sha256") != digest:
            raise ValueError(
                f"store {self.path} was made for another design ({manifest.get('n_trials')} trials, "
                f"sha256 {str(manifest.get('design_sha256'))[:12]}...); this design has {len(design)} "
                f"trials, sha256 {digest[:12]}...; resume with the original design or use a new store"
            )
        if manifest.get("runner") != runner:
            raise ValueError(
                f"store {self.path} was made with runner {manifest.get('runner')!r}; "
                f"this sweep's runner is {runner!r}: the trials would mix two worlds; use a new store"
            )

    def writable(self) -> bool:
        """Whether new parts can be written into the store's folder."""
        return os.access(self.path, os.W_OK | os.X_OK)

    @contextlib.contextmanager
    def _lock(self):
        """Hold an exclusive lock on the store for one sweep (POSIX flock); yield whether it is writable.

        A store that cannot be written (a read-only folder or file system) is not locked:
        nothing will be written to it, and parts are whole or absent, so reading it is safe.
        """
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(f"store {self.path} is a file; a store is a folder (give a new folder's path)")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"cannot create store folder {self.path} ({exc.strerror or exc})") from None
        if not self.writable():
            yield False
            return
        try:
            import fcntl
        except ImportError:  # no flock on this platform: single writer by convention
            yield True
            return
        try:
            fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        except PermissionError:  # the folder's lock cannot be taken: treat the store as read-only
            yield False
            return
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RuntimeError(f"store {self.path} is in use by another sweep") from None
            try:
                yield True
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)
