"""Reader-facing numbers: the formats the issue named as wrong are right."""

import math

import pandas as pd
import pytest

from attainment_lite.booktools.tables import MISSING, readable_number, use_readable_tables


@pytest.mark.parametrize("value, text", [
    (4.0, "4"), (1000.0, "1000"), (0.0, "0"), (-3.0, "-3"), (0.012345, "0.0123"), (51.63, "51.6"),
    (1234.5, "1234"), (1.2e-6, "1.20e-6"), (3.4e7, "3.40e+7"), (math.nan, MISSING), (0.5, "0.5"),
])
def test_numbers_read_as_a_reader_expects(value, text):
    assert readable_number(value) == text


def test_a_table_shows_every_column_and_no_exponent_for_integers():
    use_readable_tables()
    try:
        table = pd.DataFrame({f"column_{i}": [4.0, math.nan] for i in range(14)})
        text, html = table.to_string(), table._repr_html_()
        assert "…" not in text and "..." not in text and "column_13" in html
        assert "4.000000e+00" not in text and " 4 " in text
    finally:
        pd.reset_option("display.float_format")
        pd.reset_option("display.max_columns")
        pd.reset_option("display.width")
        pd.reset_option("display.max_colwidth")
        pd.reset_option("display.max_rows")
