"""Designs over the feature-parameter space, parallel sweeps, and a resumable store.

A *design* is a table of trials to run: the point x = (ice, angle_deg, kp, ki, kd)
and a per-trial seed, keyed by a ``trial_id`` that hashes both, so that the same
trial has the same id in every design and every run. :func:`run_sweep` runs the
rows of a design that a :class:`SweepStore` does not hold yet, in local processes
(joblib/loky) or on a ``dask.distributed`` cluster, and writes each finished chunk
to the store as its own Parquet part, atomically; a sweep killed at any moment
resumes where it stopped, without recomputing or duplicating a trial.
:func:`write_provenance` records how a committed table was made.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import hashlib
import itertools
import json
import math
import numbers
import os
import platform
import time
import uuid
import warnings
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from . import __version__
from .data import (  # light: data imports pandas only when first used
    OUTCOME_COLUMNS,
    TRIALS_SCHEMA,
    _LazyModule,
    atomic_write_parquet,
    check_seed,
    save_trials,
    validate_trials,
)

# Worker processes import this module to run chunks; pandas is loaded only by
# the functions that build and join tables, so workers never pay for it.
pd = _LazyModule("pandas")

__all__ = [
    "DESIGN_SPACE",
    "AXES",
    "DESIGN_COLUMNS",
    "TrialError",
    "make_trial_ids",
    "grid_design",
    "sobol_design",
    "lhs_design",
    "points_design",
    "run_sweep",
    "SweepStore",
    "write_provenance",
    "verify_provenance",
]

#: The paper's feature-parameter space X, axis -> closed range ``(low, high)``.
#:
#: - ``ice``: 0 or 1, whether the ramp carries the low-friction patch (discrete).
#: - ``angle_deg``: ramp inclination in degrees, [0, 30].
#: - ``kp``: proportional gain, dimensionless (the PID acts on the wheel-speed
#:   error normalised by the set-point), [0.01, 2].
#: - ``ki``: integral gain on the normalised error, per second, [0, 0.05].
#: - ``kd``: derivative gain on the normalised error, in seconds, [0, 0.01].
#:
#: Read-only; pass a modified copy as ``space=`` to the design functions.
DESIGN_SPACE: Mapping[str, tuple[float, float]] = MappingProxyType({
    "ice": (0, 1),
    "angle_deg": (0.0, 30.0),
    "kp": (0.01, 2.0),
    "ki": (0.0, 0.05),
    "kd": (0.0, 0.01),
})

#: The axes of a point x, in the order a runner takes them.
AXES: tuple[str, ...] = ("ice", "angle_deg", "kp", "ki", "kd")

#: Columns of a design table, in order.
DESIGN_COLUMNS: tuple[str, ...] = ("trial_id",) + AXES + ("seed",)

_RESULT_COLUMNS: tuple[str, ...] = ("trial_id",) + OUTCOME_COLUMNS + ("wall_s",)

# Automatic chunks hold at most this many trials: ~0.3 s trials give ~2.4 s tasks,
# long enough that process overhead is negligible, short enough that a killed
# sweep loses little and the store's parts stay small.
_MAX_AUTO_CHUNK = 8
# ... and there are at least this many chunks per worker, so that uneven trial
# times still balance across workers.
_CHUNKS_PER_WORKER = 16

_TRIAL_ID_SCHEME = "attainment_lite.trial/v1"
_TRIAL_ID_HEX = 16  # 64 bits: a collision among a million trials has odds ~3e-8


class TrialError(RuntimeError):
    """A runner raised on one trial; the message names the trial and its inputs."""


# --------------------------------------------------------------------------- ids


def make_trial_ids(frame: pd.DataFrame) -> pd.Series:
    """Stable ids for the trials in ``frame``: a hash of the inputs and seed.

    The id is the first 16 hex digits of the SHA-1 of the exact inputs
    (floats by their hexadecimal form), so it is the same on every machine and
    in every design that contains the trial, and changes if any input changes
    by one ulp.

    Parameters
    ----------
    frame : pandas.DataFrame
        With columns ``ice``, ``angle_deg``, ``kp``, ``ki``, ``kd``, ``seed``.

    Returns
    -------
    pandas.Series of str
        Indexed like ``frame``.
    """
    missing = [c for c in AXES + ("seed",) if c not in frame.columns]
    if missing:
        raise ValueError(f"make_trial_ids needs column(s) {', '.join(missing)}")
    ice = frame["ice"].to_numpy()
    floats = [frame[c].to_numpy(dtype="float64") for c in AXES[1:]]
    seed = frame["seed"].to_numpy()
    ids = []
    for i in range(len(frame)):
        key = "|".join(
            [_TRIAL_ID_SCHEME, str(int(ice[i]))]
            + [float(col[i]).hex() for col in floats]
            + [str(int(seed[i]))]
        )
        ids.append(hashlib.sha1(key.encode()).hexdigest()[:_TRIAL_ID_HEX])
    return pd.Series(ids, index=frame.index, name="trial_id", dtype="str")


# ----------------------------------------------------------------------- checks


def _check_positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer; got {value!r}")
    return int(value)


def _check_space(space: Mapping[str, Sequence[float]]) -> dict[str, tuple[float, float]]:
    if not isinstance(space, Mapping):
        raise TypeError(f"space must be a mapping axis -> (low, high); got {type(space).__name__}")
    if set(space) != set(AXES):
        raise ValueError(f"space must have exactly the axes {', '.join(AXES)}; got {', '.join(map(str, space))}")
    out = {}
    for axis in AXES:
        try:
            lo, hi = (float(v) for v in space[axis])
        except (TypeError, ValueError):
            raise ValueError(f"space[{axis!r}] must be a pair (low, high); got {space[axis]!r}") from None
        spec = TRIALS_SCHEMA[axis]
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"space[{axis!r}] must be finite with low <= high; got {(lo, hi)}")
        if lo < spec.low or hi > spec.high:
            raise ValueError(
                f"space[{axis!r}] = {(lo, hi)} leaves the trials schema's range "
                f"[{spec.low:g}, {spec.high:g}]"
            )
        if axis == "ice" and not {lo, hi} <= {0.0, 1.0}:
            raise ValueError(f"space['ice'] must be (0, 1), (0, 0) or (1, 1); got {(lo, hi)}")
        out[axis] = (lo, hi)
    return out


def _check_value(axis: str, value, space: Mapping[str, tuple[float, float]], where: str) -> float:
    lo, hi = space[axis]
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number; got {value!r}")
    if axis == "ice" and value not in (0, 1):
        raise ValueError(f"{where} must be 0 or 1 (ice patch absent or present); got {value!r}")
    if not lo <= value <= hi:
        hint = f" {TRIALS_SCHEMA[axis].hint}" if TRIALS_SCHEMA[axis].hint else ""
        raise ValueError(f"{where} must lie in [{lo:g}, {hi:g}]; got {value!r}{hint}")
    return float(value)


def _check_fixed(fixed, space) -> dict[str, float]:
    if fixed is None:
        return {}
    if not isinstance(fixed, Mapping):
        raise TypeError(f"fixed must be a mapping axis -> value; got {type(fixed).__name__}")
    unknown = [k for k in fixed if k not in AXES]
    if unknown:
        raise ValueError(
            f"fixed has unknown axis {', '.join(repr(k) for k in unknown)}; axes are {', '.join(AXES)}"
        )
    return {k: _check_value(k, v, space, f"fixed[{k!r}]") for k, v in fixed.items()}


# ---------------------------------------------------------------------- designs


def _finish_design(points: pd.DataFrame, seed_seq: np.random.SeedSequence, n_repeats: int) -> pd.DataFrame:
    """Repeat each point, attach per-trial seeds and ids, type and check the table."""
    n_repeats = _check_positive_int(n_repeats, "n_repeats")
    rows = points.loc[points.index.repeat(n_repeats)].reset_index(drop=True)
    # 32-bit trial seeds fit every RNG the trial may feed (numpy, PyBullet);
    # a repeated x gets distinct seeds with overwhelming probability, and the
    # uniqueness check below catches the rest.
    rows["seed"] = seed_seq.generate_state(len(rows), dtype=np.uint32).astype(np.int64)
    rows.insert(0, "trial_id", make_trial_ids(rows))
    design = validate_trials(rows[list(DESIGN_COLUMNS)], require_outcome=False)
    return design


def _unit_to_space(u: np.ndarray, axes: Sequence[str], space) -> dict[str, np.ndarray]:
    cols = {}
    for j, axis in enumerate(axes):
        lo, hi = space[axis]
        if axis == "ice":
            # Threshold a coordinate at 0.5: both classes come out equally often
            # (exactly, for Sobol with n a power of two and for LHS with n even).
            cols[axis] = np.where(u[:, j] >= 0.5, hi, lo).astype(np.int8)
        else:
            cols[axis] = np.clip(lo + u[:, j] * (hi - lo), lo, hi)
    return cols


def _sampled_design(kind: str, n, seed, fixed, n_repeats, space) -> pd.DataFrame:
    from scipy.stats import qmc

    n = _check_positive_int(n, "n")
    seed = check_seed(seed)
    space = _check_space(space)
    fixed = _check_fixed(fixed, space)
    free = [a for a in AXES if a not in fixed]
    # Independent streams: one scrambles the sampler, one draws trial seeds.
    sample_ss, trial_ss = np.random.SeedSequence(seed).spawn(2)
    cols: dict[str, np.ndarray] = {}
    if free:
        rng = np.random.default_rng(sample_ss)
        if kind == "sobol":
            sampler = qmc.Sobol(d=len(free), scramble=True, rng=rng)
            with warnings.catch_warnings():
                # n need not be a power of two: the first n points of the
                # sequence are still a valid (if less balanced) design.
                warnings.filterwarnings("ignore", message=".*balance properties.*")
                u = sampler.random(n)
        else:
            u = qmc.LatinHypercube(d=len(free), scramble=True, rng=rng).random(n)
        cols.update(_unit_to_space(u, free, space))
    for axis, value in fixed.items():
        cols[axis] = np.full(n, value, dtype=np.int8 if axis == "ice" else np.float64)
    points = pd.DataFrame({a: cols[a] for a in AXES})
    return _finish_design(points, trial_ss, n_repeats)


def sobol_design(
    n: int,
    seed: int,
    *,
    fixed: Mapping[str, float] | None = None,
    n_repeats: int = 1,
    space: Mapping[str, Sequence[float]] = DESIGN_SPACE,
) -> pd.DataFrame:
    """A scrambled Sobol design: ``n`` space-filling points of X, seeded.

    The free axes are the coordinates of a scrambled Sobol sequence scaled to
    ``space``; ``ice`` comes from one coordinate thresholded at 0.5, so both
    classes appear equally often (exactly so when ``n`` is a power of two).
    The first ``n`` points of a design are the same for every larger ``n``.

    Parameters
    ----------
    n : int
        Number of distinct points x; the design has ``n * n_repeats`` rows.
    seed : int
        Seeds the scrambling and, through an independent stream, the trials.
    fixed : mapping, optional
        Axes pinned to one value, e.g. ``{"kp": 1.0}`` for the paper's Ki/Kd
        slices; the other axes are sampled.
    n_repeats : int, default 1
        Trials per point, with different seeds (the simulator's noise).
    space : mapping, default DESIGN_SPACE
        Ranges of the axes; must lie inside the trials schema.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`DESIGN_COLUMNS`; repeats of a point are adjacent.
    """
    return _sampled_design("sobol", n, seed, fixed, n_repeats, space)


def lhs_design(
    n: int,
    seed: int,
    *,
    fixed: Mapping[str, float] | None = None,
    n_repeats: int = 1,
    space: Mapping[str, Sequence[float]] = DESIGN_SPACE,
) -> pd.DataFrame:
    """A Latin-hypercube design: each free axis stratified into ``n`` bins.

    ``ice`` comes from a stratified coordinate thresholded at 0.5, so the two
    classes differ in count by at most one. Parameters and return as in
    :func:`sobol_design`.
    """
    return _sampled_design("lhs", n, seed, fixed, n_repeats, space)


def grid_design(
    axes: Mapping[str, int | Sequence[float]],
    seed: int,
    *,
    fixed: Mapping[str, float] | None = None,
    n_repeats: int = 1,
    space: Mapping[str, Sequence[float]] = DESIGN_SPACE,
) -> pd.DataFrame:
    """A full-factorial grid over some axes, the others pinned.

    Parameters
    ----------
    axes : mapping
        Axis -> either a count ``k >= 2`` (``k`` evenly spaced values over the
        axis's range; for ``ice`` the count must be 2, giving 0 and 1) or a
        sequence of explicit values inside the range.
    seed : int
        Seeds the per-trial seeds.
    fixed : mapping, optional
        Axis -> one value, for every axis not in ``axes``. Each axis must be in
        exactly one of ``axes`` and ``fixed``.
    n_repeats : int, default 1
        Trials per grid point, with different seeds.
    space : mapping, default DESIGN_SPACE
        Ranges the values must lie in.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`DESIGN_COLUMNS`, the grid in row-major order over
        :data:`AXES` (``ice`` varies slowest).

    Examples
    --------
    Kp against angle, with and without ice, at Ki = Kd = 0:

    >>> d = grid_design({"ice": 2, "angle_deg": 7, "kp": 5}, seed=0,
    ...                 fixed={"ki": 0.0, "kd": 0.0})
    >>> len(d)
    70
    """
    seed = check_seed(seed)
    space = _check_space(space)
    if not isinstance(axes, Mapping):
        raise TypeError(f"axes must be a mapping axis -> count or values; got {type(axes).__name__}")
    unknown = [k for k in axes if k not in AXES]
    if unknown:
        raise ValueError(f"axes has unknown axis {', '.join(repr(k) for k in unknown)}; axes are {', '.join(AXES)}")
    fixed = _check_fixed(fixed, space)
    both = [a for a in AXES if a in axes and a in fixed]
    if both:
        raise ValueError(f"axis {', '.join(repr(a) for a in both)} is both in axes and fixed; give it once")
    neither = [a for a in AXES if a not in axes and a not in fixed]
    if neither:
        raise ValueError(
            f"axis {', '.join(repr(a) for a in neither)} has no values; "
            "give a count or values in axes, or one value in fixed"
        )
    values: dict[str, np.ndarray] = {}
    for axis in AXES:
        if axis in fixed:
            values[axis] = np.array([fixed[axis]])
            continue
        spec = axes[axis]
        lo, hi = space[axis]
        if isinstance(spec, numbers.Integral) and not isinstance(spec, bool):
            if axis == "ice":
                if spec != 2 or lo == hi:
                    raise ValueError(
                        f"axes['ice'] as a count must be 2 (ice absent and present) within "
                        f"space {space['ice']}; got {spec!r}; give values such as [0] instead"
                    )
                values[axis] = np.array([0.0, 1.0])
            else:
                if spec < 2:
                    raise ValueError(
                        f"axes[{axis!r}] as a count must be at least 2; got {spec!r} "
                        f"(pin one value with fixed={{{axis!r}: value}})"
                    )
                values[axis] = np.linspace(lo, hi, int(spec))
        elif isinstance(spec, (str, bytes)) or not isinstance(spec, Iterable):
            raise ValueError(f"axes[{axis!r}] must be a count or a sequence of values; got {spec!r}")
        else:
            vals = [_check_value(axis, v, space, f"axes[{axis!r}] value") for v in spec]
            if not vals:
                raise ValueError(f"axes[{axis!r}] must hold at least one value")
            values[axis] = np.array(vals, dtype=np.float64)
    grid = list(itertools.product(*(values[a] for a in AXES)))
    points = pd.DataFrame(grid, columns=list(AXES))
    points["ice"] = points["ice"].astype(np.int8)
    return _finish_design(points, np.random.SeedSequence(seed), n_repeats)


def points_design(
    points: pd.DataFrame,
    seed: int,
    *,
    n_repeats: int = 1,
    space: Mapping[str, Sequence[float]] = DESIGN_SPACE,
) -> pd.DataFrame:
    """A design from given points x, e.g. the fixes to re-simulate.

    Parameters
    ----------
    points : pandas.DataFrame
        Columns ``ice``, ``angle_deg``, ``kp``, ``ki``, ``kd``; other columns
        are ignored.
    seed : int
        Seeds the per-trial seeds.
    n_repeats : int, default 1
        Trials per point, with different seeds.
    space : mapping, default DESIGN_SPACE
        Ranges the points must lie in.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`DESIGN_COLUMNS`, points in the given order.
    """
    seed = check_seed(seed)
    space = _check_space(space)
    if not isinstance(points, pd.DataFrame):
        raise TypeError(f"points must be a pandas DataFrame; got {type(points).__name__}")
    missing = [a for a in AXES if a not in points.columns]
    if missing:
        raise ValueError(f"points is missing column(s) {', '.join(missing)}")
    pts = validate_trials(
        points[list(AXES)].assign(trial_id=[f"p{i}" for i in range(len(points))], seed=0),
        require_outcome=False,
    )[list(AXES)].reset_index(drop=True)
    for axis in AXES:
        lo, hi = space[axis]
        col = pts[axis].to_numpy()
        bad = (col < lo) | (col > hi)
        if bad.any():
            pos = int(np.argmax(bad))
            raise ValueError(
                f"{axis} must lie in [{lo:g}, {hi:g}] (the design space); "
                f"row {points.index[pos]} has {col[pos]!r}"
            )
    return _finish_design(pts, np.random.SeedSequence(seed), n_repeats)


def _design_hash(design: pd.DataFrame) -> str:
    """SHA-256 of the design's sorted trial ids: which trials, not their order."""
    h = hashlib.sha256()
    for tid in sorted(design["trial_id"]):
        h.update(tid.encode())
        h.update(b"\n")
    return h.hexdigest()


def _check_design(design) -> pd.DataFrame:
    if not isinstance(design, pd.DataFrame):
        raise TypeError(f"design must be a pandas DataFrame; got {type(design).__name__}")
    present = [c for c in OUTCOME_COLUMNS + ("wall_s",) if c in design.columns]
    if present:
        raise ValueError(
            f"design already has outcome column(s) {', '.join(present)}; "
            "pass only the design columns (e.g. design[list(DESIGN_COLUMNS)])"
        )
    design = validate_trials(design, require_outcome=False)
    if "seed" not in design.columns:
        raise ValueError("design is missing column 'seed' (a sweep needs a seed per trial)")
    expected = make_trial_ids(design)
    bad = (expected != design["trial_id"]).to_numpy()
    if bad.any():
        pos = int(np.argmax(bad))
        raise ValueError(
            f"trial_id must be make_trial_ids() of the row's inputs and seed; row "
            f"{design.index[pos]} has {design['trial_id'].iloc[pos]!r}, expected "
            f"{expected.iloc[pos]!r} (inputs edited after the design was made?)"
        )
    return design


# ------------------------------------------------------------------------ runs


def _default_runner() -> Callable:
    # Imported here: the trial module pulls in PyBullet, which designs and
    # stores do not need.
    from .trial import run_trial

    return functools.partial(run_trial)


def _runner_description(runner) -> str:
    """A name for the runner, recorded in the store's manifest.

    For a ``functools.partial`` the bound arguments are included when their
    repr is stable (no memory addresses), so resuming with another
    configuration of the same function is caught too.
    """
    func, args, kwargs = runner, (), {}
    if isinstance(runner, functools.partial):
        func, args, kwargs = runner.func, runner.args, runner.keywords
    # A function names itself; a callable instance is named by its class.
    target = func if hasattr(func, "__qualname__") else type(func)
    name = f"{target.__module__}.{target.__qualname__}"
    bound = ", ".join([repr(a) for a in args] + [f"{k}={v!r}" for k, v in sorted(kwargs.items())])
    if bound and " at 0x" not in bound:
        name += f"({bound})"
    return name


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
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered", batch_size=1)
    gen = parallel(delayed(_run_chunk)(runner, chunk) for chunk in chunks)
    try:
        yield from gen
    finally:
        gen.close()  # stops and cleans the workers' queue if we leave early


def _execute_dask(runner, chunks, client) -> Iterator[dict]:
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
        ``functools.partial(attainment_lite.trial.run_trial)``; bind a world or
        config with ``functools.partial(run_trial, config=...)``.
    n_jobs : int, default 2
        Local worker processes (joblib, loky backend); 1 runs in this process,
        -1 uses every core. Ignored when ``client`` is given.
    client : distributed.Client, optional
        Run the chunks on this dask cluster instead.
    chunk_size : int, optional
        Trials per task. Default: at most 8, and small enough for eight tasks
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
    design = _check_design(design)
    runner = _default_runner() if runner is None else runner
    if not callable(runner):
        raise TypeError(f"runner must be callable; got {type(runner).__name__}")
    if client is None:
        if isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral) or n_jobs == 0:
            raise ValueError(f"n_jobs must be a non-zero integer (-1 for every core); got {n_jobs!r}")
        from joblib import effective_n_jobs

        n_jobs = int(effective_n_jobs(int(n_jobs)))
        n_workers = n_jobs
    else:
        n_workers = max(1, sum(client.nthreads().values()))
    if chunk_size is not None:
        chunk_size = _check_positive_int(chunk_size, "chunk_size")
    if store is not None and not isinstance(store, SweepStore):
        store = SweepStore(store)

    with store._lock() if store is not None else contextlib.nullcontext():
        if store is not None:
            store.clean_temp()
            store._bind(design, _runner_description(runner))
            done = store.done_ids()
        else:
            done = set()
        todo = design[~design["trial_id"].isin(done)]
        size = chunk_size or _auto_chunk_size(len(todo), n_workers)
        chunks = _chunks(todo, size)
        by_id = design.set_index("trial_id", drop=False)
        parts = []
        from tqdm import tqdm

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


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".tmp-{uuid.uuid4().hex}{path.suffix}"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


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
            ids.update(pd.read_parquet(p, columns=["trial_id"])["trial_id"].tolist())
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
        for p in self.path.glob(".tmp-*"):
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
            design = _check_design(design)
            df = _assemble(design, df)
        return save_trials(df.reset_index(drop=True), out_path)

    # -- manifest and lock
    @property
    def manifest(self) -> dict | None:
        """The manifest, or None for a store not yet used."""
        p = self.path / self.MANIFEST
        if not p.exists():
            return None
        return json.loads(p.read_text(encoding="utf-8"))

    def _bind(self, design: pd.DataFrame, runner: str) -> None:
        """Record the design and runner, or check them against the record."""
        digest = _design_hash(design)
        manifest = self.manifest
        if manifest is None:
            if self.part_paths():
                raise ValueError(f"store {self.path} has parts but no {self.MANIFEST}; it is not a sweep store")
            _atomic_write_text(self.path / self.MANIFEST, json.dumps({
                "format": 1,
                "design_sha256": digest,
                "n_trials": int(len(design)),
                "runner": runner,
                "package_version": __version__,
                "created_utc": _utc_now(),
            }, indent=2) + "\n")
            return
        if manifest.get("design_sha256") != digest:
            raise ValueError(
                f"store {self.path} was made for another design ({manifest.get('n_trials')} trials, "
                f"sha256 {str(manifest.get('design_sha256'))[:12]}...); this design has {len(design)} "
                f"trials, sha256 {digest[:12]}...; resume with the original design or use a new store"
            )
        if manifest.get("runner") != runner:
            raise ValueError(
                f"store {self.path} was made with runner {manifest.get('runner')!r}; "
                f"this sweep's runner is {runner!r}; use a new store"
            )

    @contextlib.contextmanager
    def _lock(self):
        """Hold an exclusive lock on the store for one sweep (POSIX flock)."""
        self.path.mkdir(parents=True, exist_ok=True)
        try:
            import fcntl
        except ImportError:  # no flock on this platform: single writer by convention
            yield
            return
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RuntimeError(f"store {self.path} is in use by another sweep") from None
            try:
                yield
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)


