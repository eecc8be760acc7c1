"""Two effects at once: what the diagnosis says of twins with two catalogue effects, and of causes outside it.

Groups, from the bench's own seed (not one the tests use):

- ``pair``: two different catalogue effects, each at a size drawn from its detectable
  band (:data:`attainment_lite.discrepancy.cases.DETECTABLE_BANDS`), at n = 150 and 300
  measured trials. Right answers: the pair named (both effects, φ in the intervals);
  half right: one of the two named alone (a single effect that reproduces the data);
  wrong: a single effect or a pair that is not in the twin;
- ``single``: one catalogue effect from its detectable band (as ``bench_discrepancy``'s
  hidden cases), n = 150: a named pair there withdraws a right single name;
- ``foreign``: causes outside the catalogue (surfaces varying ±40 % per run; a heavier
  wheel rotor), n = 150: a named pair there is a confident wrong name.

For a named pair the full run also measures the gain (as ``diagnose`` does, 256 trials
re-simulated) of the pair's extension and of the best single effect's, on the same
held-out trials. ``ATTAINMENT_BENCH_QUICK=1`` runs 2 + 2 pair cases, 2 single and 2 foreign,
without the gain; the full run 8 + 4, 12 and 4 (the gain for the first 2 named pairs).
"""

from __future__ import annotations

import functools
import os
import time

import numpy as np

from attainment_lite.discrepancy import explain, gain, load_emulators
from attainment_lite.discrepancy.cases import DETECTABLE_BANDS, draw_case
from attainment_lite.space import AXES

BENCH_SEED = 20270417  # not a seed the tests draw from
QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
SIZES = (150, 300)
N_GAIN = 2  # named pairs whose extension's gain is measured (each re-simulates 2 x 256 trials)
GAIN_DESIGN_N = 256  # trials re-simulated per extension, as the CLI's default


def _draw_pair(rng) -> dict:
    a, b = rng.choice(list(DETECTABLE_BANDS), size=2, replace=False)
    effects = {}
    for effect in (str(a), str(b)):
        bands = DETECTABLE_BANDS[effect]
        lo, hi = bands[int(rng.integers(len(bands)))]
        effects[effect] = float(rng.uniform(lo, hi))
    return effects


def _foreign_runner(kind: str):
    from attainment_lite.sim.effects import Twin
    from attainment_lite.sim.trial import run_trial
    from attainment_lite.sim.world import WorldConfig

    if kind == "friction_spread":
        return Twin(world=WorldConfig(friction_spread=0.4))
    return functools.partial(run_trial, world=WorldConfig(wheel_inertia_kgm2=0.4))


def _measure(runner, n: int, seed: int):
    from attainment_lite.runs.designs import sobol_design
    from attainment_lite.runs.measured import validate_measured
    from attainment_lite.runs.sweep import run_sweep

    trials = run_sweep(sobol_design(n, seed=seed), runner=runner, n_jobs=2, progress=False)
    return validate_measured(trials[[*AXES, "success"]], min_trials=1)


def _outcome(report: dict, truth: dict) -> str:
    """right / half_right / wrong / not_named, against the set of true effects (empty: none catalogued)."""
    named = report["named"]
    if isinstance(named, list):
        return "right" if set(named) == set(truth) else "wrong"
    if named is not None:
        return "half_right" if named in truth else "wrong"
    return "not_named"


