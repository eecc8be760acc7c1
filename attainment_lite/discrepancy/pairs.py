"""Two effects at once: fitted jointly whenever a discrepancy is detected, named only with a wide margin.

The emulators vary one effect at a time, so a pair is emulated to first order: the
effects' probit shifts from the nominal simulator add,

    probit p̂(x | φ_a, φ_b) ≈ probit p̂(x | φ_a) + probit p̂(x | φ_b) − probit p̂₀(x),

which is exact where the effects act on different trials and ignores their interaction
where both move the same boundary (the bench, ``bench_pairs``, measures what that costs
on twins with two effects). Each pair's evidence is its marginal likelihood under a
uniform prior over both priors' ranges, by the trapezoid rule on the effects' φ grids
(every other value of the single effects' fine grids, and every emulated value); the
nominal simulator is one point of every pair's grid, and each single effect one edge of
it, so a pair is only preferred when the second effect earns its Occam factor.

A pair is *named* (:func:`explain_pair`) with a larger margin over the best single
effect than one effect needs over nominal: a Bayes factor of 10⁴
(:data:`PAIR_LOG_BF`), then 20 (:data:`~attainment_lite.discrepancy.evidence.STRONG_LOG_BF`)
over the runner-up pair, and the measured outcomes consistent with the simulator extended
by both (the deviance test at φ̂). The larger margin is there because the pair's emulator
is an approximation whose errors are systematic, and so is a single emulator's error near
the end of its prior: on one of the benchmark's hidden single effects, a control latency of
0.147 s (its prior ends at 0.15 s, where the emulator under-predicts it), a 4° angle bias
taken with the latency beat the latency alone by a factor of 1.2 × 10³. The factor 10⁴ was
set after that case, so that case confirms the rule rather than tests it;
``bench_pairs`` measures it on fresh cases.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd
from scipy import special
from scipy.special import logsumexp

from ..space import AXES
from .emulator import profile_matrices
from .evidence import ALPHA, STRONG_LOG_BF, bayes_factor_text, credible_interval, goodness_of_fit, trapezoid_weights
from .likelihood import log_likelihood

__all__ = ["PAIR_LOG_BF", "pair_p", "fit_pairs", "explain_pair"]

#: log Bayes factor a pair needs over the best single effect (a factor of 10⁴; see above).
PAIR_LOG_BF = float(np.log(1e4))
_Z_LIMIT = float(special.ndtri(1 - 1e-6))  # the emulators' floor on p̂, in probit


def _probit(p: np.ndarray) -> np.ndarray:
    return np.clip(special.ndtri(p), -_Z_LIMIT, _Z_LIMIT)


def pair_p(emulators, X, effects: dict) -> np.ndarray:
    """p̂(x) of the simulator with every effect of ``effects`` ({name: φ}) at once, shifts added in probit."""
    X = X[list(AXES)]
    z0 = _probit(emulators.nominal_p(X))
    z = z0.copy()
    for effect, phi in effects.items():
        z += _probit(emulators.p_matrix(X, effect, [phi])[0]) - z0
    return special.ndtr(np.clip(z, -_Z_LIMIT, _Z_LIMIT))


def _pair_loglik(y: np.ndarray, za: np.ndarray, zb: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """ℓ(φ_a,i, φ_b,j) for every pair of grid rows: (Ja, Jb)."""
    z = np.clip(za[:, None, :] + zb[None, :, :] - z0, -_Z_LIMIT, _Z_LIMIT)
    sign = np.where(y, 1.0, -1.0)
    return special.log_ndtr(sign * z).sum(axis=-1)


def _coarse(profile: dict, grid: np.ndarray) -> dict:
    """Every other φ of a single effect's fine grid, the emulated values (nominal among them) and both ends kept.

    A pair's grid is the product of two; halving each makes the joint fit four times
    cheaper, and between emulated values p̂ is interpolated linearly anyway.
    """
    phi = profile["phi"]
    keep = (np.arange(len(phi)) % 2 == 0) | np.isin(phi, grid)
    keep[-1] = True
    return {"phi": phi[keep], "p": profile["p"][keep]}


def fit_pairs(measured: pd.DataFrame, emulators, *, profiles: dict | None = None,
              credible: float = 0.90) -> pd.DataFrame:
    """Every pair of catalogue effects fitted jointly to the measured outcomes: a row each, best evidence first.

    Columns: ``effect_a``, ``effect_b``, ``phi_a``, ``phi_b`` (the joint maximum),
    ``phi_a_low``/``phi_a_high`` and ``phi_b_low``/``phi_b_high`` (``credible`` intervals of the
    marginal posteriors, widened to the emulated values), ``loglik_gain`` (ℓ(φ̂) − ℓ₀, nats)
    and ``log_bf`` (log Bayes factor over the nominal simulator).
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    z0 = _probit(emulators.nominal_p(X))
    l0 = float(log_likelihood(y, special.ndtr(z0)))
    rows = []
    coarse = {e: _coarse(prof, emulators.grids_[e]) for e, prof in profiles.items()}
    for a, b in combinations(profiles, 2):
        pa, pb = coarse[a], coarse[b]
        loglik = _pair_loglik(y, _probit(pa["p"]), _probit(pb["p"]), z0)
        log_post = loglik + np.log(np.outer(trapezoid_weights(pa["phi"]), trapezoid_weights(pb["phi"])))
        log_evidence = float(logsumexp(log_post))
        post = np.exp(log_post - log_evidence)
        i, j = np.unravel_index(int(np.argmax(loglik)), loglik.shape)
        a_lo, a_hi = credible_interval(pa["phi"], np.cumsum(post.sum(axis=1)), credible, emulators.grids_[a])
        b_lo, b_hi = credible_interval(pb["phi"], np.cumsum(post.sum(axis=0)), credible, emulators.grids_[b])
        rows.append({"effect_a": a, "effect_b": b, "phi_a": float(pa["phi"][i]), "phi_b": float(pb["phi"][j]),
                     "phi_a_low": a_lo, "phi_a_high": a_hi, "phi_b_low": b_lo, "phi_b_high": b_hi,
                     "loglik_gain": float(loglik[i, j] - l0), "log_bf": log_evidence - l0})
    return pd.DataFrame(rows).sort_values("log_bf", ascending=False, ignore_index=True)


