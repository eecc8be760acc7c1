"""Designs over the feature-parameter space X: which trials to run.

A *design* is a table of trials to run: the point x = (ice, angle_deg, kp, ki, kd)
(axes and ranges from :mod:`attainment_lite.space`) and a per-trial seed, keyed by
a ``trial_id`` that hashes both (:func:`attainment_lite.trials_table.make_trial_ids`), so
that the same trial has the same id in every design and every run. Grid, Sobol, Latin-hypercube and given-point designs are
built here; :func:`attainment_lite.runs.sweep.run_sweep` runs them.
"""

from __future__ import annotations

import itertools
import math
import numbers
from typing import Iterable, Mapping, Sequence
import warnings

import numpy as np

from ..lazy import LazyModule
from ..space import AXES, DESIGN_SPACE
from ..trials_table import OUTCOME_COLUMNS, TRIALS_SCHEMA, check_trial_ids, make_trial_ids, validate_trials
from ..validation import check_positive_int, check_seed

# Sweep workers import this module (through sweep) for the trial ids' columns only.
pd = LazyModule("pandas")

__all__ = [
    "DESIGN_COLUMNS",
    "grid_design",
    "sobol_design",
    "random_design",
    "lhs_design",
    "points_design",
    "check_design",
    "check_in_space",
]

#: Columns of a design table, in order.
DESIGN_COLUMNS: tuple[str, ...] = ("trial_id",) + AXES + ("seed",)

# ----------------------------------------------------------------------- checks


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
    n_repeats = check_positive_int(n_repeats, "n_repeats")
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
    # deferred: scipy.stats costs about 1 s at import
    from scipy.stats import qmc

    n = check_positive_int(n, "n")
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
        elif kind == "lhs":
            u = qmc.LatinHypercube(d=len(free), scramble=True, rng=rng).random(n)
        else:  # independent uniform points: what a lab's log of ad hoc trials looks like
            u = rng.random((n, len(free)))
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


def random_design(
    n: int,
    seed: int,
    *,
    fixed: Mapping[str, float] | None = None,
    n_repeats: int = 1,
    space: Mapping[str, Sequence[float]] = DESIGN_SPACE,
) -> pd.DataFrame:
    """``n`` points drawn independently and uniformly over ``space`` (ice 0 or 1 with equal odds).

    Not space-filling on purpose: measured trials logged as they come (a lab's, a
    user's) are not a Sobol design, and a diagnosis must be calibrated on such sets
    too. Parameters as for :func:`sobol_design`.
    """
    return _sampled_design("random", n, seed, fixed, n_repeats, space)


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
    check_in_space(pts.set_axis(points.index), space)
    return _finish_design(pts, np.random.SeedSequence(seed), n_repeats)

def check_in_space(table: pd.DataFrame, space: Mapping[str, Sequence[float]] = DESIGN_SPACE, *,
                   why: str = "") -> None:
    """Refuse a row of ``table`` whose point lies outside ``space``, naming the axis, the row and the value.

    ``why`` follows the range in the message (what the space is to the caller).
    """
    for axis in AXES:
        lo, hi = space[axis]
        col = table[axis].to_numpy(dtype=float)
        bad = (col < lo) | (col > hi)
        if bad.any():
            pos = int(np.argmax(bad))
            raise ValueError(f"{axis} must lie in the design space [{lo:g}, {hi:g}]{why}; "
                             f"row {table.index[pos]!r} has {float(col[pos])!r}")


def check_design(design) -> pd.DataFrame:
    """Check a design table (ids match inputs and seeds, no outcomes yet) and return it typed."""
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
    check_trial_ids(design, "design")
    return design
