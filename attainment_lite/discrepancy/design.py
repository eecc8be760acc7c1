"""Which trials next: choose the physical trials that best tell the causes apart.

Physical trials are the expensive part of a diagnosis. Given the trials measured so far
(none is legal), this module scores candidate points x by the **expected information
about the cause** their outcomes would give -- Bayesian optimal design for model
discrimination (Box and Hill 1967; Cavagnaro et al. 2010) -- and picks a batch of k.

The causes are the nominal simulator, each catalogue effect, and "other" (the nominal
simulator plus a free-form discrepancy, :mod:`~attainment_lite.discrepancy.other`).
Within an effect, φ is integrated over its posterior on a grid. A hypothesis h is a
cause with one φ; its outcome law at x is the emulator's *predictive* (its own error
integrated: :func:`~attainment_lite.discrepancy.uncertainty.predictive`), and with the
reason model each failure's reason too, so the outcome of a trial is one of success
and the failure reasons. The information of a batch S about the cause m is the mutual
information I(y_S; m) = E[log p(y_S | m) − log p(y_S)], estimated by Monte Carlo over
hypotheses drawn from the posterior and outcomes drawn from them (common random
numbers across candidates); the batch is chosen greedily, each next point the one that
adds most to the batch's joint information (so a batch does not repeat one question).

Approximations, stated: outcomes are independent given h (the emulator's error shared
between nearby points is in each marginal, not between them); "other" enters through
δ's prior predictive, not its posterior.

Lab constraints (:class:`LabConstraints`): allowed ramp settings, a batch that shares
one ice set-up, gains within limits. :func:`next_trials` returns the batch as a table a
lab can run; :func:`closed_loop` runs design → measure → diagnose against a twin until
the stopping rule (:func:`should_stop`) holds.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.special import logsumexp
from scipy.stats import qmc
from tqdm import tqdm

from ..runs.designs import points_design
from ..runs.measured import CopiedRowsWarning, validate_measured
from ..runs.sweep import run_sweep
from ..space import AXES, DESIGN_SPACE
from ..validation import check_positive_int, check_seed
from .emulator import NOMINAL
from .evidence import trapezoid_weights
from .explain import OTHER, explain
from .likelihood import has_error_model
from .other import AMPLITUDES, other_log_evidence
from .reasons import has_reasons, reason_profiles
from .time_model import time_separation
from .uncertainty import ErrorBasis, marginal_log_likelihood, predictive

__all__ = ["LabConstraints", "CausePosterior", "cause_posterior", "candidate_pool", "outcome_probabilities",
           "batch_information", "pair_information", "information_map",
           "next_trials", "start_trials", "should_stop", "closed_loop", "PHI_POINTS",
           "POOL_N", "N_SAMPLES", "START_N", "CONFIRM_P"]

#: φ values per effect in the hypotheses (evenly over the prior, the emulated values added).
PHI_POINTS = 13
#: Candidate points a batch is chosen from.
POOL_N = 256
#: Hypothesis-and-outcome draws of the Monte Carlo estimate of the information.
N_SAMPLES = 384
#: Trials of the space-filling start when nothing is measured yet.
START_N = 8
#: Success probability, under a name awaiting its trial-time check, of a confirming trial's point.
CONFIRM_P = 0.7
_ANGLE = AXES.index("angle_deg")


@dataclass(frozen=True)
class LabConstraints:
    """What a lab can run: ramp settings, one ice set-up per batch, gains within limits.

    Parameters
    ----------
    angles : sequence of float, optional
        The ramp's settings in degrees (None: any angle in the design range).
    same_ice : bool
        Every trial of a batch has the same ice state (laying ice costs more than changing gains).
    gains : mapping axis -> (low, high), optional
        Limits for ``kp``, ``ki``, ``kd`` inside the design ranges.
    """

    angles: tuple[float, ...] | None = None
    same_ice: bool = False
    gains: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.angles is not None:
            angles = tuple(float(a) for a in self.angles)
            low, high = DESIGN_SPACE["angle_deg"]
            bad = [a for a in angles if not (np.isfinite(a) and low <= a <= high)]
            if not angles or bad:
                raise ValueError(f"angles: expected ramp settings in [{low:g}, {high:g}] degrees; got {list(self.angles)!r}")
            object.__setattr__(self, "angles", tuple(sorted(set(angles))))
        for axis, limits in dict(self.gains).items():
            if axis not in ("kp", "ki", "kd"):
                raise ValueError(f"gains: limits are for 'kp', 'ki' or 'kd'; got {axis!r}")
            low, high = DESIGN_SPACE[axis]
            try:
                a, b = (float(v) for v in limits)
            except (TypeError, ValueError):
                raise ValueError(f"gains[{axis!r}]: expected (low, high); got {limits!r}") from None
            if not (low <= a < b <= high):
                raise ValueError(f"gains[{axis!r}]: expected low < high inside the design range "
                                 f"[{low:g}, {high:g}]; got ({a:g}, {b:g})")


@dataclass
class CausePosterior:
    """Hypotheses (cause, φ) with their posterior weights after the measured trials."""

    causes: list          # cause of each hypothesis
    phis: np.ndarray      # φ of each hypothesis (nan for nominal and other)
    log_weights: np.ndarray  # log posterior weight of each hypothesis (they sum to 1)

    def cause_probabilities(self) -> pd.Series:
        """P(cause | measured trials), the causes in catalogue order."""
        w = np.exp(self.log_weights)
        return pd.Series(w, index=self.causes).groupby(level=0, sort=False).sum()


def _hypothesis_grid(emulators) -> tuple[list, np.ndarray, np.ndarray]:
    """(cause, φ) of every hypothesis and its log prior: causes equally likely, φ uniform within each."""
    causes, phis, log_prior = [NOMINAL], [np.nan], [0.0]
    for effect, grid in emulators.grids_.items():
        phi = np.union1d(np.linspace(grid[0], grid[-1], PHI_POINTS), grid)
        causes += [effect] * len(phi)
        phis += list(phi)
        log_prior += list(np.log(trapezoid_weights(phi)))
    causes.append(OTHER)
    phis.append(np.nan)
    log_prior.append(0.0)
    n_causes = len(emulators.grids_) + 2
    return causes, np.array(phis), np.array(log_prior) - np.log(n_causes)


def _bases(emulators, X, causes, phis, *, joint: bool = True) -> list:
    """The latent basis of every hypothesis at the points X (other: the nominal one; its δ is added later).

    ``joint``: the joint posterior (for the likelihood of measured trials); otherwise each
    point's variance alone (for the predictive marginals of candidates).
    """
    bases = emulators.bases(X) if joint else emulators.marginal_bases(X)
    out = []
    for effect in dict.fromkeys(causes):
        if effect in (NOMINAL, OTHER):
            out.append(bases[(NOMINAL, None)])
        else:
            out += emulators.effect_bases(bases, effect, phis[np.array(causes) == effect])
    return out


def cause_posterior(measured: pd.DataFrame | None, emulators, *, reasons=None) -> CausePosterior:
    """The posterior over (cause, φ) after the measured trials (the prior when there are none).

    The likelihood of success is the marginal one (the emulator's error integrated), of the
    failure reasons the reason model's; "other" takes the evidence of the nominal simulator
    plus δ (:func:`~attainment_lite.discrepancy.other.other_log_evidence`).
    """
    if not has_error_model(emulators):
        raise ValueError("the design needs emulators with an error model (load_emulators()); got exact ones")
    causes, phis, log_w = _hypothesis_grid(emulators)
    if measured is not None and len(measured):
        X = measured[list(AXES)]
        y = measured["success"].to_numpy(bool)
        bases = _bases(emulators, X, causes, phis)
        ll = marginal_log_likelihood(y, bases[:-1])
        ll = np.append(ll, other_log_evidence(y, X, bases[-1]))
        if reasons is not None and has_reasons(measured):
            ll = ll + _reason_loglik(measured, reasons, causes, phis)
        log_w = log_w + ll
    return CausePosterior(causes, phis, log_w - logsumexp(log_w))


def _reason_probabilities(X, reasons, causes, phis) -> np.ndarray:
    """P(reason | failure, x, h) for every hypothesis: (H, n, len(REASONS)); nominal for nominal and other."""
    nominal = reasons.proba(X)
    out = []
    for effect in dict.fromkeys(causes):
        if effect in (NOMINAL, OTHER):
            out.append(nominal[None])
            continue
        out.append(reasons.profile(X, effect, phis[np.array(causes) == effect]))
    return np.concatenate(out)


def _reason_loglik(measured, reasons, causes, phis) -> np.ndarray:
    """Each hypothesis's reason log-likelihood, by the evidence's own :func:`~attainment_lite.discrepancy.reasons.reason_profiles`."""
    causes = np.array(causes)
    effects = [e for e in dict.fromkeys(causes) if e not in (NOMINAL, OTHER)]
    by_reason = reason_profiles(measured, reasons, {e: phis[causes == e] for e in effects})
    out = np.full(len(causes), by_reason["l0"])  # nominal and other: the nominal reasons
    for e in effects:
        out[causes == e] = by_reason["profiles"][e]
    return out


def candidate_pool(constraints: LabConstraints = LabConstraints(), *, n: int = POOL_N, seed: int = 0) -> pd.DataFrame:
    """Candidate points: a scrambled Sobol set over the design space, on the lab's settings and limits."""
    n, seed = check_positive_int(n, "n"), check_seed(seed)
    ranges = {a: tuple(constraints.gains.get(a, DESIGN_SPACE[a])) for a in AXES}
    m = max(1, int(np.ceil(np.log2(n))))  # a power of two keeps the Sobol set's balance; the first n are used
    u = qmc.Sobol(len(AXES), scramble=True, seed=seed).random_base2(m)[:n]
    cols = {}
    for i, a in enumerate(AXES):
        low, high = ranges[a]
        cols[a] = (u[:, i] >= 0.5).astype(int) if a == "ice" else low + u[:, i] * (high - low)
    pool = pd.DataFrame(cols)[list(AXES)]
    if constraints.angles is not None:
        settings = np.array(constraints.angles)
        pool["angle_deg"] = settings[np.minimum((u[:, _ANGLE] * len(settings)).astype(int), len(settings) - 1)]
    return pool


def outcome_probabilities(pool, emulators, posterior: CausePosterior, reasons) -> np.ndarray:
    """(H, n_pool, C): each hypothesis's law of a trial's outcome (success, then each failure reason)."""
    bases = _bases(emulators, pool, posterior.causes, posterior.phis, joint=False)
    p = np.stack([predictive(b) for b in bases])
    nominal = bases[-1]
    # other: δ's prior predictive (δ adds its variance to the nominal latent's), amplitudes given equal weight
    p[-1] = np.mean([predictive(ErrorBasis(nominal.mu, nominal.L, nominal.d + a * a)) for a in AMPLITUDES], axis=0)
    p = np.clip(p, 1e-6, 1 - 1e-6)
    if reasons is None:
        return np.stack([p, 1 - p], axis=-1)
    R = _reason_probabilities(pool, reasons, posterior.causes, posterior.phis)
    return np.concatenate([p[..., None], (1 - p)[..., None] * R], axis=-1)


def batch_information(O: np.ndarray, posterior: CausePosterior, chosen: list[int], *, n_samples: int = N_SAMPLES,
                      seed: int = 0) -> np.ndarray:
    """I(y_{chosen ∪ {x}}; cause) for every candidate x of the pool: an array (n_pool,) in nats.

    ``O`` is :func:`outcome_probabilities`'s (H, n_pool, C). Monte Carlo: hypotheses drawn
    from the posterior, outcomes from them, the same random numbers for every candidate.
    """
    rng = np.random.default_rng(seed)
    H, n_pool, C = O.shape
    w = np.exp(posterior.log_weights)
    h = rng.choice(H, size=n_samples, p=w / w.sum())
    cause_index = pd.factorize(pd.Index(posterior.causes))[0]
    logO = np.log(O)
    cum = np.cumsum(O, axis=-1)
    u = rng.random((n_samples, n_pool, 1))
    outcomes = np.minimum((u > cum[h]).sum(axis=-1), C - 1)                        # (S, n_pool)
    # log p(y_chosen | h') for every sample and hypothesis
    base = np.zeros((n_samples, H))
    for j in chosen:
        base += logO[:, j, :][:, outcomes[:, j]].T
    # add each candidate's outcome: (S, n_pool, H)
    cand = logO.transpose(1, 2, 0)[np.arange(n_pool)[None, :], outcomes]          # (S, n_pool, H)
    total = base[:, None, :] + cand + posterior.log_weights[None, None, :]          # log w_h p(y | h)
    # hypotheses of one cause are contiguous: log Σ_{h ∈ m} w_h p(y | h) for every cause at once
    starts = np.flatnonzero(np.r_[True, cause_index[1:] != cause_index[:-1]])
    peak = total.max(axis=-1, keepdims=True)
    log_joint_m = np.log(np.add.reduceat(np.exp(total - peak), starts, axis=-1)) + peak     # (S, n_pool, M)
    log_py = np.log(np.exp(log_joint_m - peak).sum(axis=-1)) + peak[..., 0]
    log_W = np.log(np.add.reduceat(np.exp(posterior.log_weights), starts))
    m = cause_index[h]
    log_pym = log_joint_m[np.arange(n_samples), :, m] - log_W[m][:, None]
    return np.mean(log_pym - log_py, axis=0)


def information_map(measured: pd.DataFrame | None, emulators, *, reasons=None, n_angle: int = 16, n_kp: int = 16,
                    ki: float | None = None, kd: float | None = None, seed: int = 0) -> pd.DataFrame:
    """What one more trial at each point of a grid of angle × Kp (both ice states) would tell about the cause.

    Ki and Kd are held at ``ki``/``kd`` (the middle of their design ranges by default).
    Columns: the point x and ``information`` (nats), for :func:`~attainment_lite.discrepancy.figures.plot_information_map`.
    """
    n_angle, n_kp = check_positive_int(n_angle, "n_angle"), check_positive_int(n_kp, "n_kp")
    fixed = {"ki": float(np.mean(DESIGN_SPACE["ki"])) if ki is None else float(ki),
             "kd": float(np.mean(DESIGN_SPACE["kd"])) if kd is None else float(kd)}
    angles = np.linspace(*DESIGN_SPACE["angle_deg"], n_angle)
    kps = np.linspace(*DESIGN_SPACE["kp"], n_kp)
    grid = pd.DataFrame([{"ice": ice, "angle_deg": a, "kp": k, **fixed} for ice in (0, 1) for k in kps for a in angles])
    grid = grid[list(AXES)]
    posterior = cause_posterior(measured, emulators, reasons=reasons)
    O = outcome_probabilities(grid, emulators, posterior, reasons)
    return grid.assign(information=batch_information(O, posterior, [], seed=seed))


def _greedy(O, posterior, k, seed, allowed=None, progress: bool = False) -> tuple[list[int], list[float]]:
    """The batch chosen one point at a time, each the one that adds most to the batch's information."""
    chosen, gains, current = [], [], 0.0
    for _ in tqdm(range(k), desc="next trials", unit="trial", disable=not progress, leave=False):
        info = batch_information(O, posterior, chosen, seed=seed)
        if allowed is not None:
            info = np.where(allowed, info, -np.inf)
        j = int(np.argmax(info))
        chosen.append(j)
        gains.append(float(info[j] - current))
        current = float(info[j])
    return chosen, gains


def _likely_successes(O, posterior: CausePosterior, confirm, k: int) -> np.ndarray:
    """The pool points where the cause ``confirm`` = (effect, φ) succeeds with probability ≥ :data:`CONFIRM_P`.

    The hypothesis of that effect nearest φ gives the probability; where fewer than ``k``
    points reach it, the ``k`` likeliest are allowed.
    """
    effect, phi = confirm
    causes = np.array(posterior.causes)
    if effect not in set(causes) or effect in (NOMINAL, OTHER):
        raise ValueError(f"confirm: expected (a catalogue effect, φ); got {confirm!r}")
    if not np.isfinite(float(phi)):
        raise ValueError(f"confirm: φ must be a finite number; got {phi!r}")
    rows = np.flatnonzero(causes == effect)
    p = O[rows[np.argmin(np.abs(posterior.phis[rows] - float(phi)))], :, 0]
    return p >= min(CONFIRM_P, np.sort(p)[-min(k, len(p))])


def next_trials(measured: pd.DataFrame | None, emulators, k: int = 4, *, constraints: LabConstraints = LabConstraints(),
                reasons=None, seed: int = 0, pool_n: int = POOL_N, progress: bool = False,
                confirm: tuple[str, float] | None = None, times=None) -> pd.DataFrame:
    """The next ``k`` trials that tell the causes apart best, as a table a lab can run.

    Columns: the point x (:data:`~attainment_lite.space.AXES`), ``setup`` (the ice state and
    ramp setting: trials of one set-up run without changing the ramp), ``expected_information``
    (what the trial adds to the batch's information about the cause, nats, in the order
    chosen). ``attrs`` holds ``information`` (the batch's, nats), ``information_success_only``
    (the same batch were the failures' reasons not recorded), ``cause_probabilities`` (before
    the batch), ``separating`` (which measurement would separate the two leading causes: with
    ``times``, a :class:`~attainment_lite.discrepancy.time_model.TimeModel`, what the successes'
    times would add too; they do not choose the batch) and ``confirming`` (``confirm``, below).
    With nothing measured (``measured`` None or empty) the trials are chosen for the prior;
    a first batch of :data:`START_N` space-filling trials is the usual start (:func:`start_trials`).

    ``confirm`` = (effect, φ̂): a name the diagnosis gave whose trial-time check could not
    decide (too few measured successes to re-run). The batch is then chosen, still by its
    information, among points where that cause succeeds with probability ≥
    :data:`CONFIRM_P`: each trial likely adds a success whose time the check can compare.
    """
    k, seed = check_positive_int(k, "k"), check_seed(seed)
    posterior = cause_posterior(measured, emulators, reasons=reasons)
    pool = candidate_pool(constraints, n=pool_n, seed=seed)
    O = outcome_probabilities(pool, emulators, posterior, reasons)
    likely = np.ones(len(pool), bool) if confirm is None else _likely_successes(O, posterior, confirm, k)
    if constraints.same_ice:
        options = []
        for ice in (0, 1):
            allowed = (pool["ice"].to_numpy() == ice) & likely
            if allowed.any():
                chosen, gains = _greedy(O, posterior, k, seed, allowed, progress)
                options.append((sum(gains), chosen, gains))
        _, chosen, gains = max(options, key=lambda o: o[0])
    else:
        chosen, gains = _greedy(O, posterior, k, seed, None if confirm is None else likely, progress=progress)
    table = pool.iloc[chosen].reset_index(drop=True)
    table.insert(len(AXES), "setup", [f"{'ice' if r.ice else 'no ice'}, ramp {r.angle_deg:.3g}°" for r in table.itertuples()])
    table["expected_information"] = gains
    success_only = _success_only(O)
    table.attrs.update(
        information=float(sum(gains)),
        information_success_only=float(batch_information(success_only, posterior, chosen[:-1], seed=seed)[chosen[-1]])
        if reasons is not None else float(sum(gains)),
        cause_probabilities=posterior.cause_probabilities().to_dict(), confirming=confirm,
        separating=_separating_measurement(posterior, O, chosen, reasons is not None, seed=seed, pool=pool,
                                           times=times))
    return table


def _success_only(O: np.ndarray) -> np.ndarray:
    """The outcome laws with the failure reasons merged: success or failure only."""
    return np.concatenate([O[..., :1], 1 - O[..., :1]], axis=-1)


def pair_information(O: np.ndarray, posterior: CausePosterior, chosen: list[int], a: str, b: str, *,
                     seed: int = 0) -> dict:
    """What the batch ``chosen`` tells between causes ``a`` and ``b`` alone (the posterior kept to those two).

    Returns ``{"with_reasons": nats, "success_only": nats}`` (equal when ``O`` holds success only).
    """
    keep = np.isin(np.array(posterior.causes), [a, b])
    sub = CausePosterior([c for c, k in zip(posterior.causes, keep) if k], posterior.phis[keep],
                         posterior.log_weights[keep] - logsumexp(posterior.log_weights[keep]))
    O = O[keep]
    last, rest = chosen[-1], chosen[:-1]
    return {"with_reasons": float(batch_information(O, sub, rest, seed=seed)[last]),
            "success_only": float(batch_information(_success_only(O), sub, rest, seed=seed)[last])}


def _likeliest(posterior: CausePosterior, cause: str) -> int:
    """The index of the cause's likeliest hypothesis."""
    rows = np.flatnonzero(np.array(posterior.causes) == cause)
    return int(rows[np.argmax(posterior.log_weights[rows])])


def _leading_law(posterior: CausePosterior, cause: str, times) -> tuple | None:
    """(effect, φ) of the cause's likeliest hypothesis, for the time model; None for "other" (δ says nothing of times)."""
    if cause == OTHER:
        return None
    if cause == NOMINAL:
        return (NOMINAL, None)
    phi = float(posterior.phis[_likeliest(posterior, cause)])
    grid = times.grids_[cause]
    return (cause, float(np.clip(phi, grid[0], grid[-1])))


def _time_words(posterior: CausePosterior, O, chosen, a: str, b: str, pool: pd.DataFrame, times) -> str:
    """What the successes' times at the batch would add between the leading causes ``a`` and ``b``, in words.

    Both figures are expected log Bayes factors between the two (each at its likeliest φ, averaged
    over which is true: ½ [KL(a ‖ b) + KL(b ‖ a)]): the outcomes' from ``O``, the times' from
    :func:`~attainment_lite.discrepancy.time_model.time_separation`.
    """
    laws = {c: _leading_law(posterior, c, times) for c in (a, b)}
    if None in laws.values():
        return "; the trial times cannot speak to 'other' (its δ changes success, not times)"
    law = {c: O[_likeliest(posterior, c)][chosen] for c in (a, b)}   # (points, outcomes)
    outcomes = float(0.5 * np.sum((law[a] - law[b]) * np.log(law[a] / law[b])))
    nats = float(time_separation(pool.iloc[chosen], times, laws[a], laws[b], law[a][:, 0], law[b][:, 0]).sum())
    words = (f"; as an expected log Bayes factor between them at each one's likeliest φ, this batch's outcomes "
             f"give {outcomes:.3f} nats and its successes' times about {nats:.3f} more (the time model's estimate; "
             f"the diagnosis weighs the times only in its re-simulation check)")
    if nats > outcomes:
        words += ": the times separate them more than the outcomes do, so log each success's time"
    return words


def _separating_measurement(posterior: CausePosterior, O, chosen, with_reasons: bool, seed: int = 0,
                            pool: pd.DataFrame | None = None, times=None) -> str:
    """Which measurement would tell the two leading causes apart, in words, from what the batch tells between them.

    With a time model (:class:`~attainment_lite.discrepancy.time_model.TimeModel`) and the pool the
    batch ``chosen`` indexes, the words say what the successes' times would add between them too.
    """
    probs = posterior.cause_probabilities().sort_values(ascending=False)
    a, b = probs.index[:2]
    words = f"the leading causes are {a} ({probs[a]:.2f}) and {b} ({probs[b]:.2f})"
    info = pair_information(O, posterior, chosen, a, b, seed=seed)
    if with_reasons:
        words += (f"; between them this batch tells {info['with_reasons']:.3f} nats, "
                  f"{info['success_only']:.3f} from success alone")
        if info["with_reasons"] > 0 and info["success_only"] < 0.25 * info["with_reasons"]:
            words += ": success alone hardly separates them, the failures' reasons do (record them)"
        else:
            words += ": record the failures' reasons too"
    else:
        words += f"; between them this batch tells {info['success_only']:.3f} nats (the trials' reasons would add more)"
    if "angle_bias" in (a, b):
        words += ("; a camera reading of the ramp's angle (the mapping chapter's predictor) tells an angle bias "
                  "apart from the others directly")
    if times is None or pool is None:
        return words + "; the trial times are not weighed here (no time model given)"
    return words + _time_words(posterior, O if with_reasons else _success_only(O), chosen, a, b, pool, times)


def start_trials(k: int = START_N, *, constraints: LabConstraints = LabConstraints(), seed: int = 0) -> pd.DataFrame:
    """A space-filling first batch (nothing measured yet): the pool's first ``k`` points, a Sobol set."""
    pool = candidate_pool(constraints, n=check_positive_int(k, "k"), seed=seed)
    if constraints.same_ice:
        pool["ice"] = int(pool["ice"].iloc[0])
    pool.insert(len(AXES), "setup", [f"{'ice' if r.ice else 'no ice'}, ramp {r.angle_deg:.3g}°" for r in pool.itertuples()])
    pool["expected_information"] = np.nan
    return pool


def _time_checked(report: dict) -> bool:
    """Whether a name's trial-time check could decide (or there was none to run: no times, or switched off)."""
    timing = report.get("time_check")
    return timing is None or timing["decided"]


def _awaiting_time_check(report: dict | None) -> tuple[str, float] | None:
    """(effect, φ̂) of a single name whose trial-time check could not decide yet, else None."""
    if report is None or report["verdict"] != "explained" or _time_checked(report):
        return None
    return report["effect"], float(report["phi"])


def should_stop(report: dict | None, next_information: float | None, n_trials: int, *, budget: int,
                min_information: float = 0.001, leading_cause: str | None = None) -> str | None:
    """Why to stop, or None: a name with its margin, the budget, or nothing left to learn about the cause.

    A name stops the loop only when the diagnosis gives it with its own margins (Bayes
    factor 20 over nominal, the runner-up and "other"; the predictive check passed).
    Too little information in the next batch (below ``min_information`` nats) stops it only
    while the leading cause is the nominal simulator: then more trials would not change
    the verdict. When the design's posterior already holds one effect but the diagnosis
    has not named it yet (its test and margins ask more), the loop goes on. Nor does a name
    whose trial-time check could not decide (no φ with
    :data:`~attainment_lite.discrepancy.times.MIN_PAIRS` successes both measured and re-run): a
    name reached on a dozen trials has passed a check with no power, and a cause outside the
    catalogue with the name's success signature (a heavier wheel rotor for a torque limit)
    is told apart by its times only; the loop goes on until the check can speak or the budget ends,
    its next batches chosen where the name predicts successes (:func:`next_trials`' ``confirm``).
    """
    if report is not None and report["named"] is not None and _time_checked(report):
        return "named"
    if n_trials >= budget:
        return "budget"
    if (next_information is not None and next_information < min_information
            and leading_cause in (None, NOMINAL)):
        return "no_information"
    return None


def closed_loop(twin, emulators, *, k: int = 4, budget: int = 150, start_n: int = START_N,
                reasons=None, constraints: LabConstraints = LabConstraints(), seed: int = 0,
                n_boot: int = 500, min_information: float = 0.001, measured: pd.DataFrame | None = None,
                progress=None) -> dict:
    """Design → measure → diagnose against a twin until :func:`should_stop`.

    ``twin`` runs the trials (a :class:`~attainment_lite.sim.effects.Twin` with hidden
    effects, or a changed world for a cause outside the catalogue). ``measured``: trials
    already measured (the loop designs from them instead of a space-filling start). Returns
    ``history`` (a table: ``batch``, ``n_trials``, ``verdict``, ``named``, ``information`` of
    the batch that followed, and P(cause) columns), ``measured`` (every trial), ``report``
    (the last diagnosis, of whatever was measured, one outcome only included) and ``stopped`` (why).
    ``progress`` is called with each history row. The batches' diagnoses read the emulators
    alone; the last one, when it names nothing, also replays the trials on the nominal
    simulator (:mod:`~attainment_lite.discrepancy.replay`): one test of the final set, where
    a replay at every batch would add up the false alarms of repeated looks.
    """
    k, budget, seed = check_positive_int(k, "k"), check_positive_int(budget, "budget"), check_seed(seed)
    rows, report = [], None
    columns = [*AXES, "success", "failure_reason", "time_s"]
    if measured is not None:
        measured = measured[[c for c in columns if c in measured.columns]].copy()
    batch_points = None if measured is not None else start_trials(start_n, constraints=constraints, seed=seed)
    for batch in range(10_000):
        if batch_points is not None:
            design = points_design(batch_points[list(AXES)], seed=seed * 7919 + batch)
            trials = run_sweep(design, runner=twin, n_jobs=1, progress=False)
            table = trials[columns].copy()
            table["failure_reason"] = table["failure_reason"].astype(str)
            measured = table if measured is None else pd.concat([measured, table], ignore_index=True)
        measured = measured.reset_index(drop=True)
        measured["trial_id"] = [f"m{i:04d}" for i in range(len(measured))]
        with warnings.catch_warnings():
            # a twin repeats a point chosen twice, often to the last digit of its time (whole physics steps)
            warnings.simplefilter("ignore", CopiedRowsWarning)
            checked = validate_measured(measured[["trial_id", *[c for c in columns if c in measured.columns]]],
                                        min_trials=1, both_outcomes=False)
        # every look at a growing set is one more chance of a false alarm: the batches' diagnoses wait for
        # both outcomes and read the emulators alone; the last one reads whatever was measured and adds
        # the replay on the simulator (one test of the final trials, not one per batch)
        both = 0 < checked["success"].sum() < len(checked)
        report = explain(checked, emulators, n_boot=n_boot, seed=seed, reasons=reasons, pairs=False,
                         replay=False) if both else None
        reason = should_stop(report, None, len(checked), budget=budget, min_information=min_information)
        nxt, information = None, None
        if reason is None:
            confirm = _awaiting_time_check(report)
            nxt = next_trials(checked, emulators, min(k, budget - len(checked)), constraints=constraints,
                              reasons=reasons, seed=seed + batch + 1, confirm=confirm)
            probs, information = pd.Series(nxt.attrs["cause_probabilities"]), nxt.attrs["information"]
            reason = should_stop(report, information, len(checked), budget=budget,
                                 min_information=min_information, leading_cause=str(probs.idxmax()))
            if reason is None and information < min_information and confirm is None:
                # nothing the design could tell apart: a space-filling batch serves the diagnosis's own test
                nxt = start_trials(len(nxt), constraints=constraints, seed=seed + 1000 + batch)
        else:
            probs = cause_posterior(checked, emulators, reasons=reasons).cause_probabilities()
        if reason is not None and (report is None or report["named"] is None):  # the last: the replay included
            report = explain(checked, emulators, n_boot=n_boot, seed=seed, reasons=reasons, pairs=False)
        rows.append({"batch": batch, "n_trials": len(checked), "verdict": None if report is None else report["verdict"],
                     "named": None if report is None else report["named"],
                     "information": information,
                     **{f"p_{c}": float(v) for c, v in probs.items()}})
        if progress is not None:
            progress(rows[-1])
        if reason is not None:
            return {"history": pd.DataFrame(rows), "measured": checked, "report": report, "stopped": reason}
        batch_points = nxt
    raise RuntimeError("closed_loop: no stop after 10 000 batches")
