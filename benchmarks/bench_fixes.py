"""Fixes: validity on the model, distance against the oracle, time per query, and validity by re-simulation.

On :data:`N_POINTS` failing points drawn from the committed sweeps (sweep400 and
sweep2000, half on each surface; :func:`attainment_lite.fixes.evaluation.failing_points`),
every method looks for an adaptive fix (gains) and a counterfactual (angle) on the
book's reference model; the dense oracle decides which points have a fix
(:func:`~attainment_lite.fixes.evaluation.compare_methods`, summarised by
:func:`~attainment_lite.fixes.evaluation.method_table`: validity re-checked on the model,
median distance over the oracle's, median ms per query after a warm-up).

Re-simulation: :data:`N_RESIM` points with an adaptive fix, the ``"optimise"`` fix under
the mean reading (p̂ ≥ 0.8) and the probabilistic one (P[p̂ > 0.8] ≥ 0.95), each
re-simulated :data:`RESIM_TRIALS` times with the nominal simulator (both readings of a
point on the same trial seeds; :func:`~attainment_lite.fixes.evaluation.resimulated_validity`).
Rates are over the points that have both fixes, with the Wilson interval of the pooled
trials, and the margin's cost in distance.

Rows: one per method × kind (the issue's keys), then a ``"summary"`` row.
``ATTAINMENT_BENCH_QUICK=1``: 12 points, 4 × 6 re-simulated trials.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pandas as pd

from attainment_lite.fixes import evaluation
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.metrics import wilson_interval
from attainment_lite.regions.reference_model import reference_model

BENCH_SEED = 20261216  # not a seed the tests or the chapter draw from
QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
N_POINTS = 12 if QUICK else 100
N_RESIM = 4 if QUICK else 30
RESIM_TRIALS = 6 if QUICK else 20
ETA, CONFIDENCE = 0.8, 0.95


def run() -> list:
    t0 = time.perf_counter()
    model = reference_model()
    trials = pd.concat([load_dataset("sweep400"), load_dataset("sweep2000")])
    points = evaluation.failing_points(model, trials, N_POINTS, eta=ETA, seed=BENCH_SEED)
    comparison = evaluation.compare_methods(model, points, eta=ETA, seed=BENCH_SEED, progress=True)
    table = evaluation.method_table(comparison)
    search_s = time.perf_counter() - t0

    with_fix = comparison.query("kind == 'adaptive' and method == 'oracle' and has_fix == True")["point"]
    chosen = np.random.default_rng(BENCH_SEED).permutation(with_fix.to_numpy())[:N_RESIM]
    resim = evaluation.resimulated_validity(model, points.loc[sorted(chosen)], n_trials=RESIM_TRIALS, eta=ETA,
                                                confidence=CONFIDENCE, seed=BENCH_SEED, progress=True)
    both = resim.groupby("point").filter(lambda g: len(g) == 2)
    figures = {}
    for reading, part in both.groupby("reading"):
        low, _ = wilson_interval(part["successes"].sum(), part["n"].sum())
        figures[reading] = (float(part["rate"].mean()), float(low))
    paired = both.pivot(index="point", columns="reading", values="distance")
    rows = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}
            for row in table.to_dict("records")]
    for row in rows:
        adaptive_optimise = row["kind"] == "adaptive" and row["method"] == "optimise"
        row["resim_success"] = round(figures["mean"][0], 4) if adaptive_optimise and "mean" in figures else None
        row["resim_success_probabilistic"] = (round(figures["probabilistic"][0], 4)
                                              if adaptive_optimise and "probabilistic" in figures else None)
    valid = table[table["validity"] >= 1.0]
    rows.append({
        "method": "summary", "kind": "-", "n_points": len(points),
        "points_ice": int((points["ice"] == 1).sum()), "points_no_ice": int((points["ice"] == 0).sum()),
        "fastest_valid": valid.loc[valid["ms_per_query"].idxmin(), "method"] if len(valid) else None,
        "n_resim_points": int(both["point"].nunique()), "resim_trials": RESIM_TRIALS,
        "resim_success_low": round(figures.get("mean", (np.nan, np.nan))[1], 4),
        "resim_success_probabilistic_low": round(figures.get("probabilistic", (np.nan, np.nan))[1], 4),
        "margin_distance_cost": round(float((paired["probabilistic"] - paired["mean"]).median()), 4),
        "search_s": round(search_s, 1), "total_s": round(time.perf_counter() - t0, 1),
        "seed": BENCH_SEED, "quick": QUICK,
    })
    return rows
