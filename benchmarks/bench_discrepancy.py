"""Measured-data diagnosis: naming, wrong names, φ coverage, false alarms at any n, causes off the catalogue, a lab's design.

Two parts, on trials simulated once and cached (:mod:`benchmarks.trust_cases`):

- the first (the keys kept from before issue #24): 30 hidden catalogue effects at
  n = 150 on a Sobol design each (the trust cases'); for every named case the gain as
  ``attainment-lite diagnose`` measures it (:func:`attainment_lite.discrepancy.held_out.gain`,
  :data:`GAIN_DESIGN_N` trials re-simulated); false alarms on consecutive Sobol chunks of
  the committed ``sweep2000`` (``false_alarm_rate``, ``false_alarm_rate_sobol``);
- "how far to trust the verdict" (issue #24): false alarms on disjoint random sets of
  fresh nominal trials at n = 150, 300 and 600, with Wilson 95 % upper bounds; naming at
  n = 300; the 90 % interval's coverage of the true φ and its width; seven causes off
  the catalogue; a lab's clustered design; the time of a diagnosis at 150 and 1000
  trials, and of a cold ``attainment-lite diagnose`` in a new process; the narrowest
  calibrated interval the naming cases' points allow (the Cramér–Rao width), beside the
  width target;
- any amount of data (part ``sizes``, its targets written before its first run,
  2026-12-24): false alarms on 30, 60, 1000 and 2000 fresh nominal trials; hidden
  catalogue effects at n = 40 and 1000 and the seven off-catalogue causes at n = 600, all
  on random points. First run (2026-12-24, on 57f2ba2's diagnosis, before the Bayes factors
  doubted the reasons; 92 min beside other work): false alarms 0 / 40 at n = 30 and 60
  (Wilson upper 0.088), 0 / 12 at 1000 (0.243) and 0 / 6 at 2000 (0.390); at n = 40, 10 of
  20 named, none wrong (the rest ``no_discrepancy`` 9, ``unexplained`` 1); at n = 1000,
  9 of 10 named, none wrong (an ice friction undetected); off the catalogue at n = 600,
  no name in 7 (``unexplained`` 4, ``ambiguous`` 1, ``no_discrepancy`` 2: the friction
  varying per run and the longer ice patch).
- re-run after φ's interval became the exact highest-density one and REASON_TRUST 0.75
  (1d91726, 2026-12-24, idle machine; parts ``naming``, ``off_catalogue``, ``lab``):
  ``name_accuracy_n300`` 0.967, wrong 0 (one payload ``unexplained``); ``phi_coverage_90``
  0.917 on 60 cases (Wilson upper 0.964; 0.900 before); median widths angle 0.149,
  latency 0.102, ice 0.109, payload 0.209, torque 0.115 (before: 0.163, 0.075, 0.125,
  0.225, 0.125); off the catalogue wrong 0 / 21, detected 0.619; the lab's wrong names 0,
  false alarms 0, named 0.8 -- the last two parts as before; part ``first`` (no gain):
  ``name_accuracy`` 0.933, wrong 0, Sobol false alarms 0 / 13, ``diagnose_s`` median 18.9 s
  (max 47.6) for 150 trials (13.9 s on c56c97f).
- re-run after the replay gained the successes' times as a third exact leg (646597a,
  2026-12-25; parts ``off_catalogue`` and ``lab``, beside other work): off the catalogue
  wrong 0 / 21, detected 0.810 (0.619 before): ``unexplained`` 12, ``ambiguous`` 5,
  ``no_discrepancy`` 4 (before 8, 5, 8) -- the four: the friction varying per run in 3 of 3,
  as the prototype said, and a longer ice patch in 1 of 3 (2 ``unexplained``); the lab's
  wrong names 0, named 0.8, false alarms 1 / 10 (0 / 10 before; that nominal case's times leg gave p = 0.0015, 0.0135
  after Bonferroni -- an exact test's false alarm; on 21 fresh nominal sets of the lab's
  design the times leg alone gave p < 0.05 in 2, mean p 0.46); part ``sizes_off_catalogue``
  (098adbb, the same diagnosis): wrong 0 / 7 at n = 600, the longer ice patch now
  ``unexplained`` (``no_discrepancy`` before), only the friction varying per run unseen
  (``unexplained`` 5, ``ambiguous`` 1, ``no_discrepancy`` 1); part ``false_alarms`` at n = 150
  only (``ATTAINMENT_BENCH_FALSE_ALARM_N=150``, abbaabb): 1 / 40 = 0.025 (Wilson upper 0.129),
  as before the times leg; n = 300 and 600 not re-run.
- re-run after the replay gained its fourth exact leg, the scatter (each point replayed twice;
  7b67113, 2026-12-25; parts ``off_catalogue`` and ``lab``, beside other work): off the
  catalogue wrong 0 / 21, detected 0.952 (0.810 before): ``unexplained`` 15, ``ambiguous`` 5,
  ``no_discrepancy`` 1 -- the friction varying per run ``unexplained`` in 3 of 3 (unseen in 3
  before), a longer ice patch still unseen in 1 of 3; the lab's wrong names 0, false alarms
  1 / 10 (as before), named 0.7 (0.8 before): a torque limit of 57.9 N·m, φ̂ 50, is withdrawn
  because its name's replay, now with the scatter leg, disagreed at each φ it tries (41.2, 50,
  62.3: p = 0.0015, 0.0015, 0.048) -- the three φ of the interval miss the truth by 4.4 N·m or
  more; ``unexplained``, not a wrong name. Part ``false_alarms`` at n = 150 only (4c04813, the
  same diagnosis; fresh pool simulated again): 1 / 40 = 0.025 (Wilson upper 0.129), as before
  the scatter leg; n = 300 and 600 not re-run. Part ``sizes_off_catalogue`` (3609dcb, the same
  diagnosis): wrong 0 / 7 at n = 600, all seven seen (``unexplained`` 6, ``ambiguous`` 1: the
  sloppier placement); the friction varying per run ``unexplained`` (``no_discrepancy`` before).
- re-run after a name's re-simulation tries φ̂ first, then five evenly spaced φ of its
  interval (a9c7bc4, 2026-12-25; parts ``lab`` and ``off_catalogue``, beside other work): the
  lab's wrong names 0, false alarms 1 / 10, named 0.8 (0.7 before: the torque limit of
  57.9 N·m named again); off the catalogue wrong 0 / 21, detected 0.952 (``unexplained`` 15,
  ``ambiguous`` 5, ``no_discrepancy`` 1), as before: the extra φ kept no wrong name. Part
  ``naming`` (the same code; its cases simulated afresh): ``name_accuracy_n300`` 0.967, wrong
  0, ``phi_coverage_90`` 0.917 (Wilson upper 0.964), median widths angle 0.149, latency
  0.102, ice 0.109, payload 0.209, torque 0.115 -- every figure as at stop 41. Part
  ``false_alarms`` at n = 300 only (bfff004; with the replay's times and scatter legs, which
  it had not run with before): 0 / 40 (Wilson upper 0.088; 0 at stop 39).
- part ``times_interval`` (φ from the successes' times up to a speed factor,
  :mod:`attainment_lite.discrepancy.time_interval`; targets written 2026-12-25 before its first
  run). Its first runs, on the n = 150 cases, changed the method three times before the figures
  below: Spearman's ranks on one stage of five φ held the truth in 18 of the first 23 cases
  (three payloads, an ice friction, an angle bias missed); then a second stage of φ around the
  first set and a sign-flip test (exact whatever each point's scatter); then ties within two of
  the simulator's 1/48 s clock steps (a torque limit of 24.22 N·m had been left out of every set
  by a step's rounding). So the figures are from the n = 300 cases, which none of those changes
  looked at (db15dd2, ``ATTAINMENT_BENCH_TIMES_N=300``, 1525 s on an idle machine): the times
  spoke in 26 of 30 (not for three of four control latencies, nor one ice friction);
  ``times_interval_coverage_90`` 24 / 26 = 0.923 (Wilson upper 0.979; one miss a payload of 29.67
  kg below the whole range searched -- the success-and-reasons interval had missed it --, one a
  payload 0.05 kg outside a 10 kg set); a robot 3 % slower with each trial's own factor
  (2 %): 0.923; slower on ice only: 0.731 (no target: a discrepancy across the settings, which
  the set does not allow for); Spearman's ranks on the same re-runs: 0.846. Median widths (of
  the prior's range) where the times spoke: torque 0.014, angle 0.080, ice 0.120, payload
  0.226 (the success-and-reasons interval: 0.115, 0.149, 0.109, 0.209); with the times where
  they spoke, against the pre-#24 widths, ``median_interval_width_with_times_ratio_max`` 0.952
  (ice; torque 0.067, angle 0.42, latency 0.21, payload 0.65): not met -- the times halve the
  torque's and the angle's, not the ice's or the payload's.

:data:`TARGETS` were written down (and committed) before the first run of the second
part. ``ATTAINMENT_BENCH_QUICK=1`` runs a few cases of each for development;
``ATTAINMENT_BENCH_NO_GAIN=1`` skips the gain's re-simulation; ``ATTAINMENT_BENCH_PARTS``
runs some parts only (comma-separated names of :data:`PARTS`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections import Counter, defaultdict
from dataclasses import replace

import numpy as np

from attainment_lite.discrepancy.emulator import load_emulators
from attainment_lite.discrepancy.explain import explain, fit_effects, verdict_label
from attainment_lite.discrepancy.held_out import gain
from attainment_lite.discrepancy.information import cramer_rao_width, fisher_information
from attainment_lite.discrepancy.reasons import has_reasons, load_reason_model
from attainment_lite.discrepancy.time_interval import interval_from_curves, search_range, time_curves
from attainment_lite.expectations import parse_expectation
from attainment_lite.metrics import wilson_interval
from attainment_lite.runs.datasets import load_dataset

from . import trust_cases
from .trust_cases import CASES_DIR

QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
NO_GAIN = os.environ.get("ATTAINMENT_BENCH_NO_GAIN") == "1"
GAIN_DESIGN_N = 256
SAFE = ("ambiguous", "unexplained", "no_discrepancy")

#: What the figures must reach (issue #24), written before the first run of the second part.
TARGETS = {
    "false_alarm_rate_n150": "<= 0.05", "false_alarm_rate_n300": "<= 0.05", "false_alarm_rate_n600": "<= 0.05",
    "name_accuracy": ">= 0.9", "wrong_name_rate": "<= 0.05",
    "name_accuracy_n300": ">= 0.9", "wrong_name_rate_n300": "<= 0.05",
    "phi_coverage_90": "in [0.85, 0.95]",
    "median_interval_width_ratio_max": "<= 0.5",  # each effect's median width over the pre-#24 one
    "off_catalogue_wrong_name_rate": "<= 0.2",
    "lab_wrong_name_rate": "<= 0.05", "lab_false_alarm_rate": "<= 0.1",
    "diagnose_s": "<= 60", "diagnose_cold_s": "<= 5",
    # the "any amount of data" part (_sizes), written 2026-12-24 before its first run
    "false_alarm_rate_n30": "<= 0.05", "false_alarm_rate_n60": "<= 0.05",
    "false_alarm_rate_n1000": "<= 0.05", "false_alarm_rate_n2000": "<= 0.05",
    "wrong_name_rate_n40": "<= 0.05", "wrong_name_rate_n1000": "<= 0.05", "name_accuracy_n1000": ">= 0.9",
    "off_catalogue_wrong_name_rate_n600": "<= 0.2",
    # the part ``times_interval`` (φ from the successes' times, up to a speed factor), written 2026-12-25
    # before its first run: its 90 % set's coverage where the times spoke, with the robot's times as
    # simulated and 3 % slower on average with a factor of its own per trial (the "slower" key: until
    # its first full run it meant 3 % slower everywhere, which the rank test reads identically by
    # construction -- a figure that could not fail; redefined before any case had run with it);
    # each effect's median width (the times' interval where they spoke, the posterior's elsewhere)
    # against the pre-#24 width
    "times_interval_coverage_90": "in [0.85, 0.95]", "times_interval_coverage_90_slower": ">= 0.85",
    "median_interval_width_with_times_ratio_max": "<= 0.5",
}
#: Each effect's median 90 % interval width as a fraction of its prior's range before #24
#: (grid-cell intervals): measured by this bench's naming part on the pre-#24 code (c709b1b),
#: on the same cached cases, 2026-12-18.
WIDTH_BEFORE: dict[str, float] = {"angle_bias": 0.1875, "control_latency": 0.4667, "ice_friction": 0.1286,
                                  "payload": 0.35, "torque_limit": 0.2143}


def _diagnose(measured, emulators):
    """As ``attainment-lite diagnose`` does: with the reason model when the trials carry their reasons."""
    kwargs = {"reasons": load_reason_model()} if has_reasons(measured) and _TAKES_REASONS else {}
    return explain(measured, emulators, n_boot=2000, seed=0, **kwargs)


def _takes_reasons() -> bool:
    import inspect

    return "reasons" in inspect.signature(explain).parameters


_TAKES_REASONS = _takes_reasons()


def _is_wrong(named: str, truth: str | None) -> bool:
    return named not in SAFE and named != truth


def _rate(k: int, n: int, key: str) -> dict:
    lo, hi = wilson_interval(np.array([k]), np.array([n]))
    return {key: k / n if n else float("nan"), f"{key}_upper": float(hi[0]), f"{key}_n": n}


def _name_figures(named: list[tuple[str, str]], suffix: str) -> dict:
    """Accuracy, wrong-name rate and confusion of (verdict label, truth) pairs, keys ending in ``suffix``."""
    return {f"name_accuracy{suffix}": sum(a == b for a, b in named) / len(named),
            f"wrong_name_rate{suffix}": sum(_is_wrong(a, b) for a, b in named) / len(named),
            f"confusion{suffix}": dict(sorted(Counter(f"{b} -> {a}" for a, b in named).items()))}


def _off_figures(rows: list[tuple[str, str]], suffix: str = "") -> dict:
    """Wrong-name rate and confusion of (cause, verdict label) pairs off the catalogue, keys ending in ``suffix``."""
    return {f"off_catalogue_wrong_name_rate{suffix}": sum(v not in SAFE for _, v in rows) / len(rows),
            f"off_catalogue{suffix}": dict(sorted(Counter(f"{c} -> {v}" for c, v in rows).items()))}


def _first_part(emulators) -> dict:
    """Naming at n = 150 (the trust cases' 30 hidden effects), the gain, and false alarms on a Sobol design.

    The Sobol sets are consecutive chunks of the committed ``sweep2000`` (a Sobol design the
    emulators never saw), beside the random sets of :func:`_false_alarms`.
    """
    cases = trust_cases.catalogue_cases(150)[: 6 if QUICK else None]
    rows, diagnose_s = [], []
    for case, measured in cases:
        t = time.perf_counter()
        report = _diagnose(measured, emulators)
        diagnose_s.append(time.perf_counter() - t)
        named = verdict_label(report)
        covered = report["named"] == case.effect and report["phi_interval"][0] <= case.phi <= report["phi_interval"][1]
        row = {"truth": case.effect, "phi": case.phi, "named": named, "covered": covered}
        if isinstance(report["named"], str) and not NO_GAIN:
            g = gain(measured, emulators, report["named"], n_design=GAIN_DESIGN_N, seed=0, progress=False)
            scores = g["table"].set_index("model")["log_loss"]
            row.update(gain=g["log_loss_gain"], gain_low=g["log_loss_gain_interval"][0],
                       winner=str(scores.idxmin()),
                       beats_correction=bool(scores["extended"] < scores["correction"]),
                       beats_measured_only=bool(scores["extended"] < scores["measured_only"]),
                       ko_beats_both=bool(scores["extended_correction"] < min(scores["extended"], scores["correction"])))
        rows.append(row)
    sobol = load_dataset("sweep2000")
    sobol_sets = [sobol.iloc[i * 150:(i + 1) * 150] for i in range(3 if QUICK else len(sobol) // 150)]
    sobol_alarms = [_diagnose(s, emulators)["verdict"] != "no_discrepancy" for s in sobol_sets]
    correct = [r for r in rows if r["named"] == r["truth"]]
    confusion = Counter(f"{r['truth']} -> {r['named']}" for r in rows)
    return {
        "n_hidden": len(rows), "n_measured": 150,
        "name_accuracy": len(correct) / len(rows),
        "wrong_name_rate": sum(_is_wrong(r["named"], r["truth"]) for r in rows) / len(rows),
        "phi_coverage": (sum(r["covered"] for r in correct) / len(correct)) if correct else float("nan"),
        **_rate(sum(sobol_alarms), len(sobol_alarms), "false_alarm_rate_sobol"),
        "false_alarm_rate": sum(sobol_alarms) / len(sobol_alarms),
        **_gain_figures([r for r in rows if "gain" in r]),
        "diagnose_s": float(np.median(diagnose_s)), "diagnose_s_max": float(np.max(diagnose_s)),
        "confusion": dict(sorted(confusion.items())),
        "cases": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in rows],
    }


def _gain_figures(named: list[dict]) -> dict:
    """Over the named cases: how often the extended model beats the others on held-out trials, and by how much."""
    if not named:
        return {"n_gain": 0, "gain_positive_rate": float("nan"), "median_log_loss_gain": float("nan")}
    rate = lambda key: sum(bool(r[key]) for r in named) / len(named)  # noqa: E731
    wins = Counter(r["winner"] for r in named)
    return {
        "n_gain": len(named), "gain_design_n": GAIN_DESIGN_N,
        "gain_positive_rate": sum(r["gain"] > 0 for r in named) / len(named),
        "median_log_loss_gain": float(np.median([r["gain"] for r in named])),
        "gain_interval_above_zero_rate": sum(r["gain_low"] > 0 for r in named) / len(named),
        "beats_correction_rate": rate("beats_correction"),
        "beats_measured_only_rate": rate("beats_measured_only"),
        "gain_models_win_share": {m: c / len(named) for m, c in sorted(wins.items())},
        # the full Kennedy–O'Hagan model (extension + δ) against both the extension and the correction
        "extended_correction_beats_both_rate": rate("ko_beats_both"),
    }


def _false_alarms(emulators) -> dict:
    """False alarms on disjoint random sets of fresh nominal trials, per n (``ATTAINMENT_BENCH_FALSE_ALARM_N=150,300``: some n only)."""
    out = {}
    sets = trust_cases.false_alarm_sets(trust_cases.nominal_pool())
    only = os.environ.get("ATTAINMENT_BENCH_FALSE_ALARM_N")
    if only:
        wanted = [w.strip() for w in only.split(",")]
        unknown = [w for w in wanted if not w.isdigit() or int(w) not in sets]
        if unknown:
            raise ValueError(f"ATTAINMENT_BENCH_FALSE_ALARM_N names {unknown}; expected comma-separated n of {sorted(sets)}")
        wanted = [int(w) for w in wanted]
        sets = {n: sets[n] for n in wanted}
    for n, group in sets.items():
        group = group[:4] if QUICK else group
        alarms = [_diagnose(s, emulators)["verdict"] != "no_discrepancy" for s in group]
        out.update(_rate(sum(alarms), len(group), f"false_alarm_rate_n{n}"))
    return out


def _naming_and_coverage(emulators) -> dict:
    """Naming at n = 300; coverage and width of the true effect's 90 % interval at n = 150 and 300."""
    out, widths, covered = {}, defaultdict(list), []
    for n in (150, 300):
        cases = trust_cases.catalogue_cases(n)[: 4 if QUICK else None]
        named = []
        for case, measured in cases:
            report = _diagnose(measured, emulators)
            named.append((verdict_label(report), case.effect))
            own = next(c for c in report["candidates"] if c["effect"] == case.effect)
            lo, hi = emulators.prior(case.effect)
            covered.append(own["phi_low"] <= case.phi <= own["phi_high"])
            widths[case.effect].append((own["phi_high"] - own["phi_low"]) / (hi - lo))
        if n == 300:
            out.update(_name_figures(named, "_n300"))
    out.update(_rate(sum(covered), len(covered), "phi_coverage_90"))
    out["median_interval_width"] = {e: float(np.median(w)) for e, w in sorted(widths.items())}
    if WIDTH_BEFORE:
        ratios = {e: out["median_interval_width"][e] / WIDTH_BEFORE[e] for e in out["median_interval_width"]}
        out["median_interval_width_ratio"] = ratios
        out["median_interval_width_ratio_max"] = max(ratios.values())
    return out


def _off_catalogue(emulators) -> dict:
    rows = [(cause, verdict_label(_diagnose(measured, emulators)))
            for cause, measured in trust_cases.off_catalogue_cases()[: 4 if QUICK else None]]
    return {**_off_figures(rows), "n_off_catalogue": len(rows),
            # reported, no target: a cause off the catalogue seen as a discrepancy at all
            "off_catalogue_detected_rate": sum(v != "no_discrepancy" for _, v in rows) / len(rows)}


def _lab(emulators) -> dict:
    cases = trust_cases.lab_cases()
    cases = cases[:3] + cases[trust_cases.N_LAB:trust_cases.N_LAB + 3] if QUICK else cases
    hidden, nominal = [], []
    for case, measured in cases:
        label = verdict_label(_diagnose(measured, emulators))
        (nominal if case.effect is None else hidden).append((label, case.effect))
    return {"lab_wrong_name_rate": sum(_is_wrong(a, b) for a, b in hidden) / len(hidden),
            "lab_name_accuracy": sum(a == b for a, b in hidden) / len(hidden),
            "lab_false_alarm_rate": sum(a != "no_discrepancy" for a, _ in nominal) / len(nominal),
            "lab_confusion": dict(sorted(Counter(f"{b or 'nominal'} -> {a}" for a, b in hidden + nominal).items()))}


def _sizes(emulators) -> dict:
    """Any amount of data: false alarms on 30 to 2000 fresh nominal trials, names at n = 40 and 1000 and off the catalogue at 600.

    Every set is random points (a log, not a design). The few-trial sets ask whether a small
    lab set raises alarms it cannot support; the large ones whether the emulators' own error,
    counted in the evidence, stays counted when it is summed over a thousand trials and more.
    """
    out = {}
    for n, group in trust_cases.size_false_alarm_sets(trust_cases.nominal_pool()).items():
        group = group[:2] if QUICK else group
        verdicts = [verdict_label(_diagnose(s, emulators)) for s in group]
        out.update(_rate(sum(v != "no_discrepancy" for v in verdicts), len(group), f"false_alarm_rate_n{n}"))
        out[f"false_alarm_verdicts_n{n}"] = dict(sorted(Counter(verdicts).items()))
    by_n = defaultdict(list)
    for case, measured in trust_cases.size_catalogue_cases()[: 4 if QUICK else None]:
        by_n[case.n].append((verdict_label(_diagnose(measured, emulators)), case.effect))
    for n, named in sorted(by_n.items()):
        out.update(_name_figures(named, f"_n{n}"))
    return {**out, **_sizes_off_catalogue(emulators)}


def _sizes_off_catalogue(emulators) -> dict:
    """The part ``sizes``' causes off the catalogue alone (seven cases of 600 trials; a part of its own to re-run cheaply)."""
    off = defaultdict(list)
    for cause, n, measured in trust_cases.size_off_catalogue_cases()[: 2 if QUICK else None]:
        off[n].append((cause, verdict_label(_diagnose(measured, emulators))))
    out = {}
    for n, rows in sorted(off.items()):
        out.update(_off_figures(rows, f"_n{n}"))
    return out


def _timing(emulators) -> dict:
    pool = trust_cases.nominal_pool()
    t = time.perf_counter()
    _diagnose(pool.iloc[:1000], emulators)
    out = {"diagnose_s_n1000": time.perf_counter() - t}
    path = CASES_DIR / "cold.csv"
    pool.iloc[:150].to_csv(path, index=False)
    subprocess.run([sys.executable, "-m", "attainment_lite.cli", "diagnose", str(path), "--no-gain"],
                   capture_output=True, check=True)  # the emulators' file cache filled, if it has one
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "attainment_lite.cli", "diagnose", str(path), "--no-gain"],
                   capture_output=True, check=True)
    out["diagnose_cold_s"] = time.perf_counter() - t
    # the same without the replay on the simulator (these nominal trials are replayed: 150 simulated trials),
    # so the emulators' load and the evidence are timed apart from the replay (added with the replay)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "attainment_lite.cli", "diagnose", str(path), "--no-gain", "--no-replay"],
                   capture_output=True, check=True)
    out["diagnose_cold_no_replay_s"] = time.perf_counter() - t
    return out


