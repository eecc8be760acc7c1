"""The trial-time model: its law is a density, it blends runs linearly in φ, it reads times and refuses bad ones."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from attainment_lite.discrepancy.emulator import NOMINAL
from attainment_lite.discrepancy.time_model import (TimeModel, load_time_model, success_log_times,
                                                     time_log_likelihood, time_separation)
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.space import AXES


@pytest.fixture(scope="module")
def model():
    return load_time_model()


@pytest.fixture(scope="module")
def runs():
    return load_dataset("emulators")


def _successes(runs, effect, value=None, n=40):
    mask = runs["effect"] == effect
    if value is not None:
        mask &= runs["effect_value"] == value
    return runs[mask & runs["success"]].head(n)


def test_the_law_of_a_log_time_integrates_to_one_and_its_cdf_is_its_integral(model, runs):
    point = _successes(runs, NOMINAL, n=1)[list(AXES)]
    grid = np.linspace(0.0, 4.0, 8001)  # log seconds: 1 s to 55 s
    X = pd.concat([point] * len(grid), ignore_index=True)
    density = np.exp(model.log_density(X, grid, "torque_limit", 42.0))
    mass = np.trapezoid(density, grid)
    assert mass == pytest.approx(1.0, abs=0.02)  # the Student-t part's far tails lie outside 1-55 s
    cdf = model.cdf(X, grid, "torque_limit", 42.0)
    inside = np.concatenate([[0.0], np.cumsum((density[1:] + density[:-1]) / 2 * np.diff(grid))])
    assert np.allclose(cdf - cdf[0], inside, atol=2e-3)


def test_at_the_nominal_phi_it_is_the_nominal_run_and_between_grid_values_a_linear_mix(model, runs):
    table = _successes(runs, "payload", 16.0)
    X, log_t = table[list(AXES)], np.log(table["time_s"].to_numpy())
    nominal_phi = model.nominal_values_["payload"]
    assert np.allclose(model.log_density(X, log_t, "payload", nominal_phi), model.log_density(X, log_t))
    low, high = (np.exp(model.log_density(X, log_t, "payload", v)) for v in (8.0, 16.0))
    mid = np.exp(model.log_density(X, log_t, "payload", 10.0))
    assert np.allclose(mid, 0.75 * low + 0.25 * high)


def test_a_runs_own_successes_score_higher_under_their_run_than_under_nominal(model, runs):
    # a lower torque limit climbs slower: its times are far likelier under its own run
    table = _successes(runs, "torque_limit", 20.0, n=100)
    assert time_log_likelihood(table, model, "torque_limit", 20.0) > time_log_likelihood(table, model) + 20


def test_failures_contribute_nothing_and_a_success_needs_a_positive_time(model, runs):
    table = _successes(runs, NOMINAL, n=10).copy()
    failed = runs[(runs["effect"] == NOMINAL) & ~runs["success"]].head(5).copy()
    failed["time_s"] = np.nan
    both = pd.concat([table, failed], ignore_index=True)
    assert time_log_likelihood(both, model) == pytest.approx(time_log_likelihood(table, model))
    bad = table.copy()
    bad.loc[bad.index[3], "time_s"] = -1.0
    with pytest.raises(ValueError, match=r"column 'time_s', row .*positive time"):
        success_log_times(bad)
    with pytest.raises(ValueError, match="no column 'time_s'"):
        success_log_times(table.drop(columns="time_s"))


def test_bad_arguments_raise_naming_what_is_expected(model, runs):
    X = _successes(runs, NOMINAL, n=3)[list(AXES)]
    with pytest.raises(ValueError, match=r"torque_limit: φ must lie in the runs' range"):
        model.log_density(X, np.zeros(3), "torque_limit", 500.0)
    with pytest.raises(ValueError, match="effect must be 'nominal' or one of"):
        model.moments(X, "gravity", 1.0)
    with pytest.raises(ValueError, match="log_t has 2 values for 3 points"):
        model.log_density(X, np.zeros(2))
    with pytest.raises(ValueError, match="robust must lie in"):
        TimeModel(robust=0.0)
    with pytest.raises(ValueError, match=r"lack column\(s\) \['time_s'\]"):
        TimeModel().fit(runs.drop(columns="time_s"))


def test_time_separation_is_zero_between_a_cause_and_itself_and_grows_with_the_shift(model, runs):
    X = _successes(runs, NOMINAL, n=20)[list(AXES)]
    p = np.full(len(X), 0.8)
    same = time_separation(X, model, ("torque_limit", 50.0), ("torque_limit", 50.0), p, p)
    assert np.allclose(same, 0.0)
    near = time_separation(X, model, (NOMINAL, None), ("torque_limit", 65.0), p, p).sum()
    far = time_separation(X, model, (NOMINAL, None), ("torque_limit", 20.0), p, p).sum()
    assert 0 < near < far
    # a cause that never succeeds at the points has no time to tell
    assert np.allclose(time_separation(X, model, (NOMINAL, None), ("torque_limit", 20.0), 0 * p, 0 * p), 0.0)


def test_time_profiles_are_the_log_likelihood_at_each_phi_and_nothing_without_successes(model, runs):
    from attainment_lite.discrepancy.time_model import time_profiles

    table = _successes(runs, "payload", 26.0, n=30)
    phis = {"payload": np.array([0.0, 12.0, 26.0, 40.0]), "angle_bias": np.array([-1.0, 2.0])}
    out = time_profiles(table, model, phis)
    assert out["l0"] == pytest.approx(time_log_likelihood(table, model))
    for effect, grid in phis.items():
        assert np.allclose(out["profiles"][effect], [time_log_likelihood(table, model, effect, p) for p in grid])
    assert int(np.argmax(out["profiles"]["payload"])) in (2, 3)  # a 26 kg run's own times favour a heavy payload
    failed = runs[(runs["effect"] == NOMINAL) & ~runs["success"]].head(4)
    assert all(np.all(v == 0) for v in time_profiles(failed, model, phis)["profiles"].values())
