"""Evidence for an explanation: the margins a name needs, the posterior over φ, and the fit after extension.

One definition for the single effects (:mod:`~attainment_lite.discrepancy.explain`) and the
pairs (:mod:`~attainment_lite.discrepancy.pairs`): a uniform prior over each effect's
range, integrated by the trapezoid rule on its fine grid; credible intervals widened to
the emulated values; the deviance test of the outcomes under the extended simulator.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.special import logsumexp

from .likelihood import log_likelihood
from .uncertainty import draw_outcomes

__all__ = ["ALPHA", "STRONG_LOG_BF", "BF_PRINT_CAP_LOG10", "bayes_factor_text", "trapezoid_weights", "posterior",
           "mixture_log_density", "widen_to_grid", "credible_interval", "hpd_interval", "goodness_of_fit"]

#: Level of the detection test and of the goodness-of-fit test after extension.
ALPHA = 0.05
#: log Bayes factor that counts as strong evidence (Kass & Raftery: a factor of 20, 2 ln BF ≥ 6).
STRONG_LOG_BF = float(np.log(20.0))


#: The largest Bayes factor a report prints as a number. The evidence integrates the
#: emulators' own error, whose scale is calibrated on about 2400 held-out nominal trials
#: (a few nats of marginal likelihood tell the scales apart); a factor beyond 10^4
#: rests on the tails of that error model, which no held-out check resolves.
BF_PRINT_CAP_LOG10 = 4


def bayes_factor_text(log_bf: float) -> str:
    """A Bayes factor from its log, as a report prints it: a number up to 10^4, "more than 10^4" beyond."""
    if log_bf / np.log(10) > BF_PRINT_CAP_LOG10:
        return f"more than 10^{BF_PRINT_CAP_LOG10}"
    value = np.exp(log_bf)
    return f"{value:.3g}" if value >= 0.01 else f"{value:.1e}"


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


def mixture_log_density(phi: np.ndarray, logliks, weights) -> np.ndarray:
    """Log density on the grid φ of the mixture Σ_k w_k p_k(φ | data) of the posteriors of ``logliks``.

    Each posterior is normalised on the grid (uniform prior, trapezoid rule) before it is
    weighted, so ``weights`` are the probabilities of the models, not of their likelihoods:
    a mixture of "the reason model is right" and "it says nothing about φ" keeps the
    tails of the second whatever the first's sharpness.
    """
    weights = np.asarray(weights, float)
    if weights.ndim != 1 or len(weights) != len(logliks) or np.any(weights < 0) or not np.isclose(weights.sum(), 1):
        raise ValueError(f"weights: expected {len(logliks)} probabilities that sum to 1, got {weights.tolist()}")
    terms = [np.log(w) + np.asarray(ll, float) - posterior(phi, ll)[0] for w, ll in zip(weights, logliks) if w > 0]
    return logsumexp(np.vstack(terms), axis=0)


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


def hpd_interval(phi: np.ndarray, loglik: np.ndarray, credible: float) -> tuple[float, float]:
    """The highest-posterior-density ``credible`` interval of φ (uniform prior on the grid's range).

    The posterior's density is taken linear between the fine grid's points, as the
    trapezoid rule of the evidence takes it; the level c is found at which the set
    {density > c} holds ``credible`` of the mass, and the set is reported as its hull (one
    interval: the profile is unimodal in the cases that matter, and a hull never reports
    less than the set). Its ends fall inside grid cells: until 2026-12-24 whole cells
    were kept, which widened the 90 % interval by about one cell and its coverage with it.
    """
    phi = np.asarray(phi, float)
    d = np.exp(np.asarray(loglik, float) - np.max(loglik))
    a, b, w = d[:-1], d[1:], np.diff(phi)
    low_end, high_end = np.minimum(a, b), np.maximum(a, b)
    cell = 0.5 * (a + b) * w  # each cell's trapezoid mass
    total = float(cell.sum())

    def share_above(c: float) -> float:
        whole = low_end >= c
        part = ~whole & (high_end > c)
        frac = np.divide(high_end - c, high_end - low_end, out=np.zeros_like(w), where=part)
        mass = np.where(whole, cell, 0.0) + np.where(part, frac * w * 0.5 * (high_end + c), 0.0)
        return float(mass.sum()) / total

    top = 1.0 - 1e-12  # just below the density's maximum (1 after scaling)
    if share_above(top) >= credible:  # flat at its top: the whole plateau
        c = top
    else:
        c = brentq(lambda level: share_above(level) - credible, 0.0, top, xtol=1e-12)
    cells = np.flatnonzero(high_end > c)
    first, last = cells[0], cells[-1]

    def crossing(k: int) -> float:
        return float(phi[k] + w[k] * (c - a[k]) / (b[k] - a[k]))

    low = float(phi[first]) if a[first] >= c else crossing(first)
    high = float(phi[last + 1]) if b[last] >= c else crossing(last)
    return low, high


def goodness_of_fit(y: np.ndarray, p: np.ndarray, *, n_boot: int = 2000, seed: int = 0, basis=None) -> float:
    """p-value of outcomes y under probabilities p: the deviance test, its null by parametric bootstrap.

    With ``basis`` (the model's latent posterior at the trials), the null's outcomes come
    from function draws, so the emulator's own error is part of the null.
    """
    rng = np.random.default_rng(seed)
    null = draw_outcomes(basis, n_boot, rng) if basis is not None else rng.random((n_boot, len(y))) < p
    boot = -2 * log_likelihood(null, p)
    return float((1 + np.sum(boot >= -2 * log_likelihood(y, p))) / (1 + n_boot))