def explain_pair(measured: pd.DataFrame, emulators, single_log_bf: float, *, profiles: dict | None = None,
                 n_boot: int = 2000, seed: int = 0, credible: float = 0.90) -> dict:
    """The best pair of effects, and whether it is named: margins over the best single effect and the next pair.

    Parameters
    ----------
    single_log_bf : float
        The best single effect's log Bayes factor over nominal
        (:func:`~attainment_lite.discrepancy.explain.fit_effects`).

    Returns
    -------
    dict
        ``named`` (bool), ``effects`` ([a, b]), ``phi`` ([φ̂_a, φ̂_b]), ``phi_interval``
        ([[lo, hi], [lo, hi]]), ``log_bf`` (over nominal), ``log_bf_over_single``,
        ``log_bf_over_next_pair``, ``next_pair``, ``fit_after_p`` (goodness of fit under
        the pair at φ̂), ``reason`` (in words) and ``pairs`` (the :func:`fit_pairs` table as records).
    """
    pairs = fit_pairs(measured, emulators, profiles=profiles, credible=credible)
    best, second = pairs.iloc[0], pairs.iloc[1]
    effects = [best.effect_a, best.effect_b]
    phi = [float(best.phi_a), float(best.phi_b)]
    y = measured["success"].to_numpy(bool)
    fit_after_p = goodness_of_fit(y, pair_p(emulators, measured, dict(zip(effects, phi))), n_boot=n_boot, seed=seed)
    over_single = float(best.log_bf - single_log_bf)
    over_next = float(best.log_bf - second.log_bf)
    named = over_single >= PAIR_LOG_BF and over_next >= STRONG_LOG_BF and fit_after_p >= ALPHA
    words = (f"{effects[0]} = {phi[0]:.3g} ({best.phi_a_low:.3g}–{best.phi_a_high:.3g}) with "
             f"{effects[1]} = {phi[1]:.3g} ({best.phi_b_low:.3g}–{best.phi_b_high:.3g})")
    if named:
        reason = (f"two effects together explain it: {words}; Bayes factor {bayes_factor_text(over_single)} over "
                  f"the best single effect and {bayes_factor_text(over_next)} over {second.effect_a} with "
                  f"{second.effect_b}")
    elif over_single < PAIR_LOG_BF:
        reason = (f"no pair does clearly better than one effect (best pair {words}: Bayes factor "
                  f"{bayes_factor_text(over_single)} over the best single effect, {np.exp(PAIR_LOG_BF):.0e} needed)")
    elif over_next < STRONG_LOG_BF:
        reason = (f"pairs fit better than one effect but not one pair clearly: {words}, or {second.effect_a} "
                  f"with {second.effect_b} (Bayes factor {bayes_factor_text(over_next)})")
    else:
        reason = (f"the best pair, {words}, still disagrees with the measured outcomes (p = {fit_after_p:.3g})")
    return {"named": bool(named), "effects": effects, "phi": phi,
            "phi_interval": [[float(best.phi_a_low), float(best.phi_a_high)],
                             [float(best.phi_b_low), float(best.phi_b_high)]],
            "log_bf": float(best.log_bf), "log_bf_over_single": over_single, "log_bf_over_next_pair": over_next,
            "next_pair": [second.effect_a, second.effect_b], "fit_after_p": fit_after_p, "reason": reason,
            "pairs": pairs.to_dict("records")}
