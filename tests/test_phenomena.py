"""The paper's phenomena and the effects' signatures, tested on the committed data.

The checks (tests and levels) are stated in attainment_lite.sim.phenomena; the
simulation chapter shows the same checks.
"""

import numpy as np
import pandas as pd
import pytest

from attainment_lite.sim import phenomena
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.sim.effects import EFFECTS

@pytest.fixture(scope="module")
def checks():
    return phenomena.paper_phenomena(load_dataset("sweep2000"), load_dataset("slices")).set_index("check")


@pytest.mark.parametrize("check", [
    "ice_bins_tested", "ice_bins_violating",                          # ice shrinks the region
    "kp_band_best_rate", "kp_band_p_low", "kp_band_p_high",           # Kp has a band
    "case_failing_rate", "case_fix_rate", "case_high_gain_p",         # the paper's worked cases
    "ice_high_kp_slope", "ice_high_kp_p",                             # large Kp on ice is detrimental
    "steep_no_ice_rate", "gentle_no_ice_rate",                        # steepness limit without ice
    "kikd_p_value",                                                   # Ki, Kd at Kp = 1: no effect
])
def test_paper_phenomenon_holds_on_the_committed_sweep(check, checks):
    row = checks.loc[check]
    assert phenomena.holds(row.value, row.expect), f"{check} = {row.value} breaks {row.expect!r}: {row.what}"


def test_each_effect_changes_outcomes_inside_its_signature_and_not_outside():
    """McNemar's exact test, level 0.01: every box of the region changes, the rest does not."""
    signatures = phenomena.effect_signatures(load_dataset("effects"))
    assert set(signatures["effect"]) == set(EFFECTS)
    for row in signatures.itertuples():
        if row.where == "outside":
            assert row.p_value > 0.01, f"{row.effect}: significant change outside its region ({row})"
        else:
            assert row.p_value < 0.01, f"{row.effect}: no significant change in box {row.where} ({row})"


def test_paired_test_finds_nothing_in_identical_outcomes_negative_control():
    rng = np.random.default_rng(0)
    outcomes = pd.Series(rng.random(200) < 0.5)
    assert phenomena.paired_effect_test(outcomes, outcomes)["p_value"] == 1.0


def test_ice_check_reports_a_violation_when_ice_is_made_to_help():
    trials = load_dataset("sweep2000").copy()
    # Negative control: swap the surfaces' labels, so "ice" now succeeds more.
    trials["ice"] = 1 - trials["ice"]
    checks = phenomena.paper_phenomena(trials, load_dataset("slices")).set_index("check")
    assert checks.loc["ice_bins_violating", "value"] > 0


def test_gain_effect_test_detects_a_real_gain_effect_positive_control():
    rng = np.random.default_rng(1)
    n = 400
    t = pd.DataFrame({"angle_deg": rng.uniform(0, 30, n), "ki": rng.uniform(0, 0.05, n), "kd": rng.uniform(0, 0.01, n)})
    t["success"] = rng.random(n) < 1 / (1 + np.exp(-(2 - 80 * t["ki"])))
    assert phenomena.gain_effect_test(t)["p_value"] < 0.01
