"""Failure reasons as evidence: P(reason | failure, x, effect, φ) from the committed emulator runs.

Success alone cannot tell apart causes with the same success signature (a less grippy
ramp reads as an angle bias, a heavier wheel rotor as a lower torque limit). The
measured failures' reasons (slid back, stalled, slipped off the side, flipped, timed out)
can: here they are scored under each candidate that :func:`~attainment_lite.discrepancy.explain.explain`
fitted on success, and tested under the best one.

The model: for each emulator run (the nominal one, and each effect at each grid value),
a k-nearest-neighbour estimate over the run's *failing* trials in scaled x (each axis over
its design range, :func:`attainment_lite.space.unit_scaled`), shrunk towards the run's
overall reason frequencies (themselves smoothed, so no reason has probability 0); between
grid values of φ the two neighbouring runs' probabilities are mixed linearly in φ, and the
nominal value of φ is the nominal run. It is fitted once per process
(:func:`load_reason_model`), keyed by the data file's SHA-256.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..runs.datasets import fit_once
from ..sim.effects import EFFECTS, nominal_value
from ..space import AXES, unit_scaled
from ..trials_table import FAILURE_REASONS
from ..validation import check_positive_int, check_probability, check_seed
from .emulator import NOMINAL, bracket_one, grid_bracket

__all__ = ["REASONS", "REASON_TRUST", "ReasonModel", "load_reason_model", "has_reasons", "reason_log_likelihood",
           "reason_profiles", "doubted_reason_loglik", "reason_codes", "reason_check"]

#: The failure reasons, in the order of the model's probability columns ("none" is a success).
REASONS: tuple[str, ...] = tuple(r for r in FAILURE_REASONS if r != "none")
# k and strength maximise the held-out reason log-likelihood on the committed runs (4 folds of their
# design points; k in 5-40, strength in 1-8); there the check's level at the runs' own φ was 0.02.
_K = 15          # neighbours: about a tenth of a run's failures on one surface
_STRENGTH = 2.0  # pseudo-trials of the run's overall frequencies added to the k neighbours
_FLOOR = 0.5     # pseudo-count of every reason in the run's overall frequencies (none is impossible)
#: Probability that the reason model is right, in φ's posterior within an effect: the posterior is the mixture
#: REASON_TRUST p(φ | success, reasons) + (1 − REASON_TRUST) p(φ | success), since the model's own error (a kNN
#: estimate, blended linearly in φ between runs) is not counted. The largest of 0.25, 0.5, 0.75, 0.9 whose 90 %
#: interval covered at least 90 % of 90 held-out simulated cases and whose 99 % interval missed at most one, by a
#: rule written before it ran (``benchmarks/bench_reason_weight.py``; its third run chose 0.9 at 81 of 90 with
#: intervals of whole grid cells; its fourth, 2026-12-24, with the exact highest-density interval, 0.75: 87 of 90
#: at 90 %, where 0.9 held 76; no miss at 99 %). The diagnosis's Bayes factors read the same mixture (:func:`doubted_reason_loglik`); the
#: design's posterior over causes, which only chooses trials, takes the reasons at their word (doubting them
#: there left the design chapter's hidden angle bias `ambiguous` after its 40 trials, named at 32 without).
REASON_TRUST = 0.75


class _RunEstimate:
    """One run's smoothed kNN estimate of P(reason | failure, x)."""

    def __init__(self, X: np.ndarray, codes: np.ndarray, k: int, strength: float, floor: float):
        # deferred: scikit-learn estimators cost up to 2 s at import
        from sklearn.neighbors import NearestNeighbors

        counts = np.bincount(codes, minlength=len(REASONS))
        self.base = (counts + floor) / (counts.sum() + floor * len(REASONS))
        self.k, self.strength, self.codes = min(k, len(codes)), strength, codes
        self.nn = NearestNeighbors(n_neighbors=self.k).fit(X) if self.k else None

    def proba(self, Xs: np.ndarray) -> np.ndarray:
        if self.nn is None or not len(Xs):
            return np.tile(self.base, (len(Xs), 1))
        idx = self.nn.kneighbors(Xs, return_distance=False)
        near = (self.codes[idx][..., None] == np.arange(len(REASONS))).sum(axis=1)
        return (near + self.strength * self.base) / (self.k + self.strength)


