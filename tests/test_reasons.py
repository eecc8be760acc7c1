"""The failure-reason model and check, on the committed emulator runs (no simulation).

Measured tables are built from the committed runs' points: reasons drawn from a run's
own model must pass its check, reasons of a clearly different run (control latency at
0.15 s, the only run that flips) must fail the nominal one's, and bad labels must raise.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from attainment_lite.runs.datasets import load_dataset
from attainment_lite.discrepancy import explain
from attainment_lite.discrepancy.emulator import NOMINAL
from attainment_lite.discrepancy.reasons import (REASONS, load_reason_model, reason_check,
    reason_log_likelihood)
from attainment_lite.discrepancy.report import report_json, report_text
from attainment_lite.space import AXES

SEED = 31


@pytest.fixture(scope="module")
def model():
    return load_reason_model()


@pytest.fixture(scope="module")
def runs():
    return load_dataset("emulators")


def _run(runs, effect, value=None):
    own = runs[runs["effect"] == effect]
    own = own if value is None else own[own["effect_value"] == value]
    return own[[*AXES, "success", "failure_reason"]].reset_index(drop=True)


def _with_drawn_reasons(table, P, seed):
    """The table's failures given reasons drawn from P (rows: its failures, in order)."""
    draws = (np.random.default_rng(seed).random((len(P), 1)) > np.cumsum(P, axis=1)).sum(axis=1)
    out = table.assign(failure_reason=table["failure_reason"].astype(str))
    out.loc[~out["success"], "failure_reason"] = np.array(REASONS)[np.minimum(draws, len(REASONS) - 1)]
    return out


def test_probabilities_are_positive_and_sum_to_one(model, runs):
    X = runs[list(AXES)].sample(200, random_state=SEED)
    for effect, phi in [(NOMINAL, None), ("control_latency", 0.13), ("angle_bias", -3.3), ("payload", 40.0)]:
        P = model.proba(X, effect, phi)
        assert P.shape == (200, len(REASONS))
        assert np.all(P > 0) and np.allclose(P.sum(axis=1), 1.0)


def test_at_the_nominal_phi_it_is_the_nominal_run_and_between_grid_values_a_linear_mix(model, runs):
    X = runs[list(AXES)].head(50)
    nominal = model.proba(X)
    for effect, phi0 in model.nominal_values_.items():
        np.testing.assert_array_equal(model.proba(X, effect, phi0), nominal)
    low, high = model.proba(X, "control_latency", 0.11), model.proba(X, "control_latency", 0.15)
    np.testing.assert_allclose(model.proba(X, "control_latency", 0.12), 0.75 * low + 0.25 * high)
    with pytest.raises(ValueError, match="control_latency"):
        model.proba(X, "control_latency", 0.2)


def test_reasons_drawn_from_a_runs_own_model_pass_its_check(model, runs):
    table = _run(runs, "payload", 26.0).sample(150, random_state=SEED).reset_index(drop=True)
    fails = table[~table["success"]]
    drawn = _with_drawn_reasons(table, model.proba(fails, "payload", 26.0), SEED)
    rc = reason_check(drawn, model, [{"effect": "payload", "phi": 26.0}], n_boot=500, seed=SEED)
    assert rc["n_failures"] == len(fails) and rc["agrees"] and rc["counts_p_value"] >= 0.05, rc
    assert sum(rc["counts"].values()) == len(fails) and sum(rc["expected"].values()) == pytest.approx(len(fails))


def test_a_flipping_run_makes_the_nominal_fit_reject_and_favours_its_own_effect(model, runs):
    table = _run(runs, "control_latency", 0.15).sample(150, random_state=SEED).reset_index(drop=True)
    candidates = [{"effect": "control_latency", "phi": 0.0},  # the nominal simulator, as the best candidate
                  {"effect": "control_latency", "phi": 0.15}, {"effect": "payload", "phi": 30.0}]
    rc = reason_check(table, model, candidates, n_boot=500, seed=SEED)
    assert rc["counts"]["flipped"] > 0
    assert not rc["agrees"] and rc["p_value"] < 0.01 and rc["counts_p_value"] < 0.01, rc
    assert rc["favoured"] == "control_latency" and rc["candidates"][1]["loglik_gain"] > 10
    assert rc["candidates"][0]["loglik_gain"] == 0.0
    json.dumps(rc)  # plain data


