"""The predictive check with φ refitted in every replicate, on an analytic candidate (no simulation).

The candidate: p(x | φ) = Φ(1.5 − 3·u + φ), u the ramp angle scaled to [0, 1], on a grid of
41 values of φ in [−1, 1]; failures have three reasons whose shares move with φ. Data drawn
from the candidate must pass at about the test's level, with p-values spread evenly (the
refit puts the fit's own flexibility in the null); data whose successes depend on ice,
which the candidate cannot make, and data whose reasons point to another φ than their
successes, must fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from attainment_lite.discrepancy.criticism import STATISTICS, check_cells, predictive_check
from attainment_lite.discrepancy.likelihood import profile_log_likelihoods
from attainment_lite.runs.designs import sobol_design
from attainment_lite.space import AXES, DESIGN_SPACE

SEED = 23
PHI = np.linspace(-1.0, 1.0, 41)
N = 150


@pytest.fixture(scope="module")
def X():
    return sobol_design(N, seed=SEED)[list(AXES)]


def _latent(X, phi):
    low, high = DESIGN_SPACE["angle_deg"]
    u = (X["angle_deg"].to_numpy(float) - low) / (high - low)
    return 1.5 - 3.0 * u + np.asarray(phi, float)[:, None]


def _P(X):
    return norm.cdf(_latent(X, PHI))


def _R(X):
    """(J, n, 3): reason shares softmax(φ·[2, 0, −2]), the same at every x."""
    logits = PHI[:, None] * np.array([2.0, 0.0, -2.0])
    shares = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    return np.broadcast_to(shares[:, None, :], (len(PHI), len(X), 3)).copy()


def _draw(X, j, rng, reasons_j=None):
    y = rng.random(len(X)) < _P(X)[j]
    codes = np.full(len(X), -1)
    if reasons_j is not None:
        shares = _R(X)[reasons_j, 0]
        codes[~y] = rng.choice(3, size=int((~y).sum()), p=shares)
    return y, codes


def test_data_drawn_from_the_candidate_pass_at_about_the_level_with_even_p_values(X):
    rng = np.random.default_rng(SEED)
    P, results = _P(X), []
    for s in range(40):
        y, _ = _draw(X, 25, rng)
        j_hat = int(np.argmax(profile_log_likelihoods(y, P)))  # drawn where the data's own fit lies, as explain does
        results.append(predictive_check(y, X, P, j_hat, n_boot=199, seed=s))
    rejected = np.mean([r["p_value"] < 0.05 for r in results])
    deviance_p = [r["p_values"]["success_deviance"] for r in results]
    assert rejected <= 0.15, rejected
    assert 0.3 <= np.mean(deviance_p) <= 0.7, np.mean(deviance_p)  # a fixed-φ check would pile up near 1
    assert set(results[0]["p_values"]) == {"success_deviance", "success_cells"}


def test_successes_that_depend_on_ice_which_the_candidate_cannot_make_fail_the_cell_statistic(X):
    rng = np.random.default_rng(SEED + 1)
    ice = X["ice"].to_numpy(float) > 0.5
    p_true = norm.cdf(_latent(X, [0.0])[0] + np.where(ice, -1.2, 1.2))
    y = rng.random(N) < p_true
    result = predictive_check(y, X, _P(X), 20, n_boot=499, seed=SEED)
    assert result["p_values"]["success_cells"] < 0.01 and result["p_value"] < 0.05, result


def test_reasons_from_the_candidate_pass_and_reasons_pointing_to_another_phi_fail(X):
    rng = np.random.default_rng(SEED + 2)
    P, R = _P(X), _R(X)
    y, codes = _draw(X, 30, rng, reasons_j=30)
    agree = predictive_check(y, X, P, 30, reasons=R, codes=codes, phi=PHI, n_boot=499, seed=SEED)
    assert set(agree["p_values"]) == set(STATISTICS)
    assert agree["p_value"] >= 0.05, agree
    y, codes = _draw(X, 30, rng, reasons_j=3)  # successes at φ = 0.5, reasons at φ = −0.85
    j = 17  # where a joint fit lands between them
    disagree = predictive_check(y, X, P, j, reasons=R, codes=codes, phi=PHI, n_boot=499, seed=SEED)
    assert disagree["p_value"] < 0.05 and disagree["p_values"]["phi_tension"] < 0.05, disagree
    assert disagree["statistics"]["phi_tension"] > 0.5


def test_the_cells_are_ice_by_three_angle_bands_by_two_kp_bands(X):
    cells = check_cells(X)
    assert cells.min() >= 0 and cells.max() <= 11 and len(np.unique(cells)) == 12
    assert np.all((cells >= 6) == (X["ice"].to_numpy() > 0.5))


@pytest.mark.parametrize("kwargs, match", [
    ({"P": np.full((41, 10), 0.5)}, "one entry a trial"),
    ({"phi_hat_index": 41}, "phi_hat_index must index"),
    ({"reasons": np.full((41, N, 3), 1 / 3), "codes": np.zeros(10, int)}, "reasons must be"),
    ({"n_boot": 0}, "n_boot"),
])
def test_bad_input_is_refused_naming_what_is_expected(X, kwargs, match):
    args = {"P": _P(X), "phi_hat_index": 20, **kwargs}
    y = np.ones(N, bool)
    with pytest.raises(ValueError, match=match):
        predictive_check(y, X, args.pop("P"), args.pop("phi_hat_index"), **args)
