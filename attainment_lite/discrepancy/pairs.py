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

For emulators that know their own error the pair's likelihood is marginal, as the single
effects' is (:mod:`~attainment_lite.discrepancy.uncertainty`): the pair's latent is
f_a + f_b − f_0, and the three emulated models' errors are independent (each is a GP on
its own simulated run), so its covariance is Σ_a + Σ_b + Σ_0 -- except where an effect sits
at its nominal value, whose model *is* the nominal one: then the pair is the other effect
alone, error and all. Between emulated values the covariances blend linearly, as a single
effect's do. Each cell's covariance lives in the span of the models' leading error
directions (:func:`pair_bases`); the best single effect it is compared with is then the
single effects' marginal evidence on success (:func:`best_single_log_bf`), on the same terms.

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
from .emulator import NOMINAL, profile_matrices
from .evidence import (ALPHA, STRONG_LOG_BF, bayes_factor_text, credible_interval, goodness_of_fit, hpd_interval,
                       posterior, trapezoid_weights)
from .likelihood import has_error_model, log_likelihood, marginal_evidence
from .uncertainty import MAX_RANK, ErrorBasis, marginal_log_likelihood, predictive

__all__ = ["PAIR_LOG_BF", "pair_p", "pair_bases", "best_single_log_bf", "fit_pairs", "explain_pair"]

#: log Bayes factor a pair needs over the best single effect (a factor of 10⁴; see above).
PAIR_LOG_BF = float(np.log(1e4))
_Z_LIMIT = float(special.ndtri(1 - 1e-6))  # the emulators' floor on p̂, in probit
#: Shared error directions a pair's cells keep (two single models' worth), and cells per Laplace call.
_PAIR_RANK = 2 * MAX_RANK
_CELLS_PER_CALL = 64
#: Every how many points of a single effect's marginal grid a pair's grid keeps (with every emulated value).
_MARGINAL_STRIDE = 3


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


def _thinned(phi: np.ndarray, emulated: np.ndarray, stride: int) -> np.ndarray:
    """Which φ of a single effect's grid a pair's grid keeps: every ``stride``-th, the emulated values, both ends.

    A pair's grid is the product of two; thinning each makes the joint fit that much
    cheaper squared, and between emulated values the latent is blended linearly anyway.
    """
    keep = (np.arange(len(phi)) % stride == 0) | np.isin(phi, emulated)
    keep[-1] = True
    return keep


def _coarse(profile: dict, grid: np.ndarray) -> dict:
    """A per-trial profile on every other φ of its fine grid (see :func:`_thinned`)."""
    keep = _thinned(profile["phi"], grid, 2)
    return {"phi": profile["phi"][keep], "p": profile["p"][keep]}


def _node_weights(emulators, effect: str, phis: np.ndarray, nodes: list) -> tuple[np.ndarray, np.ndarray]:
    """Per φ, its blend's weight on each node model (J, len(nodes)); and the weight on non-nominal ones (J,)."""
    low, high, w = emulators.effect_nodes(effect, phis)
    W = np.zeros((len(phis), len(nodes)))
    for j, (lo, hi, wj) in enumerate(zip(low, high, w)):
        W[j, nodes.index(lo)] += 1.0 - wj
        W[j, nodes.index(hi)] += wj
    return W, 1.0 - W[:, 0]  # node 0 is the nominal model


