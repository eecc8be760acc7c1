"""Tables as a reader reads them: integers as integers, three significant figures, no NaN, no cut columns.

pandas prints a float column the same way for every value, so 4 becomes
``4.000000e+00`` next to 1e-6, and a missing value ``NaN``. :func:`readable_number`
formats one number for a reader; :func:`use_readable_tables` makes it pandas' float
format for the chapter's session (text and HTML), and lets wide tables wrap their
text instead of cutting columns with "…". pandas prints a missing cell itself (its
``na_rep``), so a chapter fills missing values with :data:`MISSING` or words before
showing them. Units belong in the column names, which the chapters give.
"""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["readable_number", "use_readable_tables", "MISSING"]

#: What a missing or undefined value reads as.
MISSING = "—"


def readable_number(value) -> str:
    """One number for a reader: 4 → "4", 1000.0 → "1000", 0.012345 → "0.0123", 1.2e-6 → "1.2e-06", NaN → "—"."""
    v = float(value)
    if math.isnan(v):
        return MISSING
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v.is_integer() and abs(v) < 1e6:
        return str(int(v))
    if 1e-3 <= abs(v) < 1e4:
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return f"{v:.2e}".replace("e-0", "e-").replace("e+0", "e+") if v != 0 else "0"


def use_readable_tables(max_rows: int = 30) -> None:
    """Make :func:`readable_number` pandas' float format, and wrap wide tables rather than cut them."""
    pd.set_option("display.float_format", readable_number)
    pd.set_option("display.max_columns", None)   # never hide a column behind "…"
    pd.set_option("display.width", 120)
    pd.set_option("display.max_colwidth", 80)
    pd.set_option("display.max_rows", max_rows)
