"""Emulators of the simulator over (x, φ): p̂(x | effect, φ) for every catalogue effect.

The committed ``emulators`` data set runs one 512-point Sobol design over X by the
nominal simulator and by a twin with each effect at each value of its grid over the
prior (:data:`attainment_lite.runs.datasets.EMULATOR_GRID`), all with the same seeds. A
performance model (:class:`attainment_lite.regions.performance_model.PerformanceModel`) is fitted to
each run; between grid values the probit of p̂ is interpolated linearly in φ. The
common seeds make neighbouring runs differ by the effect, not by the draw of the
design, so the interpolation follows the effect. Every run's model shares the
nominal model's kernel (``shared_kernel``): fitted one by one, the hyper-parameters
jumped between neighbouring values of φ (an angle length-scale 32 → 28 → 12 → 35) and
made the likelihood bumpy in φ.

Each model is a GP, so it knows its own error: :meth:`EffectEmulators.bases` gives the
latent's joint posterior at the measured points, which the evidence integrates
(:mod:`~attainment_lite.discrepancy.uncertainty`). The scale of that error (κ,
``error_scale_``) is calibrated on the committed nominal sweeps, trials the emulators
never saw.

Nothing here depends on measured data: the emulators are fitted once, kept as plain
arrays in the cache (an ``.npz`` with a JSON sidecar, keyed by the data file's digest;
never a pickle) and loaded by every diagnosis (:func:`load_emulators`).
"""

from __future__ import annotations

import json

from joblib import Parallel, delayed
import numpy as np
import pandas as pd
from scipy import special

from ..atomic import atomic_write, atomic_write_text
from ..paths import CACHE_DIR
from ..regions.performance_model import PerformanceModel
from ..runs.datasets import dataset_path, fit_once, load_dataset
from ..runs.provenance import read_sidecar
from ..sim.effects import EFFECTS, nominal_value
from ..space import AXES
from ..validation import check_positive_int
from .uncertainty import ErrorBasis, blend, error_basis, marginal_log_likelihood

__all__ = ["NOMINAL", "grid_bracket", "bracket_one", "EffectEmulators", "load_emulators", "emulators_cache_path", "profile_matrices", "ERROR_SCALES",
           "CALIBRATION_DATASETS"]

#: Label of the nominal simulator's run in the emulators data set.
NOMINAL = "nominal"
_P_FLOOR = 1e-6  # p̂ is kept this far from 0 and 1: the simulator's outcomes are never quite certain
_FINE_POINTS = 81  # φ values a profile is evaluated at, beside the emulated ones


#: Candidate scales κ of the emulators' posterior covariance; the calibration picks one.
ERROR_SCALES = tuple(2.0 ** k for k in range(-2, 7))
#: Nominal trials the emulators never saw, on which κ is calibrated.
CALIBRATION_DATASETS = ("sweep400", "sweep2000")
#: Version of the emulators' file format in the cache.
_FORMAT = "attainment_lite.emulators/2"


def _fit_run(X: pd.DataFrame, y: pd.Series, seed: int, kernel_of=None):
    """One run's performance model (a joblib task)."""
    return PerformanceModel(seed=seed, kernel_of=kernel_of).fit(X, y)


def grid_bracket(grid: np.ndarray, phis) -> tuple[np.ndarray, np.ndarray]:
    """For each φ, the index j of the grid interval [grid[j], grid[j + 1]] that holds it and its weight w in it.

    The one definition of "linear in φ between neighbouring emulated values": a quantity at φ is
    (1 − w) × its value at grid[j] + w × its value at grid[j + 1] (the last interval holds the top end).
    """
    phis = np.asarray(phis, dtype=float)
    j = np.clip(np.searchsorted(grid, phis, side="right") - 1, 0, len(grid) - 2)
    return j, (phis - grid[j]) / (grid[j + 1] - grid[j])


def bracket_one(effect: str, grid: np.ndarray, phi) -> tuple[int, float]:
    """:func:`grid_bracket` of one φ, refused with the effect named when it is missing or outside the runs' range."""
    if phi is None or not np.isfinite(phi) or not grid[0] <= phi <= grid[-1]:
        raise ValueError(f"{effect}: φ must lie in the runs' range [{grid[0]:g}, {grid[-1]:g}]; got {phi!r}")
    j, w = grid_bracket(grid, phi)
    return int(j), float(w)


