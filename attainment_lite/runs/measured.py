"""Measured trials: a physical robot's (or its twin's) table, loaded and checked.

A user who ran trials on a real robot brings a CSV or Parquet file with a row per
trial: the point x (``ice``, ``angle_deg``, ``kp``, ``ki``, ``kd``) and the outcome
``success``. Optional columns: ``failure_reason``, values of
:data:`attainment_lite.trials_table.FAILURE_REASONS` (the name the simulator's trials
table uses, one name everywhere), which separates causes that success alone cannot;
``time_s``, the trial's duration; ``trial_id``, the robot's own trial
names, which must be unique; any other column, kept as it is. Repeated rows at the
same x are legal: repeats are real.

Every check of the trials schema applies (:func:`attainment_lite.trials_table.validate_trials`),
and these besides: the point must lie in the design space that the simulator was
explored on (a gain below Kp = 0.01 has no simulated neighbour), both outcomes must
occur, and there must be enough trials for the method that reads them. Nothing is
coerced: a bad cell is an error that names the column, the first bad row and what
is expected.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pandas as pd

from ..atomic import atomic_write
from ..sim.effects import Twin
from ..space import AXES
from ..trials_table import read_table, validate_trials
from ..validation import check_output_path, check_positive_int, count
from .designs import check_in_space, sobol_design
from .sweep import run_sweep

__all__ = ["CopiedRowsWarning", "MEASURED_COLUMNS", "MIN_MEASURED_TRIALS", "validate_measured", "load_measured", "save_measured",
           "check_measured_path", "parse_effects", "measure_twin"]

#: The columns a measured table must have.
MEASURED_COLUMNS: tuple[str, ...] = AXES + ("success",)
#: Fewest trials a diagnosis accepts by default: below it a test has no power worth the name.
MIN_MEASURED_TRIALS = 20


def validate_measured(df: pd.DataFrame, *, min_trials: int = MIN_MEASURED_TRIALS,
                      source: str = "measured table", both_outcomes: bool = True) -> pd.DataFrame:
    """Check a measured table and return it typed (see the module docstring for the rules).

    Parameters
    ----------
    df : pandas.DataFrame
        The measured trials.
    min_trials : int
        Fewest trials accepted (the method that reads them may need more).
    source : str
        How errors name the table (a file name).
    both_outcomes : bool, default True
        Refuse a table of successes only or failures only (a diagnosis needs both).

    Returns
    -------
    pandas.DataFrame
        A new table: the schema's columns typed, a ``trial_id`` (``m0``, ``m1``, ...) added when the file has none, other
        columns kept.
    """
    min_trials = check_positive_int(min_trials, "min_trials")
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"{source} must be a pandas DataFrame; got {type(df).__name__}")
    table = df.copy()
    if "reason" in table.columns:
        raise ValueError(f"{source} has a column 'reason'; the failure reason's column is named 'failure_reason' "
                         "(rename it; values as in the trials table: none, slipped_off_side, slid_back, ...)")
    if "trial_id" not in table.columns:
        table.insert(0, "trial_id", [f"m{i}" for i in range(len(table))])
    try:
        table = validate_trials(table, required=MEASURED_COLUMNS)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    if len(table) < min_trials:
        raise ValueError(f"{source} has {count(len(table), 'trial')}; at least {min_trials} are needed")
    try:
        check_in_space(table, why=" that the simulator was explored on")
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    _warn_copied_rows(table, source)
    successes = int(table["success"].sum())
    if both_outcomes and successes in (0, len(table)):
        only = "successes" if successes else "failures"
        raise ValueError(f"{source} holds {only} only ({count(len(table), 'trial')}); comparing it with the simulator "
                         "needs both outcomes")
    return table


class CopiedRowsWarning(UserWarning):
    """Measured rows identical down to the trial's duration: a file pasted into itself, or repeats on a coarse clock."""


