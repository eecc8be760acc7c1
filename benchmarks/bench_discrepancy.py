"""Measured-data diagnosis: naming accuracy, wrong names, φ coverage, false alarms and the gain, on fresh hidden cases.

Cases are drawn from seeds that the tests do not use (the bench's own SeedSequence);
each simulates n = 150 measured trials from a twin. For every named case the gain is
measured as ``attainment-lite diagnose`` measures it (:func:`attainment_lite.discrepancy.gain`:
φ̂ on 100 trials, the other 50 held out), with :data:`GAIN_DESIGN_N` re-simulated trials
(the CLI's default, 256: at 128, which halves the bench's time, the extended model beat
the nominal one in 26 of 30 named cases; at 256, in 30 of 30 (``bench_gain``, the same
cases)). ``ATTAINMENT_BENCH_QUICK=1`` runs
6 + 6 cases for development; the closing figures come from the full 30 + 30.
"""

from __future__ import annotations

import os
import time
from collections import Counter

import numpy as np

from attainment_lite.discrepancy import explain, gain, load_emulators
from attainment_lite.discrepancy.cases import draw_case, simulate_case
from attainment_lite.discrepancy.explain import verdict_label

BENCH_SEED = 20261215  # not a seed the tests draw from
QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
GAIN_DESIGN_N = 256


def run() -> dict:
    n_hidden = n_nominal = 6 if QUICK else 30
    t0 = time.perf_counter()
    emulators = load_emulators()
    emulator_s = time.perf_counter() - t0
    rng = np.random.default_rng(BENCH_SEED)
    cases = [draw_case(rng) for _ in range(n_hidden)] + [draw_case(rng, nominal=True) for _ in range(n_nominal)]
    rows, diagnose_s = [], []
    for case in cases:
        measured = simulate_case(case)
        t = time.perf_counter()
        report = explain(measured, emulators, n_boot=2000, seed=0)
        diagnose_s.append(time.perf_counter() - t)
        named = verdict_label(report)
        covered = (report["named"] == case.effect
                   and report["phi_interval"][0] <= case.phi <= report["phi_interval"][1])
        row = {"truth": case.effect or "nominal", "phi": case.phi, "named": named, "covered": covered}
        if report["verdict"] == "explained":
            g = gain(measured, emulators, report["effect"], n_design=GAIN_DESIGN_N, seed=0, progress=False)
            scores = g["table"].set_index("model")["log_loss"]
            row.update(gain=g["log_loss_gain"], gain_low=g["log_loss_gain_interval"][0],
                       beats_correction=bool(scores["extended"] < scores["correction"]),
                       beats_measured_only=bool(scores["extended"] < scores["measured_only"]))
        rows.append(row)
    hidden = [r for r in rows if r["truth"] != "nominal"]
    nominal = [r for r in rows if r["truth"] == "nominal"]
    correct = [r for r in hidden if r["named"] == r["truth"]]
    wrong = [r for r in hidden if r["named"] not in (r["truth"], "ambiguous", "unexplained", "no_discrepancy")]
    confusion = Counter(f"{r['truth']} -> {r['named']}" for r in rows)
    return {
        "n_hidden": len(hidden), "n_nominal": len(nominal), "n_measured": 150,
        "name_accuracy": len(correct) / len(hidden),
        "wrong_name_rate": len(wrong) / len(hidden),
        "phi_coverage": (sum(r["covered"] for r in correct) / len(correct)) if correct else float("nan"),
        "false_alarm_rate": sum(r["named"] != "no_discrepancy" for r in nominal) / len(nominal),
        **_gain_figures([r for r in rows if "gain" in r]),
        "diagnose_s": float(np.median(diagnose_s)), "diagnose_s_max": float(np.max(diagnose_s)),
        "emulator_fit_s": emulator_s, "quick": QUICK,
        "confusion": dict(sorted(confusion.items())),
        # each case, so that where the extension does not win can be read (by effect and size)
        "cases": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in rows],
    }


def _gain_figures(named: list[dict]) -> dict:
    """Over the named cases: how often the extended model beats the others on held-out trials, and by how much."""
    if not named:
        return {"n_gain": 0, "gain_positive_rate": float("nan"), "median_log_loss_gain": float("nan")}
    rate = lambda key: sum(bool(r[key]) for r in named) / len(named)  # noqa: E731
    return {
        "n_gain": len(named), "gain_design_n": GAIN_DESIGN_N,
        "gain_positive_rate": sum(r["gain"] > 0 for r in named) / len(named),
        "median_log_loss_gain": float(np.median([r["gain"] for r in named])),
        "gain_interval_above_zero_rate": sum(r["gain_low"] > 0 for r in named) / len(named),
        "beats_correction_rate": rate("beats_correction"),
        "beats_measured_only_rate": rate("beats_measured_only"),
    }
