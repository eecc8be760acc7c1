"""Which trials next: the information of a batch, the lab's constraints, the closed loop, the command.

The information is checked on hand-made hypotheses first (no emulators): a point where the
causes predict the same outcome tells nothing, one where they differ tells up to the
cause's entropy, and a batch does not repeat a question already answered. Then on the
committed emulators: a batch respects the lab's settings, and a closed loop against a twin
with a strong hidden effect names it within a few batches.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from attainment_lite.cli import main
from attainment_lite.discrepancy.design import (CausePosterior, LabConstraints, batch_information, candidate_pool,
    closed_loop, next_trials, should_stop, start_trials)
from attainment_lite.space import AXES, DESIGN_SPACE

SEED = 19


def _two_causes(p_a, p_b):
    """Two equally likely causes (one φ each) and their success probabilities at each candidate."""
    O = np.array([[[p, 1 - p] for p in p_a], [[p, 1 - p] for p in p_b]], dtype=float)
    return O, CausePosterior(["a", "b"], np.array([np.nan, np.nan]), np.log([0.5, 0.5]))


def _binary_information(p_a, p_b):
    """H(p̄) − ½ H(p_a) − ½ H(p_b): the mutual information of one binary outcome and two equally likely causes."""
    H = lambda p: -(p * np.log(p) + (1 - p) * np.log1p(-p))  # noqa: E731
    return H((p_a + p_b) / 2) - (H(p_a) + H(p_b)) / 2


def test_a_point_where_the_causes_agree_tells_nothing_and_one_where_they_differ_tells_up_to_a_bit():
    O, posterior = _two_causes([0.5, 0.5, 0.99, 0.7], [0.5, 0.01, 0.01, 0.6])
    info = batch_information(O, posterior, [], n_samples=4000, seed=SEED)
    exact = _binary_information(np.array([0.5, 0.5, 0.99, 0.7]), np.array([0.5, 0.01, 0.01, 0.6]))
    np.testing.assert_allclose(info, exact, atol=0.03)      # the Monte Carlo estimate of the closed form
    assert abs(info[0]) < 0.02                              # same prediction: nothing to learn
    assert info.max() <= np.log(2) + 0.02                   # never more than the cause's entropy
    assert int(np.argmax(info)) == 2


def test_a_batch_does_not_repeat_a_question_already_answered():
    # point 0 separates the causes almost surely; point 1 the same question again; point 2 half as well
    O, posterior = _two_causes([0.999, 0.999, 0.8], [0.001, 0.001, 0.2])
    alone = batch_information(O, posterior, [], n_samples=4000, seed=SEED)
    after_first = batch_information(O, posterior, [0], n_samples=4000, seed=SEED)
    np.testing.assert_allclose(alone, _binary_information(O[0, :, 0], O[1, :, 0]), atol=0.03)  # point 2 alone: 0.19
    assert np.all(after_first - alone[0] < 0.02)                             # after point 0, nothing is left
    assert np.all(after_first <= np.log(2) + 0.02)


def test_within_a_cause_phi_is_integrated_not_mistaken_for_another_cause():
    # cause a at two φ that predict 0.9 and 0.1; cause b predicts 0.5: p̄ is 0.5 under both causes
    O = np.array([[[0.9, 0.1]], [[0.1, 0.9]], [[0.5, 0.5]]])
    posterior = CausePosterior(["a", "a", "b"], np.array([1.0, 2.0, np.nan]), np.log([0.25, 0.25, 0.5]))
    info = batch_information(O, posterior, [], n_samples=8000, seed=SEED)
    assert abs(info[0]) < 0.02


def test_the_pool_keeps_the_labs_ramp_settings_and_gain_limits():
    c = LabConstraints(angles=(5, 10, 15), gains={"kp": (0.2, 0.8)})
    pool = candidate_pool(c, n=100, seed=SEED)
    assert len(pool) == 100 and list(pool.columns) == list(AXES)
    assert set(pool["angle_deg"]) <= {5.0, 10.0, 15.0} and len(set(pool["angle_deg"])) == 3
    assert pool["kp"].between(0.2, 0.8).all() and set(pool["ice"]) == {0, 1}
    assert pool["kd"].between(*DESIGN_SPACE["kd"]).all()


@pytest.mark.parametrize("kwargs, match", [
    ({"angles": (5, 45)}, "angles: expected ramp settings in"),
    ({"angles": ()}, "angles: expected ramp settings in"),
    ({"gains": {"kp": (0.8, 0.2)}}, r"gains\['kp'\]: expected low < high"),
    ({"gains": {"speed": (0, 1)}}, "gains: limits are for 'kp', 'ki' or 'kd'"),
    ({"gains": {"kd": "x"}}, r"gains\['kd'\]: expected \(low, high\)"),
])
def test_bad_lab_constraints_are_refused_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LabConstraints(**kwargs)


def test_the_stopping_rule_stops_on_a_name_the_budget_or_too_little_to_learn():
    named, unnamed = {"named": "payload"}, {"named": None}
    assert should_stop(named, 1.0, 10, budget=100) == "named"
    assert should_stop(unnamed, 1.0, 100, budget=100) == "budget"
    assert should_stop(unnamed, 1e-4, 10, budget=100, min_information=1e-3) == "no_information"
    assert should_stop(unnamed, 1e-4, 10, budget=100, leading_cause="nominal") == "no_information"
    assert should_stop(unnamed, 1e-4, 10, budget=100, leading_cause="payload") is None  # the diagnosis asks more
    assert should_stop(unnamed, 0.1, 10, budget=100) is None
    # a name whose trial times could not be checked (too few successes re-run) is provisional
    unchecked = {"named": "torque_limit", "time_check": {"decided": False}}
    checked = {"named": "torque_limit", "time_check": {"decided": True}}
    assert should_stop(unchecked, 0.1, 14, budget=100) is None
    assert should_stop(unchecked, 0.1, 100, budget=100) == "budget"
    assert should_stop(checked, 0.1, 30, budget=100) == "named"


@pytest.fixture(scope="module")
def emulators():
    from attainment_lite.discrepancy import load_emulators

    return load_emulators()


def test_a_batch_on_the_emulators_keeps_one_ice_set_up_and_the_ramp_settings(emulators):
    c = LabConstraints(angles=(5, 10, 15, 20, 25), same_ice=True)
    table = next_trials(None, emulators, 3, constraints=c, seed=SEED, pool_n=64)
    assert len(table) == 3 and table["ice"].nunique() == 1
    assert set(table["angle_deg"]) <= {5.0, 10.0, 15.0, 20.0, 25.0}
    assert (table["expected_information"] > 0).all() and table.attrs["information"] > 0
    assert table.attrs["information"] <= np.log(7) + 0.05  # seven causes, equally likely before any trial
    assert set(table.attrs["cause_probabilities"]) == {"nominal", "ice_friction", "torque_limit", "payload",
                                                       "control_latency", "angle_bias", "other"}


@pytest.mark.parametrize("same_ice", [False, True])
def test_a_batch_confirming_a_name_goes_where_the_name_predicts_successes(emulators, same_ice):
    """A name awaiting its trial-time check needs measured successes: the batch is chosen where it predicts them."""
    from attainment_lite.discrepancy.design import CONFIRM_P
    from attainment_lite.discrepancy.uncertainty import predictive

    effect, phi = "control_latency", float(emulators.grids_["control_latency"][1])

    def p_named(table):
        return predictive(emulators.effect_bases(emulators.marginal_bases(table[list(AXES)]), effect, [phi])[0])

    c = LabConstraints(same_ice=same_ice)
    free = next_trials(None, emulators, 4, constraints=c, seed=SEED, pool_n=64)
    confirming = next_trials(None, emulators, 4, constraints=c, seed=SEED, pool_n=64, confirm=(effect, phi))
    assert p_named(free).min() < 0.5                      # the information alone goes where the name fails
    assert p_named(confirming).min() >= CONFIRM_P, p_named(confirming)
    assert confirming.attrs["confirming"] == (effect, phi) and free.attrs["confirming"] is None
    assert (confirming["expected_information"] >= 0).all() and confirming["ice"].nunique() <= (1 if same_ice else 2)


@pytest.mark.parametrize("confirm, match", [(("nominal", 0.0), "confirm: expected"), (("payload", float("nan")), "finite")])
def test_a_confirming_batch_refuses_a_cause_without_phi(emulators, confirm, match):
    with pytest.raises(ValueError, match=match):
        next_trials(None, emulators, 2, seed=SEED, pool_n=16, confirm=confirm)


def test_the_closed_loop_names_a_strong_hidden_effect_within_a_few_batches(emulators):
    from attainment_lite.discrepancy import load_reason_model

    from attainment_lite.sim.effects import Twin

    result = closed_loop(Twin({"payload": 35.0}), emulators, k=4, budget=40, reasons=load_reason_model(),
                         seed=SEED, n_boot=200)
    history = result["history"]
    assert result["stopped"] == "named" and result["report"]["named"] == "payload", history
    assert history["n_trials"].iloc[-1] <= 40 and history["n_trials"].is_monotonic_increasing
    assert np.allclose(history.filter(like="p_").sum(axis=1), 1.0)


@dataclasses.dataclass(frozen=True)
class _FailsEveryTrial:
    """A stand-in robot that stalls wherever it is put (a flat battery): one outcome only."""

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        return TrialResult(False, "stalled", 12.0, 0.1, 0.02, 0.0)


def test_a_loop_whose_trials_all_fail_ends_with_a_diagnosis_not_silence(emulators):
    """Every trial failing where the simulator succeeds is a discrepancy: the loop's last diagnosis says so."""
    from attainment_lite.discrepancy import load_reason_model

    result = closed_loop(_FailsEveryTrial(), emulators, k=4, budget=16, reasons=load_reason_model(), seed=SEED,
                         n_boot=200)
    assert not result["measured"]["success"].any()
    assert result["report"] is not None and result["report"]["verdict"] != "no_discrepancy", result["stopped"]


