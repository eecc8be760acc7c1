"""The explicit "other" explanation: nominal plus a free-form δ(x), on a synthetic nominal model.

The nominal latent is known exactly (no emulator error), so the evidence of δ is its own:
on data drawn from the nominal model it pays its Occam factor (negative log Bayes factor),
on data with a bump that no shift of the whole model makes it wins clearly.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from attainment_lite.discrepancy.other import AMPLITUDES, LENGTHSCALES, delta_basis, other_log_evidence
from attainment_lite.discrepancy.uncertainty import ErrorBasis, marginal_log_likelihood
from attainment_lite.runs.designs import sobol_design
from attainment_lite.space import AXES

SEED = 41


@pytest.fixture(scope="module")
def X():
    return sobol_design(200, seed=SEED)[list(AXES)]


def _nominal(X):
    mu = 2.0 - 0.12 * X["angle_deg"].to_numpy(float)  # p from 0.98 on a flat ramp to 0.02 at 34°
    return ErrorBasis(mu, np.zeros((len(X), 0)), np.zeros(len(X)))


def _log_bf(y, X):
    nominal = _nominal(X)
    return other_log_evidence(y, X, nominal) - float(marginal_log_likelihood(y, [nominal])[0])


def test_on_nominal_data_the_free_form_discrepancy_pays_its_occam_factor(X):
    rng = np.random.default_rng(SEED)
    p = norm.cdf(_nominal(X).mu)
    bfs = [_log_bf(rng.random(len(X)) < p, X) for _ in range(8)]
    assert np.mean(bfs) < 0 and max(bfs) < np.log(20), bfs


def test_a_bump_no_shift_of_the_model_makes_is_explained_by_it(X):
    rng = np.random.default_rng(SEED + 1)
    mu = _nominal(X).mu
    bump = (X["ice"].to_numpy() > 0.5) & (X["kp"].to_numpy() < 0.8)
    y = rng.random(len(X)) < norm.cdf(mu - 2.5 * bump)
    assert _log_bf(y, X) > np.log(20) * 2


def test_the_prior_of_delta_has_the_stated_scale_and_refuses_bad_hyperparameters(X):
    b = delta_basis(X, 2.0, 0.5)
    var = np.einsum("ij,ij->i", b.L, b.L) + b.d
    np.testing.assert_allclose(var, 4.0, rtol=1e-6)
    assert np.all(b.mu == 0)
    assert len(AMPLITUDES) * len(LENGTHSCALES) == 6
    for bad in [(0.0, 0.5), (1.0, -1.0), (np.nan, 0.5)]:
        with pytest.raises(ValueError, match="amplitude and lengthscale must be positive"):
            delta_basis(X, *bad)
