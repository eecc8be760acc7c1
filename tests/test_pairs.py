"""Two effects at once, on the analytic emulators of ``test_discrepancy_logic`` (exact probabilities).

There "steep" acts without ice and "slip" on ice only, so their probit shifts add exactly:
data with both must be named as the pair, with both values inside their intervals, where no
single effect explains it. One effect must not be named as a pair, and a cause that no pair
of the catalogue produces must not be given a confident pair.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import special

from attainment_lite.runs.designs import sobol_design
from attainment_lite.discrepancy import explain
from attainment_lite.discrepancy.pairs import explain_pair, fit_pairs, pair_p
from attainment_lite.space import AXES
from analytic_emulators import EFFECTS, AnalyticEmulators, true_logit, draw_measured


@pytest.fixture(scope="module")
def emulators():
    return AnalyticEmulators()


def test_the_pairs_probability_adds_the_effects_probit_shifts(emulators):
    X = sobol_design(64, seed=1)[list(AXES)]
    both = pair_p(emulators, X, {"steep": 3.0, "slip": 2.0})
    assert np.allclose(both, special.expit(true_logit(X, {"steep": 3.0, "slip": 2.0})), atol=1e-9)  # disjoint: exact
    assert np.allclose(pair_p(emulators, X, {}), emulators.nominal_p(X))
    assert np.allclose(pair_p(emulators, X, {"gain": 1.0}), emulators.p_matrix(X, "gain", [1.0])[0])


def test_two_hidden_effects_are_named_as_the_pair_with_both_values_in_their_intervals(emulators):
    truth = {"steep": 3.0, "slip": 2.5}
    report = explain(draw_measured(400, seed=31, shifts=truth), emulators, replay=False, n_boot=500, seed=0)
    assert report["verdict"] == "explained_by_pair" and report["effect"] is None, report["reason"]  # no single name
    pair = report["pair"]
    assert pair["named"], pair["reason"]
    assert set(pair["effects"]) == set(truth) and report["reason"].startswith("no single catalogued effect")
    for effect, (lo, hi) in zip(pair["effects"], pair["phi_interval"]):
        assert lo <= truth[effect] <= hi, (effect, lo, hi)
    assert pair["log_bf_over_single"] >= np.log(20) and pair["log_bf_over_next_pair"] >= np.log(20)


def test_one_effect_is_not_named_as_a_pair(emulators):
    measured = draw_measured(300, seed=32, shifts={"slip": 2.5})
    report = explain(measured, emulators, replay=False, n_boot=300, seed=0)
    assert report["verdict"] == "explained" and report["effect"] == "slip"
    pair = report["pair"]
    assert not pair["named"] and pair["log_bf_over_single"] < np.log(20), pair["reason"]
    again = explain_pair(measured, emulators, report["candidates"][0]["log_bf"], n_boot=300)
    assert again["effects"] == pair["effects"] and again["log_bf"] == pytest.approx(pair["log_bf"])


def test_nominal_data_tries_no_pair(emulators):
    report = explain(draw_measured(150, seed=34), emulators, replay=False, n_boot=300, seed=0)
    assert report["verdict"] == "no_discrepancy" and report["pair"] is None


def test_a_cause_no_pair_produces_gets_no_confident_pair(emulators):
    """The sharp drop at high Ki of the single-effect test: no effect, nor two of them, makes it."""
    X = sobol_design(300, seed=5)[list(AXES)]
    p = special.expit(true_logit(X, {}) - 8.0 * (X["ki"].to_numpy() > 0.025))
    report = explain(X.assign(success=np.random.default_rng(5).random(300) < p), emulators, replay=False, n_boot=500, seed=0)
    assert report["verdict"] in ("unexplained", "ambiguous")
    assert report["pair"] is not None and not report["pair"]["named"], report["pair"]["reason"]


def test_every_pair_is_fitted_once_with_intervals_inside_both_priors(emulators):
    table = fit_pairs(draw_measured(200, seed=33, shifts={"steep": -3.0, "slip": 2.0}), emulators)
    assert len(table) == len(EFFECTS) * (len(EFFECTS) - 1) // 2
    assert list(table["log_bf"]) == sorted(table["log_bf"], reverse=True)
    for row in table.itertuples():
        for effect, lo, phi, hi in ((row.effect_a, row.phi_a_low, row.phi_a, row.phi_a_high),
                                    (row.effect_b, row.phi_b_low, row.phi_b, row.phi_b_high)):
            p_lo, p_hi = EFFECTS[effect][1]
            assert p_lo <= lo <= phi <= hi <= p_hi


def test_the_json_and_the_text_carry_the_pair(emulators):
    import json

    from attainment_lite.discrepancy.report import report_json, report_text

    report = explain(draw_measured(400, seed=31, shifts={"steep": 3.0, "slip": 2.5}), emulators, replay=False, n_boot=300, seed=0)
    data = json.loads(report_json(report))
    assert set(data["pair"]["effects"]) == {"steep", "slip"} and "pairs" not in data["pair"]
    assert "two effects at once: " in report_text(report)


def _fake_trial(ice, angle_deg, kp, ki, kd, seed, *, record=False):
    """A stand-in for the twin with two effects: the gain's plumbing, not its physics."""
    from attainment_lite.sim.trial import TrialResult

    ok = bool(angle_deg < 15 + 5 * kp)
    return TrialResult(ok, "none" if ok else "stalled", 1.0, 1.0, 1.0 if ok else 0.5, 0.0)


