"""Detect: are measured outcomes consistent with the nominal simulator, and where are they not?

H0: each measured outcome y_i is a draw from the nominal simulator at its point x_i,
y_i ~ Bernoulli(p̂₀(x_i)), with p̂₀ the nominal emulator's posterior predictive
probability (which carries the GP's own uncertainty about the simulator). Two
statistics, each calibrated by a parametric bootstrap under H0:

- the *deviance* −2 Σ log p̂₀(y_i | x_i): large when outcomes surprise the simulator
  anywhere, whatever the cause, catalogued or not;
- the *catalogue likelihood ratio* max over effects of 2 [ℓ_e(φ̂_e) − ℓ₀]: large when
  some catalogued effect fits much better (more power against those causes).

The p-value is the smaller of the two bootstrap p-values, doubled (Bonferroni).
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
from .emulator import profile_matrices
from .likelihood import log_likelihood, profile_log_likelihoods

__all__ = ["DetectionResult", "detect", "discrepancy_cells"]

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
           profiles: dict | None = None) -> DetectionResult:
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

    Returns
    -------
    DetectionResult
        ``p_value``, ``deviance`` and ``deviance_p``, ``catalogue_lr`` and
        ``catalogue_lr_p``, ``n_trials`` and ``cells`` (a DataFrame).
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    p0 = emulators.nominal_p(X)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    rng = np.random.default_rng(seed)
    y_boot = rng.random((n_boot, len(y))) < p0  # outcomes drawn under H0

    def deviance(outcomes):
        return -2 * log_likelihood(outcomes, p0)

    def catalogue_lr(outcomes):
        l0 = log_likelihood(outcomes, p0)
        best = np.max([np.max(profile_log_likelihoods(outcomes, prof["p"]), axis=-1)
                       for prof in profiles.values()], axis=0)
        return 2 * (best - l0)

    observed = {"deviance": float(deviance(y)), "catalogue_lr": float(catalogue_lr(y))}
    boot = {"deviance": deviance(y_boot), "catalogue_lr": catalogue_lr(y_boot)}
    # (1 + #{T* >= T}) / (1 + B): a valid p-value with a finite bootstrap
    p = {k: float((1 + np.sum(boot[k] >= observed[k])) / (1 + n_boot)) for k in observed}
    return DetectionResult(
        p_value=min(1.0, 2 * min(p.values())),
        deviance=observed["deviance"], deviance_p=p["deviance"],
        catalogue_lr=observed["catalogue_lr"], catalogue_lr_p=p["catalogue_lr"],
        n_trials=int(len(y)), cells=discrepancy_cells(measured, p0),
    )
