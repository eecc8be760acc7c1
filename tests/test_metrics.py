"""Tests of attainment_lite.metrics: scores of success probabilities against outcomes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from attainment_lite import metrics


def test_metrics_on_known_values():
    y = np.array([1, 0, 1, 1])
    p = np.array([0.9, 0.2, 0.6, 0.6])
    assert metrics.log_loss(y, p) == pytest.approx(-np.mean(np.log([0.9, 0.8, 0.6, 0.6])))
    assert metrics.brier_score(y, p) == pytest.approx(np.mean([0.01, 0.04, 0.16, 0.16]))
    table = metrics.reliability_table(y, p, n_bins=10)
    assert list(table.columns[:1]) == ["bin"] and table["count"].sum() == 4
    # bins 2 (0.2), 6 (0.6, 0.6), 9 (0.9): |0-0.2|·¼ + |1-0.6|·½ + |1-0.9|·¼
    assert metrics.expected_calibration_error(y, p) == pytest.approx(0.05 + 0.2 + 0.025)
    assert isinstance(table, pd.DataFrame)


@pytest.mark.parametrize("y, match", [
    ([1, 0, 0.7, 1], "row 2 has 0.7"),
    (["yes", "no", "yes", "no"], "boolean or 0/1"),
    ([1, 0, np.nan, 1], "row 2 .*NaN"),
    ([1, 0, 1], "4 outcomes"),
])
def test_outcome_check_names_the_bad_row(y, match):
    with pytest.raises(ValueError, match=match):
        metrics.log_loss(np.asarray(y, dtype=object if isinstance(y[0], str) else float), np.full(4, 0.5))


def test_probabilities_outside_the_unit_interval_are_refused():
    with pytest.raises(ValueError, match="probabilities in \\[0, 1\\]"):
        metrics.brier_score([1, 0], [0.5, 1.2])


def test_the_log_loss_difference_is_the_two_log_losses_apart_with_an_interval_around_it():
    import numpy as np

    from attainment_lite import metrics

    rng = np.random.default_rng(0)
    p_true = rng.uniform(0.05, 0.95, 2000)
    y = rng.random(2000) < p_true
    half = np.full(2000, 0.5)
    d = metrics.log_loss_difference(y, half, p_true, n_boot=500, seed=1)
    assert d["difference"] == pytest.approx(metrics.log_loss(y, half) - metrics.log_loss(y, p_true))
    assert 0 < d["low"] < d["difference"] < d["high"] and d["n"] == 2000
    same = metrics.log_loss_difference(y, p_true, p_true, n_boot=100)
    assert same["difference"] == same["low"] == same["high"] == 0.0
    with pytest.raises(ValueError, match="level"):
        metrics.log_loss_difference(y, half, p_true, level=1.0)
