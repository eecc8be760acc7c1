"""The extension's gain, as ``diagnose`` measures it and on a large fresh test set from the same twin.

``bench_discrepancy`` scores the models on the 50 measured trials that the gain's split
holds out, as a user must. With 50 trials the sign of a small gain is partly chance, so
this bench separates the two questions -- *is the extended model better?* and *can
50 held-out trials show it?* -- by also scoring the same fitted models on
:data:`N_FRESH` fresh trials of the same twin (a Sobol design of another seed, never
seen by any fit). Cases are ``bench_discrepancy``'s 30 hidden ones (the same draws);
the gain uses the CLI's default design of :data:`DESIGN_N` re-simulated trials.

Each case's row is appended to ``_build/bench/gain_cases.jsonl`` as soon as it is
done, and a rerun skips the cases already there (the full run takes over an hour on
two cores). ``ATTAINMENT_BENCH_QUICK=1`` runs 4 cases with smaller sets.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from attainment_lite.discrepancy import explain, gain, load_emulators
from attainment_lite.discrepancy.held_out import score_models
from attainment_lite.discrepancy.cases import draw_case, simulate_case
from attainment_lite.runs.measured import measure_twin, validate_measured

from .bench_discrepancy import BENCH_SEED

QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
N_CASES = 4 if QUICK else 30
DESIGN_N = 64 if QUICK else 256
N_FRESH = 60 if QUICK else 200
FRESH_SEED_OFFSET = 1_000_003  # the fresh design's Sobol seed: the case's seed plus this
CASES_FILE = Path(__file__).resolve().parents[1] / "_build" / "bench" / ("gain_cases_quick.jsonl" if QUICK
                                                                         else "gain_cases.jsonl")


def _case_row(case, emulators) -> dict:
    measured = simulate_case(case)
    report = explain(measured, emulators, n_boot=2000, seed=0)
    row = {"seed": case.seed, "truth": case.effect, "phi": round(case.phi, 4), "verdict": report["verdict"],
           "named": report["named"]}
    if not isinstance(report["named"], str):  # single effects only here (bench_pairs measures pairs)
        return row
    g = gain(measured, emulators, report["named"], n_design=DESIGN_N, seed=0, progress=False)
    fresh = validate_measured(measure_twin(case.effects(), N_FRESH, case.seed + FRESH_SEED_OFFSET,
                                           progress=False), min_trials=1)
    for label, table in (("split", g["table"]), ("fresh", score_models(g["fitted"], fresh, seed=0))):
        t = table.set_index("model")
        row[f"{label}_gain"] = round(float(t.loc["extended", "log_loss_gain"]), 5)
        row[f"{label}_gain_low"] = round(float(t.loc["extended", "gain_low"]), 5)
        for other in ("correction", "measured_only"):
            row[f"{label}_beats_{other}"] = bool(t.loc["extended", "log_loss"] < t.loc[other, "log_loss"])
    row["phi_train"] = round(g["phi_train"], 4)
    return row


def _done() -> dict:
    if not CASES_FILE.exists():
        return {}
    rows = [json.loads(line) for line in CASES_FILE.read_text().splitlines() if line.strip()]
    return {r["seed"]: r for r in rows}


def run() -> dict:
    rng = np.random.default_rng(BENCH_SEED)
    cases = [draw_case(rng) for _ in range(N_CASES)]  # bench_discrepancy draws its hidden cases first, the same way
    emulators = load_emulators()
    done = _done()
    CASES_FILE.parent.mkdir(parents=True, exist_ok=True)
    for i, case in enumerate(cases):
        if case.seed in done:
            continue
        row = _case_row(case, emulators)
        with CASES_FILE.open("a") as f:
            f.write(json.dumps(row) + "\n")
        done[case.seed] = row
        print(f"case {i + 1}/{len(cases)}: {row}", flush=True)
    rows = [done[c.seed] for c in cases]
    named = [r for r in rows if "split_gain" in r]
    figures = {"n_cases": len(rows), "n_named": len(named), "design_n": DESIGN_N, "n_split_test": 50,
               "n_fresh_test": N_FRESH, "quick": QUICK}
    for label in ("split", "fresh"):
        gains = np.array([r[f"{label}_gain"] for r in named])
        figures.update({
            f"{label}_gain_positive_rate": float(np.mean(gains > 0)) if len(gains) else float("nan"),
            f"{label}_median_gain": float(np.median(gains)) if len(gains) else float("nan"),
            f"{label}_interval_above_zero_rate": float(np.mean([r[f"{label}_gain_low"] > 0 for r in named])),
            f"{label}_beats_correction_rate": float(np.mean([r[f"{label}_beats_correction"] for r in named])),
            f"{label}_beats_measured_only_rate": float(np.mean([r[f"{label}_beats_measured_only"] for r in named])),
        })
    by_effect = {}
    for r in named:
        by_effect.setdefault(r["truth"], []).append(r["fresh_gain"] > 0)
    figures["fresh_gain_positive_by_effect"] = {k: f"{sum(v)}/{len(v)}" for k, v in sorted(by_effect.items())}
    figures["cases"] = rows
    return figures