def test_next_trials_from_the_command_line_writes_a_plan_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "first.csv"
    assert main(["next-trials", "--start", "--k", "5", "--angles", "5,10,15", "--out", str(out)]) == 0
    plan = pd.read_csv(out)
    assert len(plan) == 5 and set(plan["angle_deg"]) <= {5.0, 10.0, 15.0} and "setup" in plan.columns
    assert "5 trials on" in capsys.readouterr().out
    assert main(["next-trials", "--start", "--k", "5", "--out", str(out)]) == 2  # the plan is kept
    assert "exists; pass --force to replace it" in capsys.readouterr().err and pd.read_csv(out).equals(plan)
    fresh = str(tmp_path / "second.csv")
    assert main(["next-trials", "--k", "4", "--out", fresh]) == 2
    assert "give a measured file, or --start" in capsys.readouterr().err
    assert main(["next-trials", "--start", "--angles", "5;10", "--out", fresh]) == 2
    assert "--angles must be comma-separated" in capsys.readouterr().err
    assert main(["next-trials", "--start", "--out", str(tmp_path / "plan.txt")]) == 2


def test_next_trials_confirms_a_name_from_the_command_line_and_refuses_a_bad_one(tmp_path, capsys):
    measured = start_trials(6, seed=SEED)[list(AXES)]
    measured["success"] = [True, False, True, True, False, True]
    measured["failure_reason"] = ["none", "stalled", "none", "none", "slid_back", "none"]
    measured["time_s"] = [5.0, 12.0, 6.5, 4.2, 9.0, 7.7]
    path = tmp_path / "measured.csv"
    measured.to_csv(path, index_label="trial_id")
    out = tmp_path / "next.csv"
    assert main(["next-trials", str(path), "--k", "3", "--pool", "32", "--confirm", "payload=30",
                 "--out", str(out)]) == 0
    assert len(pd.read_csv(out)) == 3
    capsys.readouterr()
    for bad, words in (("payload", "--confirm must be EFFECT=PHI"), ("mass=3", "--confirm must be EFFECT=PHI"),
                       ("payload=99", "--confirm: φ of payload must lie in [0, 40]")):
        assert main(["next-trials", str(path), "--confirm", bad, "--out", str(tmp_path / "x.csv")]) == 2
        assert words in capsys.readouterr().err
    assert main(["next-trials", "--start", "--confirm", "payload=30", "--out", str(tmp_path / "y.csv")]) == 2
    assert "--confirm needs the measured file" in capsys.readouterr().err