def pair_bases(emulators, bases: dict, a: str, phi_a, b: str, phi_b) -> list[ErrorBasis]:
    """The pair's latent f_a + f_b − f_0 at every cell of the φ_a × φ_b grid (row-major), error counted.

    Mean: the blends' means added, the nominal one taken once away. Covariance: each
    non-nominal node model's Σ with its blend weight, and the nominal Σ_0 with weight
    u_a u_b + (1 − u_a)(1 − u_b) (u: an effect's weight off its nominal value), so that an
    effect at its nominal value leaves the other effect's own latent and, with both
    away from it, the three independent errors add (see the module). Every Σ is held in
    the span of the node models' leading error directions, :data:`_PAIR_RANK` of them; the
    rest of each trial's variance stays per trial.
    """
    phi_a, phi_b = np.atleast_1d(np.asarray(phi_a, float)), np.atleast_1d(np.asarray(phi_b, float))
    nodes = [(NOMINAL, None)] + sorted({k for k in bases if k[0] in (a, b)}, key=str)
    Wa, ua = _node_weights(emulators, a, phi_a, nodes)
    Wb, ub = _node_weights(emulators, b, phi_b, nodes)
    mean_w = (Wa[:, None, :] + Wb[None, :, :]).reshape(-1, len(nodes))
    mean_w[:, 0] -= 1.0
    cov_w = (Wa[:, None, :] + Wb[None, :, :]).reshape(-1, len(nodes))
    cov_w[:, 0] = (np.outer(ua, ub) + np.outer(1 - ua, 1 - ub)).ravel()
    mu = np.stack([bases[k].mu for k in nodes])             # (K, n)
    Ls = [bases[k].L for k in nodes]
    stacked = np.hstack(Ls)
    U, S, _ = np.linalg.svd(stacked, full_matrices=False) if stacked.shape[1] else (stacked, np.zeros(0), None)
    r = int(min(_PAIR_RANK, (S > S[0] * 1e-6).sum() if len(S) else 0))
    U = U[:, :r]
    A = [U.T @ L for L in Ls]                                # each model's factor in the shared directions
    G = np.stack([Ak @ Ak.T for Ak in A])                    # (K, r, r)
    rest = np.stack([bases[k].d + np.einsum("ij,ij->i", L, L) - np.einsum("ij,ij->i", U @ Ak, U @ Ak)
                     for k, L, Ak in zip(nodes, Ls, A)]).clip(min=0.0)
    M = np.tensordot(cov_w, G, axes=1)                      # each cell's Σ in the shared directions
    jitter = 1e-9 * np.trace(M, axis1=1, axis2=2).max(initial=1.0) * np.eye(r)
    factors = np.matmul(U, np.linalg.cholesky(M + jitter))
    means, rests = mean_w @ mu, cov_w @ rest
    return [ErrorBasis(m, f, d) for m, f, d in zip(means, factors, rests)]


def best_single_log_bf(marginal: dict) -> float:
    """The best single effect's log Bayes factor over nominal on success, from the marginal profiles."""
    return max(posterior(phi, ll)[0] for phi, ll in marginal["profiles"].values()) - marginal["l0"]


def _pair_marginal_loglik(y, emulators, bases, a, phi_a, b, phi_b) -> np.ndarray:
    """ℓ(φ_a,i, φ_b,j), the emulators' error integrated: (Ja, Jb)."""
    cells = pair_bases(emulators, bases, a, phi_a, b, phi_b)
    ll = np.concatenate([marginal_log_likelihood(y, cells[i:i + _CELLS_PER_CALL])
                         for i in range(0, len(cells), _CELLS_PER_CALL)])
    return ll.reshape(len(phi_a), len(phi_b))