# ------------------------------------------------------------------ provenance


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _provenance_path(parquet_path: Path) -> Path:
    return parquet_path.with_name(parquet_path.name + ".provenance.json")


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"provenance arguments must be JSON-serialisable; got {type(obj).__name__}")


def _pybullet_version() -> str | None:
    # Read from the installed metadata rather than importing PyBullet (slow,
    # and it prints a banner).
    from importlib import metadata

    try:
        return metadata.version("pybullet")
    except metadata.PackageNotFoundError:
        return None


def _n_rows(path: Path) -> int | None:
    """Rows of a Parquet file; ``None`` for other files (a model checkpoint has no rows)."""
    if path.suffix != ".parquet":
        return None
    import pyarrow.parquet as pq

    return int(pq.read_metadata(path).num_rows)


def write_provenance(
    parquet_path: str | os.PathLike,
    *,
    generator: str,
    arguments: Mapping[str, Any],
    seed: int | None,
) -> Path:
    """Write the sidecar ``<file>.provenance.json`` saying how a file was made.

    Parameters
    ----------
    parquet_path : path-like
        The data file, already written.
    generator : str
        What made it: a dotted function name or a make target
        (``"attainment_lite.sweep.run_sweep"``, ``"make data/trials.parquet"``).
    arguments : mapping
        The generator's arguments, JSON-serialisable.
    seed : int or None
        The seed the data was made with.

    Returns
    -------
    pathlib.Path
        The sidecar's path. It holds the generator, arguments, seed, the
        package, PyBullet and Python versions, the row count (Parquet files), the UTC time
        and the file's SHA-256.
    """
    path = Path(parquet_path)
    if not path.is_file():
        raise FileNotFoundError(f"no data file at {path}")
    if not isinstance(generator, str) or not generator:
        raise ValueError(f"generator must be a non-empty string; got {generator!r}")
    if not isinstance(arguments, Mapping):
        raise TypeError(f"arguments must be a mapping; got {type(arguments).__name__}")
    if seed is not None:
        seed = check_seed(seed)
    record = {
        "file": path.name,
        "generator": generator,
        "arguments": dict(arguments),
        "seed": seed,
        "package": "attainment_lite",
        "package_version": __version__,
        "pybullet_version": _pybullet_version(),
        "python_version": platform.python_version(),
        "n_rows": _n_rows(path),
        "created_utc": _utc_now(),
        "sha256": _sha256_file(path),
    }
    text = json.dumps(record, indent=2, default=_json_default) + "\n"
    out = _provenance_path(path)
    _atomic_write_text(out, text)
    return out


def verify_provenance(parquet_path: str | os.PathLike) -> dict:
    """Check a data file against its provenance sidecar.

    Returns
    -------
    dict
        The sidecar's record.

    Raises
    ------
    FileNotFoundError
        If the file or its sidecar is missing.
    ValueError
        If the file's SHA-256 (or row count) differs from the record: the file
        changed after it was made; regenerate it with the recorded generator.
    """
    path = Path(parquet_path)
    side = _provenance_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no data file at {path}")
    if not side.is_file():
        raise FileNotFoundError(f"no provenance sidecar {side.name} beside {path}")
    record = json.loads(side.read_text(encoding="utf-8"))
    actual = _sha256_file(path)
    if record.get("sha256") != actual:
        raise ValueError(
            f"{path.name} has sha256 {actual[:12]}..., its provenance records "
            f"{str(record.get('sha256'))[:12]}...; the file changed after it was made "
            f"(regenerate with {record.get('generator')!r})"
        )
    n = _n_rows(path)
    if record.get("n_rows") != n:
        raise ValueError(f"{path.name} has {n} rows, its provenance records {record.get('n_rows')}")
    return record
