"""The successes' trial times as an outcome: p(log time | success, x, effect, φ) from the committed emulator runs.

The emulators model success and the reason model the failures; this models how long a
success takes. On this simulator the time separates causes that success and reasons
cannot (a lower torque limit climbs slower where a heavier wheel rotor does not), and its
seed-to-seed spread is small (a few per cent of the time), so a handful of successes
carries much evidence -- which is also why the model's own error must be in its spread.

The model: for each emulator run (the nominal one, and each effect at each grid value),
a k-nearest-neighbour estimate over the run's *successes* in scaled x
(:func:`attainment_lite.space.unit_scaled`): the log time is μ(x) + s(x) z, with μ the k
neighbours' mean log time and s² their mean squared *leave-one-out* residual (each training
success predicted by its own k neighbours, itself left out), shrunk towards the run's pooled
one by :data:`_SHRINK` pseudo-neighbours. A leave-one-out residual is the error of predicting
a new success from its neighbours, so s holds the seed's noise *and* the estimate's error,
and where the time changes fast across x the spread is wider. The times are skewed (a
success cannot be much faster than the wheels allow; a slip can make it much slower), so z
is not normal: its law is a kernel density of every run's standardised leave-one-out
residuals, mixed with :data:`_ROBUST` of a Student t with 2 degrees of freedom so that no
single time carries unbounded evidence. Between grid values of φ the two neighbouring runs'
densities are mixed linearly in φ (as the reason model mixes its probabilities), and the
nominal value of φ is the nominal run. Fitted once per process (:func:`load_time_model`),
keyed by the data file's SHA-256. ``benchmarks/bench_times.py`` checks it on held-out
trials.

What it is used for, and why not more (``bench_times``, 2026-12-24): one time at a time it is
calibrated -- its 90 % interval held 0.945 of 1574 fresh nominal successes and 0.953 of 5964
successes of 60 hidden catalogue effects at their true φ, mostly between grid values -- but summed
over a case's successes its errors do not cancel (they are shared between nearby points, and each
run's estimate has its own): with each effect at its best φ, the times alone favoured a wrong
effect by more than ln 20 in 6 of those 60 cases, and read the ice's friction at 0.1-0.4 for true
values of 0.05-0.09 (in 6 of 14 at the end of its range). Counting the errors jointly does not mend it
(measured by prototypes not kept): a Gaussian copula whose correlation is an RBF kernel in scaled x,
its share (0.7) and length-scale (0.5) fitted at the truth of the 90 reason-weight calibration cases,
cut the true effect's median evidence over nominal to 17 nats but left a wrong effect ahead by more
than ln 20 in 11 of the 60. So the diagnosis does not weigh the times in its likelihood; they withdraw a name
by exact re-simulation (:mod:`~attainment_lite.discrepancy.times`), and this model says, in the
design's words, what a batch's times would add (:func:`time_separation`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..runs.datasets import fit_once
from ..sim.effects import EFFECTS, nominal_value
from ..space import AXES, unit_scaled
from .emulator import NOMINAL, bracket_one

__all__ = ["TimeModel", "load_time_model", "success_log_times", "time_log_likelihood", "time_profiles", "time_separation"]

# k and the shrinkage were chosen on the nominal run by the held-out log density of the 1304 successes
# of the committed nominal sweeps (sweep2000 + sweep400; k of 3-30; 2026-12-24): k of 5-12 gave
# 1.33 nats a success with a normal z (a constant normal 0.36), and its 90 % intervals covered 0.94 but
# lopsidedly (0.001 of the times below the interval, 0.061 above); with z's law estimated, 1.59 nats,
# 0.942 covered, 0.023 below and 0.035 above, and the worst time −5.4 nats, not −26.
_K = 8           # neighbours among a run's successes (a run has 38-335)
_SHRINK = 5.0    # pseudo-neighbours of the run's pooled leave-one-out variance in each local variance
_ROBUST = 0.01   # share of z's law given to a Student t (2 degrees of freedom): a bound on one time's evidence
_Z_GRID = np.linspace(-15.0, 15.0, 3001)  # where z's kernel density is tabulated (outside it, only the t part)


class _RunTimes:
    """One run's kNN estimate of the mean and variance of log time over its successes."""

    def __init__(self, X: np.ndarray, log_t: np.ndarray, k: int, shrink: float):
        # deferred: scikit-learn estimators cost up to 2 s at import
        from sklearn.neighbors import NearestNeighbors

        if len(log_t) < 3:
            raise ValueError(f"a run has {len(log_t)} successes; the time model needs at least 3 in every run")
        self.k, self.shrink, self.log_t = min(k, len(log_t) - 1), float(shrink), log_t
        self.nn = NearestNeighbors(n_neighbors=self.k + 1).fit(X)
        self.own = self.nn.kneighbors(X, return_distance=False)[:, 1:]   # each success's neighbours, itself left out
        self.residual = log_t - log_t[self.own].mean(axis=1)              # leave-one-out
        self.residual2 = self.residual ** 2
        self.pooled = float(self.residual2.mean())

    def moments(self, Xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """μ and s² at the points (for a training point, its neighbours include itself)."""
        if not len(Xs):
            return np.zeros(0), np.zeros(0)
        idx = self.nn.kneighbors(Xs, n_neighbors=self.k, return_distance=False)
        return self.log_t[idx].mean(axis=1), self._variance(idx)

    def _variance(self, idx: np.ndarray) -> np.ndarray:
        return (self.residual2[idx].sum(axis=1) + self.shrink * self.pooled) / (self.k + self.shrink)

    def standardised_residuals(self) -> np.ndarray:
        """Each training success's leave-one-out residual over its own leave-one-out s: samples of z."""
        return self.residual / np.sqrt(self._variance(self.own))


class _Shape:
    """The law of z: a kernel density of standardised residuals, tabulated, mixed with a little Student t."""

    def __init__(self, z: np.ndarray, robust: float):
        from scipy.stats import gaussian_kde, t

        self.robust, self._t = float(robust), t(2)
        pdf = gaussian_kde(z)(_Z_GRID)
        cdf = np.concatenate([[0.0], np.cumsum((pdf[1:] + pdf[:-1]) / 2 * np.diff(_Z_GRID))])
        self._pdf, self._cdf = pdf / cdf[-1], cdf / cdf[-1]
        self.mean = float((1 - robust) * np.trapezoid(_Z_GRID * self._pdf, _Z_GRID))
        self.var = float((1 - robust) * np.trapezoid(_Z_GRID ** 2 * self._pdf, _Z_GRID) - self.mean ** 2
                         + robust * 9.0)  # the t part's variance is infinite: counted as that of 3 standard units

    def logpdf(self, z):
        kde = np.interp(z, _Z_GRID, self._pdf, left=0.0, right=0.0)
        return np.log((1 - self.robust) * kde + self.robust * self._t.pdf(z))

    def cdf(self, z):
        return (1 - self.robust) * np.interp(z, _Z_GRID, self._cdf, left=0.0, right=1.0) + self.robust * self._t.cdf(z)


def _points(X: pd.DataFrame, log_t) -> tuple[np.ndarray, np.ndarray]:
    """The points scaled and their log times, as many of each."""
    log_t = np.asarray(log_t, float)
    Xs = unit_scaled(X)
    if len(log_t) != len(Xs):
        raise ValueError(f"log_t has {len(log_t)} values for {len(Xs)} points")
    return Xs, log_t


class TimeModel:
    """p(log time | success, x, effect, φ), fitted once from the emulator runs.

    Parameters
    ----------
    k : int
        Neighbours among each run's successes.
    shrink : float
        Weight, in neighbours, of the run's pooled variance in each local variance.

    Attributes
    ----------
    grids_ : dict effect -> ndarray
        The φ values with a run, the nominal value included, sorted (as the emulators' grids).
    """

    def __init__(self, k: int = _K, shrink: float = _SHRINK, robust: float = _ROBUST):
        if not (isinstance(k, (int, np.integer)) and k >= 1):
            raise ValueError(f"k must be a positive integer; got {k!r}")
        if not (np.isfinite(shrink) and shrink > 0):
            raise ValueError(f"shrink must be a positive number; got {shrink!r}")
        if not (np.isfinite(robust) and 0 < robust < 1):
            raise ValueError(f"robust must lie in (0, 1); got {robust!r}")
        self.k, self.shrink, self.robust = int(k), float(shrink), float(robust)

    def fit(self, runs: pd.DataFrame) -> "TimeModel":
        """One estimate per run of the emulators table (columns ``effect``, ``effect_value``, ``success``, ``time_s``)."""
        missing = [c for c in ("effect", "effect_value", "success", "time_s", *AXES) if c not in runs.columns]
        if missing:
            raise ValueError(f"emulator runs lack column(s) {missing}; expected the 'emulators' data set")
        ok = runs[runs["success"].to_numpy(bool)]
        t = pd.to_numeric(ok["time_s"], errors="coerce").to_numpy(float)
        if not (np.isfinite(t).all() and (t > 0).all()):
            raise ValueError("emulator runs: column 'time_s' must be a positive number on every success")
        Xs, log_t = unit_scaled(ok), np.log(t)
        effect, value = ok["effect"].to_numpy(), ok["effect_value"].to_numpy(float)
        estimate = lambda mask: _RunTimes(Xs[mask], log_t[mask], self.k, self.shrink)  # noqa: E731
        if not (runs["effect"] == NOMINAL).any():
            raise ValueError("emulator runs have no nominal run (effect == 'nominal')")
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
        self.shape_ = _Shape(np.concatenate([r.standardised_residuals() for r in self.runs_.values()]), self.robust)
        return self

    def _run(self, effect: str, value: float) -> _RunTimes:
        return self.runs_[(NOMINAL, None)] if value == self.nominal_values_[effect] else self.runs_[(effect, value)]

    def _blend(self, effect: str, phi) -> list[tuple[float, _RunTimes]]:
        """The runs whose densities make φ's, with their weights (one run at a grid value, else two)."""
        if effect == NOMINAL:
            return [(1.0, self.runs_[(NOMINAL, None)])]
        if effect not in self.grids_:
            raise ValueError(f"effect must be 'nominal' or one of {list(self.grids_)}; got {effect!r}")
        grid = self.grids_[effect]
        j, w = bracket_one(effect, grid, phi)
        parts = [(1 - w, self._run(effect, float(grid[j]))), (w, self._run(effect, float(grid[j + 1])))]
        return [(a, r) for a, r in parts if a > 0]

    def log_density(self, X: pd.DataFrame, log_t, effect: str = NOMINAL, phi: float | None = None) -> np.ndarray:
        """log p(log time_i | success, x_i, effect, φ) for each row (``effect="nominal"`` needs no φ)."""
        Xs, log_t = _points(X, log_t)
        parts = []
        for a, run in self._blend(effect, phi):
            mu, var = run.moments(Xs)
            sd = np.sqrt(var)
            parts.append(np.log(a) + self.shape_.logpdf((log_t - mu) / sd) - np.log(sd))
        return np.logaddexp.reduce(np.stack(parts), axis=0)

    def cdf(self, X: pd.DataFrame, log_t, effect: str = NOMINAL, phi: float | None = None) -> np.ndarray:
        """P(log time ≤ log_t_i | success, x_i, effect, φ) for each row: where each observed time falls in its law."""
        Xs, log_t = _points(X, log_t)
        return sum(a * self.shape_.cdf((log_t - mu) / np.sqrt(var)) for a, run in self._blend(effect, phi)
                   for mu, var in [run.moments(Xs)])

    def moments(self, X: pd.DataFrame, effect: str = NOMINAL, phi: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Mean and variance of log time at each point: the blend's moments (a mixture of two runs between grid values)."""
        Xs = unit_scaled(X)
        zm, zv = self.shape_.mean, self.shape_.var
        parts = [(a, mu + np.sqrt(v) * zm, v * zv) for a, run in self._blend(effect, phi) for mu, v in [run.moments(Xs)]]
        mean = sum(a * mu for a, mu, _ in parts)
        var = sum(a * (v + mu ** 2) for a, mu, v in parts) - mean ** 2
        return mean, var


def load_time_model(*, k: int = _K, shrink: float = _SHRINK, robust: float = _ROBUST) -> TimeModel:
    """The time model of the committed ``emulators`` data set, fitted once per process (keyed by its SHA-256)."""
    return fit_once("emulators", "TimeModel", lambda runs: TimeModel(k=k, shrink=shrink, robust=robust).fit(runs),
                    int(k), float(shrink), float(robust))


def success_log_times(measured: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """The measured successes' x and log times, every success's ``time_s`` checked (a positive number of seconds)."""
    for col in ("success", "time_s"):
        if col not in measured.columns:
            raise ValueError(f"measured table has no column {col!r}; the time model needs each success's time")
    if not pd.api.types.is_bool_dtype(measured["success"]):
        raise ValueError("measured table: column 'success' must be boolean")
    ok = measured[measured["success"].to_numpy(bool)]
    t = pd.to_numeric(ok["time_s"], errors="coerce").to_numpy(float)
    bad = ~(np.isfinite(t) & (t > 0))
    if bad.any():
        ids = ok["trial_id"].to_numpy() if "trial_id" in ok.columns else ok.index.to_numpy()
        raise ValueError(f"measured table, column 'time_s', row {ids[np.argmax(bad)]!r}: a success needs a positive "
                         f"time in seconds; got {ok['time_s'].to_numpy()[np.argmax(bad)]!r}")
    return ok[list(AXES)], np.log(t)


def time_log_likelihood(measured: pd.DataFrame, model: TimeModel, effect: str = NOMINAL,
                        phi: float | None = None) -> float:
    """Σ over the measured successes of log p(log time | success, x, effect, φ); failures contribute nothing."""
    X, log_t = success_log_times(measured)
    return float(model.log_density(X, log_t, effect, phi).sum()) if len(log_t) else 0.0


def time_profiles(measured: pd.DataFrame, model: TimeModel, phis_by_effect) -> dict:
    """The successes' time log-likelihood along each effect's φ grid (as :func:`~attainment_lite.discrepancy.reasons.reason_profiles`).

    Returns ``{"l0": the nominal simulator's, "profiles": {effect: ℓ_t(φ_j) as an array}}`` for
    ``phis_by_effect`` ``{effect: φ grid}``; failures contribute nothing.
    """
    X, log_t = success_log_times(measured)
    if not len(log_t):
        return {"l0": 0.0, "profiles": {e: np.zeros(len(p)) for e, p in phis_by_effect.items()}}
    return {"l0": float(model.log_density(X, log_t).sum()),
            "profiles": {e: np.array([model.log_density(X, log_t, e, float(p)).sum() for p in phis])
                         for e, phis in phis_by_effect.items()}}


def _kl_normal(m1, v1, m2, v2):
    return 0.5 * (np.log(v2 / v1) + (v1 + (m1 - m2) ** 2) / v2 - 1)


def time_separation(X: pd.DataFrame, model: TimeModel, a: tuple, b: tuple, p_success_a, p_success_b) -> np.ndarray:
    """What one trial's time at each point would tell between causes ``a`` and ``b``, nats (expected, per point).

    ``a`` and ``b`` are (effect, φ) (``("nominal", None)`` for the nominal simulator); ``p_success_*``
    each cause's success probability at the points. The figure is the expected log Bayes
    factor of the time for the true cause, averaged over which of the two is true:
    ½ [P_a(success) KL(a ‖ b) + P_b(success) KL(b ‖ a)], each law moment-matched to a
    normal in log time (an approximation: the model's own law is skewed). It counts the time only (success and reasons are the design's
    information); a failure has no time.
    """
    ma, va = model.moments(X, *a)
    mb, vb = model.moments(X, *b)
    pa, pb = np.asarray(p_success_a, float), np.asarray(p_success_b, float)
    return 0.5 * (pa * _kl_normal(ma, va, mb, vb) + pb * _kl_normal(mb, vb, ma, va))
