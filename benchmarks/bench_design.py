"""Which trials next: the sequential design against a Sobol design and a fixed design optimised in advance.

Cases (issue #25), every one with its own seed, the same seed for each design:

- 30 hidden catalogue effects: the trust cases' (:func:`benchmarks.trust_cases.catalogue_cases`
  at n = 150, whose Sobol trials are cached);
- 10 nominal twins and 10 causes outside the catalogue (the trust cases' seven causes,
  the first ten of their 21 cases, Sobol trials cached).

Designs: **Sobol** (the case's own 150-trial Sobol design, diagnosed on its first 30, 60,
90 and 150 trials); **fixed** (one design of :data:`FIXED_N` trials chosen in advance by
the same information criterion under the prior, with no data, greedy; its prefixes
diagnosed); **sequential** (:func:`attainment_lite.discrepancy.design.closed_loop`: a
space-filling start of 8, then batches of :data:`K` chosen from the trials so far, until a
name, nothing left to learn, or :data:`BUDGET` trials). A case counts as named at n when
the diagnosis names the right effect with at most n trials.

``ambiguous_resolved_30``: the catalogue cases left ``ambiguous`` by 150 Sobol trials,
continued by the sequential design for 30 more trials. The 30 cases above drawn from the
detectable bands leave none so (measured), so the part ``ambiguous`` draws cases of its own
from the sizes *short of* the bands (:func:`short_bands`: from halfway between nominal and a
band's weak end to that end), where two causes can stay within the naming margin, and keeps
those 150 Sobol trials leave ``ambiguous``; its rule and sizes were written down before it
first ran. ``ATTAINMENT_BENCH_DESIGN_PART=ambiguous`` runs that part alone and updates its
keys in an existing ``design.json``.

``unresolved_resolved_30`` (the figure proposed in the place of ``ambiguous_resolved_30``,
whose premise the part above measured to be close to an empty set: 0 of 44 cases left
``ambiguous`` by 150 Sobol trials): the catalogue cases the Sobol design has *not* named
right after :data:`CONTINUE_FROM` = 30 or 60 trials (``ambiguous``, ``unexplained``,
undetected or a wrong name), the point where a lab would ask what to run next, continued
from those Sobol trials by 30 designed trials (the sequential design, stopping at a name);
beside it, the share the same cases' next 30 Sobol trials name right
(``unresolved_resolved_30_sobol``). Written, with its target, before its first run.
``ATTAINMENT_BENCH_DESIGN_PART=main`` runs everything but the part ``ambiguous`` (which
takes up to 60 draws of 150 trials each). ``seconds_per_batch``: one
proposal of k = 4 after 30 measured trials. ``ATTAINMENT_BENCH_QUICK=1`` runs a few cases.

:data:`TARGETS` were written down, and committed, before the first run.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from attainment_lite.discrepancy.cases import DETECTABLE_BANDS, HiddenCase
from attainment_lite.discrepancy.design import (LabConstraints, batch_information, candidate_pool, cause_posterior,
    closed_loop, next_trials, outcome_probabilities)
from attainment_lite.discrepancy.emulator import load_emulators
from attainment_lite.discrepancy.explain import explain
from attainment_lite.discrepancy.reasons import load_reason_model
from attainment_lite.runs.designs import points_design, sobol_design
from attainment_lite.runs.sweep import run_sweep
from attainment_lite.sim.effects import Twin, nominal_value
from attainment_lite.sim.trial import TrialConfig
from attainment_lite.sim.world import WorldConfig
from attainment_lite.space import AXES

from . import trust_cases
from .trust_cases import CASES_DIR, OFF_CATALOGUE, TRUST_SEED

QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
K = 6             # trials a batch of the sequential design
BUDGET = 90       # trials at most, sequential
FIXED_N = 90      # trials of the fixed design optimised in advance
PREFIXES = (30, 60, 90)
N_NOMINAL = 10
N_OFF = 10
SAFE = ("ambiguous", "unexplained", "no_discrepancy")
PART = os.environ.get("ATTAINMENT_BENCH_DESIGN_PART", "all")   # "all", "main" or "ambiguous"
CONTINUE_FROM = (30, 60)   # Sobol trials after which an unresolved case is continued
CONTINUE_N = 30            # trials added to it, designed or Sobol
SHORT_DRAWS = 4 if QUICK else 60   # cases drawn short of the bands, at most
SHORT_KEEP = 2 if QUICK else 12    # ambiguous ones continued by the sequential design, at most

#: What the figures must reach (issue #25), written before the first run.
TARGETS = {
    "ratio_vs_sobol": "<= 0.4",          # trials the sequential design needs to match Sobol's accuracy at 150, / 150
    "ambiguous_resolved_30": ">= 0.7",
    # written 2026-12-24 before its first run: the 0.7 carried to the figure in its place,
    # for the cases unresolved after 60 Sobol trials (the share after 30 is reported beside it)
    "unresolved_resolved_30_at_60": ">= 0.7",
    "wrong_name_rate": "<= 0.05",        # sequential, over catalogue and off-catalogue cases
    "false_alarm_rate": "<= 0.05",       # sequential, nominal twins: any verdict but no_discrepancy at any batch
    "seconds_per_batch": "<= 10",
}


def _cases():
    catalogue = trust_cases.catalogue_cases(150)
    off = trust_cases.off_catalogue_cases()[:N_OFF]
    off_twins = []
    for cause, _ in off:
        change = OFF_CATALOGUE[cause]
        off_twins.append(Twin(world=WorldConfig(**change.get("world", {})), config=TrialConfig(**change.get("trial", {}))))
    rng = np.random.default_rng([TRUST_SEED, 25])
    nominal = [HiddenCase(None, None, 150, int(rng.integers(2**31 - 1))) for _ in range(N_NOMINAL)]
    if QUICK:
        catalogue, off, off_twins, nominal = catalogue[:3], off[:2], off_twins[:2], nominal[:2]
    rows = [{"kind": "catalogue", "truth": c.effect, "seed": c.seed, "twin": Twin(c.effects()), "sobol": m}
            for c, m in catalogue]
    rows += [{"kind": "off_catalogue", "truth": None, "cause": cause, "seed": 1000 + i, "twin": twin, "sobol": m}
             for i, ((cause, m), twin) in enumerate(zip(off, off_twins))]
    for i, c in enumerate(nominal):
        design = sobol_design(150, seed=c.seed)
        m = trust_cases.as_measured(run_sweep(design, CASES_DIR / f"design_nominal_{i:02d}", runner=Twin(),
                                            progress=False))
        rows.append({"kind": "nominal", "truth": None, "seed": c.seed, "twin": Twin(), "sobol": m})
    return rows


def short_bands(bands: dict = DETECTABLE_BANDS) -> dict:
    """Per effect, the sizes short of each detectable band: from halfway between nominal and its weak end, to it."""
    out = {}
    for effect, own in bands.items():
        phi0 = nominal_value(effect)
        weak = [lo if abs(lo - phi0) < abs(hi - phi0) else hi for lo, hi in own]
        out[effect] = tuple(tuple(sorted(((phi0 + w) / 2, w))) for w in weak)
    return out


def _ambiguous_part(emulators, reasons) -> dict:
    """Cases short of the bands that 150 Sobol trials leave ``ambiguous``, continued by 30 designed trials."""
    rng = np.random.default_rng([TRUST_SEED, 2525])
    bands = short_bands()
    verdicts, rows = [], []
    for i in range(SHORT_DRAWS):
        effect = str(rng.choice(list(bands)))
        lo, hi = bands[effect][int(rng.integers(len(bands[effect])))]
        case = HiddenCase(effect, float(rng.uniform(lo, hi)), 150, int(rng.integers(2**31 - 1)))
        twin = Twin(case.effects())
        sobol = trust_cases.as_measured(run_sweep(sobol_design(150, seed=case.seed), CASES_DIR / f"design_short_{i:02d}",
                                                  runner=twin, progress=False))
        report = _diagnose(sobol, emulators, reasons)
        label = _label(report)
        verdicts.append(label)
        row = {"truth": effect, "phi": case.phi, "sobol_150": label}
        if label == "ambiguous" and len(rows) < SHORT_KEEP:
            row["between"] = report["ambiguous_between"]
            more = closed_loop(twin, emulators, k=K, budget=180, reasons=reasons, seed=case.seed % 2**31,
                               n_boot=1000, measured=sobol)
            row["after_30"] = _label(more["report"])
            row["resolved_30"] = row["after_30"] == effect
            row["trials"] = int(more["history"]["n_trials"].iloc[-1])
            rows.append(row)
        print(f"  short {i + 1}/{SHORT_DRAWS} {effect} = {case.phi:.3g}: sobol150 {label}"
              + (f", after the design {row['after_30']} at {row['trials']}" if "after_30" in row else ""), flush=True)
        if len(rows) >= SHORT_KEEP:
            break
    resolved = [r["resolved_30"] for r in rows]
    return {"short_bands": {e: [list(b) for b in v] for e, v in bands.items()},
            "short_draws": len(verdicts), "short_verdicts_sobol_150": pd.Series(verdicts).value_counts().to_dict(),
            "short_ambiguous_cases": rows,
            "ambiguous_resolved_30_short": float(np.mean(resolved)) if resolved else None,
            "wrong_name_rate_after_30_short": float(np.mean([r["after_30"] not in (*SAFE, r["truth"]) for r in rows]))
            if rows else None}


def _diagnose(measured, emulators, reasons):
    if not 0 < measured["success"].sum() < len(measured):
        return None
    return explain(measured.reset_index(drop=True), emulators, n_boot=1000, seed=0, reasons=reasons, pairs=False)


def _fixed_design(emulators, reasons) -> pd.DataFrame:
    """:data:`FIXED_N` points chosen greedily under the prior (no data): the design optimised once in advance."""
    posterior = cause_posterior(None, emulators, reasons=reasons)
    pool = candidate_pool(LabConstraints(), n=512, seed=TRUST_SEED % 2**31)
    O = outcome_probabilities(pool, emulators, posterior, reasons)
    chosen = []
    for _ in range(FIXED_N):
        info = batch_information(O, posterior, chosen, seed=0)
        info[chosen] = -np.inf  # a design of distinct points (repeats add little under the prior)
        chosen.append(int(np.argmax(info)))
    return pool.iloc[chosen].reset_index(drop=True)


def _named_at(label_by_n: dict, truth) -> dict:
    return {n: label_by_n.get(n) == truth for n in label_by_n}


def run() -> dict:
    emulators, reasons = load_emulators(), load_reason_model()
    if PART == "ambiguous":
        path = Path(__file__).resolve().parents[1] / "_build" / "bench" / "design.json"
        figures = json.loads(path.read_text()) if path.exists() else {"targets": TARGETS}
        figures.update(_ambiguous_figures(figures, _ambiguous_part(emulators, reasons)))
        return figures
    t0 = time.perf_counter()
    cases = _cases()
    fixed = _fixed_design(emulators, reasons)
    fixed_s = time.perf_counter() - t0
    rows = []
    for i, case in enumerate(cases):
        row = {"kind": case["kind"], "truth": case["truth"], "cause": case.get("cause")}
        # Sobol and fixed: prefixes of the case's design
        for name, measured in (("sobol", case["sobol"]),
                               ("fixed", _measure_fixed(fixed, case, i))):
            for n in (*PREFIXES, 150) if name == "sobol" else PREFIXES:
                report = _diagnose(measured.iloc[:n], emulators, reasons)
                row[f"{name}_{n}"] = _label(report)
        # sequential
        result = closed_loop(case["twin"], emulators, k=K, budget=BUDGET, reasons=reasons, seed=case["seed"] % 2**31,
                             n_boot=1000)
        history = result["history"]
        row["sequential_stopped"] = result["stopped"]
        row["sequential_n"] = int(history["n_trials"].iloc[-1])
        row["sequential_label"] = _label(result["report"])
        row["sequential_any_alarm"] = bool((history["verdict"].fillna("no_discrepancy") != "no_discrepancy").any())
        if case["kind"] == "catalogue" and row["sobol_150"] == "ambiguous":
            more = closed_loop(case["twin"], emulators, k=K, budget=180, reasons=reasons,
                               seed=case["seed"] % 2**31, n_boot=1000, measured=case["sobol"])
            row["resolved_30"] = more["report"] is not None and more["report"]["named"] == case["truth"]
        if case["kind"] == "catalogue":
            for start in CONTINUE_FROM:
                if row[f"sobol_{start}"] != case["truth"]:
                    more = closed_loop(case["twin"], emulators, k=K, budget=start + CONTINUE_N, reasons=reasons,
                                       seed=case["seed"] % 2**31, n_boot=1000, measured=case["sobol"].iloc[:start])
                    row[f"continued_{start}"] = _label(more["report"])
        rows.append(row)
        print(f"  {i + 1}/{len(cases)} {row['kind']} {row['truth'] or row.get('cause') or ''}: sobol150 "
              f"{row['sobol_150']}, sequential {row['sequential_label']} at {row['sequential_n']}", flush=True)
    figures = _figures(rows, emulators, reasons, fixed_s)
    if PART != "main":
        figures.update(_ambiguous_figures(figures, _ambiguous_part(emulators, reasons)))
    return figures


def _continued_figures(cat: pd.DataFrame) -> dict:
    """Of the cases Sobol has not named right after ``start`` trials, the share 30 designed / 30 Sobol trials more name right."""
    out = {"unresolved_after_sobol": {}, "unresolved_resolved_30": {}, "unresolved_resolved_30_sobol": {},
           "unresolved_wrong_name_30": {}}
    for start in CONTINUE_FROM:
        col = f"continued_{start}"
        left = cat[cat[f"sobol_{start}"] != cat["truth"]] if col in cat else cat.iloc[:0]
        n = int(len(left))
        out["unresolved_after_sobol"][start] = n
        out["unresolved_resolved_30"][start] = float((left[col] == left["truth"]).mean()) if n else None
        out["unresolved_resolved_30_sobol"][start] = (
            float((left[f"sobol_{start + CONTINUE_N}"] == left["truth"]).mean()) if n else None)
        out["unresolved_wrong_name_30"][start] = (
            float(((left[col] != left["truth"]) & ~left[col].isin(SAFE)).mean()) if n else None)
    out["unresolved_resolved_30_at_60"] = out["unresolved_resolved_30"][60]
    return out


def _ambiguous_figures(figures: dict, part: dict) -> dict:
    """``ambiguous_resolved_30`` over every ambiguous case: the band cases' (if any) and the short ones'."""
    band = figures.get("ambiguous_resolved_30_bands", figures.get("ambiguous_resolved_30"))
    n_band = figures.get("ambiguous_after_sobol_150_bands", figures.get("ambiguous_after_sobol_150")) or 0
    short = [r["resolved_30"] for r in part["short_ambiguous_cases"]]
    n = n_band + len(short)
    return {**part, "ambiguous_resolved_30_bands": band, "ambiguous_after_sobol_150_bands": n_band,
            "ambiguous_after_sobol_150": n,
            "ambiguous_resolved_30": None if n == 0 else float(((band or 0.0) * n_band + sum(short)) / n)}


def _label(report) -> str:
    """A diagnosis in one word: the name, or the verdict; ``no_discrepancy`` where there was none (one outcome only)."""
    if report is None:
        return "no_discrepancy"
    named = report["named"]
    return report["verdict"] if named is None else (named if isinstance(named, str) else "+".join(named))


def _measure_fixed(fixed: pd.DataFrame, case: dict, i: int) -> pd.DataFrame:
    design = points_design(fixed[list(AXES)], seed=case["seed"] % 2**31)
    trials = run_sweep(design, CASES_DIR / f"design_fixed_{case['kind']}_{i:02d}", runner=case["twin"], progress=False)
    return trust_cases.as_measured(trials)


def _figures(rows, emulators, reasons, fixed_s) -> dict:
    table = pd.DataFrame(rows)
    cat = table[table["kind"] == "catalogue"]
    named_cases = table[table["kind"] != "nominal"]
    acc = {}
    for design in ("sobol", "fixed"):
        acc[design] = {n: float((cat[f"{design}_{n}"] == cat["truth"]).mean()) for n in
                       ((*PREFIXES, 150) if design == "sobol" else PREFIXES)}
    right_seq = (cat["sequential_label"] == cat["truth"])
    acc["sequential"] = {n: float((right_seq & (cat["sequential_n"] <= n)).mean()) for n in PREFIXES}
    trials = np.where(right_seq, cat["sequential_n"], np.inf)
    # trials the sequential design needs to reach the Sobol design's accuracy at 150
    target = acc["sobol"][150]
    ns = np.sort(trials)
    need = next((float(n) for j, n in enumerate(ns) if (j + 1) / len(ns) >= target and np.isfinite(n)), np.inf)
    wrong = lambda col: float(((named_cases[col] != named_cases["truth"].fillna("-")) &  # noqa: E731
                               ~named_cases[col].isin(SAFE)).mean())
    nominal = table[table["kind"] == "nominal"]
    resolved = cat["resolved_30"].dropna() if "resolved_30" in cat else pd.Series(dtype=bool)
    # one proposal of k = 4 after 30 measured trials of the first catalogue case
    sample = trust_cases.catalogue_cases(150)[0][1].iloc[:30]
    t = time.perf_counter()
    next_trials(sample, emulators, 4, reasons=reasons, seed=0)
    batch_s = time.perf_counter() - t
    return {
        "targets": TARGETS, "quick": QUICK, "k": K, "budget": BUDGET,
        "n_catalogue": int(len(cat)), "n_nominal": int(len(nominal)), "n_off_catalogue": int((table["kind"] == "off_catalogue").sum()),
        "trials_to_name_median": float(np.median(trials)) if np.isfinite(np.median(trials)) else None,
        "trials_to_name_p90": float(np.percentile(trials, 90)) if np.isfinite(np.percentile(trials, 90)) else None,
        "name_accuracy_at": acc,
        "sobol_accuracy_150": target,
        "trials_to_match_sobol_150": None if not np.isfinite(need) else need,
        "ratio_vs_sobol": None if not np.isfinite(need) else need / 150,
        "ambiguous_after_sobol_150": int(len(resolved)),
        "ambiguous_resolved_30": float(resolved.mean()) if len(resolved) else None,
        "wrong_name_rate": wrong("sequential_label"),
        "wrong_name_rate_sobol_150": wrong("sobol_150"),
        "false_alarm_rate": float(nominal["sequential_any_alarm"].mean()) if len(nominal) else None,
        "false_alarm_rate_final": float((nominal["sequential_label"] != "no_discrepancy").mean()) if len(nominal) else None,
        "seconds_per_batch": batch_s,
        "fixed_design_s": fixed_s,
        "stopped": table["sequential_stopped"].value_counts().to_dict(),
        **_continued_figures(cat),
        "cases": table.to_dict("records"),
    }


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "_build" / "bench" / "design.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(run(), indent=2, default=str))
