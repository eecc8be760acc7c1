"""Scores of success probabilities against outcomes, shared by every model in the book.

As :mod:`sklearn.metrics` stands apart from its estimators: the performance model,
the learned-feature comparison, the benchmarks and the chapters all score with these
functions, so that "log-loss" means the same number everywhere. Outcomes are
True/False or 0/1 (success); probabilities are of success.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .validation import check_positive_int, check_probability, check_seed

__all__ = ["check_outcomes", "trial_log_losses", "log_loss", "wilson_interval", "brier_score", "log_loss_difference", "reliability_table",
           "expected_calibration_error"]

_P_CLIP = 1e-12  # probabilities are clipped this far from 0 and 1 in log-loss


def check_outcomes(y, n: int) -> np.ndarray:
    """Outcomes y as a bool array of length ``n`` (True = success), or raise naming the problem.

    Accepts booleans or exact 0/1 numbers; 0.7, "yes" or NaN are refused with the row.
    """
    arr = np.asarray(y)
    if arr.ndim != 1:
        arr = arr.reshape(-1) if arr.ndim == 2 and 1 in arr.shape else arr
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ValueError(f"y must be a 1-d array of {n} outcomes (one per row of X); got shape {np.shape(y)}")
    if arr.dtype == bool:
        return arr
    try:
        num = arr.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"y must be boolean or 0/1; got values of dtype {arr.dtype}") from None
    if not np.isfinite(num).all():
        pos = int(np.argmax(~np.isfinite(num)))
        raise ValueError(f"y must be boolean or 0/1 and finite; row {pos} has {float(num[pos])!r} (NaN or inf)")
    ok = (num == 0) | (num == 1)
    if not ok.all():
        pos = int(np.argmin(ok))
        value = arr[pos].item() if isinstance(arr[pos], np.generic) else arr[pos]
        raise ValueError(f"y must be boolean or 0/1; row {pos} has {value!r}")
    return num == 1


def _yp(y, p):
    ya = check_outcomes(y, len(np.asarray(p).reshape(-1))).astype(float)
    pa = np.asarray(p, dtype=float).reshape(-1)
    if not np.isfinite(pa).all() or (pa < 0).any() or (pa > 1).any():
        raise ValueError("p must hold probabilities in [0, 1]")
    return ya, pa


def trial_log_losses(ya: np.ndarray, pa: np.ndarray) -> np.ndarray:
    """Each trial's negative log-likelihood (nats), p clipped :data:`_P_CLIP` from 0 and 1."""
    pa = np.clip(pa, _P_CLIP, 1 - _P_CLIP)
    return -(ya * np.log(pa) + (1 - ya) * np.log1p(-pa))


def wilson_interval(k, n, z: float = 1.96):
    """Wilson score interval (low, high) of a success rate k / n, elementwise; NaN where n = 0.

    Unlike the normal approximation it stays inside [0, 1] and is honest at 0/n and n/n
    (3 successes of 3 give (0.44, 1.0) at 95 %).
    """
    k, n = np.asarray(k, float), np.asarray(n, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)  # rounding can leave ±1e-17


def log_loss(y, p) -> float:
    """Mean negative log-likelihood (nats) of outcomes y under success probabilities p."""
    return float(np.mean(trial_log_losses(*_yp(y, p))))


def brier_score(y, p) -> float:
    """Mean squared difference between outcome (0/1) and success probability."""
    ya, pa = _yp(y, p)
    return float(np.mean((pa - ya) ** 2))


def log_loss_difference(y, p_reference, p_model, *, n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> dict:
    """How much lower the model's log-loss is than the reference's, with a paired bootstrap interval.

    Returns ``difference`` (reference − model, nats per trial: > 0, the model predicts
    better), ``low`` and ``high`` (the percentile interval at ``level``, resampling trials
    with both models' losses kept together) and ``n`` (trials).
    """
    check_positive_int(n_boot, "n_boot")
    level = check_probability(level, "level")
    ya, pr = _yp(y, p_reference)
    _, pm = _yp(y, p_model)
    diff = trial_log_losses(ya, pr) - trial_log_losses(ya, pm)
    idx = np.random.default_rng(check_seed(seed)).integers(0, len(diff), size=(n_boot, len(diff)))
    boot = diff[idx].mean(axis=1)
    tail = (1 - level) / 2
    return {"difference": float(diff.mean()), "low": float(np.quantile(boot, tail)),
            "high": float(np.quantile(boot, 1 - tail)), "n": int(len(diff))}


def reliability_table(y, p, n_bins: int = 10):
    """Equal-width bins of p: mean predicted probability, observed success rate and count per bin."""
    ya, pa = _yp(y, p)
    n_bins = check_positive_int(n_bins, "n_bins")
    idx = np.minimum((pa * n_bins).astype(int), n_bins - 1)
    count = np.bincount(idx, minlength=n_bins)
    with np.errstate(invalid="ignore"):
        mean_p = np.bincount(idx, weights=pa, minlength=n_bins) / count
        rate = np.bincount(idx, weights=ya, minlength=n_bins) / count
    edges = np.linspace(0, 1, n_bins + 1)
    return pd.DataFrame({"bin": np.arange(n_bins), "low": edges[:-1], "high": edges[1:],
                         "mean_predicted": mean_p, "observed_rate": rate, "count": count})


def expected_calibration_error(y, p, n_bins: int = 10) -> float:
    """Σ_bins (count / n) · |observed rate - mean predicted|, over equal-width bins of p."""
    table = reliability_table(y, p, n_bins)
    used = table["count"] > 0
    w = table.loc[used, "count"] / table["count"].sum()
    return float((w * (table.loc[used, "observed_rate"] - table.loc[used, "mean_predicted"]).abs()).sum())
