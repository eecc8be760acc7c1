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

__all__ = ["readable_number", "readable_p_value", "use_readable_tables", "labelled_cells", "MISSING", "P_FLOOR"]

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


#: Below this a p-value prints as "< 1e-4": a test's resolution, not a measured zero.
P_FLOOR = 1e-4


def readable_p_value(p) -> str:
    """A p-value for a reader: "< 1e-4" below :data:`P_FLOOR`, two significant figures under 0.01, else two decimals."""
    v = float(p)
    if math.isnan(v):
        return MISSING
    if v < P_FLOOR:
        return "< 1e-4"
    return f"{v:.2g}" if v < 0.01 else f"{v:.2f}"


def use_readable_tables(max_rows: int = 30) -> None:
    """Make :func:`readable_number` pandas' float format, and wrap wide tables rather than cut them."""
    pd.set_option("display.float_format", readable_number)
    pd.set_option("display.max_columns", None)   # never hide a column behind "…"
    pd.set_option("display.width", 120)
    pd.set_option("display.max_colwidth", None)  # a long text cell wraps in the page, it is not cut
    pd.set_option("display.max_rows", max_rows)


def labelled_cells(html: str, columns) -> str:
    """A pandas Styler's HTML with each body cell labelled by its column (``data-label``).

    The book's stylesheet stacks a labelled table's cells on a phone and shows each
    label above its value, so no column is ever off-screen.
    """
    import re

    names = [str(c) for c in columns]

    def label(match):
        col = int(match.group(2))
        text = names[col].replace("&", "&amp;").replace('"', "&quot;")
        return f'{match.group(1)} data-label="{text}"'

    out, n = re.subn(r'(<td [^>]*class="data row\d+ col(\d+)")', label, html)
    if n == 0:
        raise ValueError("no body cells found: labelled_cells expects a pandas Styler's to_html()")
    return out
