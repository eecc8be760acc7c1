"""Name the cause: fit each catalogue effect's φ to the measured outcomes and compare them.

For each effect, the emulators give the latent of p̂(x_i | φ) with its joint posterior
on a fine grid of φ over its prior; the measured outcomes give the likelihood ℓ(φ),
the emulator's own error integrated (:mod:`~attainment_lite.discrepancy.uncertainty`: a
trial where the emulator is unsure cannot carry the evidence alone, and errors that
the emulator makes at many points at once count once). With a uniform prior over the
prior's range:

- φ̂ is the posterior's mode, and its 90 % interval the highest-posterior-density
  interval of the continuous posterior (it keeps an end of the prior when the posterior
  piles up there, where an equal-tailed one cannot; exact emulators without a posterior, such as the
  tests' analytic ones, keep the per-trial likelihood and the interval widened to the
  emulated values);
- the effect's evidence is its marginal likelihood, and the *Bayes factor* of two
  explanations their ratio (the nominal simulator is every effect at its nominal φ);
- its out-of-sample gain is the k-fold held-out log-likelihood over the nominal model
  (φ fitted on the other folds).

The verdict (:func:`explain`) names an effect only with a clear margin: strong
evidence (log Bayes factor ≥ :data:`STRONG_LOG_BF`, i.e. a factor of 20) over the
nominal simulator *and* over the runner-up, and measured outcomes consistent with
the extended simulator. Otherwise it says so: ``no_discrepancy`` (detection finds
none), ``ambiguous`` (the candidates within the margin of the best, with the points
of X where their predictions differ most: the trials that would separate them), or
``unexplained`` (a discrepancy that no candidate explains, or that remains after the
best one is added).

What a name means: the catalogued effect that reproduces the measured outcomes. A
cause outside the catalogue with the same signature in success can be named as that
effect -- on this simulator a heavier wheel rotor reads as a lower torque limit (the
slipping side's gain limit depends on their ratio). Telling such causes apart needs
other evidence than success: when the measured table has the failures' reasons and
the reason model is given, the reasons criticise the best candidate
(:mod:`~attainment_lite.discrepancy.reasons`), and a candidate whose reasons disagree
with the failures is not named (``unexplained``): its stalls and slides do not look
like the data's.

Pairs of effects are fitted at once too (:mod:`~attainment_lite.discrepancy.pairs`); a pair
is named only with the same margins, over the best single effect among them, and then no
single name stands.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..runs.designs import sobol_design
from ..space import AXES
from .detect import detect
from .emulator import profile_matrices
from .evidence import (ALPHA, STRONG_LOG_BF, bayes_factor_text, credible_interval, goodness_of_fit, hpd_interval,
    posterior)
from .likelihood import has_error_model, log_likelihood, marginal_evidence, profile_log_likelihoods
from .pairs import explain_pair
from .reasons import has_reasons, reason_check
from .uncertainty import predictive

__all__ = ["ALPHA", "STRONG_LOG_BF", "VERDICTS", "fit_effects", "explain", "named_cause", "verdict_label",
           "has_error_model"]

#: Every verdict :func:`explain` returns.
VERDICTS = ("no_discrepancy", "explained", "ambiguous", "unexplained")
_CREDIBLE = 0.90
def _cv_gain(y: np.ndarray, P: np.ndarray, p0: np.ndarray, k: int, seed: int) -> float:
    """k-fold held-out log-likelihood gain over the nominal model, φ fitted on the other folds."""
    folds = np.random.default_rng(seed).permutation(len(y)) % k
    gain = 0.0
    for f in range(k):
        test = folds == f
        j = int(np.argmax(profile_log_likelihoods(y[~test], P[:, ~test])))
        gain += float(log_likelihood(y[test], P[j, test]) - log_likelihood(y[test], p0[test]))
    return gain


def fit_effects(measured: pd.DataFrame, emulators, *, profiles: dict | None = None, k_folds: int = 5,
                seed: int = 0, credible: float = _CREDIBLE, bases: dict | None = None,
                marginal: dict | None = None) -> pd.DataFrame:
    """Every catalogue effect fitted to the measured outcomes: a row each, best evidence first.

    Columns: ``effect``, ``phi`` (φ̂), ``phi_low``/``phi_high`` (the ``credible`` interval, 90 %),
    ``nominal_phi``, ``loglik_gain`` (ℓ(φ̂) − ℓ₀, nats), ``log_bf`` (log Bayes factor over
    the nominal simulator), ``cv_gain`` (k-fold held-out log-likelihood gain, nats) and
    ``log_bf_trialwise`` (the Bayes factor with p̂ taken as exact, which the pairs compare
    with). For emulators with an error model ℓ integrates it (``bases``: their latent
    posteriors at the measured points, computed when not given; ``marginal``: the marginal
    profiles, as :func:`~attainment_lite.discrepancy.detect.detect` takes them).
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X)
    p0 = emulators.nominal_p(X)
    l0_trialwise = float(log_likelihood(y, p0))
    if bases is not None and marginal is None:
        marginal = marginal_evidence(y, emulators, bases)
    l0 = marginal["l0"] if bases is not None else l0_trialwise
    rows = []
    for effect, prof in profiles.items():
        P = prof["p"]
        trialwise = profile_log_likelihoods(y, P)
        log_evidence_trialwise, _ = posterior(prof["phi"], trialwise)
        if bases is not None:
            phi, loglik = marginal["profiles"][effect]
            log_evidence, _ = posterior(phi, loglik)
            low, high = hpd_interval(phi, loglik, credible)
        else:
            phi, loglik = prof["phi"], trialwise
            log_evidence, cdf = posterior(phi, loglik)
            low, high = credible_interval(phi, cdf, credible, emulators.grids_[effect])
        best = int(np.argmax(loglik))
        rows.append({
            "effect": effect, "phi": float(phi[best]), "phi_low": low, "phi_high": high,
            "nominal_phi": float(prof["nominal"]), "loglik_gain": float(loglik[best] - l0),
            "log_bf": log_evidence - l0, "cv_gain": _cv_gain(y, P, p0, k_folds, seed),
            "log_bf_trialwise": log_evidence_trialwise - l0_trialwise,
        })
    return pd.DataFrame(rows).sort_values("log_bf", ascending=False, ignore_index=True)


