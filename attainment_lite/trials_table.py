"""The trials table: its schema, validation, loading and saving.

Every table of trials in the project -- a sweep's output, a design before it is
run, the measured trials of the physical robot (or its twin) -- has one schema,
:data:`TRIALS_SCHEMA`. :func:`validate_trials` is the single gate through which a
table enters the package: it checks every column against the schema, casts only
where the cast is exact (``0``/``1`` to ``bool``, ``1.0`` to ``1``) and rejects
anything else with a message that names the column, the first bad row and what
was expected, so that a unit slip (radians for degrees) or a corrupted export is
caught where it enters rather than three chapters later.
"""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
import math
import numbers
import os
from pathlib import Path
from types import MappingProxyType
from typing import Mapping
import warnings

import numpy as np

from .atomic import atomic_write
from .lazy import LazyModule
from .space import AXES, X_AXES
from .validation import check_output_path

pd = LazyModule("pandas")  # sweep workers import the schema, not pandas

__all__ = [
    "FAILURE_REASONS",
    "ColumnSpec",
    "TRIALS_SCHEMA",
    "KEY_COLUMNS",
    "INPUT_COLUMNS",
    "OUTCOME_COLUMNS",
    "OPTIONAL_COLUMNS",
    "RADIANS_MAX",
    "make_trial_ids",
    "check_trial_ids",
    "validate_trials",
    "read_table",
    "load_trials",
    "save_trials",
    "check_parquet_path",
    "atomic_write_parquet",
]


_TRIAL_ID_SCHEME = "attainment_lite.trial/v1"
_TRIAL_ID_HEX = 16  # 64 bits: a collision among a million trials has odds ~3e-8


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


def check_trial_ids(frame: pd.DataFrame, what: str = "table") -> None:
    """Refuse a table whose ``trial_id`` is not :func:`make_trial_ids` of its inputs and seed.

    An edited or rounded export keeps ids that no longer hash its rows; this names the
    first such row, so the mismatch is caught where the table enters.
    """
    expected = make_trial_ids(frame)
    bad = (expected != frame["trial_id"]).to_numpy()
    if bad.any():
        pos = int(np.argmax(bad))
        raise ValueError(
            f"trial_id must be make_trial_ids() of the row's inputs and seed; {what} row "
            f"{_fmt_label(frame.index[pos])} has {frame['trial_id'].iloc[pos]!r}, expected "
            f"{expected.iloc[pos]!r} (inputs edited or rounded after the trial ran?)"
        )


#: Why a trial ended; ``"none"`` exactly when the trial succeeded.
FAILURE_REASONS: tuple[str, ...] = (
    "none",
    "slipped_off_side",
    "slid_back",
    "stalled",
    "flipped",
    "timeout",
)


@dataclass(frozen=True)
class ColumnSpec:
    """What one column of the trials table holds.

    Parameters
    ----------
    dtype : {"str", "int8", "int64", "float64", "bool", "category"}
        The pandas dtype of the validated column.
    role : {"key", "input", "outcome", "optional"}
        ``key`` and ``input`` columns are always required, ``outcome`` columns
        when ``require_outcome=True``, ``optional`` columns never.
    description : str
        One line saying what the column means.
    unit : str or None
        Physical unit, or None for dimensionless or categorical columns.
    low, high : float
        Closed range of allowed values (numeric columns); ``-inf``/``inf`` for
        an open side. Numbers must be finite in any case.
    categories : tuple of str or None
        Allowed values of a categorical column.
    nullable : bool
        Whether missing values (NaN) are allowed.
    hint : str
        Appended to out-of-range messages: the likely cause.
    """

    dtype: str
    role: str
    description: str
    unit: str | None = None
    low: float = -math.inf
    high: float = math.inf
    categories: tuple[str, ...] | None = None
    nullable: bool = False
    hint: str = ""


