"""Failure reasons as evidence: how often the reason check flags catalogue effects (false flags) and causes outside the catalogue.

Groups, n = 150 measured trials each, from the bench's own seed (not one the tests use):

- ``catalogue``: an effect and size drawn from the detectable bands
  (:data:`attainment_lite.discrepancy.cases.DETECTABLE_BANDS`); the best candidate's
  reason check should *not* reject (its rejection rate is the false-flag rate), and
  the reasons should favour the true effect among the candidates;
- ``ramp_friction``: a less grippy ramp (``WorldConfig(ramp_friction=0.45)``), named
  ``angle_bias`` on success alone; ``wheel_inertia``: a heavier wheel rotor
  (``WorldConfig(wheel_inertia_kgm2=0.4)``), named ``torque_limit``: the check should reject.

``holdout`` needs no simulation: the committed runs' design points in 4 folds, the
model refitted without a fold, and the check run on each run's held-out failures at
the run's own φ (the level of the test when φ is exact). Two statistics are reported: the
reason deviance (the check's ``p_value``) and the Pearson statistic of the reason counts
(``counts_p_value``); ``agrees`` reads their Bonferroni combination (``combined_p_value``). ``ATTAINMENT_BENCH_QUICK=1``
runs 4 + 2 + 2 simulated cases; the full run 20 + 10 + 10.
"""

from __future__ import annotations

import functools
import os
import time

import numpy as np

from attainment_lite.discrepancy import explain, load_emulators
from attainment_lite.discrepancy.cases import draw_case, simulate_case
from attainment_lite.discrepancy.emulator import NOMINAL
from attainment_lite.discrepancy.explain import verdict_label
from attainment_lite.discrepancy.reasons import ReasonModel, load_reason_model, reason_check
from attainment_lite.space import AXES

BENCH_SEED = 20270303  # not a seed the tests draw from
QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
N_MEASURED = 150
ALPHA = 0.05


def _outside_runner(group: str):
    from attainment_lite.sim.effects import Twin
    from attainment_lite.sim.trial import run_trial
    from attainment_lite.sim.world import WorldConfig

    if group == "ramp_friction":
        return Twin(world=WorldConfig(ramp_friction=0.45))
    return functools.partial(run_trial, world=WorldConfig(wheel_inertia_kgm2=0.4))


def _simulate_outside(group: str, seed: int):
    from attainment_lite.runs.designs import sobol_design
    from attainment_lite.runs.measured import validate_measured
    from attainment_lite.runs.sweep import run_sweep

    trials = run_sweep(sobol_design(N_MEASURED, seed=seed), runner=_outside_runner(group), n_jobs=2, progress=False)
    return validate_measured(trials[[*AXES, "success", "failure_reason"]], min_trials=1)


def _holdout_level(n_folds: int = 4, n_boot: int = 1000) -> dict:
    """The check's rejection rate on committed runs' held-out failures, at each run's own φ."""
    from attainment_lite.runs.datasets import load_dataset

    runs = load_dataset("emulators")
    points = np.array(sorted(runs["point_id"].unique()))
    fold_of = dict(zip(points, np.random.default_rng(BENCH_SEED).permutation(len(points)) % n_folds))
    folds = runs["point_id"].map(fold_of).to_numpy()
    keys = list(runs[["effect", "effect_value"]].drop_duplicates().itertuples(index=False))
    p_values, counts_p_values, combined = [], [], []
    for f in range(n_folds):
        model = ReasonModel().fit(runs[folds != f])
        test = runs[folds == f]
        for effect, value in keys:
            table = test[(test["effect"] == effect) & (test["effect_value"] == value)]
            candidate = {"effect": "payload", "phi": 0.0} if effect == NOMINAL else {"effect": effect, "phi": value}
            rc = reason_check(table, model, [candidate], n_boot=n_boot, seed=f)
            p_values.append(rc["p_value"])
            counts_p_values.append(rc["counts_p_value"])
            combined.append(rc["combined_p_value"])
    return {"n_holdout": len(p_values), "holdout_reject_rate": float(np.mean(np.array(p_values) < ALPHA)),
            "holdout_combined_reject_rate": float(np.mean(np.array(combined) < ALPHA)),
            "holdout_counts_reject_rate": float(np.mean(np.array(counts_p_values) < ALPHA))}


def run() -> dict:
    n_catalogue, n_outside = (4, 2) if QUICK else (20, 10)
    rng = np.random.default_rng(BENCH_SEED)
    emulators = load_emulators()
    reasons = load_reason_model()
    cases = ([("catalogue", draw_case(rng, n=N_MEASURED)) for _ in range(n_catalogue)]
             + [(g, int(rng.integers(0, 2**31 - 1))) for g in ("ramp_friction", "wheel_inertia") for _ in range(n_outside)])
    rows, check_s = [], []
    for group, case in cases:
        measured = simulate_case(case) if group == "catalogue" else _simulate_outside(group, case)
        t = time.perf_counter()
        report = explain(measured, emulators, n_boot=2000, seed=0, reasons=reasons)
        check_s.append(time.perf_counter() - t)
        rc = report["reason_check"]
        truth = case.effect if group == "catalogue" else group
        rows.append({"group": group, "truth": truth, "phi": case.phi if group == "catalogue" else None,
                     "named": verdict_label(report),
                     "best": rc["best_effect"], "reason_p": rc["p_value"], "rejects": not rc["agrees"],
                     "counts_p": rc["counts_p_value"], "counts_rejects": rc["counts_p_value"] < ALPHA,
                     "favoured": rc["favoured"], "n_failures": rc["n_failures"]})
    figures: dict = {"n_measured": N_MEASURED, "quick": QUICK, "alpha": ALPHA}
    for group in ("catalogue", "ramp_friction", "wheel_inertia"):
        own = [r for r in rows if r["group"] == group]
        named = [r for r in own if r["named"] not in ("ambiguous", "unexplained", "no_discrepancy")]
        figures[f"n_{group}"] = len(own)
        figures[f"reject_rate_{group}"] = float(np.mean([r["rejects"] for r in own]))
        figures[f"counts_reject_rate_{group}"] = float(np.mean([r["counts_rejects"] for r in own]))
        # what a verdict rule "reasons reject -> unexplained" would change: named cases it would un-name
        figures[f"n_named_{group}"] = len(named)
        figures[f"named_rejected_{group}"] = sum(r["rejects"] for r in named)
    catalogue = [r for r in rows if r["group"] == "catalogue"]
    figures["favours_truth_rate_catalogue"] = float(np.mean([r["favoured"] == r["truth"] for r in catalogue]))
    figures.update(_holdout_level(n_boot=500 if QUICK else 2000))
    figures["explain_s_median"] = float(np.median(check_s))
    figures["cases"] = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in rows]
    return figures