class ReasonModel:
    """P(reason | failure, x, effect, φ), fitted once from the emulator runs.

    Parameters
    ----------
    k : int
        Neighbours in each run's failing trials.
    strength : float
        Weight, in trials, of the run's overall reason frequencies against the k neighbours.
    floor : float
        Pseudo-count of every reason in a run's overall frequencies.

    Attributes
    ----------
    grids_ : dict effect -> ndarray
        The φ values with a run, the nominal value included, sorted (as the emulators' grids).
    nominal_values_ : dict effect -> float
        φ of the nominal simulator.
    """

    def __init__(self, k: int = _K, strength: float = _STRENGTH, floor: float = _FLOOR):
        if not (isinstance(k, (int, np.integer)) and k >= 1):
            raise ValueError(f"k must be a positive integer; got {k!r}")
        if not (np.isfinite(strength) and strength > 0 and np.isfinite(floor) and floor > 0):
            raise ValueError(f"strength and floor must be positive; got {strength!r} and {floor!r}")
        self.k, self.strength, self.floor = int(k), float(strength), float(floor)

    def fit(self, runs: pd.DataFrame) -> "ReasonModel":
        """One estimate per run of the emulators table (columns ``effect``, ``effect_value``, ``failure_reason``)."""
        missing = [c for c in ("effect", "effect_value", "success", "failure_reason", *AXES) if c not in runs.columns]
        if missing:
            raise ValueError(f"emulator runs lack column(s) {missing}; expected the 'emulators' data set")
        fail = runs[~runs["success"].to_numpy(bool)]
        reasons = fail["failure_reason"].astype(str)
        unknown = sorted(set(reasons) - set(REASONS))
        if unknown:
            raise ValueError(f"emulator runs: column 'failure_reason' holds {unknown} on failed trials; "
                             f"expected one of {REASONS}")
        codes = reasons.map({r: i for i, r in enumerate(REASONS)}).to_numpy(int)
        Xs = unit_scaled(fail)
        estimate = lambda mask: _RunEstimate(Xs[mask], codes[mask], self.k, self.strength, self.floor)  # noqa: E731
        if not (runs["effect"] == NOMINAL).any():
            raise ValueError("emulator runs have no nominal run (effect == 'nominal')")
        effect, value = fail["effect"].to_numpy(), fail["effect_value"].to_numpy(float)
        self.runs_ = {(NOMINAL, None): estimate(effect == NOMINAL)}
        self.nominal_values_ = {e: nominal_value(e) for e in EFFECTS}
        self.grids_ = {}
        for name in EFFECTS:
            values = sorted(float(v) for v in runs.loc[runs["effect"] == name, "effect_value"].unique())
            if not values:
                raise ValueError(f"emulator runs have no run of effect {name!r}")
            for v in values:
                self.runs_[(name, v)] = estimate((effect == name) & (value == v))
            self.grids_[name] = np.array(sorted(values + [self.nominal_values_[name]]))
        return self

    def _run(self, effect: str, value: float) -> _RunEstimate:
        return self.runs_[(NOMINAL, None)] if value == self.nominal_values_[effect] else self.runs_[(effect, value)]

    def proba(self, X: pd.DataFrame, effect: str = NOMINAL, phi: float | None = None) -> np.ndarray:
        """P(reason | failure, x_i, effect, φ) as an array (n, len(REASONS)); ``effect="nominal"`` needs no φ."""
        Xs = unit_scaled(X)
        if effect == NOMINAL:
            return self.runs_[(NOMINAL, None)].proba(Xs)
        if effect not in self.grids_:
            raise ValueError(f"effect must be 'nominal' or one of {list(self.grids_)}; got {effect!r}")
        grid = self.grids_[effect]
        j, w = bracket_one(effect, grid, phi)
        low = self._run(effect, float(grid[j])).proba(Xs)
        return low if w == 0 else (1 - w) * low + w * self._run(effect, float(grid[j + 1])).proba(Xs)

    def profile(self, X: pd.DataFrame, effect: str, phis) -> np.ndarray:
        """P(reason | failure, x_i, effect, φ_j) for many φ at once: an array (J, n, len(REASONS)).

        The same numbers as :meth:`proba` at each φ, with each emulated run's estimate computed once.
        """
        phis = np.asarray(phis, float)
        if effect not in self.grids_:
            raise ValueError(f"effect must be one of {list(self.grids_)}; got {effect!r}")
        grid = self.grids_[effect]
        if not (np.all(np.isfinite(phis)) and phis.min(initial=grid[0]) >= grid[0] and phis.max(initial=grid[0]) <= grid[-1]):
            raise ValueError(f"{effect}: every φ must lie in the runs' range [{grid[0]:g}, {grid[-1]:g}]; "
                             f"got {phis.min():g} to {phis.max():g}")
        Xs = unit_scaled(X)
        at_grid = np.stack([self._run(effect, float(v)).proba(Xs) for v in grid])
        j, w = grid_bracket(grid, phis)
        w = w[:, None, None]
        return (1 - w) * at_grid[j] + w * at_grid[j + 1]




