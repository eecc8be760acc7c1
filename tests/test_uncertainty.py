"""The emulators' own error: the low-rank basis, the marginal likelihood that integrates it, function draws."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, special, stats

from attainment_lite.discrepancy.evidence import hpd_interval
from attainment_lite.discrepancy.uncertainty import (ErrorBasis, blend, draw_outcomes, error_basis,
                                                     marginal_log_likelihood, predictive)

SEED = 20261218


def _case(n=40, seed=SEED):
    rng = np.random.default_rng(seed)
    mu = rng.normal(0.0, 1.5, n)
    x = np.linspace(0, 1, n)
    cov = 0.6 * np.exp(-0.5 * (x[:, None] - x[None, :]) ** 2 / 0.3 ** 2) + 1e-9 * np.eye(n)
    return mu, cov, rng


def test_without_shared_error_the_marginal_is_the_per_trial_predictive():
    mu, _, rng = _case()
    d = rng.uniform(0, 0.5, len(mu))
    y = rng.random(len(mu)) < 0.5
    got = marginal_log_likelihood(y, [ErrorBasis(mu, np.zeros((len(mu), 0)), d)])[0]
    p = special.ndtr(mu / np.sqrt(1 + d))
    assert got == pytest.approx(np.sum(np.where(y, np.log(p), np.log1p(-p))), rel=1e-10)


def test_one_shared_direction_matches_quadrature():
    """Rank one: the Laplace value against the exact one-dimensional integral (within 0.05 nats)."""
    mu, _, rng = _case(n=30)
    L = rng.normal(0, 0.7, (30, 1))
    y = rng.random(30) < special.ndtr(mu)

    def integrand(w):
        z = np.where(y, 1, -1) * (mu + L[:, 0] * w)
        return np.exp(special.log_ndtr(z).sum()) * stats.norm.pdf(w)

    exact = np.log(integrate.quad(integrand, -10, 10, limit=200)[0])
    got = marginal_log_likelihood(y, [ErrorBasis(mu, L, np.zeros(30))])[0]
    assert got == pytest.approx(exact, abs=0.05)


def test_models_integrated_together_give_what_each_gives_alone():
    """The batch's Newton steps stop per model (a converged model leaves the batch): each model's value
    is the one it has alone, whether it converges first or last, and padded ranks change nothing."""
    mu, cov, rng = _case()
    easy, hard = error_basis(mu, cov), error_basis(3 * mu, 4 * cov)
    lean = ErrorBasis(mu, error_basis(mu, cov).L[:, :1], np.diag(cov).copy())
    y = rng.random(len(mu)) < special.ndtr(mu)
    together = marginal_log_likelihood(y, [easy, hard, lean, easy])
    alone = [marginal_log_likelihood(y, [b])[0] for b in (easy, hard, lean, easy)]
    assert together == pytest.approx(alone, rel=1e-7)
    assert together[0] == together[3]


def test_shared_error_lowers_the_evidence_of_data_that_lean_on_it():
    """Outcomes all on one side of μ: trusting μ exactly overstates how well the model predicts them."""
    mu, cov, _ = _case()
    basis = error_basis(mu, cov)
    y = mu < 0  # every outcome against the emulator's point prediction
    exact = marginal_log_likelihood(y, [ErrorBasis(mu, np.zeros((len(mu), 0)), np.zeros(len(mu)))])[0]
    assert marginal_log_likelihood(y, [basis])[0] > exact  # the error model explains a shared shift


def test_the_basis_keeps_the_covariance_it_is_given():
    mu, cov, _ = _case()
    b = error_basis(mu, cov)
    approx = b.L @ b.L.T + np.diag(b.d)
    assert np.allclose(np.diag(approx), np.diag(cov))
    assert np.abs(approx - cov).max() < 0.02 * cov.max()
    scaled = error_basis(mu, cov, scale=4.0)
    assert np.allclose(scaled.L @ scaled.L.T + np.diag(scaled.d), 4 * approx)


def test_a_blend_interpolates_means_and_covariances_linearly():
    mu, cov, _ = _case()
    low, high = error_basis(mu, cov), error_basis(mu + 1.0, 2 * cov)
    mid = blend(low, high, 0.25)
    assert np.allclose(mid.mu, mu + 0.25)
    full = lambda b: b.L @ b.L.T + np.diag(b.d)  # noqa: E731
    assert np.allclose(full(mid), 0.75 * full(low) + 0.25 * full(high))


def test_function_draws_have_the_predictive_marginals():
    """Each trial's success rate over 20 000 draws against Φ(μ/√(1 + Var f)): a chi-square test at level 0.001."""
    mu, cov, rng = _case(n=12)
    b = error_basis(mu, cov)
    draws = draw_outcomes(b, 20_000, rng)
    p = predictive(b)
    chi2 = np.sum((draws.sum(0) - 20_000 * p) ** 2 / (20_000 * p * (1 - p)))
    assert stats.chi2.sf(chi2, df=len(p)) > 0.001


def test_function_draws_carry_the_shared_error():
    """Outcomes of one draw move together: their correlation across trials is positive where Σ is."""
    mu, cov, rng = _case(n=12)
    mu = np.zeros_like(mu)
    draws = draw_outcomes(error_basis(mu, cov * 5), 20_000, rng).astype(float)
    corr = np.corrcoef(draws.T)
    assert corr[0, 1] > 0.2
    independent = draw_outcomes(ErrorBasis(mu, np.zeros((12, 0)), np.diag(cov) * 5), 20_000, rng).astype(float)
    assert abs(np.corrcoef(independent.T)[0, 1]) < 0.05


def test_the_hpd_interval_keeps_the_end_of_the_prior_where_the_posterior_piles_up():
    phi = np.linspace(0, 1, 201)
    rising = 8.0 * phi  # log posterior grows to the prior's end
    lo, hi = hpd_interval(phi, rising, 0.9)
    assert hi == 1.0 and 0.6 < lo < 0.8
    peaked = -0.5 * ((phi - 0.5) / 0.05) ** 2
    lo, hi = hpd_interval(phi, peaked, 0.9)
    assert lo == pytest.approx(0.5 - 1.645 * 0.05, abs=0.01) and hi == pytest.approx(0.5 + 1.645 * 0.05, abs=0.01)


def test_the_hpd_interval_ends_inside_grid_cells_where_the_posterior_crosses_its_level():
    """On a coarse grid (a cell of a quarter σ) the 90 % interval is the normal's ±1.645 σ to 0.015 σ (a sixteenth of a
    cell), not rounded out to whole cells; a flat posterior gives the whole prior."""
    phi = np.linspace(-5, 5, 41)
    lo, hi = hpd_interval(phi, -0.5 * phi ** 2, 0.9)
    assert lo == pytest.approx(-1.645, abs=0.015) and hi == pytest.approx(1.645, abs=0.015)
    assert not np.isin([lo, hi], phi).any()
    assert hpd_interval(phi, np.zeros_like(phi), 0.9) == (-5.0, 5.0)