def test_successes_contribute_nothing(model, runs):
    table = _run(runs, NOMINAL).head(80)
    fails = table[~table["success"]]
    assert reason_log_likelihood(table, model) == pytest.approx(reason_log_likelihood(fails, model))


@pytest.mark.parametrize("success, label, match", [
    (False, "none", "a failed trial has reason 'none'"),
    (False, "fell_over", "'fell_over' is not a failure reason"),
    (False, None, "None is not a failure reason"),
    (True, "stalled", "success is True"),
])
def test_bad_reason_labels_raise_naming_the_column_and_the_row(model, runs, success, label, match):
    table = _run(runs, NOMINAL).head(30)
    table["failure_reason"] = table["failure_reason"].astype(object)
    table["trial_id"] = [f"m{i:04d}" for i in range(len(table))]
    table.loc[7, ["success", "failure_reason"]] = [success, label]
    table["success"] = table["success"].astype(bool)
    with pytest.raises(ValueError, match=rf"column 'failure_reason', row 'm0007': {match}"):
        reason_log_likelihood(table, model)


class _FlatEmulators:
    """Emulators that predict success 1/2 everywhere: enough for explain's plumbing."""

    def __init__(self):
        self.grids_ = {"payload": np.array([0.0, 20.0, 40.0]), "angle_bias": np.array([-4.0, 0.0, 4.0])}
        self.nominal_values_ = {"payload": 0.0, "angle_bias": 0.0}

    def nominal_p(self, X):
        return np.full(len(X), 0.5)

    def p_matrix(self, X, effect, phis):
        return np.full((len(phis), len(X)), 0.5)


def test_explain_gives_no_reason_check_without_a_reason_column_and_one_with_it(model):
    from attainment_lite.runs.designs import sobol_design

    X = sobol_design(64, seed=SEED)[list(AXES)]
    measured = X.assign(success=np.arange(64) % 2 == 0)
    assert explain(measured, _FlatEmulators(), replay=False, n_boot=100, reasons=model)["reason_check"] is None
    with_reasons = measured.assign(failure_reason=np.where(measured["success"], "none", "slid_back"))
    assert explain(with_reasons, _FlatEmulators(), replay=False, n_boot=100)["reason_check"] is None  # no model, no check
    report = explain(with_reasons, _FlatEmulators(), replay=False, n_boot=100, reasons=model)
    rc = report["reason_check"]
    assert rc["n_failures"] == 32 and rc["counts"]["slid_back"] == 32
    assert rc["best_effect"] == report["candidates"][0]["effect"]
    assert json.loads(report_json(report))["reason_check"]["p_value"] == rc["p_value"]
    assert "failure reasons (32 failures)" in report_text(report)
    all_succeeded = measured.assign(success=True, failure_reason="none")
    text = report_text(explain(all_succeeded, _FlatEmulators(), replay=False, n_boot=100, reasons=model))
    assert "failure reasons: none to read" in text and "agree with" not in text  # nothing to agree with