def load_reason_model(*, k: int = _K, strength: float = _STRENGTH, floor: float = _FLOOR) -> ReasonModel:
    """The reason model of the committed ``emulators`` data set, fitted once per process (keyed by its SHA-256)."""
    return fit_once("emulators", "ReasonModel", lambda runs: ReasonModel(k=k, strength=strength, floor=floor).fit(runs),
                    int(k), float(strength), float(floor))


def has_reasons(measured: pd.DataFrame) -> bool:
    """Whether a measured table carries the failure reason (column ``failure_reason``)."""
    return "failure_reason" in measured.columns


def _failures(measured: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """The failed trials' x and reason codes, every row's reason checked against its outcome."""
    col = "failure_reason"
    if not has_reasons(measured):
        raise ValueError("measured table has no column 'failure_reason'; the reason check needs each trial's reason")
    if "success" not in measured.columns or not pd.api.types.is_bool_dtype(measured["success"]):
        raise ValueError("measured table: column 'success' must be present and boolean")
    success = measured["success"].to_numpy(bool)
    raw = measured[col]
    labels = raw.astype(object).where(raw.notna(), None).to_numpy()
    ids = measured["trial_id"].to_numpy() if "trial_id" in measured.columns else measured.index.to_numpy()
    for i, (ok, r) in enumerate(zip(success, labels)):
        why = None
        if r not in FAILURE_REASONS:
            why = f"{r!r} is not a failure reason (expected one of {FAILURE_REASONS})"
        elif ok and r != "none":
            why = f"success is True but the reason is {r!r}; a success has reason 'none'"
        elif not ok and r == "none":
            why = f"a failed trial has reason 'none'; it needs one of {REASONS}"
        if why:
            raise ValueError(f"measured table, column {col!r}, row {ids[i]!r}: {why}")
    codes = np.array([REASONS.index(r) for r in labels[~success]], dtype=int)
    return measured.loc[~success, list(AXES)], codes


def reason_codes(measured: pd.DataFrame) -> np.ndarray:
    """Each row's failure reason as its index in :data:`REASONS`, −1 for a success (the rows checked as for the evidence)."""
    _, codes = _failures(measured)
    out = np.full(len(measured), -1, dtype=int)
    out[~measured["success"].to_numpy(bool)] = codes
    return out


def _loglik(P: np.ndarray, codes: np.ndarray) -> float:
    return float(np.log(P[np.arange(len(codes)), codes]).sum())


def reason_profiles(measured: pd.DataFrame, model: ReasonModel, phis_by_effect: Mapping) -> dict:
    """The failures' reason log-likelihood along each effect's φ grid, for the evidence.

    Returns ``{"l0": the nominal simulator's, "profiles": {effect: ℓ_r(φ_j) as an array}}`` for
    ``phis_by_effect`` ``{effect: φ grid}``; successes contribute nothing.
    """
    X, codes = _failures(measured)
    if not len(codes):
        return {"l0": 0.0, "profiles": {e: np.zeros(len(p)) for e, p in phis_by_effect.items()}}
    rows = np.arange(len(codes))
    out = {e: np.log(model.profile(X, e, phis)[:, rows, codes]).sum(axis=1) for e, phis in phis_by_effect.items()}
    return {"l0": _loglik(model.proba(X), codes), "profiles": out}


def doubted_reason_loglik(loglik, nominal_loglik: float) -> np.ndarray:
    """The failures' reason log-likelihood of each hypothesis, doubted: log[T e^ℓ + (1 − T) e^ℓ₀], T = REASON_TRUST.

    With probability T the reason model is right; otherwise it says nothing about the cause,
    and the reasons follow the nominal simulator's law (ℓ₀, ``nominal_loglik``) whatever the
    hypothesis -- so the nominal one keeps ℓ₀, and a reason model wrong about a hypothesis
    costs it at most log(1 − T) against what success says. Integrated over φ it is the
    evidence of the two models that φ's posterior in :func:`~attainment_lite.discrepancy.explain.fit_effects`
    mixes, with the same probabilities (that posterior keeps them as they are, where the
    evidence's own posterior would reweigh them by the data: see
    :func:`~attainment_lite.discrepancy.evidence.mixture_log_density`).
    """
    return np.logaddexp(np.log(REASON_TRUST) + np.asarray(loglik, float), np.log1p(-REASON_TRUST) + nominal_loglik)


def reason_log_likelihood(measured: pd.DataFrame, model: ReasonModel, effect: str = NOMINAL,
                          phi: float | None = None) -> float:
    """Σ over the measured failures of log P(reason | failure, x, effect, φ); successes contribute nothing."""
    X, codes = _failures(measured)
    return _loglik(model.proba(X, effect, phi), codes) if len(codes) else 0.0


def reason_check(measured: pd.DataFrame, model: ReasonModel, candidates, *, n_boot: int = 2000, seed: int = 0,
                 alpha: float = 0.05) -> dict:
    """The candidates scored by the failures' reasons, and the best one's goodness of fit.

    Parameters
    ----------
    candidates : list of mappings or DataFrame
        ``effect`` and ``phi`` (φ̂) of each candidate, best first (explain's ``candidates``).

    Returns
    -------
    dict
        ``n_failures``, ``counts`` (the measured reasons), ``expected`` (their expected counts under
        the best candidate), ``nominal_loglik``, ``candidates``
        (each ``effect``, ``phi``, ``loglik`` and ``loglik_gain`` over nominal, nats),
        ``best_effect``/``best_phi`` (the first candidate), ``deviance`` (−2 × its reason
        log-likelihood), ``p_value`` (parametric bootstrap of the reasons at the measured
        failures, ``n_boot`` draws from ``seed``), ``pearson`` and ``counts_p_value`` (the
        same test with the Pearson statistic of the reason counts against ``expected``: the
        deviance is conservative where the smoothed model is less sharp than the truth, the
        counts test sees a reason that is too frequent overall), ``combined_p_value`` (the
        smaller of the two, doubled: Bonferroni), ``agrees`` (combined p ≥ ``alpha``) and ``favoured`` (the candidate with the largest gain; None without failures).
    """
    n_boot, seed, alpha = check_positive_int(n_boot, "n_boot"), check_seed(seed), check_probability(alpha, "alpha")
    records = candidates.to_dict("records") if isinstance(candidates, pd.DataFrame) else list(candidates)
    if not records or not all(isinstance(c, Mapping) and "effect" in c and "phi" in c for c in records):
        raise ValueError("candidates must be a non-empty list of records with 'effect' and 'phi'")
    X, codes = _failures(measured)
    n = len(codes)
    l0 = _loglik(model.proba(X), codes) if n else 0.0
    scored = []
    for c in records:
        P = model.proba(X, c["effect"], float(c["phi"]))
        ll = _loglik(P, codes) if n else 0.0
        scored.append({"effect": str(c["effect"]), "phi": float(c["phi"]), "loglik": ll, "loglik_gain": ll - l0})
        if len(scored) == 1:
            P_best = P
    deviance = -2 * scored[0]["loglik"]
    expected = P_best.sum(axis=0)
    pearson = float(np.sum((np.bincount(codes, minlength=len(REASONS)) - expected) ** 2 / expected)) if n else 0.0
    p_value = counts_p_value = 1.0
    if n:
        u = np.random.default_rng(seed).random((n_boot, n, 1))
        draws = np.minimum((u > np.cumsum(P_best, axis=1)).sum(axis=2), len(REASONS) - 1)
        boot = -2 * np.log(P_best[np.arange(n), draws]).sum(axis=1)
        p_value = float((1 + np.sum(boot >= deviance)) / (1 + n_boot))
        boot_counts = (draws[..., None] == np.arange(len(REASONS))).sum(axis=1)
        boot_pearson = np.sum((boot_counts - expected) ** 2 / expected, axis=1)
        counts_p_value = float((1 + np.sum(boot_pearson >= pearson - 1e-9)) / (1 + n_boot))
    return {
        "n_failures": int(n), "counts": {r: int(np.sum(codes == i)) for i, r in enumerate(REASONS)},
        "expected": {r: float(e) for r, e in zip(REASONS, expected)},
        "nominal_loglik": l0, "candidates": scored,
        "best_effect": scored[0]["effect"], "best_phi": scored[0]["phi"],
        "deviance": float(deviance), "p_value": p_value, "pearson": pearson, "counts_p_value": counts_p_value,
        "combined_p_value": min(1.0, 2 * min(p_value, counts_p_value)),
        "alpha": float(alpha), "agrees": bool(min(1.0, 2 * min(p_value, counts_p_value)) >= alpha),
        "favoured": max(scored, key=lambda c: c["loglik_gain"])["effect"] if n else None,
    }
