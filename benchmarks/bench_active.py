"""Active sampling of the attainment region against Sobol, in one harness (issue #26).

Written down, and committed, before any active run was scored: :data:`TARGETS` (the
issue's figures) and the stopping rule's constant (``target_f1`` = 0.95 of
:class:`attainment_lite.regions.active.ActiveRegionSampler`). The rule's two later
conditions (at least 10 trials per axis; the region stable over 4 fits) were chosen after
a run of seeds 0–9 had shown it stopping early: ``stopping_rule_success_fresh`` scores the
rule on the seeds it was not chosen on (10 and up) apart.
"""

from __future__ import annotations

#: What the figures must reach (issue #26), written before the first run.
TARGETS = {
    "ratio_vs_sobol": "<= 0.25",          # trials the best active design needs for Sobol's F1 at 400, / 400
    "best_f1": ">= 0.9",                  # the best active design's mean F1 at its largest budget
    "stopping_rule_success": ">= 0.9",    # share of seeds stopped by the rule with true F1 >= 0.9
    "seconds_per_batch": "<= 2",          # one proposal of a batch of 2 after 400 trials, 2 cores
}

import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from scipy import stats
from tqdm import tqdm

from attainment_lite.regions.active import ACQUISITIONS, REGION_MODEL, ActiveRegionSampler
from attainment_lite.regions.active_evaluation import active_curve, on_boundary, scoring_grid, sobol_curve
from attainment_lite.regions.reference_model import dense_reference_model
from attainment_lite.runs.designs import sobol_design
from attainment_lite.runs.sweep import run_sweep

QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
ETA = 0.8
#: ATTAINMENT_BENCH_ACTIVE_OTHER_ETAS="" runs η = 0.8 only; ATTAINMENT_BENCH_ACTIVE_SEEDS=10 fewer seeds (a
#: shorter run on a shared machine: the figures then carry their own n_seeds and wider intervals).
OTHER_ETAS = tuple(float(v) for v in os.environ.get("ATTAINMENT_BENCH_ACTIVE_OTHER_ETAS", "0.5,0.95").split(",") if v)
N_SEEDS = 3 if QUICK else int(os.environ.get("ATTAINMENT_BENCH_ACTIVE_SEEDS", "20"))  # Sobol and each acquisition at η = 0.8
N_SEEDS_OTHER = 2 if QUICK else 5         # seeds of each acquisition at the other levels
OTHER_ACQUISITIONS = ("straddle", "global_sur")
SOBOL_N = 400
ACTIVE_BUDGET = 60 if QUICK else 160      # an active design's trials (the ratio is measurable up to 0.4)
CHECKPOINTS = (30, 50, 100, 150, 200, 300, 400)
MODEL = REGION_MODEL                      # the same GP for every design: the sampler's


def _interval(values) -> tuple[float, float, float]:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return float("nan"), float("nan"), float("nan")
    m = float(v.mean())
    if len(v) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
    return m, m - h, m + h


def _sobol_task(seed, grid, truths):
    trials = run_sweep(sobol_design(SOBOL_N, seed=seed), n_jobs=1, progress=False)
    return pd.concat([sobol_curve(CHECKPOINTS, seed, grid, truths[eta], eta, model_params=MODEL, trials=trials)
                      for eta in truths], ignore_index=True)


def _active_task(acquisition, eta, seed, grid, truth):
    curve, sampler = active_curve(acquisition, ACTIVE_BUDGET, seed, grid, truth, eta, n_jobs=1)
    return curve, sampler.trials_


def _ratio(active: pd.DataFrame, target: float) -> float | None:
    mean = active.groupby("n_trials")["f1"].mean()
    reached = mean.index[mean.to_numpy() >= target]
    return float(reached[0] / SOBOL_N) if len(reached) else None


#: The seeds the stopping rule's later conditions were chosen on (see the module); the others are fresh for it.
RULE_SEEDS = range(10)


def _stopping(active: pd.DataFrame) -> float:
    wins = []
    for _, run in active.groupby("seed"):
        stopped = run[run["would_stop"]]
        wins.append(bool(len(stopped)) and bool(stopped.iloc[0]["f1"] >= 0.9))
    return float(np.mean(wins))


def _seconds_per_batch(grid) -> dict:
    trials = run_sweep(sobol_design(SOBOL_N, seed=12345), n_jobs=2, progress=False)
    sampler = ActiveRegionSampler(ETA, acquisition="global_sur", batch=2, seed=0)
    sampler.ask()  # the start (not used: the 400 Sobol trials stand for what was told)
    t0 = time.perf_counter()
    sampler.tell(trials)
    t1 = time.perf_counter()
    sampler.ask()
    t2 = time.perf_counter()
    return {"fit_s": t1 - t0, "propose_s": t2 - t1, "seconds_per_batch": t2 - t0}


