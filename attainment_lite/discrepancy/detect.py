"""Detect: are measured outcomes consistent with the nominal simulator, and where are they not?

H0: each measured outcome y_i is a draw from the nominal simulator at its point x_i.
The simulator is known only through its emulator, a GP whose error is shared between
nearby points, so the null replicates are drawn as the emulator's posterior says the
simulator could be: a latent function drawn from its joint posterior at the measured
points (:func:`~attainment_lite.discrepancy.uncertainty.draw_outcomes`), then Bernoulli
outcomes. Drawing each outcome from the point prediction p̂₀ instead makes the test
exact for the emulator, not for the simulator: its error then reads as a discrepancy
whose evidence grows with every trial (a nominal robot called wrong in 69 % of sets of
600 committed trials). Emulators without a posterior (exact, analytic ones) keep the
point-prediction null. Two legs:

- the *deviance* −2 Σ log p̂₀(y_i | x_i), p̂₀ the draws' own marginals: large when outcomes
  surprise the simulator anywhere, whatever the cause, catalogued or not; its p-value
  by the parametric bootstrap above;
- the *catalogue*: with an error model, the largest Bayes factor of a catalogued effect
  over the nominal simulator, both marginal likelihoods integrating the emulator's
  error. Under H0 a Bayes factor is an e-value (its expectation is 1), so by Markov's
  inequality P(BF_e ≥ b) ≤ 1/b, and over the K effects p = min(1, K / max_e BF_e) is a
  valid p-value without any bootstrap (Shafer, Vovk et al., "Test martingales, Bayes
  factors and p-values", 2011). Without an error model: the likelihood ratio
  max_e 2 [ℓ_e(φ̂_e) − ℓ₀], by the bootstrap.

The p-value is the smaller of the two legs' p-values, doubled (Bonferroni).
*Where*: per cell of ice × angle × Kp, the measured and the simulated success
rates, with a Wilson interval for the measured one and a two-sided exact test of
the cell's successes against the Poisson-binomial of p̂₀ (normal approximation).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..metrics import wilson_interval
from ..space import AXES
from ..validation import check_positive_int
from .emulator import NOMINAL, profile_matrices
from .evidence import ALPHA, posterior
from .likelihood import has_error_model, log_likelihood, marginal_evidence, profile_log_likelihoods
from .uncertainty import draw_outcomes, predictive

__all__ = ["DetectionResult", "detect", "discrepancy_cells", "min_n_boot", "check_n_boot"]


def min_n_boot(alpha: float = ALPHA) -> int:
    """The fewest bootstrap replicates whose smallest p-value, 2 / (n_boot + 1), lies below ``alpha``.

    The test's p-value is twice the smaller of two bootstrap p-values, each at least
    1 / (n_boot + 1); with fewer replicates no data could ever be called a discrepancy.
    """
    return int(np.floor(2.0 / alpha))


def check_n_boot(n_boot, name: str = "n_boot") -> int:
    """``n_boot`` as a count that can reach the test's level :data:`ALPHA`; returned as ``int``."""
    need = min_n_boot()
    return check_positive_int(n_boot, name, minimum=need,
                              why=f"with fewer the smallest p-value, 2/({name} + 1), cannot fall below α = {ALPHA:g}")

#: Cells of the 'where' table: angle and Kp bins (edges), within each ice state.
ANGLE_EDGES = (0.0, 10.0, 20.0, 30.0)
KP_EDGES = (0.0, 0.3, 1.0, 2.0)


class DetectionResult(dict):
    """The test's outcome: ``p_value``, each statistic with its own p-value, the cells table.

    A dict (so it serialises as JSON) with attribute access for reading.
    """

    __getattr__ = dict.__getitem__


def discrepancy_cells(measured: pd.DataFrame, p0: np.ndarray) -> pd.DataFrame:
    """Measured against simulated success per cell of ice × angle × Kp, with intervals and p-values."""
    y = measured["success"].to_numpy(bool)
    angle_bin = np.digitize(measured["angle_deg"].to_numpy(float), ANGLE_EDGES[1:-1])
    kp_bin = np.digitize(measured["kp"].to_numpy(float), KP_EDGES[1:-1])
    rows = []
    for ice in (0, 1):
        for a in range(len(ANGLE_EDGES) - 1):
            for k in range(len(KP_EDGES) - 1):
                inside = (measured["ice"].to_numpy() == ice) & (angle_bin == a) & (kp_bin == k)
                n = int(inside.sum())
                if n == 0:
                    continue
                successes, expected = int(y[inside].sum()), float(p0[inside].sum())
                var = float((p0[inside] * (1 - p0[inside])).sum())
                z = (successes - expected) / np.sqrt(var + 0.25)  # +1/4: continuity, and no zero variance
                lo, hi = wilson_interval(np.array([successes]), np.array([n]))
                rows.append({"ice": ice, "angle_deg": f"{ANGLE_EDGES[a]:g}–{ANGLE_EDGES[a + 1]:g}",
                             "kp": f"{KP_EDGES[k]:g}–{KP_EDGES[k + 1]:g}", "n": n,
                             "measured_rate": successes / n, "measured_low": float(lo[0]),
                             "measured_high": float(hi[0]), "simulated_rate": expected / n,
                             "p_value": float(2 * stats.norm.sf(abs(z)))})
    return pd.DataFrame(rows)