def _warn_copied_rows(table: pd.DataFrame, source: str) -> None:
    """Warn when rows repeat exactly, ``time_s`` included (repeated points are legal; identical timings are suspect).

    A warning, not a refusal: two honest trials at one point can end on the same physics
    step (the twin's repeats do, at about one point in three), so only the user can tell a
    repeat from a copy.
    """
    if "time_s" not in table.columns:
        return
    columns = [c for c in table.columns if c != "trial_id"]
    copies = table.duplicated(subset=columns, keep="first")
    if "failure_reason" in table.columns:  # a timed-out trial lasts the time limit: repeats of one are legal
        copies &= table["failure_reason"].astype(str) != "timeout"
    if copies.any():
        ids = table.loc[copies, "trial_id"].astype(str).tolist()
        warnings.warn(f"{source}: {len(ids)} row(s) repeat an earlier row exactly, time_s included "
                      f"(first: {', '.join(ids[:3])}); a file concatenated with itself? Repeated trials at one "
                      "point are legal, and can last the same time where times are logged on a coarse clock (the "
                      "simulator's are whole physics steps of 1/240 s), but copies count the same evidence twice: "
                      "check them before they are diagnosed", CopiedRowsWarning, stacklevel=3)


def load_measured(path: str | os.PathLike, *, min_trials: int = MIN_MEASURED_TRIALS,
                  both_outcomes: bool = True) -> pd.DataFrame:
    """Read a measured-trials file (``.csv``, ``.parquet`` or ``.pq``) and check it.

    The file's own trial ids are kept (they are not the simulator's hashes); see
    :func:`validate_measured` for what is checked (``both_outcomes=False``: a table of one
    outcome only is legal, as for choosing the next trials after a first batch that all failed).
    """
    path = Path(path)
    raw = read_table(path)
    return validate_measured(raw, min_trials=min_trials, source=path.name, both_outcomes=both_outcomes)


def parse_effects(text: str) -> dict[str, float]:
    """``"payload=25,control_latency=0.05"`` as ``{"payload": 25.0, "control_latency": 0.05}``.

    ``""`` or ``"nominal"`` is the nominal world. Effect names and values are checked
    by :class:`attainment_lite.sim.effects.Twin`; here only the form.
    """
    if not isinstance(text, str):
        raise TypeError(f"effects must be text such as 'payload=25'; got {type(text).__name__}")
    if text.strip() in ("", "nominal"):
        return {}
    effects: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"each effect must read name=value (e.g. payload=25); got {item.strip()!r}")
        if name in effects:
            raise ValueError(f"effect {name!r} is given twice")
        try:
            effects[name] = float(value)
        except ValueError:
            raise ValueError(f"effect {name!r} needs a number after '='; got {value.strip()!r}") from None
    return effects


def measure_twin(effects: dict[str, float], n: int, seed: int, *, n_jobs: int = 2,
                 progress: bool = True) -> pd.DataFrame:
    """A stand-in for a physical robot: ``n`` trials of a twin on a Sobol design, as a measured table.

    The twin (:class:`attainment_lite.sim.effects.Twin`) is the nominal world with
    ``effects`` switched on. The table has what a physical robot's log would have --
    ``trial_id``, the point x, ``success``, ``failure_reason`` and the trial's ``time_s`` -- and
    nothing that names the effects, so it can be diagnosed blind. A real user's file
    goes through the same :func:`load_measured`.
    """
    twin = Twin(dict(effects))
    design = sobol_design(n, seed=seed)
    trials = run_sweep(design, runner=twin, n_jobs=n_jobs, progress=progress)
    table = trials[["ice", "angle_deg", "kp", "ki", "kd", "success", "failure_reason", "time_s"]].copy()
    table.insert(0, "trial_id", [f"m{i:04d}" for i in range(len(table))])
    table["failure_reason"] = table["failure_reason"].astype(str)
    return table.reset_index(drop=True)


MEASURED_SUFFIXES = (".csv", ".parquet", ".pq")


def check_measured_path(path: str | os.PathLike, name: str = "path", *, force: bool | None = None) -> Path:
    """``path`` as a measured-data file to write (``.csv``, ``.parquet`` or ``.pq``), checked before any work
    (``force``: see :func:`~attainment_lite.validation.check_output_path`)."""
    return check_output_path(path, name, MEASURED_SUFFIXES, force=force)


def save_measured(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a measured table as CSV or Parquet (by suffix), atomically, after checking it.

    The table is validated first (:func:`validate_measured`, any number of trials, one
    outcome only allowed: such a file is legal input to choosing the next trials), so a
    table that would not read back as measured data never replaces a file.
    """
    path = check_measured_path(path)
    validate_measured(table, min_trials=1, source="the measured table", both_outcomes=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh:
        table.to_csv(fh, index=False) if path.suffix.lower() == ".csv" else table.to_parquet(fh, index=False)
    return path
