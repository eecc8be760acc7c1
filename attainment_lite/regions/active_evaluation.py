"""How good a design's region is: F1 and level-set Brier score against a dense truth on a fixed grid of X.

One harness for every design (Sobol, each acquisition of :mod:`attainment_lite.regions.active`),
so the benchmark and the chapter compare them on the same terms: the same truth, the
same grid, the same performance model fitted to each design's trials.

- the truth: the region {p ≥ η} of the dense reference (the GP on the committed
  4096-trial sweep, :func:`attainment_lite.regions.reference_model.dense_reference_model`),
  read at the points of :func:`scoring_grid`;
- F1 of a model's region {p̂ ≥ η} against it; the level-set Brier score of its
  probabilistic reading P[p > η] (Letham et al. 2022 score level sets both ways).
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from ..runs.designs import sobol_design
from ..runs.sweep import run_sweep
from ..space import AXES, DESIGN_SPACE
from ..validation import check_positive_int, check_probability, check_seed
from .active import ActiveRegionSampler, fit_region_model, region_agreement

__all__ = ["SCORING_GRID_SHAPE", "scoring_grid", "region_scores", "on_boundary", "sobol_curve", "active_curve"]

#: Points per axis of the scoring grid: ice 0/1, the angle every 2.5°, Kp, Ki and Kd evenly.
SCORING_GRID_SHAPE = {"ice": 2, "angle_deg": 13, "kp": 8, "ki": 5, "kd": 5}


def scoring_grid() -> pd.DataFrame:
    """The fixed grid of X every region is scored on (5200 points over the design ranges)."""
    values = []
    for axis in AXES:
        lo, hi = DESIGN_SPACE[axis]
        values.append(np.array([lo, hi]) if axis == "ice" else np.linspace(lo, hi, SCORING_GRID_SHAPE[axis]))
    grid = pd.DataFrame(list(itertools.product(*values)), columns=list(AXES))
    grid["ice"] = grid["ice"].astype(np.int8)
    return grid


def region_scores(model, grid: pd.DataFrame, truth: np.ndarray, eta: float) -> dict[str, float]:
    """F1 (and its precision and recall) of {p̂ ≥ η} against ``truth`` on ``grid``; level-set Brier of P[p > η]."""
    eta = check_probability(eta, "eta")
    truth = np.asarray(truth, bool)
    if truth.shape != (len(grid),):
        raise ValueError(f"truth must hold one 0/1 value per grid row ({len(grid)}); got shape {truth.shape}")
    inside = model.predict_success(grid) >= eta
    tp = int((inside & truth).sum())
    fp = int((inside & ~truth).sum())
    fn = int((~inside & truth).sum())
    f1 = region_agreement(inside, truth)
    brier = float(np.mean((model.prob_above(grid, eta) - truth) ** 2))
    return {"f1": f1, "precision": tp / (tp + fp) if tp + fp else 1.0, "recall": tp / (tp + fn) if tp + fn else 1.0,
            "brier": brier}


def on_boundary(model, points: pd.DataFrame, eta: float, *, radius: float = 0.05, n_probe: int = 64,
                seed: int = 0) -> np.ndarray:
    """Whether each point lies within ``radius`` of the boundary of ``model``'s region {p̂ ≥ η}.

    A point is on the boundary when the region's verdict differs somewhere in the box of
    half-width ``radius`` (a share of each design range) around it, ice held: probed at
    ``n_probe`` seeded points of the box. Distance, not |p̂ − η|: a sharp truth puts almost
    no point within a band of p̂ around η, however close to the edge it lies.
    """
    eta = check_probability(eta, "eta")
    rng = np.random.default_rng(check_seed(seed))
    X = points[list(AXES)].to_numpy(float)
    lo = np.array([DESIGN_SPACE[a][0] for a in AXES])
    span = np.array([DESIGN_SPACE[a][1] - DESIGN_SPACE[a][0] for a in AXES])
    shift = rng.uniform(-radius, radius, size=(n_probe, len(AXES))) * span
    shift[:, AXES.index("ice")] = 0.0
    probes = np.clip(X[:, None, :] + shift[None, :, :], lo, lo + span).reshape(-1, len(AXES))
    inside = model.predict_success(pd.DataFrame(probes, columns=list(AXES))) >= eta
    here = model.predict_success(points[list(AXES)]) >= eta
    return (inside.reshape(len(X), n_probe) != here[:, None]).any(1)


def sobol_curve(checkpoints, seed: int, grid: pd.DataFrame, truth: np.ndarray, eta: float, *,
                model_params: dict | None = None, runner=None, n_jobs: int = 1, trials: pd.DataFrame | None = None,
                progress: bool = False) -> pd.DataFrame:
    """A Sobol design's scores at each number of trials in ``checkpoints`` (its first n trials each time).

    ``trials``: the design already run (its rows in Sobol order); otherwise it is simulated.
    """
    checkpoints = sorted(check_positive_int(n, "checkpoints") for n in checkpoints)
    seed = check_seed(seed)
    if trials is None:
        trials = run_sweep(sobol_design(checkpoints[-1], seed=seed), runner=runner, n_jobs=n_jobs, progress=progress)
    rows = []
    for n in checkpoints:
        model = fit_region_model(trials.iloc[:n], seed=seed, **(model_params or {}))
        scores = region_scores(model, grid, truth, eta) if model is not None else \
            {"f1": float("nan"), "precision": float("nan"), "recall": float("nan"), "brier": float("nan")}
        rows.append({"design": "sobol", "seed": seed, "eta": eta, "n_trials": n, **scores})
    return pd.DataFrame(rows)


def active_curve(acquisition: str, budget: int, seed: int, grid: pd.DataFrame, truth: np.ndarray, eta: float, *,
                 checkpoints=None, sampler_params: dict | None = None, runner=None,
                 n_jobs: int = 1) -> tuple[pd.DataFrame, ActiveRegionSampler]:
    """An active design's scores after every batch up to ``budget`` trials (or at ``checkpoints`` only), and its sampler.

    The sampler's stopping rule is recorded, not obeyed: ``expected_f1`` and ``would_stop``
    at each row say what the model believed, and the scores what was true.
    """
    budget = check_positive_int(budget, "budget")
    params = dict(sampler_params or {})
    params.setdefault("target_f1", 0.95)
    sampler = ActiveRegionSampler(eta, acquisition=acquisition, seed=seed, **params)
    marks = None if checkpoints is None else set(checkpoints)
    rows = []
    while sampler.n_trials < budget:
        design = sampler.ask(max_points=budget - sampler.n_trials)
        sampler.tell(run_sweep(design, runner=runner, n_jobs=n_jobs, progress=False))
        n = sampler.n_trials
        if sampler.model_ is None or (marks is not None and n not in marks and n < budget):
            continue
        hist = sampler.history_.iloc[-1]
        rows.append({"design": acquisition, "seed": seed, "eta": eta, "n_trials": n,
                     **region_scores(sampler.model_, grid, truth, eta),
                     "expected_f1": float(hist["expected_f1"]), "region_agreement": float(hist["region_agreement"]),
                     "would_stop": bool(sampler.should_stop()),
                     "fit_s": float(hist["fit_s"])})
    return pd.DataFrame(rows), sampler
