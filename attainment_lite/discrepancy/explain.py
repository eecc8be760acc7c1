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

When the trials carry their failure reasons and the reason model is given, the reasons
are outcomes of the likelihood too (:mod:`~attainment_lite.discrepancy.reasons`): φ, its
interval and the Bayes factors read success and reasons together (stall, slide back and
slip off sideways separate causes that success cannot), with doubt: each is the mixture of
"the reason model is right" and "it says nothing about φ", the second with probability
1 − :data:`~attainment_lite.discrepancy.reasons.REASON_TRUST`, since the reason model's own
error is not counted. The detection's emulator-based
legs read success alone; where they see nothing, the measured points are replayed on the
nominal simulator (:mod:`~attainment_lite.discrepancy.replay`), an exact test of success,
reasons and the successes' times together, and -- replayed twice -- of whether the robot's
outcomes scatter more than the simulator's, that carries none of the emulators' error.

The verdict (:func:`explain`) names an effect only with a clear margin: strong
evidence (log Bayes factor ≥ :data:`STRONG_LOG_BF`, i.e. a factor of 20) over the
nominal simulator *and* over the runner-up, more evidence than the explicit "other"
explanation (the nominal simulator plus a free-form discrepancy δ(x),
:mod:`~attainment_lite.discrepancy.other`), and measured trials that pass the model
criticism of the extended simulator (:mod:`~attainment_lite.discrepancy.criticism`: a
predictive check with φ refitted in every replicate, on success, cells of X and the
reasons) and, where the trials log their times, successes as fast as the named simulator's
(:mod:`~attainment_lite.discrepancy.times`: the name re-simulated at the measured points).
Otherwise it says so: ``no_discrepancy`` (detection finds none), ``ambiguous``
(the candidates within the margin of the best, with the points of X where their
predictions differ most, or the best and ``"other"`` when δ explains the trials as
well), ``unexplained`` (a discrepancy that no candidate explains, that δ explains
by the margin better, that remains after the best one is added, or whose times disagree), or
``explained_by_pair`` (no single effect explains it, and two at once do, by the pairs'
margins).

