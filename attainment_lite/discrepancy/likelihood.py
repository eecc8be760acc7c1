"""Bernoulli log-likelihoods of measured outcomes, for one model or a whole profile over φ."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..space import AXES
from .emulator import profile_matrices

__all__ = ["log_likelihood", "profile_log_likelihoods", "likelihood_profiles"]


def log_likelihood(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Σ over the last axis of the Bernoulli log-likelihood of outcomes y under probabilities p."""
    return np.sum(np.where(y, np.log(p), np.log1p(-p)), axis=-1)


def profile_log_likelihoods(y: np.ndarray, P: np.ndarray) -> np.ndarray:
    """ℓ(φ_j) for every row of outcomes y (…, n) and every row of P (J, n): shape (…, J), by one product."""
    log_p, log_q = np.log(P), np.log1p(-P)
    return np.asarray(y, dtype=float) @ (log_p - log_q).T + log_q.sum(axis=1)


def likelihood_profiles(measured, emulators):
    """Each effect's log-likelihood gain over the nominal simulator on its fine φ grid: a long table.

    Columns ``effect``, ``phi`` and ``loglik_gain`` (ℓ(φ) − ℓ₀, nats), for plotting and reading.
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    l0 = float(log_likelihood(y, emulators.nominal_p(X)))
    rows = []
    for effect, prof in profile_matrices(X, emulators).items():
        gains = profile_log_likelihoods(y, prof["p"]) - l0
        rows += [{"effect": effect, "phi": float(phi), "loglik_gain": float(g)} for phi, g in zip(prof["phi"], gains)]
    return pd.DataFrame(rows)
