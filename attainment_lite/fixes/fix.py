"""Fixes: the smallest change of a failing point x that brings the model's prediction into the attainment region.

The paper's debugging step. At x = (z, θ) the performance model predicts failure;
changing only the gains θ is an *adaptive* fix (the robot can apply it), changing only
the features z a *counterfactual* (a change of the world: an explanation of the
failure). Both look for the nearest point of the region, with

- **distance** Euclidean in *design ranges*: each axis's change divided by its design
  range (:data:`attainment_lite.space.DESIGN_SPACE`: Kp 0.01–2, Ki 0–0.05, Kd 0–0.01,
  angle 0–30°, ice 0–1), so removing the ice costs 1, like a move across the whole
  angle range;
- **target** the mean reading p̂(x) ≥ η, or the probabilistic one P[p̂(x) > η] ≥
  ``confidence``, which asks for a margin;
- **ice as binary**: when ice is free both states are tried (0 and 1, never a
  fraction); a continuous ice reading (the image map's output) is thresholded at
  ``ice_midpoint``, as the paper does;
- **frozen axes exactly frozen**: the fix copies x and writes only the free axes.

Three methods (engines in :mod:`attainment_lite.fixes.search`): ``"optimise"`` (SLSQP,
several starts), ``"sis"`` (the paper's sequential importance sampling and resampling
with an attribution prior) and ``"oracle"`` (dense brute force, the reference).
:func:`verify` re-simulates a fix.
"""

from __future__ import annotations

from dataclasses import dataclass
import time

import numpy as np
import pandas as pd
from scipy import special

from . import search
from ..metrics import wilson_interval
from ..runs.designs import points_design
from ..runs.sweep import run_sweep
from ..space import AXES, DESIGN_SPACE, FEATURE_AXES, GAIN_AXES, X_AXES
from ..validation import check_positive_int, check_probability, check_real, check_seed

__all__ = ["METHODS", "COUNTERFACTUAL_FREE", "Fix", "Verification", "find_fix", "adaptive_fix",
           "counterfactual_fix", "verify", "scaled_distance"]

#: The search methods, fastest first.
METHODS = ("optimise", "sis", "oracle")
#: The feature sets a counterfactual may change.
COUNTERFACTUAL_FREE = (("angle_deg",), ("ice",), ("ice", "angle_deg"))
_READINGS = ("mean", "probabilistic")
_P_EDGE = 1e-12  # probabilities are kept this far from 0 and 1 before the probit of the margin
_LOW = np.array([DESIGN_SPACE[a][0] for a in AXES], float)
_SPAN = np.array([DESIGN_SPACE[a][1] - DESIGN_SPACE[a][0] for a in AXES], float)


def scaled_distance(x_from: dict, x_to: dict) -> float:
    """Euclidean distance between two points of X, each axis in units of its design range."""
    a = np.array([float(x_from[k]) for k in AXES])
    b = np.array([float(x_to[k]) for k in AXES])
    return float(np.linalg.norm((b - a) / _SPAN))


