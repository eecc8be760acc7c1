"""Model criticism of the best candidate: a predictive check with φ refitted in every replicate.

A name is a claim that the simulator extended by one effect reproduces the measured
trials. The check asks whether data drawn from that extended simulator look like the
measured data on statistics aimed at where a wrong candidate would show:

- ``success_deviance``: the outcomes' deviance;
- ``success_cells``: Pearson's X² of the successes counted in cells of X (ice, three
  bands of ramp angle, two of Kp) -- a candidate that moves the boundary in the wrong
  place is wrong in some cells and right on average;
- ``reason_deviance`` and ``reason_counts`` (when the trials carry their failure
  reasons): the reasons' deviance and Pearson's X² of their counts -- a stall where the
  candidate slides back;
- ``phi_tension`` (with reasons): how far apart φ fitted to the successes alone and φ
  fitted to the reasons alone lie -- one catalogued effect moves both by one φ, a cause
  outside the catalogue that mimics it in success need not.

Each replicate draws the outcomes from the candidate at φ̂ (a function from the
emulator's posterior, then Bernoulli outcomes, then a reason for each failure),
*refits* φ on the replicate as the diagnosis fitted it on the data, and computes the
statistics at the replicate's own φ̂ -- so the fit's own flexibility is in the null
(a check at a fixed φ̂ is conservative: the data were used to choose φ̂, the replicates
not). The refit maximises the per-trial likelihood of success and reasons over the
effect's fine φ grid. The p-values combine by their minimum, calibrated on the same
replicates (the share of replicates whose smallest p-value is as small: Westfall and
Young's single-step min-p), which keeps the level without Bonferroni's penalty for
statistics that move together.
"""

from __future__ import annotations

import numpy as np

from ..space import AXES, DESIGN_SPACE
from ..validation import check_positive_int, check_seed
from .likelihood import log_likelihood, profile_log_likelihoods
from .uncertainty import ErrorBasis, draw_outcomes

__all__ = ["STATISTICS", "check_cells", "predictive_check"]

#: The check's statistics, in the order of its p-values.
STATISTICS = ("success_deviance", "success_cells", "reason_deviance", "reason_counts", "phi_tension")
_ANGLE_BANDS = 3
_KP_BANDS = 2
_CHUNK = 250  # replicates refitted at once (memory: chunk × grid × trials)


def check_cells(X) -> np.ndarray:
    """Each trial's cell of X for the cell statistic: ice × three bands of angle × two of Kp (12 cells)."""
    def band(axis, k):
        low, high = DESIGN_SPACE[axis]
        return np.clip(((np.asarray(X[axis], float) - low) / (high - low) * k).astype(int), 0, k - 1)

    return (np.asarray(X["ice"], float) > 0.5).astype(int) * _ANGLE_BANDS * _KP_BANDS \
        + band("angle_deg", _ANGLE_BANDS) * _KP_BANDS + band("kp", _KP_BANDS)


def _cells_x2(y: np.ndarray, p: np.ndarray, cells: np.ndarray, n_cells: int) -> np.ndarray:
    """Pearson's X² of successes per cell, rows of y (B, n) against rows of p (B, n)."""
    onehot = np.eye(n_cells)[cells]                                  # (n, C)
    observed, expected = y @ onehot, p @ onehot
    variance = (p * (1 - p)) @ onehot
    keep = variance > 1e-9
    return np.where(keep, (observed - expected) ** 2 / np.where(keep, variance, 1.0), 0.0).sum(axis=-1)


def _reason_stats(codes: np.ndarray, logR: np.ndarray, R: np.ndarray):
    """Reason deviance and counts' X² for rows of codes (B, n; −1 = success) under rows of R (B, n, K)."""
    fail = codes >= 0
    safe = np.where(fail, codes, 0)
    picked = np.take_along_axis(logR, safe[..., None], axis=-1)[..., 0]
    deviance = -2 * np.where(fail, picked, 0.0).sum(axis=-1)
    K = R.shape[-1]
    counts = (fail[..., None] & (safe[..., None] == np.arange(K))).sum(axis=-2)
    expected = (R * fail[..., None]).sum(axis=-2)
    # a reason expected less than once (a flip where flips are rare) would, drawn once, dominate X²
    # and fatten the null's tail until nothing is rejected: such cells are divided by 1, not by E
    # (set after seeing the bench's heavier-rotor cases, as was the min-p combination below)
    x2 = ((counts - expected) ** 2 / np.maximum(expected, 1.0)).sum(axis=-1)
    return deviance, x2


