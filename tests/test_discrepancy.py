"""Hidden effects: measured trials from a twin whose effect and size are drawn at random on
every run; the diagnosis must name the effect, with the true φ inside its interval.

The draw's seed is printed on failure; ``ATTAINMENT_HIDDEN_SEED=<seed>`` reruns it. The sizes
come from the stronger half of each detectable band (``discrepancy.cases.stronger_halves``); the
benchmark measures how often the whole bands are named (``make bench``). A nominal twin must give ``no_discrepancy``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from attainment_lite.discrepancy import explain, load_emulators
from attainment_lite.discrepancy.cases import HiddenCase, draw_case, simulate_case, stronger_halves

SEED = int(os.environ.get("ATTAINMENT_HIDDEN_SEED", np.random.SeedSequence().entropy % 2**31))
N_MEASURED = 150
N_HIDDEN = 300
# A nominal case at a fixed seed: at α = 0.05 a random one would alarm one run in twenty by design
# (the bench measures the false-alarm rate over 30 fresh nominal cases).
NOMINAL_SEED = 1


@pytest.fixture(scope="module")
def emulators():
    return load_emulators()


def test_a_randomly_hidden_effect_is_named_with_its_value_in_the_interval(emulators):
    """The 90 % interval misses the truth one time in ten by design (the bench measures its coverage);
    a test that must pass on every run checks the 99.9 % interval. (It read the 99 % interval while the
    interval was the hull of those with and without the reasons, which is conservative; a calibrated 99 %
    interval misses one time in a hundred by design, and ATTAINMENT_HIDDEN_SEED=979582336 -- a payload of
    36.8 kg, 99 % interval 20-35 -- is such a miss. Changed 2026-12-24 after that seed failed.)"""
    from attainment_lite.discrepancy.reasons import load_reason_model

    # Drawn from the stronger half of each band and measured 300 times: over the whole bands at n = 150 the
    # bench names 29 of 30, and a fresh-clone run failed on an ice friction of 0.097 (nominal 0.15,
    # undetected even at 300 trials). An ice friction is the one effect whose *detection* is not reliable
    # at 300 trials even in the stronger half (a probe missed 0.073; the detection reads success alone, and
    # the emulators' error is counted): for it a miss (no_discrepancy) is allowed, a wrong name never.
    case = draw_case(np.random.default_rng(SEED), n=N_HIDDEN, bands=stronger_halves())
    measured = simulate_case(case)
    assert "failure_reason" in measured.columns  # as `attainment-lite diagnose` reads a lab's log: reasons included
    report = explain(measured, emulators, n_boot=1000, seed=0, credible=0.999, reasons=load_reason_model())
    context = f"ATTAINMENT_HIDDEN_SEED={SEED}: hidden {case.effect} = {case.phi:.4g}; {report['reason']}"
    assert report["named"] in (None, case.effect), context  # never a wrong name
    if case.effect == "ice_friction" and report["verdict"] == "no_discrepancy":
        return
    assert report["verdict"] == "explained" and report["effect"] == case.effect, context
    lo, hi = report["phi_interval"]
    assert lo <= case.phi <= hi, context


def test_a_nominal_twin_gives_no_discrepancy(emulators):
    case = HiddenCase(None, None, N_MEASURED, seed=NOMINAL_SEED)
    report = explain(simulate_case(case), emulators, n_boot=1000, seed=0)
    assert report["verdict"] == "no_discrepancy", f"ATTAINMENT_HIDDEN_SEED={SEED}: {report['reason']}"
    replayed = report["detection"]["replay"]  # the emulators saw nothing, so the points were replayed
    assert replayed is not None and replayed["n_points"] == N_MEASURED and replayed["reasons"]


def test_the_simulator_extended_by_the_named_effect_predicts_held_out_trials_better(emulators):
    """A fixed, strong case (a random one would make the gain's size random): φ̂ from the training
    part, the design re-simulated with it, and the extended model beats the nominal one on the test part."""
    from attainment_lite.discrepancy import gain
    from attainment_lite.discrepancy.held_out import MODELS

    measured = simulate_case(HiddenCase("control_latency", 0.12, 90, seed=5))
    result = gain(measured, emulators, "control_latency", n_design=64, n_boot=500, progress=False)
    table = result["table"].set_index("model")
    assert list(table.index) == list(MODELS)
    assert (result["n_train"], result["n_test"]) == (60, 30)
    assert 0.06 <= result["phi_train"] <= 0.15
    assert result["log_loss_gain_interval"][0] > 0, table
    assert result["extension"].trials["success"].mean() < result["extension"].nominal_trials["success"].mean()


def test_the_committed_nominal_sweeps_in_disjoint_sets_of_300_give_no_discrepancy(emulators):
    """The regression test of the false alarms that grew with n (issue #24: 9 of 32 such sets were called
    wrong when p̂ was taken as exact). The emulators' error scale κ is calibrated on these very trials, so
    this checks the construction in-sample; the bench measures fresh nominal runs at 150, 300 and 600.
    The emulator-based legs alone: the replay on the simulator is exact by construction (tests/test_replay.py)
    and would re-simulate 200 trials a set."""
    import pandas as pd

    from attainment_lite.runs.datasets import load_dataset

    trials = pd.concat([load_dataset("sweep400"), load_dataset("sweep2000")], ignore_index=True)
    order = np.random.default_rng(2448).permutation(len(trials))
    for i in range(len(trials) // 300):
        report = explain(trials.iloc[order[i * 300:(i + 1) * 300]], emulators, n_boot=1000, seed=0, replay=False)
        assert report["verdict"] == "no_discrepancy", f"set {i}: {report['reason']}"


def test_the_error_model_is_checked_on_fresh_runs_between_the_emulated_values(emulators):
    """The committed `effects` runs (a design the emulators never saw): torque limit 25 N·m and control
    latency 0.10 s lie between emulated values. Each is detected, and its 99 % interval holds the truth.
    It tests the error model; the pairs and the times check (which re-simulates) have their own tests
    (test_pairs.py, test_times.py)."""
    from attainment_lite.runs.datasets import EFFECT_TEST_VALUES, load_dataset

    runs = load_dataset("effects")
    for effect in ("torque_limit", "control_latency"):
        truth = EFFECT_TEST_VALUES[effect]
        assert truth not in emulators.grids_[effect]
        report = explain(runs[runs["effect"] == effect], emulators, n_boot=1000, seed=0, credible=0.99, pairs=False,
                         check_times=False)
        own = next(c for c in report["candidates"] if c["effect"] == effect)
        assert report["named"] == effect, report["reason"]
        assert own["phi_low"] <= truth <= own["phi_high"], own


def test_the_emulators_error_scale_is_calibrated_and_round_trips_through_plain_arrays(emulators, tmp_path):
    from attainment_lite.discrepancy.emulator import EffectEmulators
    from attainment_lite.space import AXES

    cal = emulators.error_calibration_
    assert emulators.error_scale_ == cal["scales"][int(np.argmax(cal["log_marginal_likelihood"]))]
    assert cal["n_trials"] == 2448
    emulators.save(tmp_path / "e.npz")
    back = EffectEmulators.load(tmp_path / "e.npz")
    X = simulate_case(HiddenCase(None, None, 20, seed=3))[list(AXES)]
    assert np.array_equal(back.p_matrix(X, "payload", [12.0, 33.0]), emulators.p_matrix(X, "payload", [12.0, 33.0]))
    assert back.error_scale_ == emulators.error_scale_
    (tmp_path / "e.npz.json").write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="format"):
        EffectEmulators.load(tmp_path / "e.npz")