def _information(emulators) -> dict:
    """The narrowest calibrated 90 % interval the naming cases' points allow (Cramér–Rao), against the width target.

    On the naming part's 60 cases (their true effect and φ, their Sobol points; nothing is
    simulated), per effect the median of 2 z / √I as a fraction of the prior's range, I the
    Fisher information of success alone and of success and reasons
    (:func:`attainment_lite.discrepancy.information.fisher_information`). A width target
    below the joint bound cannot be met by an interval that keeps its coverage.
    """
    reasons = load_reason_model()
    widths = defaultdict(lambda: defaultdict(list))
    for n in (150, 300):
        for case, design in trust_cases.catalogue_designs(n)[: 4 if QUICK else None]:
            info = fisher_information(design, emulators, case.effect, case.phi, reasons=reasons)
            lo, hi = emulators.prior(case.effect)
            widths[case.effect]["success"].append(cramer_rao_width(info["success"]) / (hi - lo))
            widths[case.effect]["joint"].append(cramer_rao_width(info["success"] + info["reasons"]) / (hi - lo))
    bound = {e: {k: float(np.median(v)) for k, v in sorted(d.items())} for e, d in sorted(widths.items())}
    target = {e: WIDTH_BEFORE[e] / 2 for e in bound}
    return {"cramer_rao_width_90": bound, "median_interval_width_target": target,
            "width_target_attainable": {e: bound[e]["joint"] <= target[e] for e in bound}}