def test_phi_and_its_interval_read_the_mixture_of_trusting_and_ignoring_the_reasons(model, runs):
    """φ̂ and its 90 % interval come from REASON_TRUST p_joint + (1 − REASON_TRUST) p_success; the Bayes
    factor from the same mixture's evidence; the re-simulation checks search the hull of both intervals."""
    from attainment_lite.discrepancy import fit_effects, load_emulators
    from attainment_lite.discrepancy.evidence import hpd_interval, mixture_log_density, posterior
    from attainment_lite.discrepancy.likelihood import marginal_evidence
    from attainment_lite.discrepancy.reasons import REASON_TRUST, reason_profiles

    emulators = load_emulators()
    effect = "control_latency"
    value = float(emulators.grids_[effect][-2])
    measured = _run(runs, effect, value).iloc[:150].assign(failure_reason=lambda t: t["failure_reason"].astype(str))
    row = fit_effects(measured, emulators, reasons=model).set_index("effect").loc[effect]
    X, y = measured[list(AXES)], measured["success"].to_numpy(bool)
    marginal = marginal_evidence(y, emulators, emulators.bases(X))
    phi, success = marginal["profiles"][effect]
    by_reason = reason_profiles(measured, model, {effect: phi})
    joint = success + by_reason["profiles"][effect]
    assert 0 < REASON_TRUST < 1
    mixed = mixture_log_density(phi, [joint, success], [REASON_TRUST, 1 - REASON_TRUST])
    assert (row["phi_low"], row["phi_high"]) == pytest.approx(hpd_interval(phi, mixed, 0.9))
    assert row["phi"] == pytest.approx(phi[np.argmax(mixed)]) and row["phi_low"] <= row["phi"] <= row["phi_high"]
    z_joint, z_success = posterior(phi, joint)[0], posterior(phi, success)[0] + by_reason["l0"]
    assert row["log_bf"] == pytest.approx(np.log(REASON_TRUST * np.exp(z_joint - z_success) + 1 - REASON_TRUST)
                                          + z_success - marginal["l0"] - by_reason["l0"])
    s_low, s_high = hpd_interval(phi, success, 0.9)
    j_low, j_high = hpd_interval(phi, joint, 0.9)
    assert (row["check_low"], row["check_high"]) == pytest.approx(
        (min(s_low, j_low, row["phi_low"]), max(s_high, j_high, row["phi_high"])))
    # the mixture's tails are success's: its 99 % interval keeps most of the success-only posterior
    m_low, m_high = hpd_interval(phi, mixed, 0.99)
    inside = (phi >= m_low) & (phi <= m_high)
    density = np.exp(success - success.max()) * np.gradient(phi)
    assert density[inside].sum() / density.sum() >= 1 - 0.01 / (1 - REASON_TRUST) - 0.005


def test_reasons_that_the_reason_model_finds_unlikely_for_an_effect_cost_it_at_most_log_one_minus_trust(model, runs):
    """A reason model wrong about an effect cannot sink it: against its evidence from success alone
    (the reasons at their nominal law) the mixture's Bayes factor loses at most log(1 − REASON_TRUST)."""
    from attainment_lite.discrepancy import fit_effects, load_emulators
    from attainment_lite.discrepancy.reasons import REASON_TRUST

    emulators = load_emulators()
    measured = _run(runs, "torque_limit", float(emulators.grids_["torque_limit"][1])).iloc[:150]
    measured = measured.assign(failure_reason=lambda t: t["failure_reason"].astype(str))
    with_reasons = fit_effects(measured, emulators, reasons=model).set_index("effect")["log_bf"]
    success_only = fit_effects(measured.drop(columns="failure_reason"), emulators).set_index("effect")["log_bf"]
    floor = success_only + np.log(1 - REASON_TRUST)
    assert (with_reasons >= floor - 1e-9).all()
    assert (with_reasons < success_only).any()  # some effect's reasons disagree: the floor is what holds it


def test_the_doubted_reason_likelihood_keeps_the_nominal_one_and_floors_the_rest():
    from attainment_lite.discrepancy.reasons import REASON_TRUST, doubted_reason_loglik

    assert doubted_reason_loglik(-12.0, -12.0) == pytest.approx(-12.0)
    assert doubted_reason_loglik(-1e4, -12.0) == pytest.approx(-12.0 + np.log(1 - REASON_TRUST))
    assert doubted_reason_loglik(-2.0, -12.0) == pytest.approx(-2.0 + np.log(REASON_TRUST), abs=1e-4)