def _separating_points(emulators, candidates: pd.DataFrame, n: int = 5, seed: int = 0) -> pd.DataFrame:
    """Points of X where the candidates' fitted predictions differ most: trials that would tell them apart."""
    pool = sobol_design(1024, seed=seed)[list(AXES)]
    preds = np.vstack([emulators.p_matrix(pool, row.effect, [row.phi])[0] for row in candidates.itertuples()])
    spread = preds.max(axis=0) - preds.min(axis=0)
    top = np.argsort(spread)[::-1][:n]
    table = pool.iloc[top].reset_index(drop=True)
    for row, p in zip(candidates.itertuples(), preds[:, top]):
        table[f"p_{row.effect}"] = p
    return table


def explain(measured: pd.DataFrame, emulators, *, n_boot: int = 2000, seed: int = 0,
            credible: float = _CREDIBLE, profiles: dict | None = None, pairs: bool = True,
            reasons=None, bases: dict | None = None) -> dict:
    """Diagnose measured trials: detection, every candidate's fit, and a verdict with its reason.

    Parameters
    ----------
    profiles : dict, optional
        The effects' p̂ matrices from :func:`~attainment_lite.discrepancy.emulator.profile_matrices`
        at the measured points, reused when the caller has them.
    bases : dict, optional
        The models' latent posteriors at the measured points
        (:meth:`~attainment_lite.discrepancy.emulator.EffectEmulators.bases`), reused when the
        caller has them (they depend on the points, not the outcomes).
    pairs : bool, default True
        When a discrepancy is detected, also fit every pair of effects at once
        (:func:`~attainment_lite.discrepancy.pairs.explain_pair`).
    reasons : ReasonModel, optional
        The failure reasons' model (:func:`~attainment_lite.discrepancy.reasons.load_reason_model`),
        passed like the emulators; with it, and a ``failure_reason`` column in the table,
        the report carries the reasons' check.

    Returns
    -------
    dict
        ``verdict`` (one of :data:`VERDICTS`), ``effect``, ``phi`` and ``phi_interval``
        (the ``credible`` interval, 90 % by default; for ``explained``, None otherwise), ``p_value`` (detection), ``candidates`` (the
        :func:`fit_effects` table as records), ``ambiguous_between`` and ``separating_points``
        (for ``ambiguous``), ``fit_after_p`` (goodness of fit of the best candidate),
        ``reason`` (the verdict in words), ``n_trials``, ``detection`` (the full result) and
        ``reason_check`` (:func:`~attainment_lite.discrepancy.reasons.reason_check` of the failures'
        reasons at the candidates' φ̂, given ``reasons`` and a reason column; None otherwise) and
        ``pair`` (:func:`~attainment_lite.discrepancy.pairs.explain_pair`'s result when pairs were
        tried, None otherwise; a named pair makes the verdict ``unexplained`` -- no *single* effect
        explains the trials, a single name is withdrawn -- and leads its reason), and ``named``
        (:func:`named_cause`: what the diagnosis names). The verdict reads success only.
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X)
    marginal = None if bases is None else marginal_evidence(y, emulators, bases)
    detection = detect(measured, emulators, n_boot=n_boot, seed=seed, profiles=profiles, bases=bases,
                       marginal=marginal)
    candidates = fit_effects(measured, emulators, profiles=profiles, seed=seed, credible=credible, bases=bases,
                             marginal=marginal)
    best, second = candidates.iloc[0], candidates.iloc[1]
    report = {"verdict": None, "effect": None, "phi": None, "phi_interval": None,
              "p_value": detection["p_value"], "candidates": candidates.to_dict("records"),
              "ambiguous_between": None, "separating_points": None, "fit_after_p": None,
              "n_trials": int(len(y)), "detection": detection, "reason_check": None, "pair": None,
              "named": None}
    if reasons is not None and has_reasons(measured):
        report["reason_check"] = reason_check(measured, reasons, report["candidates"],
                                              n_boot=n_boot, seed=seed + 2, alpha=ALPHA)
    if detection["p_value"] >= ALPHA:
        report.update(verdict="no_discrepancy", reason=(
            f"the measured outcomes are consistent with the nominal simulator (p = {detection['p_value']:.3g})"))
        return report
    best_basis = emulators.effect_bases(bases, best.effect, [best.phi])[0] if bases is not None else None
    p_best = predictive(best_basis) if best_basis is not None else emulators.p_matrix(X, best.effect, [best.phi])[0]
    fit_after_p = goodness_of_fit(y, p_best, n_boot=n_boot, seed=seed + 1, basis=best_basis)
    report["fit_after_p"] = fit_after_p
    if best.log_bf < STRONG_LOG_BF:
        report.update(verdict="unexplained", reason=(
            f"the simulator is wrong (p = {detection['p_value']:.3g}), but no catalogued effect explains it: "
            f"the best, {best.effect}, has a Bayes factor of only {bayes_factor_text(best.log_bf)} over nominal"))
    elif best.log_bf - second.log_bf < STRONG_LOG_BF:
        close = candidates[candidates["log_bf"] > best.log_bf - STRONG_LOG_BF]
        report.update(verdict="ambiguous", ambiguous_between=close["effect"].tolist(),
                      separating_points=_separating_points(emulators, close, seed=seed).to_dict("records"),
                      reason=(f"{' and '.join(close['effect'])} explain the measured trials about equally "
                              f"(Bayes factor of the best over the next {bayes_factor_text(best.log_bf - second.log_bf)})"))
    elif fit_after_p < ALPHA:
        report.update(verdict="unexplained", reason=(
            f"{best.effect} = {best.phi:.3g} fits best, but the measured outcomes still disagree with the "
            f"simulator extended by it (p = {fit_after_p:.3g}): a cause outside the catalogue, or more than one"))
    elif report["reason_check"] is not None and not report["reason_check"]["agrees"]:
        rc = report["reason_check"]
        report.update(verdict="unexplained", reason=(
            f"{best.effect} = {best.phi:.3g} reproduces the successes, but the failures' reasons disagree with it "
            f"(reason check p = {rc['combined_p_value']:.3g}): a cause outside the catalogue whose successes "
            "look like this effect's, or more than one"))
    else:
        report.update(verdict="explained", effect=best.effect, phi=float(best.phi),
                      phi_interval=[float(best.phi_low), float(best.phi_high)], reason=(
                          f"{best.effect} = {best.phi:.3g} ({credible:.0%} interval {best.phi_low:.3g}–{best.phi_high:.3g}; "
                          f"nominal {best.nominal_phi:.3g}); Bayes factor {bayes_factor_text(best.log_bf)} over nominal "
                          f"and {bayes_factor_text(best.log_bf - second.log_bf)} over {second.effect}. The name is the "
                          "catalogued effect that reproduces the measurements: a cause outside the catalogue with "
                          "the same signature cannot be excluded"))
    if pairs:
        # the pairs' evidence takes p̂ as exact: compared with the single effects' on the same terms
        best_trialwise = float(candidates["log_bf_trialwise"].max())
        pair = explain_pair(measured, emulators, best_trialwise, profiles=profiles, n_boot=n_boot,
                            seed=seed + 3, credible=credible)
        report["pair"] = pair
        if pair["named"]:  # a single name, if any, is withdrawn: one effect does not explain the trials
            report.update(verdict="unexplained", effect=None, phi=None, phi_interval=None, ambiguous_between=None,
                          separating_points=None,
                          reason=f"no single catalogued effect explains the measured trials; {pair['reason']}")
    report["named"] = named_cause(report)
    return report


def named_cause(report: dict):
    """What a diagnosis names: the effect (``explained``), the two effects of a named pair, or None.

    The one rule that the command line, the benches and the chapter read (through the
    report's ``named`` key) instead of working it out from the verdict and the pair.
    """
    if report["verdict"] == "explained":
        return report["effect"]
    pair = report.get("pair")
    if pair is not None and pair["named"]:
        return list(pair["effects"])
    return None


def verdict_label(report: dict) -> str:
    """The diagnosis in one word: the named effect, ``"a+b"`` for a named pair, or the verdict."""
    named = report["named"]
    if named is None:
        return report["verdict"]
    return named if isinstance(named, str) else "+".join(named)
