"""Checks of scalar arguments, in one place, with one wording.

Like :mod:`sklearn.utils.validation`: every module checks its seeds, counts and
bounded numbers here, so an error reads the same wherever it is raised -- it names
the argument, what is expected, and the value given -- and a fix to a check is made
once. Tables are checked by :func:`attainment_lite.trials_table.validate_trials`, not here.
Output paths are checked here too (:func:`check_output_path`), before any work starts, and
counts and numbers are worded here for every message (:func:`count`: "1 trial";
:func:`fixed`: never "-0.0").
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

__all__ = ["check_seed", "check_positive_int", "check_real", "check_probability", "check_n_jobs",
           "check_output_path", "count", "fixed"]


def check_seed(seed, name: str = "seed") -> int:
    """A seed: a non-negative integer, not a bool; returned as ``int``."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"{name} must be a non-negative integer; got {seed!r}")
    return int(seed)


def check_positive_int(value, name: str, *, minimum: int = 1, why: str = "") -> int:
    """An integer count of at least ``minimum`` (a bool is refused); returned as ``int``.

    ``why`` is added to the message in parentheses, e.g. ``"batch norm needs 2 images"``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        expected = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        reason = f" ({why})" if why else ""
        raise ValueError(f"{name} must be {expected}{reason}; got {value!r}")
    return int(value)


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    if math.isinf(high):
        return f"{'>' if low_open else '>='} {low:g}"
    if math.isinf(low):
        return f"{'<' if high_open else '<='} {high:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def check_real(value, name: str, *, low: float = -math.inf, high: float = math.inf,
               low_open: bool = False, high_open: bool = False, hint: str = "") -> float:
    """A finite real number inside a (closed by default) interval; returned as ``float``.

    Booleans and strings are refused rather than read as numbers: ``True`` for a gain
    or ``"0.5"`` for an angle is a slip, not a value.
    """
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if ok and math.isfinite(v):
        ok = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    else:
        ok = False
    if not ok:
        where = _interval(low, high, low_open, high_open) if (math.isfinite(low) or math.isfinite(high)) else ""
        expected = f"a finite number {where}".rstrip()
        extra = f" {hint}" if hint else ""
        raise ValueError(f"{name} must be {expected}; got {value!r}{extra}")
    return v


def check_probability(value, name: str) -> float:
    """A level strictly between 0 and 1, such as the region's threshold η."""
    return check_real(value, name, low=0.0, high=1.0, low_open=True, high_open=True)


def check_n_jobs(value, name: str = "n_jobs") -> int:
    """Worker processes as joblib counts them: a non-zero integer, -1 for every core; returned as ``int``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value == 0:
        raise ValueError(f"{name} must be a non-zero integer (-1 for every core); got {value!r}")
    return int(value)


def check_output_path(path, name: str, suffixes: tuple[str, ...], *, force: bool | None = None) -> Path:
    """A file the caller will write, checked before the work that fills it; returned as a ``Path``.

    The suffix must be one of ``suffixes`` (any case: ``.CSV`` is ``.csv``); the path
    must not be a folder, and the nearest folder above it that exists must be a
    writable folder (the missing ones are made when the file is written). ``force``
    says what to do with a file already there: ``None`` replaces it (the Python API,
    like ``DataFrame.to_csv``); ``False`` refuses it, ``True`` replaces it (the
    command line, like ``cp -i`` answered by ``--force``). A read-only file is refused
    either way: its mode says someone meant to keep it.
    """
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        listed = ", ".join(suffixes[:-1]) + (" or " if len(suffixes) > 1 else "") + suffixes[-1]
        raise ValueError(f"{name} must end in {listed}; got {path.name!r}")
    if path.is_dir():
        raise ValueError(f"{name} {path} is a folder; give a file name ending in {suffixes[0]}")
    parent = next((p for p in (path.parent, *path.parent.parents) if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise ValueError(f"{name} {path} lies below {parent}, which is a file, not a folder")
    if parent is not None and not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{name} {path} cannot be written: the folder {parent} is not writable")
    if path.exists():
        if not path.stat().st_mode & 0o222 or not os.access(path, os.W_OK):
            raise ValueError(f"{name} {path} exists and is read-only; choose another name or make it writable")
        if force is False:
            raise ValueError(f"{name} {path} exists; pass --force to replace it")
    return path


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` with its noun in the right number: ``count(1, "trial")`` is ``"1 trial"``, 2 gives ``"2 trials"``."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"


def fixed(x: float, digits: int = 1, *, sign: bool = False) -> str:
    """``x`` with ``digits`` decimals; a value that rounds to zero prints as 0, not -0 (``sign``: a leading +)."""
    rounded = round(float(x), digits) + 0.0  # -0.0 + 0.0 is 0.0
    return f"{rounded:+.{digits}f}" if sign else f"{rounded:.{digits}f}"