@dataclass
class Fix:
    """A fix and what it does on the model.

    Attributes
    ----------
    kind : ``"adaptive"`` (gains moved) or ``"counterfactual"`` (features moved)
    method : the search that found it
    free : the axes the search could move
    x, x_fix : the point before and after (axis → value, axes' units; ice 0/1)
    found : True when x_fix reaches the target; False: no point within the design
        space does (as far as the method found), and x_fix is the best point found
    distance : scaled distance from x to x_fix (design ranges)
    p_before, p_after : p̂ at x and at x_fix
    reading_before, reading_after : the target's reading (p̂, or P[p̂ > η])
    eta, reading, confidence : the target
    moved : the axes whose value changed
    ice_reading : the continuous ice reading given for x, when one was (else None)
    n_evaluations, seconds : the search's cost (points the model was asked about; wall time)
    """

    kind: str
    method: str
    free: tuple
    x: dict
    x_fix: dict
    found: bool
    distance: float
    p_before: float
    p_after: float
    reading_before: float
    reading_after: float
    eta: float
    reading: str
    confidence: float
    moved: tuple
    ice_reading: float | None = None
    n_evaluations: int = 0
    seconds: float = 0.0

    def table(self) -> pd.DataFrame:
        """Before and after, one row per axis, units in the index."""
        units = {a: X_AXES[a].unit for a in AXES}
        index = [a if units[a] in (None, "1") else f"{a} [{units[a]}]" for a in AXES]
        return pd.DataFrame({"before": [self.x[a] for a in AXES], "after": [self.x_fix[a] for a in AXES],
                             "moved": [a in self.moved for a in AXES]}, index=index)

    def summary(self) -> str:
        """The fix in plain words."""
        target = (f"p̂ ≥ {self.eta:g}" if self.reading == "mean"
                  else f"P[p̂ > {self.eta:g}] ≥ {self.confidence:g}")
        if not self.found:
            return (f"no {self.kind} fix within the design space reaches {target} (method {self.method}); "
                    f"the best point found reads {self.reading_after:.3f} at "
                    + ", ".join(f"{a} = {self.x_fix[a]:.4g}" for a in self.free))
        if not self.moved:
            return f"x already reaches {target} (p̂ = {self.p_before:.3f}); nothing to fix"
        changes = ", ".join(f"{a} {self.x[a]:.4g} → {self.x_fix[a]:.4g}" for a in self.moved)
        return (f"{self.kind} fix ({self.method}): {changes}; p̂ {self.p_before:.3f} → {self.p_after:.3f} "
                f"(target {target}); distance {self.distance:.3f} design ranges")

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


# ---------------------------------------------------------------------------- checks


def _check_point(x, ice_midpoint) -> tuple[dict, float | None]:
    """x as a mapping axis → value inside the space's limits; a continuous ice reading thresholded."""
    if isinstance(x, pd.DataFrame):
        if len(x) != 1:
            raise ValueError(f"x must be one point; got a table of {len(x)} rows")
        x = x.iloc[0]
    if isinstance(x, pd.Series):
        x = x.to_dict()
    if not isinstance(x, dict):
        if np.ndim(x) == 1 and len(x) == len(AXES):
            x = dict(zip(AXES, x))
        else:
            raise TypeError(f"x must map the axes {list(AXES)} to values (dict, Series, or 5 numbers); got {x!r}")
    missing = [a for a in AXES if a not in x]
    if missing:
        raise ValueError(f"x is missing axis {missing[0]!r}; it needs {list(AXES)}")
    point = {}
    for a in AXES:
        spec = X_AXES[a]
        value = x[a].item() if isinstance(x[a], np.generic) else x[a]
        if a == "ice" and ice_midpoint is not None:  # a mapped reading may fall outside [0, 1] (the paper's 1.09)
            point[a] = check_real(value, "x['ice'] (a continuous ice reading)")
        else:
            point[a] = check_real(value, f"x[{a!r}]", low=spec.low, high=spec.high, hint=spec.hint)
    ice_reading = None
    if ice_midpoint is not None:
        ice_reading = point["ice"]
        point["ice"] = 1.0 if ice_reading >= check_real(ice_midpoint, "ice_midpoint") else 0.0
    elif point["ice"] not in (0.0, 1.0):
        raise ValueError(f"x['ice'] must be 0 or 1; got {point['ice']!r}. A continuous ice reading "
                         "(e.g. from the image map) needs ice_midpoint=, the map's midpoint to threshold at")
    return point, ice_reading


def _check_free(free) -> tuple:
    if isinstance(free, str):
        free = (free,)
    free = tuple(free)
    unknown = [a for a in free if a not in AXES]
    if unknown or not free or len(set(free)) != len(free):
        raise ValueError(f"free must name distinct axes of {list(AXES)}; got {free!r}")
    return tuple(a for a in AXES if a in free)  # the space's order


# ---------------------------------------------------------------------------- the search


