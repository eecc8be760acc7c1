"""Bernoulli log-likelihoods of measured outcomes, for one model or a whole profile over φ.

Two kinds: *per trial* (p̂ taken as exact: :func:`log_likelihood`,
:func:`profile_log_likelihoods`) and *marginal* (the emulator's own error integrated:
:func:`marginal_profiles`, :func:`nominal_marginal`), which the evidence uses for
emulators that have an error model.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..space import AXES
from .emulator import NOMINAL, profile_matrices
from .uncertainty import marginal_log_likelihood

__all__ = ["log_likelihood", "profile_log_likelihoods", "likelihood_profiles", "marginal_profiles",
           "nominal_marginal", "marginal_evidence", "has_error_model", "MARGINAL_POINTS"]

#: φ values per effect at which the marginal likelihood is evaluated (beside the emulated ones).
MARGINAL_POINTS = 41


def log_likelihood(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Σ over the last axis of the Bernoulli log-likelihood of outcomes y under probabilities p."""
    return np.sum(np.where(y, np.log(p), np.log1p(-p)), axis=-1)


def profile_log_likelihoods(y: np.ndarray, P: np.ndarray) -> np.ndarray:
    """ℓ(φ_j) for every row of outcomes y (…, n) and every row of P (J, n): shape (…, J), by one product."""
    log_p, log_q = np.log(P), np.log1p(-P)
    return np.asarray(y, dtype=float) @ (log_p - log_q).T + log_q.sum(axis=1)


def marginal_profiles(y: np.ndarray, emulators, bases: dict) -> dict:
    """Per effect, (φ, ℓ(φ)) on a fine grid: ℓ the marginal log-likelihood, the emulator's error integrated."""
    out = {}
    for effect, grid in emulators.grids_.items():
        phi = np.union1d(np.linspace(grid[0], grid[-1], MARGINAL_POINTS), grid)
        out[effect] = (phi, marginal_log_likelihood(y, emulators.effect_bases(bases, effect, phi)))
    return out


def has_error_model(emulators) -> bool:
    """Whether the emulators know their own error (a joint posterior at any points)."""
    return hasattr(emulators, "bases")


def marginal_evidence(y: np.ndarray, emulators, bases: dict) -> dict:
    """``{"l0": the nominal marginal log-likelihood, "profiles": marginal_profiles(...)}``, computed once a diagnosis."""
    return {"l0": nominal_marginal(y, bases), "profiles": marginal_profiles(y, emulators, bases)}


def nominal_marginal(y: np.ndarray, bases: dict) -> float:
    """The nominal simulator's marginal log-likelihood of the outcomes, its emulator's error integrated."""
    return float(marginal_log_likelihood(y, [bases[(NOMINAL, None)]])[0])


def likelihood_profiles(measured, emulators):
    """Each effect's log-likelihood gain over the nominal simulator on its fine φ grid: a long table.

    Columns ``effect``, ``phi`` and ``loglik_gain`` (ℓ(φ) − ℓ₀, nats), for plotting and reading:
    the marginal likelihood (the emulator's error integrated) for emulators that have an
    error model, the per-trial one otherwise -- the likelihood the evidence uses.
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    rows = []
    if has_error_model(emulators):
        bases = emulators.bases(X)
        l0 = nominal_marginal(y, bases)
        profiles = {e: (phi, ll - l0) for e, (phi, ll) in marginal_profiles(y, emulators, bases).items()}
    else:
        l0 = float(log_likelihood(y, emulators.nominal_p(X)))
        profiles = {e: (prof["phi"], profile_log_likelihoods(y, prof["p"]) - l0)
                    for e, prof in profile_matrices(X, emulators).items()}
    for effect, (phis, gains) in profiles.items():
        rows += [{"effect": effect, "phi": float(phi), "loglik_gain": float(g)} for phi, g in zip(phis, gains)]
    return pd.DataFrame(rows)