class EffectEmulators:
    """p̂(x | effect, φ), fitted once from the emulator runs.

    Parameters
    ----------
    seed : int
        Seed of the performance models (their fits are deterministic in it).
    n_jobs : int, default 2
        Processes the runs' models are fitted in.
    shared_kernel : bool, default True
        Fit every effect's runs with the nominal model's kernel held fixed.

    Attributes
    ----------
    grids_ : dict effect -> ndarray
        The φ values with a fitted model, the nominal value included, sorted.
    models_ : dict (effect, φ) -> PerformanceModel
        The fitted models; the nominal one is stored once under ``(NOMINAL, None)``.
    nominal_values_ : dict effect -> float
        φ of the nominal simulator.
    error_scale_ : float
        κ, the scale of the models' posterior covariance that held-out nominal trials
        support (1 until :meth:`calibrate_error`).
    error_calibration_ : dict
        κ's candidates and their held-out log marginal likelihoods (nats), and the trials used.
    """

    def __init__(self, seed: int = 0, n_jobs: int = 2, shared_kernel: bool = True):
        self.seed = seed
        self.n_jobs = n_jobs
        self.shared_kernel = shared_kernel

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
        nominal_model = _fit_run(nominal[list(AXES)], nominal["success"], self.seed)
        others = {k: v for k, v in tables.items() if k != (NOMINAL, None)}
        kernel_of = nominal_model if self.shared_kernel else None
        models = Parallel(n_jobs=self.n_jobs, backend="loky")(
            delayed(_fit_run)(t[list(AXES)], t["success"], self.seed, kernel_of) for t in others.values())
        self.models_ = {(NOMINAL, None): nominal_model, **dict(zip(others, models))}
        self.error_scale_ = 1.0
        self.error_calibration_ = {}
        return self

    # -- the models' own error ---------------------------------------------------------------
    def bases(self, X, effects=None) -> dict:
        """Each model's latent at the rows of X as an :class:`~attainment_lite.discrepancy.uncertainty.ErrorBasis`.

        Keyed as :attr:`models_`; κ (``error_scale_``) applied. ``effects`` limits the
        models to those effects (and the nominal one).
        """
        keys = [k for k in self.models_ if effects is None or k[0] == NOMINAL or k[0] in effects]
        out = {}
        for key in keys:
            mu, cov = self.models_[key].latent_cov(X)
            out[key] = error_basis(mu, cov, scale=self.error_scale_)
        return out

    def marginal_bases(self, X, effects=None) -> dict:
        """As :meth:`bases` with each point's variance only (no shared directions): for predictive marginals.

        Much cheaper than the joint posterior at many points (no n × n covariance), and
        enough wherever points are scored one at a time (the design's candidate pool).
        """
        keys = [k for k in self.models_ if effects is None or k[0] == NOMINAL or k[0] in effects]
        out = {}
        for key in keys:
            mu, var = self.models_[key].latent(X)
            out[key] = ErrorBasis(mu, np.zeros((len(mu), 0)), self.error_scale_ * np.asarray(var, float))
        return out

    def effect_nodes(self, effect: str, phis) -> tuple[list, list, np.ndarray]:
        """Each φ's two emulated neighbours (keys of :attr:`models_`) and its weight on the upper one.

        The nominal value's key is the nominal model's: the nominal simulator is one point of
        every effect's grid.
        """
        phis = np.asarray(phis, dtype=float)
        grid = self.grids_[effect]
        self._check_range(effect, phis)
        k, w = grid_bracket(grid, phis)

        def key(value):
            return (NOMINAL, None) if value == self.nominal_values_[effect] else (effect, float(value))

        return [key(grid[i]) for i in k], [key(grid[i + 1]) for i in k], w

    def effect_bases(self, bases: dict, effect: str, phis) -> list[ErrorBasis]:
        """The latent at each φ of ``phis``: the blend of the two emulated neighbours' bases."""
        low, high, w = self.effect_nodes(effect, phis)
        return [blend(bases[lo], bases[hi], float(wi)) for lo, hi, wi in zip(low, high, w)]

    def calibrate_error(self, trials: pd.DataFrame, scales=ERROR_SCALES) -> "EffectEmulators":
        """Choose κ by the held-out marginal likelihood of nominal trials the emulators never saw.

        A GP's posterior covariance is its own account of its error; κ says how far to
        trust that account: κ > 1 when the emulator errs more than it thinks. Picked from
        ``scales`` by maximum marginal likelihood of ``trials`` (type-II maximum likelihood).
        """
        X, y = trials[list(AXES)], trials["success"].to_numpy(bool)
        mu, cov = self.models_[(NOMINAL, None)].latent_cov(X)
        unit = error_basis(mu, cov)
        scaled = [ErrorBasis(unit.mu, unit.L * np.sqrt(s), unit.d * s) for s in scales]
        loglik = marginal_log_likelihood(y, scaled)
        self.error_scale_ = float(scales[int(np.argmax(loglik))])
        self.error_calibration_ = {"scales": [float(s) for s in scales], "log_marginal_likelihood": loglik.tolist(),
                                   "n_trials": int(len(y))}
        return self

    # -- plain arrays ---------------------------------------------------------------------
    def save(self, path) -> None:
        """The fitted emulators as an ``.npz`` of plain arrays and a JSON sidecar beside it (no pickle)."""
        arrays, index = {}, []
        for i, ((effect, value), model) in enumerate(self.models_.items()):
            for name, array in model.laplace_arrays().items():
                arrays[f"m{i}_{name}"] = array
            index.append([effect, value])
        meta = {"format": _FORMAT, "seed": int(self.seed), "shared_kernel": bool(self.shared_kernel),
                "models": index, "grids": {e: g.tolist() for e, g in self.grids_.items()},
                "nominal_values": self.nominal_values_, "error_scale": self.error_scale_,
                "error_calibration": self.error_calibration_}
        with atomic_write(path, "wb") as fh:
            np.savez(fh, **arrays)
        atomic_write_text(f"{path}.json", json.dumps(meta, indent=1) + "\n")

    @classmethod
    def load(cls, path) -> "EffectEmulators":
        """Emulators saved by :meth:`save`; a file of another format is refused."""
        meta = json.loads(open(f"{path}.json", encoding="utf-8").read())
        if meta.get("format") != _FORMAT:
            raise ValueError(f"{path}: format {meta.get('format')!r}; expected {_FORMAT!r}")
        self = cls(seed=meta["seed"], shared_kernel=meta["shared_kernel"])
        with np.load(path, allow_pickle=False) as f:
            self.models_ = {}
            for i, (effect, value) in enumerate(meta["models"]):
                arrays = {name: f[f"m{i}_{name}"] for name in PerformanceModel.LAPLACE_ARRAYS}
                key = (effect, None if value is None else float(value))
                self.models_[key] = PerformanceModel.from_laplace_arrays(arrays, seed=meta["seed"])
        self.grids_ = {e: np.array(g, dtype=float) for e, g in meta["grids"].items()}
        self.nominal_values_ = {e: float(v) for e, v in meta["nominal_values"].items()}
        self.error_scale_ = float(meta["error_scale"])
        self.error_calibration_ = meta["error_calibration"]
        return self

    def _check_range(self, effect: str, phis: np.ndarray) -> None:
        lo, hi = self.grids_[effect][0], self.grids_[effect][-1]
        if phis.min() < lo or phis.max() > hi:
            raise ValueError(f"{effect}: φ must lie in the emulator's range [{lo:g}, {hi:g}]; "
                             f"got [{phis.min():g}, {phis.max():g}]")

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
        self._check_range(effect, phis)
        probit = np.vstack([special.ndtri(np.clip(self._model(effect, g).predict_success(X), _P_FLOOR,
                                                  1 - _P_FLOOR)) for g in grid])
        k, w = grid_bracket(grid, phis)
        w = w[:, None]
        return special.ndtr((1 - w) * probit[k] + w * probit[k + 1])