def predictive_check(y, X, P, phi_hat_index: int, basis: ErrorBasis | None = None, *, reasons=None,
                     codes=None, phi=None, n_boot: int = 2000, seed: int = 0) -> dict:
    """The check of one candidate at its fitted φ, with φ refitted in every replicate.

    Parameters
    ----------
    y : array (n,) of bool
        The measured outcomes.
    X : DataFrame
        The measured points (columns :data:`~attainment_lite.space.AXES`).
    P : array (J, n)
        The candidate's p̂(x_i | φ_j) on its fine φ grid (the refit's search space).
    phi_hat_index : int
        The grid index of φ̂, where the replicates are drawn.
    basis : ErrorBasis, optional
        The candidate's latent posterior at the trials at φ̂: the replicates' outcomes then
        come from function draws (the emulator's error in the null); Bernoulli draws of
        ``P[phi_hat_index]`` otherwise.
    reasons : array (J, n, K), optional
        P(reason | failure, x_i, φ_j) on the same grid; with ``codes`` (each trial's reason
        index, −1 for a success) the reasons are drawn, refitted and checked too.
    phi : array (J,), optional
        The grid's φ values, for the tension statistic (grid indices without it).

    Returns
    -------
    dict
        ``statistics`` (name → observed value), ``p_values`` (name → p), ``p_value`` (the min-p
        combination over the statistics computed), ``phi_index`` (the data's own refit on the grid),
        ``n_boot``.
    """
    n_boot, seed = check_positive_int(n_boot, "n_boot"), check_seed(seed)
    y = np.asarray(y, bool)
    P = np.clip(np.asarray(P, float), 1e-9, 1 - 1e-9)
    J, n = P.shape
    if len(y) != n or len(X) != n:
        raise ValueError(f"predictive_check: y ({len(y)}), X ({len(X)}) and P ({n} columns) must have one entry a trial")
    if not 0 <= phi_hat_index < J:
        raise ValueError(f"phi_hat_index must index the {J} grid values; got {phi_hat_index!r}")
    with_reasons = reasons is not None and codes is not None
    cells = check_cells(X[list(AXES)])
    n_cells = 2 * _ANGLE_BANDS * _KP_BANDS
    rng = np.random.default_rng(seed)
    if with_reasons:
        R = np.asarray(reasons, float)
        logR = np.log(R)
        codes = np.asarray(codes, int)
        if R.shape[:2] != (J, n) or codes.shape != (n,):
            raise ValueError(f"predictive_check: reasons must be (J, n, K) = ({J}, {n}, K) and codes (n,)")

    phi_grid = np.arange(J, dtype=float) if phi is None else np.asarray(phi, float)

    def refit(ys, cs):
        """Each replicate's φ index (success and reasons together), and φ by success alone and by reasons alone."""
        ll = profile_log_likelihoods(ys, P)                                # (B, J)
        if not with_reasons:
            return np.argmax(ll, axis=1), None
        fail = cs >= 0
        safe = np.where(fail, cs, 0)
        # (B, J, n): log P(reason of trial i in replicate b | φ_j)
        picked = np.take_along_axis(logR[None], np.broadcast_to(safe[:, None, :, None], (len(cs), J, n, 1)),
                                    axis=-1)[..., 0]
        lr = np.where(fail[:, None, :], picked, 0.0).sum(axis=-1)
        tension = np.abs(phi_grid[np.argmax(ll, axis=1)] - phi_grid[np.argmax(lr, axis=1)])
        return np.argmax(ll + lr, axis=1), tension

    def statistics(ys, cs):
        j, tension = refit(ys, cs)
        p = P[j]
        out = {"success_deviance": -2 * log_likelihood(ys, p), "success_cells": _cells_x2(ys.astype(float), p, cells, n_cells)}
        if with_reasons:
            out["reason_deviance"], out["reason_counts"] = _reason_stats(cs, logR[j], R[j])
            out["phi_tension"] = tension
        return out, j

    stats_obs, j_obs = statistics(y[None], codes[None] if with_reasons else None)
    observed = {k: float(v[0]) for k, v in stats_obs.items()}
    replicates = {k: [] for k in observed}
    p_draw = P[phi_hat_index]
    for start in range(0, n_boot, _CHUNK):
        b = min(_CHUNK, n_boot - start)
        ys = draw_outcomes(basis, b, rng) if basis is not None else rng.random((b, n)) < p_draw
        cs = None
        if with_reasons:
            u = rng.random((b, n, 1))
            cs = np.minimum((u > np.cumsum(R[phi_hat_index], axis=1)[None]).sum(axis=2), R.shape[-1] - 1)
            cs = np.where(ys, -1, cs)
        stats, _ = statistics(ys, cs)
        for k in replicates:
            replicates[k].append(stats[k])
    boot = np.column_stack([np.concatenate(replicates[k]) for k in observed])     # (B, S)
    obs = np.array([observed[k] for k in observed])
    p_obs = (1 + np.sum(boot >= obs - 1e-9, axis=0)) / (1 + n_boot)
    # each replicate's own p-values, against the other replicates: the null law of the smallest
    ranks = (np.argsort(np.argsort(-boot, axis=0, kind="stable"), axis=0, kind="stable") + 1)
    p_boot_min = ((1 + ranks) / (1 + n_boot)).min(axis=1)
    p_value = float((1 + np.sum(p_boot_min <= p_obs.min() + 1e-12)) / (1 + n_boot))
    return {"statistics": observed, "p_values": dict(zip(observed, map(float, p_obs))), "p_value": p_value,
            "phi_index": int(j_obs[0]), "n_boot": int(n_boot)}