def run() -> dict:
    t_start = time.perf_counter()
    grid = scoring_grid()
    reference = dense_reference_model()
    p_ref = reference.predict_success(grid)
    truths = {eta: p_ref >= eta for eta in (ETA, *OTHER_ETAS)}
    tasks = [delayed(_sobol_task)(seed, grid, truths) for seed in range(N_SEEDS)]
    tasks += [delayed(_active_task)(acq, ETA, seed, grid, truths[ETA]) for acq in ACQUISITIONS
              for seed in range(N_SEEDS)]
    tasks += [delayed(_active_task)(acq, eta, seed, grid, truths[eta]) for eta in OTHER_ETAS
              for acq in OTHER_ACQUISITIONS for seed in range(N_SEEDS_OTHER)]
    results = []
    for out in tqdm(Parallel(n_jobs=2, return_as="generator")(tasks), total=len(tasks), desc="designs"):
        results.append(out)
    sobol = pd.concat([r for r in results if isinstance(r, pd.DataFrame)], ignore_index=True)
    active = pd.concat([r[0] for r in results if isinstance(r, tuple)], ignore_index=True)
    trials_where = pd.concat([r[1].assign(design=r[0]["design"].iloc[0], eta=r[0]["eta"].iloc[0],
                                          seed=r[0]["seed"].iloc[0]) for r in results if isinstance(r, tuple)],
                             ignore_index=True)
    figures: dict = {"targets": TARGETS, "eta": ETA, "n_seeds": N_SEEDS, "n_seeds_other_eta": N_SEEDS_OTHER,
                     "active_budget": ACTIVE_BUDGET, "sobol_n": SOBOL_N, "truth": "dense4096 GP, scoring grid "
                     f"of {len(grid)} points", "truth_region_share": {str(e): float(t.mean()) for e, t in truths.items()}}
    curves = []
    for eta in (ETA, *OTHER_ETAS):
        s = sobol[sobol["eta"] == eta]
        for n, g in s.groupby("n_trials"):
            m, lo, hi = _interval(g["f1"])
            curves.append({"design": "sobol", "eta": eta, "n_trials": int(n), "f1_mean": m, "f1_lo": lo,
                           "f1_hi": hi, "brier_mean": float(g["brier"].mean()), "n_seeds": int(len(g))})
        a = active[active["eta"] == eta]
        for (design, n), g in a.groupby(["design", "n_trials"]):
            if n not in CHECKPOINTS and n != ACTIVE_BUDGET:
                continue
            m, lo, hi = _interval(g["f1"])
            curves.append({"design": design, "eta": eta, "n_trials": int(n), "f1_mean": m, "f1_lo": lo,
                           "f1_hi": hi, "brier_mean": float(g["brier"].mean()), "n_seeds": int(len(g))})
    figures["curves"] = curves
    per_eta = {}
    for eta in (ETA, *OTHER_ETAS):
        s = sobol[(sobol["eta"] == eta) & (sobol["n_trials"] == SOBOL_N)]["f1"].mean()
        s100 = sobol[(sobol["eta"] == eta) & (sobol["n_trials"] == 100)]
        s400 = sobol[(sobol["eta"] == eta) & (sobol["n_trials"] == SOBOL_N)]
        row = {"sobol_f1_400": float(s), "sobol_f1_100": float(s100["f1"].mean()),
               "brier_100": {"sobol": float(s100["brier"].mean())}, "brier_400": {"sobol": float(s400["brier"].mean())},
               "ratio": {}, "f1_at_budget": {}, "stopping_rule_success": {}}
        a = active[active["eta"] == eta]
        for design, g in a.groupby("design"):
            row["ratio"][design] = _ratio(g, s)
            row["f1_at_budget"][design] = float(g[g["n_trials"] == ACTIVE_BUDGET]["f1"].mean())
            row["brier_100"][design] = float(g[g["n_trials"] == 100]["brier"].mean())
            row["brier_400"][design] = None  # active designs stop at ACTIVE_BUDGET (see f1_at_budget)
            row["stopping_rule_success"][design] = _stopping(g)
            fresh = g[~g["seed"].isin(RULE_SEEDS)]
            row.setdefault("stopping_rule_success_fresh", {})[design] = _stopping(fresh) if len(fresh) else None
        per_eta[str(eta)] = row
    figures["per_eta"] = per_eta
    main = per_eta[str(ETA)]
    ratios = {d: r for d, r in main["ratio"].items() if r is not None}
    best = min(ratios, key=ratios.get) if ratios else max(main["f1_at_budget"], key=main["f1_at_budget"].get)
    figures["best_design"] = best
    figures["ratio_vs_sobol"] = ratios.get(best)
    figures["best_f1"] = max(main["f1_at_budget"].values())
    figures["brier_100"] = main["brier_100"]
    figures["brier_400"] = main["brier_400"]
    figures["stopping_rule_success"] = main["stopping_rule_success"][best]
    figures["stopping_rule_success_fresh"] = main.get("stopping_rule_success_fresh", {}).get(best)
    stops = active[(active["eta"] == ETA) & (active["design"] == best) & active["would_stop"]]
    figures["stop_n_median"] = float(stops.groupby("seed")["n_trials"].min().median()) if len(stops) else None
    figures.update(_seconds_per_batch(grid))
    # where the trials fell at η = 0.8: the share within 5 % of each range of the truth's boundary
    main_trials = trials_where[trials_where["eta"] == ETA]
    near = on_boundary(reference, main_trials, ETA)
    figures["share_on_boundary"] = {d: float(near[(main_trials["design"] == d).to_numpy()].mean())
                                    for d in main_trials["design"].unique()}
    figures["share_on_boundary"]["sobol"] = float(on_boundary(reference, sobol_design(SOBOL_N, seed=0), ETA).mean())
    out = Path(__file__).resolve().parents[1] / "_build" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    trials_where.to_parquet(out / "active_trials.parquet")   # every active trial, for later looks
    active.to_parquet(out / "active_curves.parquet")
    sobol.to_parquet(out / "active_sobol_curves.parquet")
    figures["bench_s"] = time.perf_counter() - t_start
    return figures
