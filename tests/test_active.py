"""Active sampling of the region: the look-ahead's algebra, the sampler's contract, the sweep and the command.

The acquisitions are checked against what they must be by construction (a straddle by its
formula; a global look-ahead worth nothing where the outcome is certain or the candidate
moves no reference point), EP against the Laplace path it replaces on the region, and the
loop on the fake runner (``conftest.FakeRunner``: success falls with the angle, a logistic
of 2° whose midpoint is 10° on ice and 20° without), whose region is known exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats

from attainment_lite.cli import main
from attainment_lite.regions.active import (ACQUISITIONS, STABLE_LAG, ActiveRegionSampler, acquisition_scores,
    allowed_angles, region_agreement, region_uncertainty)
from attainment_lite.regions.active_evaluation import on_boundary, region_scores, scoring_grid
from attainment_lite.regions.active_sweep import MANIFEST, active_sweep
from attainment_lite.regions.expectation_propagation import ep_posterior
from attainment_lite.regions.performance_model import PerformanceModel
from attainment_lite.space import AXES
from conftest import FakeRunner, LogisticModel

SEED = 23
ETA = 0.8


def _fake_truth(points: pd.DataFrame, eta: float = ETA) -> np.ndarray:
    """The fake runner's region {p ≥ η}, exactly: angle ≤ midpoint − 2 logit(η)."""
    midpoint = np.where(points["ice"].to_numpy() == 1, 10.0, 20.0)
    return points["angle_deg"].to_numpy() <= midpoint - 2.0 * math.log(eta / (1 - eta))


def test_straddle_is_bryans_formula():
    mu, var = np.array([0.0, 1.0, -2.0]), np.array([1.0, 0.25, 4.0])
    t = special.ndtri(ETA)
    got = acquisition_scores("straddle", mu, var, np.zeros(2), np.ones(2), np.zeros((3, 2)), t)
    np.testing.assert_allclose(got, 1.96 * np.sqrt(var) - np.abs(mu - t))


@pytest.mark.parametrize("name", ["global_sur", "eavc"])
def test_a_look_ahead_is_worth_nothing_where_the_candidate_moves_no_reference_point(name):
    mu_c, var_c = np.array([0.3, 0.0]), np.array([1.0, 2.0])
    mu_r, var_r = np.array([0.5, 1.0, -0.2]), np.array([1.0, 0.5, 2.0])
    got = acquisition_scores(name, mu_c, var_c, mu_r, var_r, np.zeros((2, 3)), special.ndtri(ETA))
    np.testing.assert_allclose(got, 0.0, atol=1e-12)


def test_the_global_look_ahead_prefers_the_candidate_that_the_reference_points_lean_on():
    # Two candidates, equally uncertain; the first is correlated with uncertain reference points.
    mu_c, var_c = np.zeros(2), np.ones(2)
    mu_r, var_r = np.full(4, special.ndtri(ETA)), np.ones(4)
    cov = np.array([[0.9, 0.9, 0.9, 0.9], [0.1, 0.1, 0.0, 0.0]])
    for name in ("global_sur", "eavc"):
        score = acquisition_scores(name, mu_c, var_c, mu_r, var_r, cov, special.ndtri(ETA))
        assert score[0] > score[1] > -1e-12


def test_an_unknown_acquisition_is_refused_by_name():
    with pytest.raises(ValueError, match="acquisition must be one of straddle, global_sur, eavc"):
        ActiveRegionSampler(acquisition="ucb")


def test_ep_agrees_with_the_exact_posterior_of_one_trial():
    # One trial, prior N(0, 1), y = 1: the tilted moments are exact (R&W eq. 3.58, σ² = 1).
    alpha, A, _ = ep_posterior(np.array([[1.0]]), np.array([1.0]), 0.0, tol=1e-12)
    z = 0.0
    r = stats.norm.pdf(z) / stats.norm.cdf(z)
    mean = r / math.sqrt(2.0)
    var = 1.0 - r * (z + r) / 2.0
    np.testing.assert_allclose(1.0 * alpha[0], mean, rtol=1e-6)       # μ = k α
    np.testing.assert_allclose(1.0 - A[0, 0], var, rtol=1e-6)         # σ² = k − k A k


def test_ep_narrows_the_latent_where_laplace_keeps_the_prior_variance(fake_trials_60):
    X, y = fake_trials_60[list(AXES)], fake_trials_60["success"]
    laplace = PerformanceModel(seed=SEED).fit(X, y)
    ep = PerformanceModel(seed=SEED, posterior="ep").fit(X, y)
    assert ep.outputscale_ == laplace.outputscale_       # the same kernel, by the Laplace evidence
    _, var_l = laplace.latent(X)
    _, var_e = ep.latent(X)
    assert np.median(var_e) < np.median(var_l)


