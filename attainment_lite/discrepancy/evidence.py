"""Evidence for an explanation: the margins a name needs, the posterior over φ, and the fit after extension.

One definition for the single effects (:mod:`~attainment_lite.discrepancy.explain`) and the
pairs (:mod:`~attainment_lite.discrepancy.pairs`): a uniform prior over each effect's
range, integrated by the trapezoid rule on its fine grid; credible intervals widened to
the emulated values; the deviance test of the outcomes under the extended simulator.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from .likelihood import log_likelihood

__all__ = ["ALPHA", "STRONG_LOG_BF", "bayes_factor_text", "trapezoid_weights", "posterior", "widen_to_grid", "credible_interval",
           "goodness_of_fit"]

#: Level of the detection test and of the goodness-of-fit test after extension.
ALPHA = 0.05
#: log Bayes factor that counts as strong evidence (Kass & Raftery: a factor of 20, 2 ln BF ≥ 6).
STRONG_LOG_BF = float(np.log(20.0))


def bayes_factor_text(log_bf: float) -> str:
    """A Bayes factor from its log, in words a report can print (powers of ten past float range)."""
    if log_bf < 700:
        return f"{np.exp(log_bf):.3g}"
    return f"10^{log_bf / np.log(10):.0f}"


def trapezoid_weights(phi: np.ndarray) -> np.ndarray:
    """Weights of a uniform prior over [φ₀, φ_end] on the grid φ, by the trapezoid rule (they sum to 1)."""
    widths = np.diff(phi)
    weights = np.zeros_like(phi)
    weights[:-1] += widths / 2
    weights[1:] += widths / 2
    return weights / weights.sum()


def posterior(phi: np.ndarray, loglik: np.ndarray):
    """Log evidence (uniform prior on [φ₀, φ_end]) and the posterior CDF, by the trapezoid rule."""
    log_post = loglik + np.log(trapezoid_weights(phi))
    log_evidence = float(logsumexp(log_post))
    cdf = np.cumsum(np.exp(log_post - log_evidence))
    return log_evidence, cdf


def widen_to_grid(low: float, high: float, grid: np.ndarray) -> tuple[float, float]:
    """The credible interval widened outwards to the nearest emulated values of φ.

    Between emulated values p̂ is interpolated, and the posterior cannot resolve φ more
    finely than the interpolation is right: measured on hidden cases, the bare 90 %
    interval covered the truth in 0.80 of them (a payload of 32 kg once fell outside a
    bare 99 % interval of 35.8–40 kg, between the emulated 26 and 40 kg).
    """
    below, above = grid[grid <= low], grid[grid >= high]
    return (float(below.max()) if below.size else float(grid[0]),
            float(above.min()) if above.size else float(grid[-1]))


def credible_interval(phi: np.ndarray, cdf: np.ndarray, credible: float, grid: np.ndarray) -> tuple[float, float]:
    """The equal-tailed ``credible`` interval of a posterior CDF on φ, widened to the emulated values ``grid``."""
    return widen_to_grid(float(np.interp((1 - credible) / 2, cdf, phi)),
                         float(np.interp((1 + credible) / 2, cdf, phi)), grid)


def goodness_of_fit(y: np.ndarray, p: np.ndarray, *, n_boot: int = 2000, seed: int = 0) -> float:
    """p-value of outcomes y under probabilities p: the deviance test, its null by parametric bootstrap."""
    rng = np.random.default_rng(seed)
    boot = -2 * log_likelihood(rng.random((n_boot, len(y))) < p, p)
    return float((1 + np.sum(boot >= -2 * log_likelihood(y, p))) / (1 + n_boot))