What a name means: the catalogued effect that reproduces the measured outcomes. A
cause outside the catalogue with the same signature in success can be named as that
effect -- on this simulator a heavier wheel rotor reads as a lower torque limit (the
slipping side's gain limit depends on their ratio); the reasons, and the check on them,
catch it only some of the time; the trial times tell them apart (a lower torque limit
climbs slower, the heavier rotor does not), so the time check withdraws that name.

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
from .emulator import NOMINAL, profile_matrices
from .evidence import (ALPHA, STRONG_LOG_BF, bayes_factor_text, credible_interval, hpd_interval,
                       mixture_log_density, posterior)
from .criticism import predictive_check
from .likelihood import has_error_model, log_likelihood, marginal_evidence, profile_log_likelihoods
from .other import other_log_evidence
from .pairs import best_single_log_bf, explain_pair
from .reasons import REASON_TRUST, doubted_reason_loglik, has_reasons, reason_check, reason_codes, reason_profiles
from .replay import confirm_by_replay, replay_test, with_replay
from .time_interval import search_range, times_interval as read_times_interval
from .times import has_times, time_check

__all__ = ["ALPHA", "STRONG_LOG_BF", "VERDICTS", "fit_effects", "explain", "named_cause", "verdict_label",
           "has_error_model"]

#: The name of the explicit "other" explanation (:mod:`~attainment_lite.discrepancy.other`) where verdicts list it.
OTHER = "other"
#: Every verdict :func:`explain` returns.
VERDICTS = ("no_discrepancy", "explained", "ambiguous", "unexplained", "explained_by_pair")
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
                marginal: dict | None = None, reasons=None) -> pd.DataFrame:
    """Every catalogue effect fitted to the measured outcomes: a row each, best evidence first.

    Columns: ``effect``, ``phi`` (φ̂), ``phi_low``/``phi_high`` (the ``credible`` interval, 90 %),
    ``nominal_phi``, ``loglik_gain`` (ℓ(φ̂) − ℓ₀, nats), ``log_bf`` (log Bayes factor over
    the nominal simulator), ``cv_gain`` (k-fold held-out log-likelihood gain, nats) and
    ``log_bf_trialwise`` (the Bayes factor with p̂ taken as exact, which the pairs compare
    with when the emulators have no error model). For emulators with an error model ℓ
    integrates it (``bases``: their latent posteriors at the measured points, computed when
    not given; ``marginal``: the marginal
    profiles, as :func:`~attainment_lite.discrepancy.detect.detect` takes them). With ``reasons``
    (a :class:`~attainment_lite.discrepancy.reasons.ReasonModel`) and a ``failure_reason`` column,
    the failures' reasons are outcomes too: their log-likelihood along φ is added to ℓ(φ) (and
    the nominal one to ℓ₀), so the Bayes factors read success and reasons together, and φ̂, its
    interval and the evidence the mixture of the models with and without the reasons
    (:data:`~attainment_lite.discrepancy.reasons.REASON_TRUST`: "without", the reasons follow
    the nominal law whatever φ); ``cv_gain`` and
    ``log_bf_trialwise`` stay on success alone. ``check_low``/``check_high``: the range of φ a
    re-simulation of the name searches before it withdraws it (the hull of the intervals with
    and without the reasons, and the mixture's; the interval itself without reasons).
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
    grids = {e: (marginal["profiles"][e][0] if bases is not None else prof["phi"]) for e, prof in profiles.items()}
    with_reasons = reasons is not None and has_reasons(measured)
    if with_reasons:
        by_reason = reason_profiles(measured, reasons, grids)
        l0 = l0 + by_reason["l0"]
    rows = []
    for effect, prof in profiles.items():
        P = prof["p"]
        trialwise = profile_log_likelihoods(y, P)
        log_evidence_trialwise, _ = posterior(prof["phi"], trialwise)
        phi = grids[effect]
        loglik = marginal["profiles"][effect][1] if bases is not None else trialwise
        success_loglik = loglik
        if with_reasons:
            loglik = loglik + by_reason["profiles"][effect]
        # With reasons, the evidence of the two models φ's posterior below mixes (doubted_reason_loglik): the reason
        # model is right with probability REASON_TRUST, or says nothing about φ. Until 2026-12-24 the Bayes factors
        # read the reasons as exact; on the benchmark's 101 cached cases the change moved no verdict of the margins.
        evidence_loglik = (success_loglik + doubted_reason_loglik(by_reason["profiles"][effect], by_reason["l0"])
                           if with_reasons else loglik)
        log_evidence, _ = posterior(phi, evidence_loglik)
        estimate = loglik  # the log density φ̂ and its interval read
        if bases is not None:
            low, high = hpd_interval(phi, loglik, credible)
            check_low, check_high = low, high
            if with_reasons:
                # The reasons' likelihood between emulated runs is a linear blend whose own error is not
                # counted: φ's posterior is the mixture "the reason model is right" (the joint posterior)
                # or "it says nothing about φ" (success alone), with probability REASON_TRUST of the first.
                estimate = mixture_log_density(phi, [loglik, success_loglik], [REASON_TRUST, 1 - REASON_TRUST])
                low, high = hpd_interval(phi, estimate, credible)
                # The re-simulation checks search the hull of the two posteriors' intervals before they
                # withdraw a name: a calibrated interval misses the truth by design, and a check run inside
                # a miss would read it as a wrong cause. (The hull was the interval until 2026-12-24;
                # it was set after a hidden control latency of 0.122 s fell outside the joint
                # 99 % interval, 0.11-0.12.)
                s_low, s_high = hpd_interval(phi, success_loglik, credible)
                check_low, check_high = min(check_low, s_low, low), max(check_high, s_high, high)
        else:
            low, high = check_low, check_high = credible_interval(phi, posterior(phi, loglik)[1], credible,
                                                                  emulators.grids_[effect])
        best = int(np.argmax(estimate))
        rows.append({
            "effect": effect, "phi": float(phi[best]), "phi_low": low, "phi_high": high,
            "check_low": check_low, "check_high": check_high,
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
            reasons=None, bases: dict | None = None, check_times: bool = True, time_runner=None,
            replay: bool = True, replay_runner=None, n_jobs: int = 2, times_interval: bool = False) -> dict:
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
    check_times : bool, default True
        Before a single effect is named, re-simulate it at the measured successes and check
        their trial times (:func:`~attainment_lite.discrepancy.times.time_check`; the table
        needs ``time_s``): a name whose times disagree at every φ of its interval is withdrawn
        (``unexplained``). It costs one re-run of up to 40 successes per φ tried (φ̂, then up to
        five φ of its interval), only when a name is given.
    replay : bool, default True
        When the emulator-based legs do not already detect a discrepancy, replay the measured
        points on the nominal simulator (:func:`~attainment_lite.discrepancy.replay.replay_test`):
        an exact third leg of the detection, with none of the emulators' error (two simulated
        trials per point, at most :data:`~attainment_lite.discrepancy.replay.MAX_POINTS` points). Pass
        False where the emulators are not of the simulator that ``run_sweep`` runs (a test's
        stand-ins) or the outcomes were drawn from the emulators themselves.
        When the replay is what detected the discrepancy, a name must also replay the measured
        outcomes at some φ of its interval
        (:func:`~attainment_lite.discrepancy.replay.confirm_by_replay`), or it is withdrawn.
        Where the failure reasons' check refutes the best candidate, the same replay of it
        decides instead of the reason model (an emulator whose error is not counted): the
        candidate is named when some φ of its interval replays the outcomes.
    times_interval : bool, default False
        For a single name given, also read its φ from the successes' times up to a speed factor
        (:func:`~attainment_lite.discrepancy.time_interval.times_interval`, on the range its
        checks search, widened: :func:`~attainment_lite.discrepancy.time_interval.search_range`): reported beside the
        interval, changing no verdict. It costs seven re-runs of up to 40 successes (five φ, and the two ends again).
    time_runner, replay_runner, n_jobs : the re-simulations' runners (callable(effect, φ) -> runner
        for the named effect's, as ``time_check``'s ``runner``; the nominal one for ``replay_test``)
        and workers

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
        tried, None otherwise; a named pair makes the verdict ``explained_by_pair`` -- no *single* effect
        explains the trials, a single name is withdrawn -- and leads its reason), ``time_check``
        (its result when a name was checked, None otherwise), ``times_interval`` (its result, given
        ``times_interval`` and a single name; None otherwise), ``replay_check`` (the name replayed,
        when the replay had detected the discrepancy or the reasons' check refuted it; None
        otherwise), and ``named``
        (:func:`named_cause`: what the diagnosis names).
    """
    X = measured[list(AXES)]
    y = measured["success"].to_numpy(bool)
    profiles = profile_matrices(X, emulators) if profiles is None else profiles
    if bases is None and has_error_model(emulators):
        bases = emulators.bases(X)
    marginal = None if bases is None else marginal_evidence(y, emulators, bases)
    detection = detect(measured, emulators, n_boot=n_boot, seed=seed, profiles=profiles, bases=bases,
                       marginal=marginal)
    if replay:  # skipped where the emulators' legs alone detect: the replay could only lower p further
        needed = 3 * min(detection["deviance_p"], detection["catalogue_lr_p"]) >= ALPHA
        detection = with_replay(detection, replay_test(measured, runner=replay_runner, n_boot=n_boot, seed=seed + 5,
                                                       n_jobs=n_jobs) if needed else None)
    with_reasons = reasons is not None and has_reasons(measured)
    candidates = fit_effects(measured, emulators, profiles=profiles, seed=seed, credible=credible, bases=bases,
                             marginal=marginal, reasons=reasons if with_reasons else None)
    best, second = candidates.iloc[0], candidates.iloc[1]
    report = {"verdict": None, "effect": None, "phi": None, "phi_interval": None,
              "p_value": detection["p_value"], "candidates": candidates.to_dict("records"),
              "ambiguous_between": None, "separating_points": None, "fit_after_p": None,
              "n_trials": int(len(y)), "detection": detection, "reason_check": None, "pair": None,
              "named": None, "other_log_bf": None, "check": None, "time_check": None, "replay_check": None,
              "times_interval": None}
    if with_reasons:
        report["reason_check"] = reason_check(measured, reasons, report["candidates"],
                                              n_boot=n_boot, seed=seed + 2, alpha=ALPHA)
    if detection["p_value"] >= ALPHA:
        report.update(verdict="no_discrepancy", reason=(
            f"the measured outcomes are consistent with the nominal simulator (p = {detection['p_value']:.3g})"))
        report["named"] = named_cause(report)
        return report
    check = _check_best(measured, emulators, profiles, bases, best, reasons if with_reasons else None,
                        n_boot=n_boot, seed=seed + 1)
    report["check"] = check
    report["fit_after_p"] = fit_after_p = check["p_value"]
    if with_reasons:  # the reasons' part of the check, φ refitted per replicate, is the one that decides
        rc, pv = report["reason_check"], check["p_values"]
        combined = min(1.0, 2 * min(pv["reason_deviance"], pv["reason_counts"]))
        rc.update(p_value=pv["reason_deviance"], counts_p_value=pv["reason_counts"], combined_p_value=combined,
                  agrees=bool(check["p_value"] >= ALPHA or min(pv, key=pv.get).startswith("success")),
                  refitted=True)
    if bases is not None:
        other = other_log_evidence(y, X, bases[(NOMINAL, None)]) - marginal["l0"]
        report["other_log_bf"] = other
    else:
        other = -np.inf
    worst = min(check["p_values"], key=check["p_values"].get)
    replayed = dict(runner=time_runner, n_boot=n_boot, seed=seed + 6, n_jobs=n_jobs)  # a name's replay, wherever read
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
    # the rules for "other" were written after its evidence was computed on the bench's cases
    # (where it never beats a catalogue name); a name needs more evidence than it, as than the runner-up
    elif other - best.log_bf >= STRONG_LOG_BF:
        report.update(verdict="unexplained", reason=(
            f"the simulator is wrong (p = {detection['p_value']:.3g}), and a free-form discrepancy explains the "
            f"trials better than any catalogued effect (Bayes factor {bayes_factor_text(other - best.log_bf)} over "
            f"the best, {best.effect}): a cause outside the catalogue"))
    elif other > best.log_bf:
        report.update(verdict="ambiguous", ambiguous_between=[best.effect, OTHER], reason=(
            f"{best.effect} and a cause outside the catalogue (a free-form discrepancy) explain the measured trials "
            f"about equally (Bayes factor of the free-form one over {best.effect} "
            f"{bayes_factor_text(other - best.log_bf)})"))
    elif (fit_after_p < ALPHA and worst.startswith("reason")
          and not (replay and _replay_name(report, measured, best, **replayed))):
        report.update(verdict="unexplained", reason=(
            f"{best.effect} = {best.phi:.3g} fits best, but the failures' reasons disagree with it (check with φ "
            f"refitted in every replicate, p = {fit_after_p:.3g}"
            + ("" if report["replay_check"] is None else f"; and {report['replay_check']['reason']}")
            + "): a cause outside the catalogue whose successes look like this effect's, or more than one"))
    elif fit_after_p < ALPHA and not worst.startswith("reason"):
        report.update(verdict="unexplained", reason=(
            f"{best.effect} = {best.phi:.3g} fits best, but the measured outcomes still disagree with the "
            f"simulator extended by it (check with φ refitted in every replicate, p = {fit_after_p:.3g}): a cause "
            "outside the catalogue, or more than one"))
    else:
        report.update(verdict="explained", effect=best.effect, phi=float(best.phi),
                      phi_interval=[float(best.phi_low), float(best.phi_high)], reason=(
                          f"{best.effect} = {best.phi:.3g} ({credible:.0%} interval {best.phi_low:.3g}–{best.phi_high:.3g}; "
                          f"nominal {best.nominal_phi:.3g}); Bayes factor {bayes_factor_text(best.log_bf)} over nominal "
                          f"and {bayes_factor_text(best.log_bf - second.log_bf)} over {second.effect}. The name is the "
                          "catalogued effect that reproduces the measurements: a cause outside the catalogue with "
                          "the same signature cannot be excluded"
                          + ("" if report["replay_check"] is None else (
                              ". The reason model's check disagreed (p = "
                              f"{fit_after_p:.3g}), but {report['replay_check']['reason']}: the simulator, not its "
                              "reason model, decides"))))
        if check_times and has_times(measured):
            timing = time_check(measured, best.effect, _interval_phis(best),
                                runner=time_runner, n_jobs=n_jobs, seed=seed + 4)
            report["time_check"] = timing
            if not timing["agrees"]:
                _withdraw(report, f"{best.effect} = {best.phi:.3g} fits best, but {timing['reason']}: a cause "
                          "outside the catalogue, or more than one cause, whose successes look like this effect's")
        if report["verdict"] == "explained" and detection.get("replay") is not None and report["replay_check"] is None:
            # the replay saw what the emulators did not: the name must answer it on the same terms
            if not _replay_name(report, measured, best, **replayed):
                _withdraw(report, f"{best.effect} = {best.phi:.3g} fits best, but {report['replay_check']['reason']}: "
                          "a cause outside the catalogue, or more than one cause")
    if pairs:
        # the pairs read success alone: compared with the single effects' evidence on success, on the same terms
        single = best_single_log_bf(marginal) if bases is not None else float(candidates["log_bf_trialwise"].max())
        pair = explain_pair(measured, emulators, single, profiles=profiles, bases=bases, marginal=marginal,
                            n_boot=n_boot, seed=seed + 3, credible=credible)
        report["pair"] = pair
        if pair["named"]:  # a single name, if any, is withdrawn: one effect does not explain the trials
            report.update(verdict="explained_by_pair", effect=None, phi=None, phi_interval=None,
                          ambiguous_between=None, separating_points=None,
                          reason=f"no single catalogued effect explains the measured trials; {pair['reason']}")
    if times_interval and report["verdict"] == "explained" and has_times(measured):
        low, high = search_range(best.effect, best.check_low, best.check_high)
        report["times_interval"] = read_times_interval(measured, best.effect, low, high, runner=time_runner,
                                                       n_jobs=n_jobs, seed=seed + 6)
    report["named"] = named_cause(report)
    return report