def test_a_batch_has_distinct_points_on_the_allowed_ramp_settings(fake_trials_60):
    sampler = ActiveRegionSampler(ETA, batch=4, angle_step=5.0, seed=SEED, n_candidates=256, n_reference=256)
    sampler.ask()
    sampler.tell(fake_trials_60)
    batch = sampler.ask()
    assert len(batch) == 4
    assert set(batch["angle_deg"]) <= set(np.arange(0, 31, 5.0))
    assert set(batch["ice"]) <= {0, 1}
    assert not batch[list(AXES)].duplicated().any()


def test_the_sampler_is_deterministic_in_its_seed(fake_trials_60):
    batches = []
    for _ in range(2):
        s = ActiveRegionSampler(ETA, seed=SEED, n_candidates=256, n_reference=256)
        first = s.ask()
        s.tell(fake_trials_60)
        batches.append((first, s.ask()))
    pd.testing.assert_frame_equal(batches[0][0], batches[1][0])
    pd.testing.assert_frame_equal(batches[0][1], batches[1][1])


def test_tell_refuses_a_trial_told_twice_and_a_table_without_outcomes(fake_trials_60):
    s = ActiveRegionSampler(ETA, seed=SEED)
    s.tell(fake_trials_60)
    with pytest.raises(ValueError, match="told twice"):
        s.tell(fake_trials_60.iloc[:3])
    with pytest.raises(ValueError):
        s.tell(fake_trials_60.drop(columns=["success"]))


def test_allowed_angles_name_their_field():
    np.testing.assert_allclose(allowed_angles(10.0), [0, 10, 20, 30])
    with pytest.raises(ValueError, match="angle_step"):
        allowed_angles(-1.0)
    with pytest.raises(ValueError, match="angles"):
        allowed_angles(angles=[45.0])
    with pytest.raises(ValueError, match="not both"):
        allowed_angles(5.0, [10.0])


@pytest.fixture(scope="module")
def fake_trials_60():
    from attainment_lite.runs.designs import sobol_design
    from attainment_lite.runs.sweep import run_sweep

    return run_sweep(sobol_design(60, seed=SEED), runner=FakeRunner(), n_jobs=1, progress=False)


@pytest.fixture(scope="module")
def fake_active(tmp_path_factory):
    folder = tmp_path_factory.mktemp("active") / "store"
    sampler = ActiveRegionSampler(ETA, acquisition="global_sur", seed=SEED, n_candidates=256, n_reference=512,
                                  target_f1=None)
    trials = active_sweep(sampler, 60, store=folder, runner=FakeRunner(), n_jobs=1, progress=False)
    return folder, sampler, trials


def test_the_active_trials_fall_on_the_boundary_more_often_than_a_uniform_design(fake_active):
    # Within ±4° of the fake runner's boundary lies 8/30 of the angle range: a uniform
    # design's share. The 40 proposed trials must beat it (one-sided binomial test, 1 %).
    _, _, trials = fake_active
    proposed = trials[trials["batch"] > 0]
    boundary = np.where(proposed["ice"] == 1, 10.0, 20.0) - 2.0 * math.log(ETA / (1 - ETA))
    near = int((np.abs(proposed["angle_deg"] - boundary) <= 4.0).sum())
    assert stats.binomtest(near, len(proposed), 8 / 30, alternative="greater").pvalue < 0.01


def test_the_active_region_matches_the_fake_runners_and_its_own_expectation_knows_it(fake_active):
    _, sampler, trials = fake_active
    grid = scoring_grid()
    scores = region_scores(sampler.model_, grid, _fake_truth(grid), ETA)
    u = region_uncertainty(sampler.model_, sampler.reference, ETA)
    assert len(trials) == 60 and trials["batch"].iloc[0] == 0
    assert scores["f1"] >= 0.9
    assert abs(u.expected_f1 - scores["f1"]) < 0.1


def test_an_active_sweep_resumes_from_its_store_and_refuses_other_settings(fake_active, tmp_path):
    folder, _, trials = fake_active
    again = active_sweep(ActiveRegionSampler(ETA, acquisition="global_sur", seed=SEED, n_candidates=256,
                                             n_reference=512, target_f1=None),
                         64, store=folder, runner=FakeRunner(log_path=str(tmp_path / "log")), n_jobs=1,
                         progress=False)
    pd.testing.assert_frame_equal(again.iloc[:60].reset_index(drop=True), trials.reset_index(drop=True),
                                  check_dtype=False)
    assert (tmp_path / "log").read_text().count("\n") == 4     # only the new batches ran
    with pytest.raises(ValueError, match="other settings .*seed"):
        active_sweep(ActiveRegionSampler(ETA, acquisition="global_sur", seed=SEED + 1, n_candidates=256,
                                         n_reference=512, target_f1=None), 64, store=folder, runner=FakeRunner(),
                     n_jobs=1, progress=False)
    assert (folder / MANIFEST).exists()