def fit_pairs(measured: pd.DataFrame, emulators, *, profiles: dict | None = None, bases: dict | None = None,
              marginal: dict | None = None, credible: float = 0.90) -> pd.DataFrame:
    """Every pair of catalogue effects fitted jointly to the measured outcomes: a row each, best evidence first.

    Columns: ``effect_a``, ``effect_b``, ``phi_a``, ``phi_b`` (the joint maximum),
    ``phi_a_low``/``phi_a_high`` and ``phi_b_low``/``phi_b_high`` (``credible`` intervals of the
    marginal posteriors: highest density with an error model, else widened to the emulated
    values), ``loglik_gain`` (ℓ(φ̂) − ℓ₀, nats) and ``log_bf`` (log Bayes factor over the
    nominal simulator). Emulators with an error model give the marginal likelihood
    (``bases`` and ``marginal`` as :func:`~attainment_lite.discrepancy.explain.fit_effects` takes
    them, computed when not given); others the per-trial one.
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X)
    if bases is not None:
        marginal = marginal_evidence(y, emulators, bases) if marginal is None else marginal
        l0 = marginal["l0"]
        grids = {e: phi[_thinned(phi, emulators.grids_[e], _MARGINAL_STRIDE)]
                 for e, (phi, _) in marginal["profiles"].items()}
    else:
        profiles = profile_matrices(X, emulators) if profiles is None else profiles
        z0 = _probit(emulators.nominal_p(X))
        l0 = float(log_likelihood(y, special.ndtr(z0)))
        coarse = {e: _coarse(prof, emulators.grids_[e]) for e, prof in profiles.items()}
        grids = {e: c["phi"] for e, c in coarse.items()}
    rows = []
    for a, b in combinations(grids, 2):
        phi_a, phi_b = grids[a], grids[b]
        if bases is not None:
            loglik = _pair_marginal_loglik(y, emulators, bases, a, phi_a, b, phi_b)
        else:
            loglik = _pair_loglik(y, _probit(coarse[a]["p"]), _probit(coarse[b]["p"]), z0)
        log_post = loglik + np.log(np.outer(trapezoid_weights(phi_a), trapezoid_weights(phi_b)))
        log_evidence = float(logsumexp(log_post))
        post = np.exp(log_post - log_evidence)
        i, j = np.unravel_index(int(np.argmax(loglik)), loglik.shape)
        if bases is not None:  # each marginal posterior's HPD interval, as a single effect's
            a_lo, a_hi = hpd_interval(phi_a, logsumexp(loglik + np.log(trapezoid_weights(phi_b)), axis=1), credible)
            b_lo, b_hi = hpd_interval(phi_b, logsumexp(loglik.T + np.log(trapezoid_weights(phi_a)), axis=1),
                                      credible)
        else:
            a_lo, a_hi = credible_interval(phi_a, np.cumsum(post.sum(axis=1)), credible, emulators.grids_[a])
            b_lo, b_hi = credible_interval(phi_b, np.cumsum(post.sum(axis=0)), credible, emulators.grids_[b])
        rows.append({"effect_a": a, "effect_b": b, "phi_a": float(phi_a[i]), "phi_b": float(phi_b[j]),
                     "phi_a_low": a_lo, "phi_a_high": a_hi, "phi_b_low": b_lo, "phi_b_high": b_hi,
                     "loglik_gain": float(loglik[i, j] - l0), "log_bf": log_evidence - l0})
    return pd.DataFrame(rows).sort_values("log_bf", ascending=False, ignore_index=True)


def explain_pair(measured: pd.DataFrame, emulators, single_log_bf: float, *, profiles: dict | None = None,
                 bases: dict | None = None, marginal: dict | None = None, n_boot: int = 2000, seed: int = 0,
                 credible: float = 0.90) -> dict:
    """The best pair of effects, and whether it is named: margins over the best single effect and the next pair.

    Parameters
    ----------
    single_log_bf : float
        The best single effect's log Bayes factor over nominal on success, on the pairs'
        terms: :func:`best_single_log_bf` for emulators with an error model, the per-trial
        one (``log_bf_trialwise`` of :func:`~attainment_lite.discrepancy.explain.fit_effects`) otherwise.
    bases, marginal
        As :func:`fit_pairs` takes them.

    Returns
    -------
    dict
        ``named`` (bool), ``effects`` ([a, b]), ``phi`` ([φ̂_a, φ̂_b]), ``phi_interval``
        ([[lo, hi], [lo, hi]]), ``log_bf`` (over nominal), ``log_bf_over_single``,
        ``log_bf_over_next_pair``, ``next_pair``, ``fit_after_p`` (goodness of fit under
        the pair at φ̂), ``reason`` (in words) and ``pairs`` (the :func:`fit_pairs` table as records).
    """
    X = measured[list(AXES)]
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X)
    pairs = fit_pairs(measured, emulators, profiles=profiles, bases=bases, marginal=marginal, credible=credible)
    best, second = pairs.iloc[0], pairs.iloc[1]
    effects = [best.effect_a, best.effect_b]
    phi = [float(best.phi_a), float(best.phi_b)]
    y = measured["success"].to_numpy(bool)
    # the fit after extension: outcomes drawn from the pair's latent with its error, where it has one
    if bases is None:
        basis, p_fit = None, pair_p(emulators, measured, dict(zip(effects, phi)))
    else:
        basis = pair_bases(emulators, bases, effects[0], phi[0], effects[1], phi[1])[0]
        p_fit = np.clip(predictive(basis), 1e-6, 1 - 1e-6)
    fit_after_p = goodness_of_fit(y, p_fit, n_boot=n_boot, seed=seed, basis=basis)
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