def test_the_gain_of_a_pair_re_simulates_with_both_values_fitted_on_the_training_part():
    from attainment_lite.runs.datasets import load_dataset
    from attainment_lite.discrepancy import gain, load_emulators
    from attainment_lite.discrepancy.pairs import fit_pairs as fit
    from attainment_lite.discrepancy.held_out import split_measured

    emulators = load_emulators()
    measured = load_dataset("measured")
    result = gain(measured, emulators, ("payload", "control_latency"), n_design=24, n_boot=200, n_jobs=1,
                  progress=False, runner=_fake_trial)
    train, _ = split_measured(measured, 1 / 3, 0)
    row = fit(train, emulators).query("effect_a == 'payload' and effect_b == 'control_latency'").iloc[0]
    assert result["effect"] == "payload+control_latency"
    assert result["phi_train"] == (row.phi_a, row.phi_b)
    assert result["extension"].effects == {"payload": row.phi_a, "control_latency": row.phi_b}
    assert len(result["extension"].trials) == 24
    with pytest.raises(ValueError, match="two different ones"):
        gain(measured, emulators, ("payload", "payload"), n_design=24)
    with pytest.raises(ValueError, match="two different ones"):
        gain(measured, emulators, ("payload", "wind"), n_design=24)


def test_a_pair_needs_a_factor_of_ten_thousand_over_the_best_single_effect(emulators):
    """A weaker second effect: the right pair beats the single one strongly (a factor over 20), not decisively."""
    from attainment_lite.discrepancy.pairs import PAIR_LOG_BF

    report = explain(draw_measured(400, seed=31, shifts={"steep": 2.0, "slip": 2.5}), emulators, replay=False, n_boot=300, seed=0)
    pair = report["pair"]
    assert set(pair["effects"]) == {"steep", "slip"}
    assert np.log(20) < pair["log_bf_over_single"] < PAIR_LOG_BF == pytest.approx(np.log(1e4))
    assert not pair["named"] and report["verdict"] == "explained" and report["effect"] == "slip", pair["reason"]


@pytest.fixture(scope="module")
def real():
    """The committed emulators and their latent posteriors at 60 of the committed measured trials."""
    from attainment_lite.discrepancy import load_emulators
    from attainment_lite.runs.datasets import load_dataset

    emulators = load_emulators()
    X = load_dataset("measured").iloc[:60][list(AXES)]
    return emulators, emulators.bases(X)


def _covariance(basis):
    return basis.L @ basis.L.T + np.diag(basis.d)


def test_a_pair_with_one_effect_at_its_nominal_value_is_the_other_effect_alone_error_and_all(real):
    from attainment_lite.discrepancy.pairs import pair_bases

    emulators, bases = real
    nominal_payload = emulators.nominal_values_["payload"]
    pair = pair_bases(emulators, bases, "payload", nominal_payload, "angle_bias", 1.8)[0]
    single = emulators.effect_bases(bases, "angle_bias", [1.8])[0]   # between two emulated values
    assert np.allclose(pair.mu, single.mu, atol=1e-12)
    assert np.allclose(np.diag(_covariance(pair)), np.diag(_covariance(single)), rtol=1e-6)
    C = _covariance(single)
    assert np.linalg.norm(_covariance(pair) - C) / np.linalg.norm(C) < 1e-3


def test_with_both_effects_away_from_nominal_the_three_emulators_errors_add(real):
    from attainment_lite.discrepancy.emulator import NOMINAL
    from attainment_lite.discrepancy.pairs import pair_bases

    emulators, bases = real
    pair = pair_bases(emulators, bases, "payload", 16.0, "angle_bias", 2.5)[0]
    a, b, nominal = bases[("payload", 16.0)], bases[("angle_bias", 2.5)], bases[(NOMINAL, None)]
    assert np.allclose(pair.mu, a.mu + b.mu - nominal.mu, atol=1e-12)
    expected = _covariance(a) + _covariance(b) + _covariance(nominal)
    assert np.allclose(np.diag(_covariance(pair)), np.diag(expected), rtol=1e-6)
    assert np.linalg.norm(_covariance(pair) - expected) / np.linalg.norm(expected) < 1e-2


def test_with_the_emulators_error_one_effect_is_not_named_as_a_pair():
    """The committed measured set (a twin with one angle bias): the pairs' marginal evidence does not beat it."""
    from attainment_lite.discrepancy import load_emulators
    from attainment_lite.discrepancy.likelihood import marginal_evidence
    from attainment_lite.discrepancy.pairs import PAIR_LOG_BF, best_single_log_bf
    from attainment_lite.runs.datasets import load_dataset

    emulators = load_emulators()
    measured = load_dataset("measured")
    report = explain(measured, emulators, replay=False, check_times=False, n_boot=300, seed=0)  # the pairs alone
    pair = report["pair"]
    assert report["verdict"] == "explained" and not pair["named"], pair["reason"]
    marginal = marginal_evidence(measured["success"].to_numpy(bool), emulators, emulators.bases(measured[list(AXES)]))
    assert pair["log_bf_over_single"] == pytest.approx(pair["log_bf"] - best_single_log_bf(marginal))
    assert pair["log_bf_over_single"] < PAIR_LOG_BF