@dataclass
class _Target:
    model: object
    eta: float
    reading: str
    confidence: float

    @property
    def level(self) -> float:
        """What the reading must reach: η for the mean reading, the confidence for the probabilistic one."""
        return self.eta if self.reading == "mean" else self.confidence

    def values(self, X: np.ndarray) -> np.ndarray:
        """The target's reading at rows X (axes' units)."""
        if self.reading == "mean":
            return np.asarray(self.model.predict_success(X), float)
        return np.asarray(self.model.prob_above(X, self.eta), float)

    def margin(self, X: np.ndarray) -> np.ndarray:
        """≥ 0 exactly where the target is reached; on the probit scale, so it is smooth for the searches."""
        values = self.values(X)
        p = np.clip(values, _P_EDGE, 1 - _P_EDGE)
        m = special.ndtri(p) - special.ndtri(self.level)
        # the sign follows the reading itself, not its clipped probit
        return np.where(values >= self.level, np.maximum(m, 0.0), np.minimum(m, -1e-15))


def _search(method: str, margin, u0: np.ndarray, seed: int, options: dict):
    if method == "oracle":
        return search.oracle_search(margin, u0, **options)
    if method == "optimise":
        return search.optimise_search(margin, u0, **options)
    return search.sis_search(margin, u0, seed=seed, **options)


def find_fix(model, x, free, eta: float = 0.8, *, reading: str = "mean", confidence: float = 0.95,
             method: str = "optimise", seed: int = 0, ice_midpoint: float | None = None, kind: str | None = None,
             **options) -> Fix:
    """The nearest point to x, moving only the ``free`` axes, where the model's reading reaches the target.

    Parameters
    ----------
    model : a fitted performance model (``predict_success``; ``prob_above`` for the
        probabilistic reading), e.g. :class:`attainment_lite.regions.performance_model.PerformanceModel`
    x : the failing point: a mapping (or Series, or 5 numbers) over :data:`AXES`
    free : axes the fix may move; ice, when free, is tried at 0 and at 1
    eta, reading, confidence : the target: ``"mean"`` p̂ ≥ η, or ``"probabilistic"``
        P[p̂ > η] ≥ confidence
    method : ``"optimise"``, ``"sis"`` or ``"oracle"``; ``options`` go to its engine in
        :mod:`attainment_lite.fixes.search`
    seed : the SIS particles' seed
    ice_midpoint : threshold for a continuous ice reading in x (None: ice must be 0 or 1)
    """
    t0 = time.perf_counter()
    eta = check_probability(eta, "eta")
    if reading not in _READINGS:
        raise ValueError(f"reading must be one of {list(_READINGS)}; got {reading!r}")
    confidence = check_probability(confidence, "confidence")
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}; got {method!r}")
    seed = check_seed(seed)
    free = _check_free(free)
    point, ice_reading = _check_point(x, ice_midpoint)
    if kind is None:
        kind = "adaptive" if set(free) <= set(GAIN_AXES) else (
            "counterfactual" if set(free) <= set(FEATURE_AXES) else "mixed")
    target = _Target(model, eta, reading, confidence)
    x0 = np.array([point[a] for a in AXES])
    continuous = [AXES.index(a) for a in free if not X_AXES[a].discrete]
    ice_i = AXES.index("ice")
    ice_levels = (0.0, 1.0) if "ice" in free else (point["ice"],)

    candidates = []  # (distance, valid, margin, x_candidate, evaluations)
    for level in ice_levels:
        base = x0.copy()
        base[ice_i] = level
        if not continuous:
            m = float(target.margin(base[None, :])[0])
            candidates.append((scaled_distance(point, dict(zip(AXES, base))), m >= 0, m, base, 1))
            continue

        def margin(U, base=base):
            X = np.repeat(base[None, :], len(U), axis=0)
            X[:, continuous] = _LOW[continuous] + U * _SPAN[continuous]
            return target.margin(X)

        u0 = (x0[continuous] - _LOW[continuous]) / _SPAN[continuous]
        result = _search(method, margin, u0, seed, options)
        xc = base.copy()
        xc[continuous] = _LOW[continuous] + result.u * _SPAN[continuous]
        # keep frozen-within-continuous exact where the search did not move an axis
        xc[continuous] = np.where(np.isclose(xc[continuous], x0[continuous], rtol=0, atol=1e-12),
                                  x0[continuous], xc[continuous])
        candidates.append((scaled_distance(point, dict(zip(AXES, xc))), result.valid, result.margin, xc,
                           result.n_evaluations))

    valid = [c for c in candidates if c[1]]
    chosen = min(valid, key=lambda c: c[0]) if valid else max(candidates, key=lambda c: c[2])
    x_fix = dict(zip(AXES, (float(v) for v in chosen[3])))
    ends = np.array([x0]), np.array([chosen[3]])
    p_before, p_after = (float(model.predict_success(v)[0]) for v in ends)
    r_before, r_after = (float(target.values(v)[0]) for v in ends)
    found = bool(chosen[1]) and r_after >= target.level
    moved = tuple(a for a in AXES if x_fix[a] != point[a])
    return Fix(kind=kind, method=method, free=free, x=point, x_fix=x_fix, found=bool(found),
               distance=float(chosen[0]), p_before=p_before, p_after=p_after,
               reading_before=r_before, reading_after=r_after, eta=eta, reading=reading, confidence=confidence,
               moved=moved, ice_reading=ice_reading, n_evaluations=int(sum(c[4] for c in candidates)),
               seconds=time.perf_counter() - t0)


