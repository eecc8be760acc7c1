import math

import nbformat
import pytest
from hypothesis import given, strategies as st

from attainment_lite.booktools.claims import Claim, check_claims, parse_expectation, read_claims


@pytest.mark.parametrize(
    "expect, value, holds",
    [(">= 0.8", 0.8, True), (">= 0.8", 0.79, False), ("< 2", 1.9, True), ("< 2", 2, False),
     ("== 3", 3, True), ("in [0.1, 0.9]", 0.1, True), ("in [0.1, 0.9]", 0.95, False),
     ("in [-17.4, -17.3]", -17.39, True), ("<= -1e-3", -0.01, True)],
)
def test_expectation_predicates_follow_their_text(expect, value, holds):
    assert parse_expectation(expect)(value) is holds


@pytest.mark.parametrize("bad", ["about 0.8", ">= ", "in [0.9, 0.1]", "=> 1", ""])
def test_malformed_expectation_is_refused_with_the_text_named(bad):
    with pytest.raises(ValueError, match="expect"):
        parse_expectation(bad)


@given(st.floats(allow_nan=False, allow_infinity=False, width=32),
       st.floats(allow_nan=False, allow_infinity=False, width=32))
def test_range_holds_exactly_between_its_bounds(a, b):
    lo, hi = min(a, b), max(a, b)
    pred = parse_expectation(f"in [{lo!r}, {hi!r}]")
    assert pred(lo) and pred(hi)
    if math.isfinite(hi + 1.0) and hi + 1.0 > hi:
        assert not pred(hi + 1.0)


def _glue_output(name, text):
    return nbformat.v4.new_output(
        "display_data",
        data={"application/papermill.record/text/plain": text},
        metadata={"scrapbook": {"name": name, "mime_prefix": "application/papermill.record/"}},
    )


def test_read_claims_pairs_values_with_expectations_and_skips_prose_only_glue():
    cell = nbformat.v4.new_code_cell("")
    cell.outputs = [_glue_output("rate", "0.91"), _glue_output("rate__expect", "'>= 0.8'"),
                    _glue_output("label", "'just for prose'")]
    nb = nbformat.v4.new_notebook(cells=[cell])
    assert read_claims(nb) == [Claim("rate", 0.91, ">= 0.8")]


def test_check_claims_reports_each_failure_by_name():
    failures = check_claims([Claim("a", 0.5, ">= 0.8"), Claim("b", 1.0, "in [0, 2]")])
    assert len(failures) == 1 and failures[0].startswith("a = 0.5")