def emulators_cache_path(seed: int = 0):
    """Where the fitted emulators of the committed data (this file digest, this seed) are kept."""
    digest = read_sidecar(dataset_path("emulators"))["sha256"][:16]
    return CACHE_DIR / f"emulators-{digest}-seed{int(seed)}.npz"


def _fit_or_load(runs: pd.DataFrame, seed: int, n_jobs: int) -> EffectEmulators:
    path = emulators_cache_path(seed)
    try:
        return EffectEmulators.load(path)
    except (OSError, ValueError, KeyError, json.JSONDecodeError):
        pass  # no cache yet, or one of another format: fit and write it
    calibration = pd.concat([load_dataset(name) for name in CALIBRATION_DATASETS], ignore_index=True)
    emulators = EffectEmulators(seed=seed, n_jobs=n_jobs).fit(runs).calibrate_error(calibration)
    path.parent.mkdir(parents=True, exist_ok=True)
    emulators.save(path)
    return emulators


def load_emulators(*, seed: int = 0, n_jobs: int = 2) -> EffectEmulators:
    """The emulators of the committed ``emulators`` data set: from the cache, or fitted once and cached.

    The data file is checked against its sidecar on every call. The first call fits
    the 27 models (the nominal one's kernel searched, the others' fixed to it) in
    ``n_jobs`` processes, calibrates κ on the committed nominal sweeps and writes the
    result to :func:`emulators_cache_path` as plain arrays; later calls, in any
    process, read it back in a fraction of a second. Kept in memory per process too.
    """
    seed = int(seed)
    return fit_once("emulators", "EffectEmulators", lambda runs: _fit_or_load(runs, seed, n_jobs), seed)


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
