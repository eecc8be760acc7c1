"""The gain's pieces: the correction GP's prior mean, the measured split, the scores and their
intervals, and the extension's design (the end-to-end gain on the twin is in test_discrepancy.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import special

from attainment_lite.runs.designs import sobol_design
from attainment_lite.discrepancy.extension import extension_design
from attainment_lite.discrepancy.held_out import region_agreement, score_models, split_measured
from attainment_lite.regions.performance_model import LAPLACE_MAX_N, LatentMean, PerformanceModel
from attainment_lite.space import AXES


def _truth(Xa: np.ndarray) -> np.ndarray:
    """A probit latent: success falls with angle and on ice, rises with Kp."""
    return 0.35 * (16 - Xa[:, 1]) + 2.0 * (Xa[:, 2] - 0.4) - 2.5 * Xa[:, 0]


def _trials(n: int, seed: int, latent=_truth) -> pd.DataFrame:
    X = sobol_design(n, seed=seed)[list(AXES)]
    p = special.ndtr(latent(X.to_numpy(float)))
    return X.assign(success=np.random.default_rng(seed).random(n) < p)


class Fixed:
    """A stand-in model with known probabilities."""

    def __init__(self, fn):
        self.fn = fn

    def predict_success(self, X):
        return self.fn(X[list(AXES)].to_numpy(float))


def test_a_correction_gp_returns_to_its_prior_mean_far_from_the_measured_trials():
    train = _trials(40, seed=3)
    model = PerformanceModel(prior_mean=_truth).fit(train[list(AXES)], train["success"])
    far = sobol_design(512, seed=9)[list(AXES)]
    near_truth = np.abs(model.predict_success(far) - special.ndtr(_truth(far.to_numpy(float)) /
                                                                  np.sqrt(1 + model.outputscale_)))
    # the posterior variance shrinks p̂ towards 1/2 by at most the prior's outputscale
    assert np.median(near_truth) < 0.05


def test_a_right_prior_mean_predicts_better_from_few_trials_than_a_constant_one():
    train, test = _trials(30, seed=4), _trials(2000, seed=5)
    with_prior = PerformanceModel(prior_mean=_truth).fit(train[list(AXES)], train["success"])
    without = PerformanceModel().fit(train[list(AXES)], train["success"])
    scores = score_models({"without": without, "with": with_prior}, test, reference="without", n_boot=200)
    assert scores.set_index("model").loc["with", "gain_low"] > 0


def test_latent_mean_is_the_models_latent_and_pickles():
    import pickle

    trials = _trials(60, seed=6)
    base = PerformanceModel().fit(trials[list(AXES)], trials["success"])
    mean = pickle.loads(pickle.dumps(LatentMean(base)))
    X = trials[list(AXES)].to_numpy(float)
    np.testing.assert_allclose(mean(X), base.latent(X)[0])
    with pytest.raises(Exception, match="fitted"):
        LatentMean(PerformanceModel())


@pytest.mark.parametrize("kwargs, match", [
    ({"prior_mean": 3.0}, "prior_mean must be a callable"),
    ({"prior_mean": lambda X: np.zeros(3)}, r"return 40 finite latent values.*shape \(3,\)"),
    ({"prior_mean": lambda X: np.full(len(X), np.nan)}, "non-finite"),
    ({"prior_mean": _truth, "likelihood": "gaussian"}, "likelihood='bernoulli' only"),
    ({"prior_mean": _truth, "n_inducing": 16}, "Laplace path only"),
])
def test_a_bad_prior_mean_is_refused_with_its_name(kwargs, match):
    trials = _trials(40, seed=7)
    with pytest.raises(ValueError, match=match):
        PerformanceModel(**kwargs).fit(trials[list(AXES)], trials["success"])


def test_a_prior_mean_above_the_laplace_limit_is_refused_before_fitting():
    trials = _trials(LAPLACE_MAX_N + 24, seed=8)
    with pytest.raises(ValueError, match="Laplace path only"):
        PerformanceModel(prior_mean=_truth).fit(trials[list(AXES)], trials["success"])


def test_the_measured_split_is_seeded_disjoint_and_complete():
    measured = _trials(90, seed=1).assign(trial_id=[f"m{i}" for i in range(90)])
    train, test = split_measured(measured, 1 / 3, seed=2)
    assert (len(train), len(test)) == (60, 30)
    assert set(train["trial_id"]).isdisjoint(test["trial_id"])
    assert set(train["trial_id"]) | set(test["trial_id"]) == set(measured["trial_id"])
    again, _ = split_measured(measured, 1 / 3, seed=2)
    pd.testing.assert_frame_equal(train, again)


def test_a_split_too_small_or_with_one_outcome_is_refused():
    with pytest.raises(ValueError, match="at least 10"):
        split_measured(_trials(24, seed=1), 1 / 3)
    one_class = _trials(60, seed=1).assign(success=True)
    with pytest.raises(ValueError, match="one outcome only"):
        split_measured(one_class, 1 / 3)
    with pytest.raises(ValueError, match="test_fraction"):
        split_measured(_trials(60, seed=1), 1.5)


def test_scores_are_the_metrics_with_intervals_around_them():
    from attainment_lite.metrics import brier_score, log_loss

    test = _trials(300, seed=12)
    true_p = lambda Xa: special.ndtr(_truth(Xa))  # noqa: E731
    models = {"nominal": Fixed(lambda Xa: np.full(len(Xa), 0.5)), "truth": Fixed(true_p)}
    table = score_models(models, test, n_boot=500, seed=0).set_index("model")
    p = true_p(test[list(AXES)].to_numpy(float))
    assert table.loc["truth", "log_loss"] == pytest.approx(log_loss(test["success"], p))
    assert table.loc["truth", "brier"] == pytest.approx(brier_score(test["success"], p))
    assert table.loc["nominal", "log_loss"] == pytest.approx(np.log(2))
    assert table.loc["nominal", ["log_loss_gain", "gain_low", "gain_high"]].tolist() == [0.0, 0.0, 0.0]
    row = table.loc["truth"]
    assert row["log_loss_low"] < row["log_loss"] < row["log_loss_high"]
    assert 0 < row["gain_low"] < row["log_loss_gain"] < row["gain_high"]
    with pytest.raises(ValueError, match="reference 'other'"):
        score_models(models, test, reference="other")


def test_region_agreement_is_one_with_itself_and_below_one_with_a_shifted_model():
    a = Fixed(lambda Xa: special.ndtr(_truth(Xa)))
    b = Fixed(lambda Xa: special.ndtr(_truth(Xa) - 1.0))
    for m in (a, b):
        m.in_region = lambda X, eta, m=m: m.predict_success(X) >= eta
    assert region_agreement(a, a) == 1.0
    assert 0.5 < region_agreement(a, b) < 1.0


def test_the_extension_design_is_the_emulators_design_with_its_nominal_outcomes():
    design, nominal = extension_design(64)
    assert len(design) == len(nominal) == 64
    assert design["trial_id"].tolist() == nominal["point_id"].tolist()
    assert (design["seed"].to_numpy() == nominal["seed"].to_numpy()).all()
    np.testing.assert_allclose(design[list(AXES)].to_numpy(float), nominal[list(AXES)].to_numpy(float))
    for bad in (5, 513):
        with pytest.raises(ValueError, match="n_design must lie in"):
            extension_design(bad)