#: How many evenly spaced φ of the checks' range (its ends included) a name's re-simulation tries after φ̂.
REPLAY_PHIS = 5


def _interval_phis(best, k: int = REPLAY_PHIS) -> list:
    """The φ a re-simulation of a name tries, in order: φ̂, then ``k`` evenly spaced φ of the range its checks
    search (its ends included), nearest φ̂ first.

    The name is withdrawn only when every φ tried disagrees; the test is exact at the true φ, so
    the closer some φ tried lies to it, the nearer the withdrawal is to a test of "the effect at
    some φ of the interval". Until 2026-12-25 the ends and φ̂ alone were tried, in ascending order:
    on the lab bench a torque limit of 57.9 N·m (φ̂ 50, range 41.2-62.3) was withdrawn, the
    nearest φ tried 4.4 N·m from it. φ̂ first stops at one replay when it agrees.
    """
    grid = np.linspace(best.check_low, best.check_high, k)
    phis = [float(best.phi)]
    for v in grid[np.argsort(np.abs(grid - best.phi), kind="stable")]:
        if not np.isclose(v, phis).any():  # φ̂ itself, or a range of one value, is tried once
            phis.append(float(v))
    return phis


def _replay_name(report: dict, measured, best, **kwargs) -> bool:
    """Whether the simulator extended by the best candidate replays the measured outcomes at some φ of its interval.

    :func:`~attainment_lite.discrepancy.replay.confirm_by_replay` (an exact test on success and
    reasons); its result is kept as the report's ``replay_check``. Read where the replay had
    detected the discrepancy, and where the reasons' check alone refutes the candidate: that
    check reads the reason model, an emulator whose own error is not counted (at the lab's
    Ki ≈ 0, Kd = 0 corner it is biased, and it refuted right names there).
    """
    report["replay_check"] = confirm = confirm_by_replay(measured, best.effect, _interval_phis(best), **kwargs)
    return bool(confirm["agrees"])