def adaptive_fix(model, x, eta: float = 0.8, **kwargs) -> Fix:
    """An adaptive fix: move the gains (Kp, Ki, Kd) only, the features frozen exactly. See :func:`find_fix`."""
    return find_fix(model, x, GAIN_AXES, eta, kind="adaptive", **kwargs)


def counterfactual_fix(model, x, free=("angle_deg",), eta: float = 0.8, **kwargs) -> Fix:
    """A counterfactual: move the features only (``free``: angle, ice, or both), the gains frozen exactly."""
    free = _check_free(free)
    if free not in COUNTERFACTUAL_FREE:
        raise ValueError(f"a counterfactual moves features only: free must be one of {list(COUNTERFACTUAL_FREE)}; "
                         f"got {free!r}")
    return find_fix(model, x, free, eta, kind="counterfactual", **kwargs)


# ---------------------------------------------------------------------------- verification


@dataclass
class Verification:
    """A fix re-simulated: ``successes`` of ``n`` trials, the rate and its 95 % Wilson interval, the trials."""

    n: int
    successes: int
    rate: float
    low: float
    high: float
    reasons: dict
    trials: pd.DataFrame

    def summary(self) -> str:
        return (f"{self.successes}/{self.n} re-simulated trials succeed ({self.rate:.0%}; 95 % interval "
                f"{self.low:.2f}–{self.high:.2f})")


def verify(fix, runner=None, n: int = 20, seed: int = 0, *, n_jobs: int = 2, progress: bool = False) -> Verification:
    """Re-simulate the fixed configuration ``n`` times (trial seeds from ``seed``) and report the success rate.

    ``runner`` is the simulator: the nominal :func:`~attainment_lite.sim.trial.run_trial`
    by default, or a :class:`~attainment_lite.sim.effects.Twin`. The interval is Wilson's:
    the paper's 3 of 3 physical successes give 0.44–1.00, so they show that the fix
    works more often than not, not that it works 80 % of the time.
    """
    n = check_positive_int(n, "n")
    point = fix.x_fix if isinstance(fix, Fix) else _check_point(fix, None)[0]
    limits = {a: (X_AXES[a].low, X_AXES[a].high) for a in AXES}  # a frozen axis may sit outside the design range
    design = points_design(pd.DataFrame([point]), check_seed(seed), n_repeats=n, space=limits)
    trials = run_sweep(design, runner=runner, n_jobs=n_jobs, progress=progress)
    k = int(trials["success"].sum())
    low, high = wilson_interval(k, n)
    reasons = trials.loc[~trials["success"].astype(bool), "failure_reason"].value_counts().to_dict()
    return Verification(n=n, successes=k, rate=k / n, low=float(low), high=float(high),
                        reasons={str(r): int(c) for r, c in reasons.items()}, trials=trials)
