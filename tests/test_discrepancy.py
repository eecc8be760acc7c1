"""Hidden effects: measured trials from a twin whose effect and size are drawn at random on
every run; the diagnosis must name the effect, with the true φ inside its interval.

The draw's seed is printed on failure; ``ATTAINMENT_HIDDEN_SEED=<seed>`` reruns it. The sizes
come from the detectable bands (``discrepancy.cases.DETECTABLE_BANDS``); the benchmark measures
how often each band is named (``make bench``). A nominal twin must give ``no_discrepancy``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from attainment_lite.discrepancy import explain, load_emulators
from attainment_lite.discrepancy.cases import HiddenCase, draw_case, simulate_case

SEED = int(os.environ.get("ATTAINMENT_HIDDEN_SEED", np.random.SeedSequence().entropy % 2**31))
N_MEASURED = 150
# A nominal case at a fixed seed: at α = 0.05 a random one would alarm one run in twenty by design
# (the bench measures the false-alarm rate over 30 fresh nominal cases).
NOMINAL_SEED = 1


@pytest.fixture(scope="module")
def emulators():
    return load_emulators()


def test_a_randomly_hidden_effect_is_named_with_its_value_in_the_interval(emulators):
    """The 90 % interval misses the truth one time in ten by design (the bench measures its coverage);
    a test that must pass on every run checks the 99 % interval."""
    case = draw_case(np.random.default_rng(SEED), n=N_MEASURED)
    report = explain(simulate_case(case), emulators, n_boot=1000, seed=0, credible=0.99)
    context = f"ATTAINMENT_HIDDEN_SEED={SEED}: hidden {case.effect} = {case.phi:.4g}; {report['reason']}"
    assert report["verdict"] == "explained" and report["effect"] == case.effect, context
    lo, hi = report["phi_interval"]
    assert lo <= case.phi <= hi, context


def test_a_nominal_twin_gives_no_discrepancy(emulators):
    case = HiddenCase(None, None, N_MEASURED, seed=NOMINAL_SEED)
    report = explain(simulate_case(case), emulators, n_boot=1000, seed=0)
    assert report["verdict"] == "no_discrepancy", f"ATTAINMENT_HIDDEN_SEED={SEED}: {report['reason']}"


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