def detect(measured: pd.DataFrame, emulators, *, n_boot: int = 2000, seed: int = 0,
           profiles: dict | None = None, bases: dict | None = None, marginal: dict | None = None) -> DetectionResult:
    """Test H0 "the measured outcomes come from the nominal simulator" (see the module docstring).

    Parameters
    ----------
    measured : pandas.DataFrame
        A checked measured table (:func:`attainment_lite.runs.measured.validate_measured`).
    emulators : EffectEmulators
        Fitted emulators (:func:`attainment_lite.discrepancy.emulator.load_emulators`).
    n_boot : int
        Bootstrap replicates of each statistic under H0.
    seed : int
        Seed of the bootstrap.
    profiles : dict, optional
        The effects' p̂ matrices from :func:`attainment_lite.discrepancy.emulator.profile_matrices`,
        reused when the caller has them.
    bases : dict, optional
        The models' latent posteriors at the measured points
        (:meth:`~attainment_lite.discrepancy.emulator.EffectEmulators.bases`), reused when
        the caller has them; for emulators that have them, computed otherwise.
    marginal : dict, optional
        ``{"l0": nominal marginal log-likelihood, "profiles": {effect: (φ, ℓ(φ))}}``, the
        marginal profiles of :func:`~attainment_lite.discrepancy.likelihood.marginal_profiles`,
        reused when the caller has them.

    Returns
    -------
    DetectionResult
        ``p_value``, ``deviance`` and ``deviance_p``, ``catalogue_lr`` and
        ``catalogue_lr_p`` (with an error model: the largest log Bayes factor and its
        e-value p-value; ``catalogue_test`` says which), ``n_trials`` and ``cells`` (a DataFrame).
    """
    n_boot = check_n_boot(n_boot)
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    p0 = emulators.nominal_p(X)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    rng = np.random.default_rng(seed)
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X, effects=())
    if bases is not None:  # outcomes drawn under H0, the emulator's own error included
        y_boot = draw_outcomes(bases[(NOMINAL, None)], n_boot, rng)
        p0 = predictive(bases[(NOMINAL, None)])  # the draws' own marginals (κ included)
    else:
        y_boot = rng.random((n_boot, len(y))) < p0

    def deviance(outcomes):
        return -2 * log_likelihood(outcomes, p0)

    p_point = emulators.nominal_p(X)  # the profiles' own nominal point (φ at its nominal value)

    def catalogue_lr(outcomes):
        l0 = log_likelihood(outcomes, p_point)
        best = np.max([np.max(profile_log_likelihoods(outcomes, prof["p"]), axis=-1)
                       for prof in profiles.values()], axis=0)
        return 2 * (best - l0)

    observed = {"deviance": float(deviance(y))}
    boot = {"deviance": deviance(y_boot)}
    if bases is None:
        observed["catalogue_lr"] = float(catalogue_lr(y))
        boot["catalogue_lr"] = catalogue_lr(y_boot)
    # (1 + #{T* >= T}) / (1 + B): a valid p-value with a finite bootstrap
    p = {k: float((1 + np.sum(boot[k] >= observed[k])) / (1 + n_boot)) for k in observed}
    test = "likelihood_ratio_bootstrap"
    if bases is not None:
        if marginal is None:
            marginal = marginal_evidence(y, emulators, bases)
        log_bf = max(posterior(phi, loglik)[0] - marginal["l0"] for phi, loglik in marginal["profiles"].values())
        observed["catalogue_lr"] = float(log_bf)
        p["catalogue_lr"] = float(min(1.0, len(marginal["profiles"]) * np.exp(-log_bf)))
        test = "bayes_factor_bound"
    return DetectionResult(
        p_value=min(1.0, 2 * min(p.values())),
        deviance=observed["deviance"], deviance_p=p["deviance"],
        catalogue_lr=observed["catalogue_lr"], catalogue_lr_p=p["catalogue_lr"], catalogue_test=test,
        n_trials=int(len(y)), cells=discrepancy_cells(measured, p0),
    )