#: The robots the times' interval must stand: 3 % slower than the simulator on average, with a factor of each trial's
#: own (log-normal, this spread: a robot whose speed varies more from trial to trial than the simulator's). A factor
#: shared by every trial is not among them: the rank test reads it identically by construction.
SLOWER, SLOWER_SPREAD = 1.03, 0.02
#: A robot slower on ice only (its wheels' grip on the patch differs): a discrepancy that varies across the ramp
#: settings, which the interval does not allow for; its coverage is reported to show what that costs (no target).
SLOWER_ON_ICE = 1.03


def _times_interval(emulators) -> dict:
    """φ from the successes' times, up to a speed factor: coverage and width on the naming part's 60 cases.

    For each case the true effect's own row of :func:`fit_effects` (with the reasons, as the
    diagnosis reads them) gives the range its checks search; the times' interval searches it
    widened (:func:`~attainment_lite.discrepancy.time_interval.search_range`), on one set of
    re-simulated curves read three times: with the case's times as simulated; 3 % slower on average
    with a factor of each trial's own (:data:`SLOWER`, :data:`SLOWER_SPREAD`); and 3 % slower on
    ice only (:data:`SLOWER_ON_ICE`, reported without a target); and, as simulated, with Spearman's rank
    test in place of the sign-flip one (reported, no target). The coverage counts the cases where the
    times spoke; the width is a fraction of the prior's range. ``ATTAINMENT_BENCH_TIMES_N=150``: one n only.
    """
    reasons = load_reason_model()
    out, covered, covered_slower, covered_ice, covered_ranks, spoke = {}, [], [], [], [], defaultdict(list)
    widths, with_times = defaultdict(list), defaultdict(list)
    only = os.environ.get("ATTAINMENT_BENCH_TIMES_N")  # e.g. "150": one n only
    for n in [int(v) for v in only.split(",")] if only else (150, 300):
        for case, measured in trust_cases.catalogue_cases(n)[: 4 if QUICK else None]:
            rows = fit_effects(measured, emulators, seed=0, reasons=reasons if has_reasons(measured) else None)
            own = rows.set_index("effect").loc[case.effect]
            lo, hi = emulators.prior(case.effect)
            curves = time_curves(measured, case.effect, *search_range(case.effect, own.check_low, own.check_high),
                                 seed=6)
            result = interval_from_curves(curves)
            stored = CASES_DIR.parent / "times_curves"  # the re-runs, kept so another reading costs no simulation
            stored.mkdir(parents=True, exist_ok=True)
            np.savez(stored / f"n{n}_{case.effect}_{case.phi:.6g}.npz", phis=curves.phis, simulated=curves.simulated,
                     robot=curves.robot, ends=curves.ends, ice=curves.points["ice"].to_numpy(), step_s=curves.step_s,
                     truth=case.phi)
            own_factor = np.random.default_rng([trust_cases.TRUST_SEED, n, case.seed]).normal(
                np.log(SLOWER), SLOWER_SPREAD, len(curves.robot))
            slower = interval_from_curves(replace(curves, robot=curves.robot + own_factor))
            on_ice = curves.points["ice"].to_numpy(bool)
            iced = interval_from_curves(replace(curves, robot=curves.robot + np.log(SLOWER_ON_ICE) * on_ice))
            spoke[case.effect].append(result["spoke"])
            width = (own.phi_high - own.phi_low) / (hi - lo)
            if result["spoke"]:
                inside = lambda r: r["interval"] is not None and r["interval"][0] <= case.phi <= r["interval"][1]  # noqa: E731
                covered.append(inside(result))
                covered_slower.append(inside(slower))
                covered_ice.append(inside(iced))
                covered_ranks.append(inside(interval_from_curves(curves, test="spearman")))
                if result["interval"] is not None:
                    widths[case.effect].append((result["interval"][1] - result["interval"][0]) / (hi - lo))
                    width = widths[case.effect][-1]
            with_times[case.effect].append(width)
            print(f"times_interval n={n} {case.effect} φ={case.phi:.4g}: {result['interval']} (slower: "
                  f"{slower['interval']}; on ice: {iced['interval']}), spoke {result['spoke']}", file=sys.stderr, flush=True)
    out.update(_rate(sum(covered), len(covered), "times_interval_coverage_90"))
    out.update(_rate(sum(covered_slower), len(covered_slower), "times_interval_coverage_90_slower"))
    out.update(_rate(sum(covered_ice), len(covered_ice), "times_interval_coverage_90_slower_on_ice"))
    out.update(_rate(sum(covered_ranks), len(covered_ranks), "times_interval_coverage_90_spearman"))  # the rank test
    out["times_interval_spoke_share"] = {e: float(np.mean(v)) for e, v in sorted(spoke.items())}
    out["times_interval_median_width"] = {e: float(np.median(v)) for e, v in sorted(widths.items())}
    out["median_interval_width_with_times"] = {e: float(np.median(v)) for e, v in sorted(with_times.items())}
    ratios = {e: w / WIDTH_BEFORE[e] for e, w in out["median_interval_width_with_times"].items()}
    out["median_interval_width_with_times_ratio"] = ratios
    out["median_interval_width_with_times_ratio_max"] = max(ratios.values())
    return out