def test_start_trials_are_space_filling_and_share_the_ice_when_asked():
    table = start_trials(8, constraints=LabConstraints(same_ice=True), seed=SEED)
    assert len(table) == 8 and table["ice"].nunique() == 1
    assert table["angle_deg"].max() - table["angle_deg"].min() > 15  # spread over the ramp's range


def test_where_success_cannot_separate_two_causes_the_reasons_can_and_the_words_say_so():
    from attainment_lite.discrepancy.design import _separating_measurement, pair_information

    # both causes succeed half the time at the point; a failure stalls under a, slides back under b
    O = np.array([[[0.5, 0.45, 0.05]], [[0.5, 0.05, 0.45]], [[0.5, 0.25, 0.25]]])
    posterior = CausePosterior(["a", "b", "c"], np.full(3, np.nan), np.log([0.45, 0.45, 0.1]))
    info = pair_information(O, posterior, [0], "a", "b", seed=SEED)
    assert abs(info["success_only"]) < 0.02 and info["with_reasons"] > 0.1, info
    words = _separating_measurement(posterior, O, [0], True, seed=SEED)
    assert "leading causes are a (0.45) and b (0.45)" in words
    assert "success alone hardly separates them, the failures' reasons do" in words


def test_the_words_say_what_the_successes_times_would_add_between_the_leading_causes():
    from attainment_lite.discrepancy.design import _separating_measurement
    from attainment_lite.discrepancy.time_model import load_time_model
    from attainment_lite.runs.datasets import load_dataset

    times = load_time_model()
    runs = load_dataset("emulators")
    pool = runs[(runs["effect"] == "nominal") & runs["success"]].head(4)[list(AXES)].reset_index(drop=True)
    # nominal and a low torque limit succeed alike at the points and fail alike: only the times tell them apart
    O = np.tile(np.array([0.8, 0.1, 0.1]), (3, 4, 1))
    posterior = CausePosterior(["nominal", "torque_limit", "other"], np.array([np.nan, 20.0, np.nan]),
                               np.log([0.45, 0.45, 0.1]))
    words = _separating_measurement(posterior, O, [0, 1, 2, 3], True, seed=SEED, pool=pool, times=times)
    assert "this batch's outcomes give 0.000 nats and its successes' times about" in words
    assert "the times separate them more than the outcomes do" in words
    assert "not weighed here" in _separating_measurement(posterior, O, [0, 1], True, seed=SEED)
    # "other" is a change of success with no law of times
    posterior = CausePosterior(["nominal", "torque_limit", "other"], np.array([np.nan, 20.0, np.nan]),
                               np.log([0.45, 0.1, 0.45]))
    assert "cannot speak to 'other'" in _separating_measurement(posterior, O, [0], True, seed=SEED, pool=pool,
                                                                  times=times)
