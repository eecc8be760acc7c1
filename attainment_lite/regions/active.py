"""Active sampling of the attainment region {x : p(x) ≥ η}: which trials to simulate next.

A Sobol design spends most of its trials deep inside or far outside the region, where one
more outcome teaches the model little. Level-set estimation chooses them instead: start
from a small Sobol set, fit the GP performance model, pick the next batch of q points by
an acquisition for the latent level set {f(x) ≥ Φ⁻¹(η)} (p = Φ(f)), run them, refit, and
stop when the model's own uncertainty about the region is small.

The model is the book's :class:`PerformanceModel` with :data:`REGION_MODEL`: the kernel by the
Laplace marginal likelihood times a normal prior on the log length-scales, the latent
posterior by expectation propagation. With the Laplace posterior a confidently right
trial leaves the variance at the prior's, so an acquisition that reads the variance keeps
asking for the same corner: on one seed (3) straddle's F1 stayed at 0.81 from 50 trials to
100; with EP it reached 0.96 by 70. With the evidence alone, on trials an acquisition
chose, a length-scale can run to its bound: refitted on four saved runs of 120 trials
(straddle and GlobalSUR, seeds 0 and 1), the Kp length-scale at 50 design ranges (Kp read
as irrelevant) or the angle's at 0.02 gave F1 0.48–0.75 at 10 of 40 sizes; with the prior
N(0, 1.5²) on the log length-scales the lowest was 0.79 and the mean rose from 0.90 to
0.93 (measured before the bench, on those runs only).

Acquisitions (all on that GP):

``straddle``
    Bryan et al. (2005): 1.96 σ(x) − |μ(x) − t|, high where the boundary is uncertain.
``global_sur``
    Letham et al. (AISTATS 2022), "GlobalSUR": the expected fall, over a reference set
    spread over X, of the misclassified volume Σ_s min(P_s, 1 − P_s), P_s = P[f_s ≥ t],
    after one more Bernoulli outcome at x. The look-ahead is theirs: the outcome y at x
    moves f(x) to the moments of Φ(±f) N(f; μ, σ²) (closed form), and f_s moves with it
    through the Gaussian conditional of f_s on f(x).
``eavc``
    Letham et al.'s expected absolute volume change: E_y |V(y) − V|, V = Σ_s P_s.

AEPsych ships these acquisitions, but its 0.8.0 release pins numpy < 2, gpytorch 1.13 and
scipy 1.14 (checked with ``pip install --dry-run aepsych`` against this book's pins), so the
book implements them here on its own GP, by the formulas of Letham et al.

Batches: the q points are picked greedily; after each pick the covariance is conditioned
on a pseudo-observation of f there with the variance of one Bernoulli outcome's
information, 1 / I(μ), I(f) = φ(f)² / (Φ(f) Φ(−f)) (the mean is held: a "believer"
batch), so the next pick looks elsewhere.

Discrete axes: candidates come from a fresh scrambled Sobol pool each round; ice is 0 or
1 (thresholded, as every design of the book makes it) and the ramp angle is snapped to
the settings a lab can make (``angle_step`` or ``angles``).

Stopping: three conditions, all from the model's own view of its region on the reference set.
(1) Its expected F1 of its own region {p̂ ≥ η}, each reference point in the true region with
probability P_s, reaches ``target_f1``. (2) At least ``min_trials`` trials, by default
10 per axis (Loeppky, Sacks & Welch 2009's rule of thumb for a GP's design). (3) The
region is stable: its F1 against the region of :data:`STABLE_LAG` fits earlier is at least
:data:`STABLE_F1` (Bloodgood & Vijay-Shanker 2009 stop active learning on stabilising
predictions). The expected F1 alone stopped too early: on 2 of 10 seeds of GlobalSUR and of
EAVC it passed 0.95 after 36–42 trials with a true F1 of 0.87–0.88, the kernel's
hyperparameters then being surer than the trials allow. (2) and (3) were chosen after that
run, on its seeds 0–9 (re-fitted from its saved trials: every design's stop then had a true
F1 ≥ 0.9, the lowest 0.908); the benchmark reports seeds 10–19 apart, as fresh ones.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import special

from ..runs.designs import points_design, sobol_design
from ..space import AXES, DESIGN_SPACE
from ..trials_table import validate_trials
from ..validation import check_positive_int, check_probability, check_real, check_seed
from .expectation_propagation import probit_tilted_moments
from .performance_model import LAPLACE_MAX_N, PerformanceModel

__all__ = ["ACQUISITIONS", "REGION_MODEL", "STABLE_F1", "STABLE_LAG", "TRIALS_PER_AXIS", "ActiveRegionSampler",
           "RegionUncertainty", "acquisition_scores", "allowed_angles", "fit_region_model", "region_agreement",
           "region_uncertainty"]

#: The acquisitions :class:`ActiveRegionSampler` knows, by name.
ACQUISITIONS = ("straddle", "global_sur", "eavc")
_STRADDLE_KAPPA = 1.96  # Bryan et al.'s 95 % multiplier
_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)
#: The GP every design of the region is fitted with (the sampler's, and Sobol's when they are compared).
REGION_MODEL = {"posterior": "ep", "lengthscale_prior": (0.0, 1.5)}
#: The stopping rule's stability: the region's F1 against the region STABLE_LAG fits earlier must reach STABLE_F1.
STABLE_LAG = 4
STABLE_F1 = 0.97
#: Trials per axis before the stopping rule may stop (Loeppky, Sacks & Welch 2009: n = 10 d).
TRIALS_PER_AXIS = 10


def _tilted_moments(mu: np.ndarray, var: np.ndarray):
    """P[y = 1] and the mean and variance of f | y for y = 0 and y = 1 (probit, f ~ N(μ, σ²))."""
    out = []
    for sign in (-1.0, 1.0):
        m, v, p = probit_tilted_moments(mu, var, sign)
        out.append((m, np.maximum(v, 1e-12)))
    return p, out  # p: the mass of y = 1, from the last (sign = +1) match


def _fisher_information(mu: np.ndarray) -> np.ndarray:
    """What one Bernoulli outcome tells about f at f = μ: φ(μ)² / (Φ(μ) Φ(−μ))."""
    logphi = -0.5 * mu * mu - _LOG_SQRT_2PI
    return np.exp(2 * logphi - special.log_ndtr(mu) - special.log_ndtr(-mu))


def acquisition_scores(name: str, mu_c, var_c, mu_r, var_r, cov_cr, threshold: float) -> np.ndarray:
    """The acquisition ``name`` at each candidate (rows of ``cov_cr``), on the reference set's columns.

    ``mu_c``, ``var_c``: the latent mean and variance at the candidates; ``mu_r``, ``var_r``:
    at the reference points; ``cov_cr``: their cross-covariance; ``threshold`` = Φ⁻¹(η).
    Higher is better. The global scores are per reference point (a share of the volume).
    """
    if name not in ACQUISITIONS:
        raise ValueError(f"acquisition must be one of {', '.join(ACQUISITIONS)}; got {name!r}")
    if name == "straddle":
        return _STRADDLE_KAPPA * np.sqrt(var_c) - np.abs(mu_c - threshold)
    p1, moments = _tilted_moments(mu_c, var_c)
    beta = cov_cr / var_c[:, None]
    shrink = cov_cr * beta  # the part of var_r that f(x) explains
    P_now = special.ndtr((mu_r - threshold) / np.sqrt(var_r))
    score = np.zeros(len(mu_c))
    for weight, (m, v) in zip((1.0 - p1, p1), moments):
        mean = mu_r[None, :] + beta * (m - mu_c)[:, None]
        var = np.maximum(var_r[None, :] - shrink * (1.0 - (v / var_c)[:, None]), 1e-12)
        P = special.ndtr((mean - threshold) / np.sqrt(var))
        if name == "global_sur":
            score -= weight * np.minimum(P, 1.0 - P).mean(1)
        else:  # eavc
            score += weight * np.abs(P.mean(1) - P_now.mean())
    if name == "global_sur":
        score += np.minimum(P_now, 1.0 - P_now).mean()
    return score


def allowed_angles(angle_step: float | None = None, angles: Sequence[float] | None = None) -> np.ndarray | None:
    """The ramp settings a lab can make: every ``angle_step`` degrees over the design range, or ``angles``; None: any."""
    lo, hi = DESIGN_SPACE["angle_deg"]
    if angle_step is not None and angles is not None:
        raise ValueError("give angle_step or angles, not both")
    if angle_step is not None:
        step = check_real(angle_step, "angle_step", low=0.0, low_open=True, high=hi - lo, hint="(degrees)")
        return np.arange(lo, hi + 1e-9, step)
    if angles is not None:
        values = np.array(sorted({check_real(a, "angles", low=lo, high=hi, hint="(degrees)") for a in angles}))
        if values.size == 0:
            raise ValueError("angles must hold at least one ramp angle")
        return values
    return None


def fit_region_model(trials: pd.DataFrame, *, seed: int = 0, **params) -> PerformanceModel | None:
    """``PerformanceModel(seed=seed, **params)`` fitted to the trials; None while they cannot carry one.

    A GP needs at least 10 trials with both outcomes: before that a design has nothing to fit.
    """
    y = trials["success"].to_numpy(bool)
    if len(y) < 10 or y.all() or not y.any():
        return None
    return PerformanceModel(seed=seed, **params).fit(trials[list(AXES)], y)


@dataclass(frozen=True)
class RegionUncertainty:
    """How sure the model is of its region {p̂ ≥ η}, on the reference set (shares of its volume)."""

    expected_f1: float
    misclassified_volume: float
    region_volume: float
    inside: np.ndarray  # the region {p̂ ≥ η} at each reference point


def region_uncertainty(model: PerformanceModel, reference: pd.DataFrame, eta: float) -> RegionUncertainty:
    """The model's expected F1 of its own region, with each reference point in the true region w.p. P[f ≥ Φ⁻¹(η)]."""
    mu, var = model.latent(reference)
    P = special.ndtr((mu - special.ndtri(eta)) / np.sqrt(var))
    inside = special.ndtr(mu / np.sqrt(1.0 + var)) >= eta
    tp = P[inside].sum()
    fp = (1.0 - P[inside]).sum()
    fn = P[~inside].sum()
    f1 = 2 * tp / (2 * tp + fp + fn) if (2 * tp + fp + fn) > 0 else 1.0
    return RegionUncertainty(float(f1), float(np.minimum(P, 1 - P).mean()), float(inside.mean()), inside)