def run() -> dict:
    from attainment_lite.sim.effects import Twin

    rng = np.random.default_rng(BENCH_SEED)
    emulators = load_emulators()
    n_pairs, n_single, n_foreign = ({150: 2, 300: 2}, 2, 2) if QUICK else ({150: 8, 300: 4}, 12, 4)
    cases = [("pair", n, _draw_pair(rng), int(rng.integers(0, 2**31 - 1))) for n in SIZES for _ in range(n_pairs[n])]
    cases += [("single", 150, {c.effect: c.phi}, c.seed) for c in (draw_case(rng) for _ in range(n_single))]
    cases += [("foreign", 150, kind, int(rng.integers(0, 2**31 - 1)))
              for i in range(n_foreign) for kind in [("friction_spread", "wheel_inertia")[i % 2]]]
    rows, seconds = [], []
    for group, n, truth, seed in cases:
        runner = _foreign_runner(truth) if group == "foreign" else Twin(truth)
        measured = _measure(runner, n, seed)
        t = time.perf_counter()
        report = explain(measured, emulators, n_boot=2000, seed=0)
        seconds.append(time.perf_counter() - t)
        pair = report["pair"]
        truth_set = {} if group == "foreign" else truth
        row = {"group": group, "n": n, "truth": truth, "verdict": report["verdict"],
               "single": report["effect"], "outcome": _outcome(report, truth_set),
               "pair_tried": pair is not None, "pair_named": bool(pair and pair["named"]),
               "best_pair": pair["effects"] if pair else None,
               "best_pair_right": bool(pair and set(pair["effects"]) == set(truth_set)),
               "log_bf_over_single": pair["log_bf_over_single"] if pair else None,
               "log_bf_over_next_pair": pair["log_bf_over_next_pair"] if pair else None,
               "fit_after_p": pair["fit_after_p"] if pair else report["fit_after_p"]}
        if pair and row["outcome"] == "right":
            intervals = dict(zip(pair["effects"], pair["phi_interval"]))
            row["phi_covered"] = all(intervals[e][0] <= truth[e] <= intervals[e][1] for e in truth)
            if not QUICK and sum("gain_pair" in r for r in rows) < N_GAIN:  # the pair's extension against the best single effect's, on the same held-out trials
                both = gain(measured, emulators, pair["effects"], n_design=GAIN_DESIGN_N, progress=False)
                one = gain(measured, emulators, report["candidates"][0]["effect"], n_design=GAIN_DESIGN_N,
                           progress=False)
                row.update(gain_pair=both["log_loss_gain"], gain_pair_low=both["log_loss_gain_interval"][0],
                           gain_single=one["log_loss_gain"])
        rows.append(row)
        print(f"  {group} n={n} {truth}: {report['verdict']} {report['effect'] or ''} -> {row['outcome']}"
              f" (pair tried {row['pair_tried']}, best pair {row['best_pair']})", flush=True)
    figures: dict = {"quick": QUICK}
    for n in SIZES:
        own = [r for r in rows if r["group"] == "pair" and r["n"] == n]
        figures[f"n_pair_{n}"] = len(own)
        for outcome in ("right", "half_right", "wrong", "not_named"):
            figures[f"pair_{outcome}_rate_{n}"] = float(np.mean([r["outcome"] == outcome for r in own]))
        tried = [r for r in own if r["pair_tried"]]
        figures[f"pair_tried_{n}"] = len(tried)
        figures[f"best_pair_right_when_tried_{n}"] = (float(np.mean([r["best_pair_right"] for r in tried]))
                                                      if tried else None)
    gains = [r for r in rows if "gain_pair" in r]
    figures["n_pair_gain"] = len(gains)
    figures["pair_gain_positive_rate"] = float(np.mean([r["gain_pair"] > 0 for r in gains])) if gains else None
    figures["pair_beats_single_rate"] = (float(np.mean([r["gain_pair"] > r["gain_single"] for r in gains]))
                                         if gains else None)
    figures["median_pair_gain"] = float(np.median([r["gain_pair"] for r in gains])) if gains else None
    covered = [r["phi_covered"] for r in rows if "phi_covered" in r]
    figures["pair_phi_coverage"] = float(np.mean(covered)) if covered else None
    single = [r for r in rows if r["group"] == "single"]
    figures["n_single"] = len(single)
    figures["single_named_rate"] = float(np.mean([r["outcome"] == "half_right" for r in single]))
    figures["single_pair_named_rate"] = float(np.mean([r["pair_named"] for r in single]))
    foreign = [r for r in rows if r["group"] == "foreign"]
    figures["n_foreign"] = len(foreign)
    figures["foreign_pair_named_rate"] = float(np.mean([r["pair_named"] for r in foreign]))
    figures["foreign_wrong_name_rate"] = float(np.mean([r["outcome"] == "wrong" for r in foreign]))
    figures["explain_s_median"] = float(np.median(seconds))
    figures["cases"] = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in rows]
    return figures