def test_the_stopping_rule_stops_before_the_budget_on_an_easy_region():
    sampler = ActiveRegionSampler(ETA, seed=SEED, n_candidates=256, n_reference=512, target_f1=0.9)
    trials = active_sweep(sampler, 200, runner=FakeRunner(), n_jobs=1, progress=False)
    assert sampler.should_stop() and len(trials) < 200
    last = sampler.history_.iloc[-1]
    assert len(trials) >= sampler.min_trials == 10 * len(AXES)
    assert last["expected_f1"] >= 0.9 and last["region_agreement"] >= 0.97


def test_the_stopping_rule_waits_for_its_fewest_trials_and_a_stable_region():
    # An easy region is sure of itself early: only min_trials and the stability hold the rule back.
    sampler = ActiveRegionSampler(ETA, seed=SEED, n_candidates=256, n_reference=512, target_f1=0.5, min_trials=10)
    active_sweep(sampler, 200, runner=FakeRunner(), n_jobs=1, progress=False)
    history = sampler.history_
    assert history["region_agreement"].iloc[:STABLE_LAG].isna().all()   # no region STABLE_LAG fits back yet
    assert len(history) > STABLE_LAG and history["region_agreement"].iloc[-1] >= 0.97
    late = ActiveRegionSampler(ETA, seed=SEED, n_candidates=256, n_reference=512, target_f1=0.5, min_trials=90)
    trials = active_sweep(late, 200, runner=FakeRunner(), n_jobs=1, progress=False)
    assert 90 <= len(trials) < 200 and late.should_stop()


def test_region_agreement_is_the_f1_of_one_region_against_another():
    a = np.array([1, 1, 0, 0], bool)
    assert region_agreement(a, a) == 1.0
    assert region_agreement(a, np.array([1, 0, 1, 0], bool)) == 0.5
    assert region_agreement(np.zeros(3, bool), np.zeros(3, bool)) == 1.0
    with pytest.raises(ValueError, match="min_trials"):
        ActiveRegionSampler(ETA, min_trials=0)


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--adaptive", "--seed", "0", "--out", "x.parquet"], "--budget"),
    (["sweep", "--adaptive", "--budget", "10", "--seed", "0", "--out", "x.parquet"], "--budget must be"),
    (["sweep", "--adaptive", "--budget", "40", "--n", "30", "--seed", "0", "--out", "x.parquet"], "--n sets"),
    (["sweep", "--adaptive", "--budget", "40", "--eta", "1.5", "--seed", "0", "--out", "x.parquet"], "--eta"),
    (["sweep", "--adaptive", "--budget", "40", "--stop-f1", "2", "--seed", "0", "--out", "x.parquet"], "--stop-f1"),
    (["sweep", "--seed", "0", "--out", "x.parquet"], "--n is required"),
])
def test_the_adaptive_command_names_a_bad_argument_before_any_trial(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.parquet").exists()


def test_every_acquisition_proposes_a_batch(fake_trials_60):
    for name in ACQUISITIONS:
        s = ActiveRegionSampler(ETA, acquisition=name, seed=SEED, n_candidates=128, n_reference=128)
        s.tell(fake_trials_60)
        assert len(s.ask()) == 2


def test_on_boundary_is_a_distance_to_the_regions_edge():
    # LogisticModel: p = logistic(20 - angle - 10 ice); its region's edge at η = 0.8 is angle = 18.6 - 10 ice.
    points = pd.DataFrame({"ice": [0, 0, 1, 1], "angle_deg": [18.0, 10.0, 8.0, 25.0], "kp": 1.0, "ki": 0.0, "kd": 0.0})
    near = on_boundary(LogisticModel(), points, ETA, radius=0.05)      # 5 % of 30° = 1.5°
    assert near.tolist() == [True, False, True, False]


def test_region_scores_of_the_truth_itself_are_perfect():
    grid = scoring_grid()
    model = LogisticModel()
    scores = region_scores(model, grid, model.predict_success(grid) >= ETA, ETA)
    assert scores["f1"] == 1.0 and scores["precision"] == 1.0 and scores["recall"] == 1.0