_SCHEMA = {
    "trial_id": ColumnSpec(
        "str", "key",
        "Stable hash of the trial's inputs and seed; unique within a table."),
    **{name: ColumnSpec("int8" if axis.discrete else "float64", "input", axis.description,
                        unit=axis.unit, low=axis.low, high=axis.high, hint=axis.hint)
       for name, axis in X_AXES.items()},
    "seed": ColumnSpec(
        "int64", "input", "Seed of the trial's random draws (sensor noise, start pose).",
        low=0, high=2**63 - 1),
    "success": ColumnSpec(
        "bool", "outcome", "True if the robot reached the top of the ramp in the time limit."),
    "failure_reason": ColumnSpec(
        "category", "outcome", "Why the trial ended; 'none' exactly when it succeeded.",
        categories=FAILURE_REASONS),
    "time_s": ColumnSpec(
        "float64", "outcome", "Simulated (or measured) time at which the trial ended.",
        unit="s", low=0.0),
    "progress_m": ColumnSpec(
        "float64", "outcome", "Distance travelled up the ramp; negative if it slid back.",
        unit="m"),
    "progress_fraction": ColumnSpec(
        "float64", "outcome", "progress_m as a fraction of the ramp's length, clipped to [0, 1].",
        unit="1", low=0.0, high=1.0),
    "lateral_m": ColumnSpec(
        "float64", "outcome", "Sideways displacement from the ramp's centre line.",
        unit="m"),
    "wall_s": ColumnSpec(
        "float64", "optional", "Wall-clock time the trial took to compute.",
        unit="s", low=0.0, nullable=True),
}

#: Column name -> :class:`ColumnSpec`, in the table's canonical column order.
TRIALS_SCHEMA: Mapping[str, ColumnSpec] = MappingProxyType(_SCHEMA)
KEY_COLUMNS: tuple[str, ...] = tuple(k for k, s in _SCHEMA.items() if s.role == "key")
INPUT_COLUMNS: tuple[str, ...] = tuple(k for k, s in _SCHEMA.items() if s.role == "input")
OUTCOME_COLUMNS: tuple[str, ...] = tuple(k for k, s in _SCHEMA.items() if s.role == "outcome")
OPTIONAL_COLUMNS: tuple[str, ...] = tuple(k for k, s in _SCHEMA.items() if s.role == "optional")

_BOOL_LIKE_INT_COLUMNS = frozenset({"ice"})  # a 0/1 indicator: True/False is exact