def _withdraw(report: dict, reason: str) -> None:
    """A name that a re-simulation contradicts is withdrawn: the verdict becomes ``unexplained``."""
    report.update(verdict="unexplained", effect=None, phi=None, phi_interval=None, reason=reason)


def _check_best(measured, emulators, profiles, bases, best, reasons, *, n_boot, seed) -> dict:
    """:func:`~attainment_lite.discrepancy.criticism.predictive_check` of the best candidate at its φ̂."""
    X = measured[list(AXES)]
    prof = profiles[best.effect]
    j = int(np.argmin(np.abs(prof["phi"] - best.phi)))
    basis = emulators.effect_bases(bases, best.effect, [best.phi])[0] if bases is not None else None
    kwargs = {}
    if reasons is not None:
        kwargs = {"reasons": reasons.profile(X, best.effect, prof["phi"]), "codes": reason_codes(measured)}
    return predictive_check(measured["success"].to_numpy(bool), X, prof["p"], j, basis, phi=prof["phi"],
                            n_boot=n_boot, seed=seed, **kwargs)


def named_cause(report: dict):
    """What a diagnosis names: the effect (``explained``), the two effects of a named pair, or None.

    The one rule that the command line, the benches and the chapter read (through the
    report's ``named`` key) instead of working it out from the verdict and the pair.
    """
    if report["verdict"] == "explained":
        return report["effect"]
    pair = report.get("pair")
    if pair is not None and pair["named"]:  # the verdict is then explained_by_pair
        return list(pair["effects"])
    return None


def verdict_label(report: dict) -> str:
    """The diagnosis in one word: the named effect, ``"a+b"`` for a named pair, or the verdict."""
    named = report["named"]
    if named is None:
        return report["verdict"]
    return named if isinstance(named, str) else "+".join(named)