def region_agreement(a: np.ndarray, b: np.ndarray) -> float:
    """F1 of one region against another on the same points (1 when both are empty)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    total = a.sum() + b.sum()
    return float(2 * (a & b).sum() / total) if total else 1.0


class ActiveRegionSampler:
    """Proposes the next batch of trials for the region {p(x) ≥ η}; ``ask`` a batch, run it, ``tell`` its outcomes.

    A lab can drive it by hand with its own robot; :func:`attainment_lite.regions.active_sweep.active_sweep`
    drives it with the simulator. The first ``ask`` is a Sobol start of ``n_start`` points;
    each later one fits the model to everything told and picks ``batch`` points.

    Parameters
    ----------
    eta : float, default 0.8
        The region's level: {x : p(x) ≥ η}.
    acquisition : {"straddle", "global_sur", "eavc"}, default "global_sur"
    batch : int, default 2
        Points per proposal (the workers a sweep runs them on).
    n_start : int, default 20
        Sobol points before the first fit.
    angle_step, angles : optional
        The ramp settings a lab can make (every ``angle_step`` degrees, or the listed
        angles); proposals use only those. Default: any angle.
    n_candidates, n_reference : int, default 512 and 1024
        The fresh Sobol pool each proposal picks from, and the fixed Sobol set over X the
        global acquisitions and the stopping rule judge the region on.
    target_f1 : float or None, default 0.95
        :meth:`should_stop` once the model's expected F1 of its own region reaches it (and
        the two other conditions hold: see the module); None never stops.
    min_trials : int or None, default None
        The fewest trials the stopping rule stops at; None: 10 per axis of X (50).
    seed : int, default 0
        Seeds the start, every pool, the reference set, the trials' seeds and the fits.

    Attributes (after the first ``tell`` with both outcomes)
    ---------------------------------------------------------
    model_ : PerformanceModel fitted to every trial told
    trials_ : pandas.DataFrame of every trial told
    history_ : pandas.DataFrame, a row per fit: ``n_trials``, ``expected_f1``,
        ``misclassified_volume``, ``region_volume``, ``region_agreement`` (F1 of the region
        against the one :data:`STABLE_LAG` fits earlier; NaN before), ``fit_s``, ``propose_s``
    """

    def __init__(self, eta: float = 0.8, *, acquisition: str = "global_sur", batch: int = 2, n_start: int = 20,
                 angle_step: float | None = None, angles: Sequence[float] | None = None, n_candidates: int = 512,
                 n_reference: int = 1024, target_f1: float | None = 0.95, min_trials: int | None = None,
                 seed: int = 0):
        self.eta = check_probability(eta, "eta")
        if acquisition not in ACQUISITIONS:
            raise ValueError(f"acquisition must be one of {', '.join(ACQUISITIONS)}; got {acquisition!r}")
        self.acquisition = acquisition
        self.batch = check_positive_int(batch, "batch")
        self.n_start = check_positive_int(n_start, "n_start", minimum=10, why="the performance model's least")
        self.angles = allowed_angles(angle_step, angles)
        self.angle_step, self.angle_list = angle_step, None if angles is None else list(angles)
        self.n_candidates = check_positive_int(n_candidates, "n_candidates")
        self.n_reference = check_positive_int(n_reference, "n_reference")
        self.target_f1 = None if target_f1 is None else check_probability(target_f1, "target_f1")
        self.min_trials = TRIALS_PER_AXIS * len(AXES) if min_trials is None else \
            check_positive_int(min_trials, "min_trials")
        self.seed = check_seed(seed)
        self.threshold = float(special.ndtri(self.eta))
        self.reference = self._snap(sobol_design(self.n_reference, seed=self._stream("reference"))[list(AXES)])
        self.trials_ = None
        self.model_ = None
        self._rounds = 0
        self._history: list[dict] = []
        self._regions: deque = deque(maxlen=STABLE_LAG + 1)  # the last fits' regions, for the stability check

    # -- the parts -------------------------------------------------------

    def _stream(self, what: str, round_: int = 0) -> int:
        """A seed of its own for each use and round, from the sampler's seed."""
        tag = {"reference": 1, "start": 2, "pool": 3, "trials": 4}[what]
        return int(np.random.SeedSequence([self.seed, tag, round_]).generate_state(1)[0])

    def _snap(self, points: pd.DataFrame) -> pd.DataFrame:
        points = points.reset_index(drop=True)
        if self.angles is not None:
            idx = np.abs(points["angle_deg"].to_numpy()[:, None] - self.angles[None, :]).argmin(1)
            points["angle_deg"] = self.angles[idx]
        return points

    def params(self) -> dict:
        """The settings that decide every proposal (what a resumed run must match)."""
        return {"eta": self.eta, "acquisition": self.acquisition, "batch": self.batch, "n_start": self.n_start,
                "angle_step": self.angle_step, "angles": self.angle_list, "n_candidates": self.n_candidates,
                "n_reference": self.n_reference, "target_f1": self.target_f1, "min_trials": self.min_trials,
                "seed": self.seed}

    @property
    def n_trials(self) -> int:
        return 0 if self.trials_ is None else len(self.trials_)

    @property
    def history_(self) -> pd.DataFrame:
        return pd.DataFrame(self._history, columns=["n_trials", "expected_f1", "misclassified_volume",
                                                    "region_volume", "region_agreement", "fit_s", "propose_s"])

    # -- ask and tell ----------------------------------------------------

    def ask(self, max_points: int | None = None) -> pd.DataFrame:
        """The next points to run, as a design table (trial ids and seeds): the start, or a batch."""
        limit = None if max_points is None else check_positive_int(max_points, "max_points")
        round_ = self._rounds
        if self.model_ is None:
            # No fit yet: the Sobol start, or (one outcome seen only) more space-filling points.
            n = self.n_start if self.trials_ is None else self.batch
            points = self._snap(sobol_design(n, seed=self._stream("start", round_))[list(AXES)])
        else:
            t0 = time.perf_counter()
            points = self._propose()
            self._history[-1]["propose_s"] = time.perf_counter() - t0
        if limit is not None:
            points = points.iloc[:limit]
        self._rounds += 1
        return points_design(points, seed=self._stream("trials", round_))

    def _propose(self) -> pd.DataFrame:
        pool = self._snap(sobol_design(self.n_candidates, seed=self._stream("pool", self._rounds))[list(AXES)])
        blocks = self.model_.latent_blocks(pool, self.reference)
        mu_c, cov_c = blocks["mu_x"], blocks["cov_x"].copy()
        var_r, cov_cr = blocks["var_y"].copy(), blocks["cov_xy"].copy()
        info = _fisher_information(mu_c)
        chosen: list[int] = []
        for _ in range(min(self.batch, len(pool))):
            var_c = np.maximum(np.diag(cov_c).copy(), 1e-12)
            score = acquisition_scores(self.acquisition, mu_c, var_c, blocks["mu_y"], var_r, cov_cr, self.threshold)
            score[chosen] = -np.inf
            j = int(np.argmax(score))
            chosen.append(j)
            # Condition on a pseudo-outcome at j (the believer batch): the next pick looks elsewhere.
            denom = cov_c[j, j] + 1.0 / max(info[j], 1e-12)
            cj, crj = cov_c[:, j].copy(), cov_cr[j, :].copy()
            cov_c -= np.outer(cj, cj) / denom
            cov_cr -= np.outer(cj, crj) / denom
            var_r = np.maximum(var_r - crj * crj / denom, 1e-12)
        return pool.iloc[chosen].reset_index(drop=True)

    def tell(self, trials: pd.DataFrame) -> "ActiveRegionSampler":
        """Add finished trials (the trials schema, with outcomes) and refit the model."""
        if not isinstance(trials, pd.DataFrame):
            raise TypeError(f"trials must be a pandas DataFrame of finished trials; got {type(trials).__name__}")
        trials = validate_trials(trials)
        if len(trials) == 0:
            raise ValueError("trials has no rows; tell the sampler the outcomes of the trials it asked for")
        table = trials if self.trials_ is None else pd.concat([self.trials_, trials], ignore_index=True)
        repeated = table["trial_id"].duplicated()
        if repeated.any():
            raise ValueError(f"trial {table['trial_id'][repeated].iloc[0]!r} was told twice; tell each trial once")
        if len(table) > LAPLACE_MAX_N:
            raise ValueError(f"active sampling fits the Laplace GP, at most {LAPLACE_MAX_N} trials; "
                             f"told {len(table)}")
        self.trials_ = table.reset_index(drop=True)
        t0 = time.perf_counter()
        model = fit_region_model(self.trials_, seed=self.seed, **REGION_MODEL)
        fit_s = time.perf_counter() - t0
        if model is not None:
            self.model_ = model
            u = region_uncertainty(model, self.reference, self.eta)
            self._regions.append(u.inside)
            agreement = region_agreement(u.inside, self._regions[0]) if len(self._regions) > STABLE_LAG \
                else float("nan")
            self._history.append({"n_trials": len(self.trials_), "expected_f1": u.expected_f1,
                                  "misclassified_volume": u.misclassified_volume, "region_volume": u.region_volume,
                                  "region_agreement": agreement, "fit_s": fit_s, "propose_s": float("nan")})
        return self

    def should_stop(self) -> bool:
        """Whether the model is sure enough of its region (never without a fit; see the module's stopping rule).

        Its expected F1 ≥ ``target_f1``, at least ``min_trials`` trials, and the region's F1
        against the one :data:`STABLE_LAG` fits earlier ≥ :data:`STABLE_F1`.
        """
        if self.target_f1 is None or not self._history:
            return False
        last = self._history[-1]
        return bool(last["expected_f1"] >= self.target_f1 and last["n_trials"] >= self.min_trials
                    and last["region_agreement"] >= STABLE_F1)