def _fmt_bound(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def _fmt_range(spec: ColumnSpec) -> str:
    left = "(" if math.isinf(spec.low) else "["
    right = ")" if math.isinf(spec.high) else "]"
    return f"{left}{_fmt_bound(spec.low)}, {_fmt_bound(spec.high)}{right}"


def _fmt_value(v) -> str:
    if isinstance(v, (np.generic,)):
        v = v.item()
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return repr(v)
    return f"{v!r} ({type(v).__name__})"


def _fmt_label(label) -> str:
    """An index label as a reader would type it: 17, not np.int64(17)."""
    if isinstance(label, np.generic):
        label = label.item()
    return repr(label) if isinstance(label, str) else str(label)


def _bad(name: str, expected: str, label, value, hint: str = "") -> ValueError:
    msg = f"{name} must {expected}; row {_fmt_label(label)} has {_fmt_value(value)}"
    if hint:
        msg += f" {hint}"
    return ValueError(msg)


def _is_missing(v) -> bool:
    if v is None or v is pd.NA or v is pd.NaT:
        return True
    return isinstance(v, (float, np.floating)) and math.isnan(v)


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _looks_boolean(text: str) -> bool:
    return text.strip().lower() in ("true", "false", "0", "1", "0.0", "1.0")


def _text_culprit(values: np.ndarray, pos: int, looks_valid):
    """The cell to blame for a bad cell at ``pos``: (position, value, hint).

    A CSV column with one bad cell is read as text throughout, so every cell is a string;
    the culprit is the first cell that would not be valid even as text ('abc' among
    '1.048', '0.3', ...), not the first string. When every string would be valid, the
    column holds values stored as text, and the first of them is named with that.
    """
    for k in range(pos, len(values)):
        v = values[k]
        if isinstance(v, str) and not looks_valid(v):
            return k, v, ""
        if not isinstance(v, (str, numbers.Real, bool, np.bool_)) and not _is_missing(v):
            return k, v, ""
    v = values[pos]
    return pos, v, "(text, not a value: the column holds values stored as text)" if isinstance(v, str) else ""


def _numeric_values(s: pd.Series, name: str, *, allow_bool: bool) -> tuple[np.ndarray, np.ndarray]:
    """Return the column as a float64 or int64 array, refusing non-numbers, and which
    cells held a float (every cell of a float column).

    Integer inputs stay int64 so that large seeds are not rounded through float.
    Missing values become NaN (which forces float64).
    """
    dtype = s.dtype
    none = np.zeros(len(s), dtype=bool)
    if pd.api.types.is_bool_dtype(dtype):
        if not allow_bool:
            label = s.index[0]
            raise _bad(name, "be a number, not a boolean", label, s.iloc[0])
        if s.isna().any():
            return s.astype("float64").to_numpy(), none
        return s.to_numpy(dtype="int64"), none
    if pd.api.types.is_integer_dtype(dtype):
        if s.isna().any():
            return s.astype("float64").to_numpy(), none
        if pd.api.types.is_unsigned_integer_dtype(dtype):
            arr = s.to_numpy()
            too_big = arr > np.iinfo(np.int64).max
            if too_big.any():
                pos = int(np.argmax(too_big))
                raise _bad(name, "fit in a signed 64-bit integer", s.index[pos], arr[pos])
        return s.to_numpy(dtype="int64"), none
    if pd.api.types.is_float_dtype(dtype):
        return s.to_numpy(dtype="float64", na_value=np.nan), np.ones(len(s), dtype=bool)
    # object, string, categorical ...: inspect each element.
    values = s.to_numpy(dtype=object)
    out = np.empty(len(values), dtype=object)
    from_float = np.zeros(len(values), dtype=bool)
    all_int = True
    for pos, v in enumerate(values):
        if _is_missing(v):
            out[pos] = np.nan
            all_int = False
        elif isinstance(v, (bool, np.bool_)):
            if not allow_bool:
                raise _bad(name, "be a number, not a boolean", s.index[pos], v)
            out[pos] = int(v)
        elif isinstance(v, numbers.Integral):
            out[pos] = int(v)
        elif isinstance(v, numbers.Real):
            out[pos] = float(v)
            from_float[pos] = True
        else:
            pos, v, hint = _text_culprit(values, pos, _looks_numeric)
            raise _bad(name, "be a number", s.index[pos], v, hint)
    if from_float.any():
        floats = out[from_float].astype("float64")
        # whole floats below 2**53 are exact integers: keep the column int64 so that the
        # integers beside them are not rounded through float
        if not (np.isfinite(floats).all() and (floats == np.floor(floats)).all()
                and (np.abs(floats) < 2.0**53).all()):
            all_int = False
        else:
            out[from_float] = floats.astype("int64")
    if all_int and len(out):
        big = [i for i, v in enumerate(out) if not -(2**63) <= v < 2**63]
        if big:
            raise _bad(name, "fit in a signed 64-bit integer", s.index[big[0]], out[big[0]])
        return out.astype("int64"), from_float
    return out.astype("float64"), from_float


def _check_missing(arr: np.ndarray, s: pd.Series, name: str, spec: ColumnSpec) -> None:
    if arr.dtype.kind == "f" and not spec.nullable:
        nan = np.isnan(arr)
        if nan.any():
            pos = int(np.argmax(nan))
            raise _bad(name, "not be missing", s.index[pos], arr[pos])


def _check_range(arr: np.ndarray, s: pd.Series, name: str, spec: ColumnSpec) -> None:
    if arr.dtype.kind == "f":
        inf = np.isinf(arr)
        if inf.any():
            pos = int(np.argmax(inf))
            raise _bad(name, f"be finite and lie in {_fmt_range(spec)}", s.index[pos], arr[pos])
        with np.errstate(invalid="ignore"):
            bad = (arr < spec.low) | (arr > spec.high)  # NaN compares False
    else:
        bad = np.zeros(len(arr), dtype=bool)
        if not math.isinf(spec.low):
            bad |= arr < int(spec.low)
        if not math.isinf(spec.high):
            bad |= arr > int(spec.high)
    if bad.any():
        pos = int(np.argmax(bad))
        raise _bad(name, f"lie in {_fmt_range(spec)}", s.index[pos], arr[pos], spec.hint)


def _validate_float(s: pd.Series, name: str, spec: ColumnSpec) -> pd.Series:
    arr = _numeric_values(s, name, allow_bool=False)[0].astype("float64")
    _check_missing(arr, s, name, spec)
    _check_range(arr, s, name, spec)
    return pd.Series(arr, index=s.index, name=name, dtype="float64")


def _validate_int(s: pd.Series, name: str, spec: ColumnSpec) -> pd.Series:
    arr, from_float = _numeric_values(s, name, allow_bool=name in _BOOL_LIKE_INT_COLUMNS)
    _check_missing(arr, s, name, spec)
    if name == "ice":
        expected = "be 0 or 1 (ice patch absent or present)"
        if arr.dtype.kind == "f":
            ok = (arr == 0.0) | (arr == 1.0)
        else:
            ok = (arr == 0) | (arr == 1)
        if not ok.all():
            pos = int(np.argmin(ok))
            raise _bad(name, expected, s.index[pos], arr[pos])
    elif arr.dtype.kind == "f":
        frac = np.isinf(arr) | (arr != np.floor(arr))
        if frac.any():
            pos = int(np.argmax(frac))
            raise _bad(name, "be a whole number", s.index[pos], arr[pos])
        # a float this large no longer holds the exact integer; name a float cell, not an
        # exact integer beside it
        large = (np.abs(arr) >= 2.0**53) & from_float
        if large.any():
            pos = int(np.argmax(large))
            raise _bad(name, "be stored as an integer (float loses digits above 2**53)",
                       s.index[pos], arr[pos])
        arr = arr.astype("int64")
    _check_range(arr, s, name, spec)
    return pd.Series(arr.astype(spec.dtype), index=s.index, name=name)


def _validate_bool(s: pd.Series, name: str, spec: ColumnSpec) -> pd.Series:
    expected = "be boolean (True/False, or 0/1)"
    if pd.api.types.is_bool_dtype(s.dtype) and not s.isna().any():
        return pd.Series(s.to_numpy(dtype=bool), index=s.index, name=name)
    values = s.to_numpy(dtype=object)
    out = np.empty(len(values), dtype=bool)
    for pos, v in enumerate(values):
        if _is_missing(v):
            raise _bad(name, "not be missing", s.index[pos], v)
        if isinstance(v, (bool, np.bool_)):
            out[pos] = bool(v)
        elif isinstance(v, numbers.Real) and not isinstance(v, str) and v in (0, 1):
            out[pos] = bool(v)
        else:
            pos, v, hint = _text_culprit(values, pos, _looks_boolean)
            raise _bad(name, expected, s.index[pos], v, hint)
    return pd.Series(out, index=s.index, name=name)


def _validate_category(s: pd.Series, name: str, spec: ColumnSpec) -> pd.Series:
    cats = spec.categories
    allowed = set(cats)
    expected = "be one of " + ", ".join(repr(c) for c in cats)
    values = s.to_numpy(dtype=object)
    for pos, v in enumerate(values):
        if _is_missing(v):
            raise _bad(name, "not be missing", s.index[pos], v)
        if not isinstance(v, str) or v not in allowed:
            raise _bad(name, expected, s.index[pos], v)
    return pd.Series(pd.Categorical(values, categories=list(cats)), index=s.index, name=name)


def _validate_str(s: pd.Series, name: str, spec: ColumnSpec) -> pd.Series:
    values = s.to_numpy(dtype=object)
    for pos, v in enumerate(values):
        if _is_missing(v):
            raise _bad(name, "not be missing", s.index[pos], v)
        if not isinstance(v, str) or not v:
            raise _bad(name, "be a non-empty string", s.index[pos], v)
    out = pd.Series(values, index=s.index, name=name, dtype="str")
    dup = out.duplicated(keep=False).to_numpy()
    if spec.role == "key" and dup.any():
        first = int(np.argmax(dup))
        second = int(np.flatnonzero(dup & (values == values[first]))[1])
        raise ValueError(
            f"{name} must be unique; rows {_fmt_label(s.index[first])} and "
            f"{_fmt_label(s.index[second])} "
            f"both have {values[first]!r}"
        )
    return out


_VALIDATORS = {
    "float64": _validate_float,
    "int8": _validate_int,
    "int64": _validate_int,
    "bool": _validate_bool,
    "category": _validate_category,
    "str": _validate_str,
}


#: An angle column whose positive values all lie at or below this looks like radians (30° = 0.5236 rad).
RADIANS_MAX = 0.53
#: ... once it has this many distinct positive values (a design at one small angle is legal).
_RADIANS_MIN_DISTINCT = 3


def _check_not_radians(angle: pd.Series) -> None:
    positive = angle[angle > 0]
    if positive.nunique() >= _RADIANS_MIN_DISTINCT and positive.max() <= RADIANS_MAX:
        label = positive.index[int(np.argmax(positive.to_numpy()))]
        raise ValueError(
            f"angle_deg looks like radians: its {positive.nunique()} distinct positive values all lie in "
            f"(0, {RADIANS_MAX}] (30° is 0.524 rad); row {_fmt_label(label)} has the largest, "
            f"{float(positive.max())!r}. Convert the column to degrees (× 180/π; numpy.degrees in "
            "Python) and load it again"
        )


def validate_trials(
    df: pd.DataFrame, *, require_outcome: bool = True, strict: bool = False, check_radians: bool = True,
    required: tuple[str, ...] | None = None,
) -> pd.DataFrame:
    """Check a trials table against :data:`TRIALS_SCHEMA` and return it typed.

    Casts are made only where they are exact (``0``/``1`` to ``bool`` in
    ``success``, ``1.0`` to ``1`` in ``ice`` or ``seed``, ints to floats);
    anything lossy or outside the schema raises. Column order, index and extra
    columns are kept, so a valid table round-trips unchanged.

    Parameters
    ----------
    df : pandas.DataFrame
        The table to check; it is not modified.
    require_outcome : bool, default True
        Whether the outcome columns (``success``, ``failure_reason``,
        ``time_s``, ``progress_m``, ``progress_fraction``, ``lateral_m``) must
        be present. False for a design, or measured inputs without outcomes;
        outcome columns that are present are checked either way.
    strict : bool, default False
        If True, columns outside the schema are an error (named in it).
    required : tuple of str, optional
        The columns that must be present, instead of the key and input columns
        (and the outcomes, with ``require_outcome``): measured trials, for one,
        need no seed and no trial id. Schema columns that are present are
        checked either way.
    check_radians : bool, default True
        Refuse an ``angle_deg`` column that looks like radians: at least three
        distinct positive values, all at most :data:`RADIANS_MAX`. False accepts
        such a table (a study of ramps below half a degree).

    Returns
    -------
    pandas.DataFrame
        A new table with every schema column of its schema dtype
        (``failure_reason`` a Categorical with the categories
        :data:`FAILURE_REASONS`).

    Raises
    ------
    ValueError
        Naming the column, the first bad row's index label and value, and what
        is expected; also for missing required columns, duplicate
        ``trial_id``, and ``failure_reason`` inconsistent with ``success``.
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"trials must be a pandas DataFrame, got {type(df).__name__}")
    if not df.columns.is_unique:
        dups = sorted({str(c) for c in df.columns[df.columns.duplicated()]})
        raise ValueError(f"column names must be unique; repeated: {', '.join(dups)}")
    what = "trials" if require_outcome else "design/input"
    if required is None:
        required = KEY_COLUMNS + INPUT_COLUMNS + (OUTCOME_COLUMNS if require_outcome else ())
    else:
        what = "measured-trials" if "success" in required else "given"
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise ValueError(
            f"missing required column(s) {', '.join(repr(c) for c in missing)} "
            f"(a {what} table needs {', '.join(required)})"
        )
    extra = [c for c in df.columns if c not in TRIALS_SCHEMA]
    if strict and extra:
        raise ValueError(
            f"unexpected column(s) {', '.join(repr(str(c)) for c in extra)} "
            f"(strict=True allows only {', '.join(TRIALS_SCHEMA)})"
        )
    out = {}
    for col in df.columns:
        spec = TRIALS_SCHEMA.get(col)
        if spec is None:
            out[col] = df[col]
        else:
            out[col] = _VALIDATORS[spec.dtype](df[col], col, spec)
    result = pd.DataFrame(out, index=df.index)
    result.columns = df.columns
    if "success" in result.columns and "failure_reason" in result.columns:
        succ = result["success"].to_numpy()
        none = (result["failure_reason"] == "none").to_numpy()
        bad = succ != none
        if bad.any():
            pos = int(np.argmax(bad))
            raise ValueError(
                "failure_reason must be 'none' exactly when success is True; "
                f"row {_fmt_label(result.index[pos])} has success={bool(succ[pos])}, "
                f"failure_reason={result['failure_reason'].iloc[pos]!r}"
            )
    if check_radians and "angle_deg" in result.columns:
        _check_not_radians(result["angle_deg"])
    return result


_PARQUET_SUFFIXES = (".parquet", ".pq")


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """A table file's rows, read but not validated: the one reader of trials files.

    By suffix, ``.parquet``/``.pq`` or ``.csv`` (``trial_id`` and the reasons read as
    text, even when a hash prefix is all digits). A missing, empty, header-only or
    unreadable file is an error naming it; a CSV column named ``Unnamed: 0`` -- a
    pandas index written without ``index=False`` -- is kept, with a warning.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if path.is_dir():
        raise ValueError(f"{path} is a folder; give a trials file (.parquet, .pq or .csv)")
    if suffix not in _PARQUET_SUFFIXES + (".csv",):
        raise ValueError(f"a trials file must end in .parquet, .pq or .csv; got {path.name!r}")
    if not path.is_file():
        raise FileNotFoundError(f"no trials file at {path}")
    try:
        if suffix in _PARQUET_SUFFIXES:
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path, dtype={"trial_id": "str", "failure_reason": "str", "reason": "str"})
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path} is empty; a trials table needs a header row and at least one trial") from None
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        kind = "Parquet" if suffix in _PARQUET_SUFFIXES else "CSV"
        raise ValueError(f"{path} is not a readable {kind} trials table ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from exc
    if suffix == ".csv" and len(df.columns) == 1 and ";" in str(df.columns[0]):
        raise ValueError(f"{path} looks semicolon-separated (one column {str(df.columns[0])[:40]!r}...); "
                         "save it with commas between the values, as CSV")
    if len(df) == 0:
        raise ValueError(f"{path} holds no trials (a header only); a trials table needs at least one row")
    stray = [c for c in df.columns if str(c).startswith("Unnamed: ")]
    if stray:
        warnings.warn(f"{path.name} has column(s) {', '.join(map(repr, stray))}: a pandas index saved by "
                      "to_csv without index=False? Kept as an extra column", UserWarning, stacklevel=3)
    return df


def load_trials(
    path: str | os.PathLike, *, require_outcome: bool = True, strict: bool = False,
    trial_ids: str = "verify", check_radians: bool = True,
) -> pd.DataFrame:
    """Read a trials table from Parquet or CSV (by suffix) and validate it.

    The file is read by :func:`read_table` (which refuses a file with no rows and
    warns of a stray CSV index column).

    Parameters
    ----------
    path : path-like
        A ``.parquet``/``.pq`` or ``.csv`` file.
    require_outcome, strict, check_radians : bool
        Passed to :func:`validate_trials`.
    trial_ids : {"verify", "keep"}, default "verify"
        ``"verify"``: every ``trial_id`` must be :func:`make_trial_ids` of its row
        (an edited or rounded export is caught here, naming the row). ``"keep"``:
        ids are taken as given and only their uniqueness is checked (a physical
        robot's own trial numbers).

    Returns
    -------
    pandas.DataFrame
        The validated table.
    """
    if trial_ids not in ("verify", "keep"):
        raise ValueError(f"trial_ids must be 'verify' or 'keep'; got {trial_ids!r}")
    path = Path(path)
    df = read_table(path)
    try:
        table = validate_trials(df, require_outcome=require_outcome, strict=strict, check_radians=check_radians)
    except ValueError as exc:
        raise ValueError(f"{path.name}: {exc}") from None
    if trial_ids == "verify":
        check_trial_ids(table, path.name)
    return table


def check_parquet_path(path: str | os.PathLike, name: str = "path", *, force: bool | None = None) -> Path:
    """A path a trials table can be saved to: a ``.parquet``/``.pq`` name in a folder that exists or
    can be made, and not a folder itself. Checked before work starts, so a long sweep is not lost
    at the end to a typo in its output name (``force``: see :func:`~attainment_lite.validation.check_output_path`)."""
    return check_output_path(path, name, _PARQUET_SUFFIXES, force=force)


def save_trials(
    df: pd.DataFrame, path: str | os.PathLike, *, require_outcome: bool = True
) -> Path:
    """Validate a trials table and write it atomically to Parquet.

    The file is written under a temporary name in the same directory and moved
    into place, so a reader never sees a half-written file.

    Parameters
    ----------
    df : pandas.DataFrame
        The table to save.
    path : path-like
        Destination ending in ``.parquet`` or ``.pq``.
    require_outcome : bool, default True
        Passed to :func:`validate_trials`.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = check_parquet_path(path)
    table = validate_trials(df, require_outcome=require_outcome)
    atomic_write_parquet(table, path)
    return path


def atomic_write_parquet(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` to ``path`` as Parquet, atomically (:func:`attainment_lite.atomic.atomic_write`)."""
    with atomic_write(path, "wb") as fh:
        df.to_parquet(fh, index=None)