#: The parts, in order; ``ATTAINMENT_BENCH_PARTS=false_alarms,naming`` runs some of them (by default all
#: but ``sizes_off_catalogue``, which ``sizes`` holds).
PARTS = {"first": _first_part, "false_alarms": _false_alarms, "naming": _naming_and_coverage,
         "off_catalogue": _off_catalogue, "lab": _lab, "sizes": _sizes, "timing": _timing, "information": _information,
         "times_interval": _times_interval, "sizes_off_catalogue": _sizes_off_catalogue}


def run() -> dict:
    t0 = time.perf_counter()
    emulators = load_emulators()
    figures = {"emulator_load_s": time.perf_counter() - t0, "quick": QUICK}
    default = [name for name in PARTS if name != "sizes_off_catalogue"]  # inside ``sizes`` already
    wanted = os.environ.get("ATTAINMENT_BENCH_PARTS", ",".join(default)).split(",")
    unknown = [w for w in wanted if w not in PARTS]
    if unknown:
        raise ValueError(f"ATTAINMENT_BENCH_PARTS names unknown part(s) {unknown}; known: {list(PARTS)}")
    for name in wanted:
        t = time.perf_counter()
        figures.update(PARTS[name](emulators))
        figures[f"part_{name}_s"] = time.perf_counter() - t
    if "median_interval_width" in figures and "cramer_rao_width_90" in figures:
        figures["median_interval_width_over_cramer_rao"] = {  # 1: as narrow as success alone allows
            e: w / figures["cramer_rao_width_90"][e]["success"] for e, w in figures["median_interval_width"].items()}
    figures["parts"] = wanted
    figures["targets"] = TARGETS
    figures["meets"] = {k: bool(parse_expectation(v)(figures[k])) for k, v in TARGETS.items() if k in figures}
    return figures
