"""The Fisher information about φ and its Cramér–Rao width, on the analytic stand-in emulators."""

import numpy as np
import pytest
from scipy import special

from analytic_emulators import AnalyticEmulators, true_logit
from attainment_lite.discrepancy.information import cramer_rao_width, fisher_information
from attainment_lite.runs.designs import sobol_design
from attainment_lite.space import AXES


class _ReasonsOfPhi:
    """Two failure reasons whose split is expit(φ) everywhere: each failure carries exact information."""

    def profile(self, X, effect, phis):
        q = special.expit(np.asarray(phis, float))[:, None, None] * np.ones((1, len(X), 1))
        return np.concatenate([q, 1 - q], axis=2)


X = sobol_design(256, seed=3)[list(AXES)]


def test_the_success_information_is_the_logistic_models_own():
    # slip lowers the logit by φ on ice: dp/dφ = -p(1-p) there, so I = Σ_ice p(1-p)
    p = special.expit(true_logit(X, {"slip": 0.5}))
    expected = float(np.sum((p * (1 - p))[X["ice"].to_numpy() == 1]))
    info = fisher_information(X, AnalyticEmulators(), "slip", 0.5)
    assert info["success"] == pytest.approx(expected, rel=1e-4)
    assert info["reasons"] == 0.0


def test_the_reasons_add_their_information_on_the_failures():
    p = special.expit(true_logit(X, {"slip": 0.5}))
    q = special.expit(0.5)
    info = fisher_information(X, AnalyticEmulators(), "slip", 0.5, reasons=_ReasonsOfPhi())
    assert info["reasons"] == pytest.approx(float(np.sum(1 - p)) * q * (1 - q), rel=1e-4)


def test_the_cramer_rao_width_is_the_spread_of_the_maximum_likelihood_estimate():
    # 400 data sets at φ = 0.5: the 90 % width of the estimate's spread is 2·1.645/√I, within 15 %
    em, rng = AnalyticEmulators(), np.random.default_rng(0)
    phis = np.linspace(-3, 3, 601)
    P = em.p_matrix(X, "slip", phis)
    y = rng.random((400, len(X))) < em.p_matrix(X, "slip", [0.5])[0]
    loglik = y @ np.log(P).T + (~y) @ np.log(1 - P).T
    estimates = phis[np.argmax(loglik, axis=1)]
    width = cramer_rao_width(fisher_information(X, em, "slip", 0.5)["success"])
    assert 2 * 1.6449 * estimates.std() == pytest.approx(width, rel=0.15)


def test_the_width_at_known_information():
    assert cramer_rao_width(4.0) == pytest.approx(1.6449, rel=1e-4)
    assert cramer_rao_width(4.0, credible=0.95) == pytest.approx(1.96, rel=1e-3)
    assert cramer_rao_width(0.0) == float("inf")


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="effect must be one of"):
        fisher_information(X, AnalyticEmulators(), "friction", 0.0)
    with pytest.raises(ValueError, match="phi"):
        fisher_information(X, AnalyticEmulators(), "slip", 9.0)
    with pytest.raises(ValueError, match="information"):
        cramer_rao_width(-1.0)
    with pytest.raises(ValueError, match="credible"):
        cramer_rao_width(1.0, credible=1.5)
