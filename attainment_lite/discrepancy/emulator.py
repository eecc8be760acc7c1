"""Emulators of the simulator over (x, φ): p̂(x | effect, φ) for every catalogue effect.

The committed ``emulators`` data set runs one 512-point Sobol design over X by the
nominal simulator and by a twin with each effect at each value of its grid over the
prior (:data:`attainment_lite.runs.datasets.EMULATOR_GRID`), all with the same seeds. A
performance model (:class:`attainment_lite.regions.performance_model.PerformanceModel`) is fitted to
each run; between grid values the probit of p̂ is interpolated linearly in φ. The
common seeds make neighbouring runs differ by the effect, not by the draw of the
design, so the interpolation follows the effect.

Nothing here depends on measured data: the emulators are fitted once per process
(:func:`load_emulators`) and reused by every diagnosis.
"""

from __future__ import annotations

from joblib import Parallel, delayed
import numpy as np
import pandas as pd
from scipy import special

from ..regions.performance_model import PerformanceModel
from ..runs.datasets import fit_once
from ..sim.effects import EFFECTS, nominal_value
from ..space import AXES
from ..validation import check_positive_int

__all__ = ["NOMINAL", "EffectEmulators", "load_emulators", "profile_matrices"]

#: Label of the nominal simulator's run in the emulators data set.
NOMINAL = "nominal"
_P_FLOOR = 1e-6  # p̂ is kept this far from 0 and 1: the simulator's outcomes are never quite certain
_FINE_POINTS = 81  # φ values a profile is evaluated at, beside the emulated ones


def _fit_run(X: pd.DataFrame, y: pd.Series, seed: int):
    """One run's performance model (a joblib task)."""
    return PerformanceModel(seed=seed).fit(X, y)


class EffectEmulators:
    """p̂(x | effect, φ), fitted once from the emulator runs.

    Parameters
    ----------
    seed : int
        Seed of the performance models (their fits are deterministic in it).
    n_jobs : int, default 2
        Processes the runs' models are fitted in.

    Attributes
    ----------
    grids_ : dict effect -> ndarray
        The φ values with a fitted model, the nominal value included, sorted.
    models_ : dict (effect, φ) -> PerformanceModel
        The fitted models; the nominal one is stored once under ``(NOMINAL, None)``.
    nominal_values_ : dict effect -> float
        φ of the nominal simulator.
    """

    def __init__(self, seed: int = 0, n_jobs: int = 2):
        self.seed = seed
        self.n_jobs = n_jobs

    def fit(self, runs: pd.DataFrame) -> "EffectEmulators":
        """Fit one performance model per run of the emulators table (columns ``effect``, ``effect_value``).

        The runs' models are independent and each fits on one BLAS thread, so they are fitted
        ``n_jobs`` at a time (joblib processes); the fits do not depend on ``n_jobs``.
        """
        check_positive_int(self.n_jobs, "n_jobs")
        missing = [c for c in ("effect", "effect_value", "success", *AXES) if c not in runs.columns]
        if missing:
            raise ValueError(f"emulator runs lack column(s) {missing}; expected the 'emulators' data set")
        self.nominal_values_ = {e: nominal_value(e) for e in EFFECTS}
        nominal = runs[runs["effect"] == NOMINAL]
        if nominal.empty:
            raise ValueError("emulator runs have no nominal run (effect == 'nominal')")
        tables = {(NOMINAL, None): nominal}
        self.grids_ = {}
        for effect in EFFECTS:
            own = runs[runs["effect"] == effect]
            values = sorted(float(v) for v in own["effect_value"].unique())
            if not values:
                raise ValueError(f"emulator runs have no run of effect {effect!r}")
            tables.update({(effect, value): own[own["effect_value"] == value] for value in values})
            self.grids_[effect] = np.array(sorted(values + [self.nominal_values_[effect]]))
        models = Parallel(n_jobs=self.n_jobs, backend="loky")(
            delayed(_fit_run)(t[list(AXES)], t["success"], self.seed) for t in tables.values())
        self.models_ = dict(zip(tables, models))
        return self

    def _model(self, effect: str, value: float):
        if value == self.nominal_values_[effect]:
            return self.models_[(NOMINAL, None)]
        return self.models_[(effect, value)]

    def nominal_p(self, X) -> np.ndarray:
        """p̂ of the nominal simulator at X."""
        p = self.models_[(NOMINAL, None)].predict_success(X)
        return np.clip(p, _P_FLOOR, 1 - _P_FLOOR)

    def prior(self, effect: str) -> tuple[float, float]:
        """The range φ is fitted over: the prior's support, which the grid spans."""
        grid = self.grids_[effect]
        return float(grid[0]), float(grid[-1])

    def p_matrix(self, X, effect: str, phis) -> np.ndarray:
        """p̂(x_i | effect, φ_j) as an array (len(phis), n): probit interpolated between grid values."""
        phis = np.asarray(phis, dtype=float)
        grid = self.grids_[effect]
        lo, hi = grid[0], grid[-1]
        if phis.min() < lo or phis.max() > hi:
            raise ValueError(f"{effect}: φ must lie in the emulator's range [{lo:g}, {hi:g}]; "
                             f"got [{phis.min():g}, {phis.max():g}]")
        probit = np.vstack([special.ndtri(np.clip(self._model(effect, g).predict_success(X), _P_FLOOR,
                                                  1 - _P_FLOOR)) for g in grid])
        k = np.clip(np.searchsorted(grid, phis, side="right") - 1, 0, len(grid) - 2)
        w = ((phis - grid[k]) / (grid[k + 1] - grid[k]))[:, None]
        return special.ndtr((1 - w) * probit[k] + w * probit[k + 1])




def load_emulators(*, seed: int = 0, n_jobs: int = 2) -> EffectEmulators:
    """The emulators fitted to the committed ``emulators`` data set, fitted once per process.

    The data file is checked against its sidecar on every call; the fit (27 Laplace
    models of 512 trials, seconds) is kept in memory for the process, keyed by the
    file's SHA-256 and ``seed``, in ``n_jobs`` processes (about 60 s on one core, 30 s on
    two). There is deliberately no on-disk cache of fitted models: it would be a pickle
    to trust.
    """
    seed = int(seed)
    return fit_once("emulators", "EffectEmulators", lambda runs: EffectEmulators(seed=seed, n_jobs=n_jobs).fit(runs),
                    seed)


def profile_matrices(X, emulators, n_points: int = _FINE_POINTS) -> dict:
    """Per effect, the fine φ grid and p̂(x_i | φ_j) at the points X: ``{effect: {"phi", "p"}}``.

    The grid spans the prior evenly and contains every emulated value, the nominal one
    included, so the nominal simulator is exactly one of its points.
    """
    out = {}
    for effect, grid in emulators.grids_.items():
        phi = np.union1d(np.linspace(grid[0], grid[-1], n_points), grid)
        out[effect] = {"phi": phi, "p": emulators.p_matrix(X, effect, phi),
                       "nominal": emulators.nominal_values_[effect]}
    return out
