"""The diagnosis's statistics and verdict logic, on analytic emulators whose truth is known.

A stand-in for the fitted emulators: p̂(x | effect, φ) is a logistic curve in x whose
shift depends on φ, a different x-direction per effect, so that each effect has its own
signature. Data drawn from one of them must be named; nominal data must not alarm; data
from a shift along a direction no effect has must not get a confident wrong name.
The stand-ins have no simulator to replay the measured points on (``replay=False``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import special

from attainment_lite.runs.designs import sobol_design
from attainment_lite.discrepancy import detect, explain, fit_effects
from attainment_lite.discrepancy import emulator as emulator_module, held_out as held_out_module
from attainment_lite.space import AXES

from analytic_emulators import EFFECTS, AnalyticEmulators, true_logit, draw_measured


@pytest.fixture(scope="module")
def emulators():
    return AnalyticEmulators()


@pytest.mark.parametrize("effect, phi", [("steep", 3.0), ("gain", -1.5), ("slip", 2.5)])
def test_a_hidden_effect_is_named_with_its_value_in_the_interval(emulators, effect, phi):
    measured = draw_measured(300, seed=11, shifts={effect: phi})
    report = explain(measured, emulators, replay=False, n_boot=500, seed=0)
    assert report["verdict"] == "explained", report["reason"]
    assert report["effect"] == effect
    lo, hi = report["phi_interval"]
    assert lo <= phi <= hi, (lo, phi, hi)


def test_nominal_data_gives_no_discrepancy_at_about_the_stated_level(emulators):
    """False alarms over 40 nominal data sets: at α = 0.05 expect 2; 6 or more has probability < 0.05."""
    alarms = sum(detect(draw_measured(150, seed=100 + k), emulators, n_boot=300, seed=k)["p_value"] < 0.05
                 for k in range(40))
    assert alarms <= 5


def test_an_effect_outside_the_catalogue_gets_no_confident_wrong_name(emulators):
    """A sharp drop at high Ki, which no effect of this catalogue produces, is not given a confident name."""
    X = sobol_design(300, seed=5)[list(AXES)]
    p = special.expit(true_logit(X, {}) - 8.0 * (X["ki"].to_numpy() > 0.025))
    measured = X.assign(success=np.random.default_rng(5).random(300) < p)
    report = explain(measured, emulators, replay=False, n_boot=500, seed=0)
    assert report["verdict"] in ("unexplained", "ambiguous"), report["reason"]


def test_candidates_are_ranked_by_evidence_with_intervals_inside_the_prior(emulators):
    table = fit_effects(draw_measured(200, seed=3, shifts={"steep": -3.0}), emulators)
    assert table["effect"].iloc[0] == "steep" and list(table["log_bf"]) == sorted(table["log_bf"], reverse=True)
    for row in table.itertuples():
        lo, hi = EFFECTS[row.effect][1]
        assert lo <= row.phi_low <= row.phi <= row.phi_high <= hi


def test_detection_reports_where_measured_and_simulated_rates_differ(emulators):
    result = detect(draw_measured(300, seed=2, shifts={"steep": 4.0}), emulators, n_boot=300)
    cells = result["cells"]
    assert result["p_value"] < 0.05 and cells["n"].sum() == 300
    worst = cells.sort_values("p_value").iloc[0]
    assert worst["measured_rate"] < worst["simulated_rate"]  # steeper ramps: fewer successes
    assert (cells["measured_low"] <= cells["measured_rate"]).all() and (cells["measured_rate"] <= cells["measured_high"]).all()


def test_the_json_report_keeps_the_keys_other_tools_read(emulators):
    import json

    from attainment_lite.discrepancy.report import report_json, report_text

    report = explain(draw_measured(200, seed=4, shifts={"slip": 2.5}), emulators, replay=False, n_boot=300)
    data = json.loads(report_json(report))
    assert {"verdict", "effect", "phi", "phi_interval", "p_value", "candidates", "gain", "n_trials"} <= set(data)
    assert {"effect", "phi", "loglik_gain"} <= set(data["candidates"][0])
    text = report_text(report)
    assert text.startswith(f"verdict: {report['verdict']}") and "candidates" in text


def test_diagnose_prints_the_verdict_and_writes_the_json(tmp_path, monkeypatch, capsys, emulators):
    import json

    import attainment_lite.discrepancy as discrepancy
    from attainment_lite import cli

    from attainment_lite.discrepancy.held_out import MODELS

    calls = []

    def fake_gain(measured, emus, effect, **kwargs):
        """The gain's plumbing, not its physics (tests/test_discrepancy.py runs the real one)."""
        calls.append((effect, kwargs["n_design"]))
        table = pd.DataFrame({"model": list(MODELS), "log_loss": [0.5, 0.2, 0.3, 0.25, 0.4], "log_loss_low": 0.1,
                              "log_loss_high": 0.6, "brier": 0.1, "brier_low": 0.05, "brier_high": 0.2,
                              "log_loss_gain": [0.0, 0.3, 0.2, 0.25, 0.1], "gain_low": [0.0, 0.1, 0.0, 0.05, -0.1],
                              "gain_high": [0.0, 0.5, 0.4, 0.45, 0.3]})
        return {"effect": effect, "phi_train": 2.9, "n_train": 133, "n_test": 67, "n_design": kwargs["n_design"],
                "log_loss_gain": 0.3, "log_loss_gain_interval": [0.1, 0.5], "table": table, "extension": object()}

    monkeypatch.setattr(emulator_module, "load_emulators", lambda: emulators)
    monkeypatch.setattr(held_out_module, "gain", fake_gain)
    path = tmp_path / "measured.csv"
    draw_measured(200, seed=6, shifts={"steep": 3.0}).to_csv(path, index=False)
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "r.json"), "--n-boot", "300",
                     "--design-n", "64"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("verdict: explained") and "the extended simulator predicts better" in out
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["effect"] == "steep" and calls == [("steep", 64)]
    assert data["gain"]["log_loss_gain"] == 0.3 and [m["model"] for m in data["gain"]["models"]] == list(MODELS)
    assert "extension" not in data["gain"]
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "r.json"), "--n-boot", "300",
                     "--no-gain"]) == 2  # the first report is kept
    assert "r.json exists; pass --force" in capsys.readouterr().err
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "r.json"), "--n-boot", "300",
                     "--no-gain", "--force"]) == 0
    assert json.loads((tmp_path / "r.json").read_text())["gain"] is None and len(calls) == 1
    capsys.readouterr()
    assert cli.main(["diagnose", str(path), "--design-n", "5"]) == 2
    assert "--design-n must lie in [10, 512]" in capsys.readouterr().err
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "r.txt")]) == 2
    assert "--json must end in .json" in capsys.readouterr().err


def test_likelihood_profiles_are_zero_at_the_nominal_value_and_peak_at_the_fit(emulators):
    from attainment_lite.discrepancy.likelihood import likelihood_profiles

    measured = draw_measured(300, seed=21, shifts={"steep": 3.0})
    profiles = likelihood_profiles(measured, emulators)
    assert set(profiles["effect"]) == set(EFFECTS)
    for effect, (nominal, _) in EFFECTS.items():
        own = profiles[profiles["effect"] == effect]
        assert own.loc[np.isclose(own["phi"], nominal), "loglik_gain"].abs().max() < 1e-9
    fits = fit_effects(measured, emulators).set_index("effect")
    steep = profiles[profiles["effect"] == "steep"]
    assert steep.loc[steep["loglik_gain"].idxmax(), "phi"] == pytest.approx(fits.loc["steep", "phi"])
    assert steep["loglik_gain"].max() == pytest.approx(fits.loc["steep", "loglik_gain"])


def test_the_diagnosis_figures_draw_one_panel_per_ice_state_effect_and_model(emulators):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from attainment_lite.discrepancy import figures
    from attainment_lite.discrepancy.likelihood import likelihood_profiles
    measured = draw_measured(300, seed=22, shifts={"steep": 3.0})
    report = explain(measured, emulators, replay=False, n_boot=200)
    cells = report["detection"]["cells"]
    axes = figures.plot_discrepancy_cells(cells)
    framed = sum(len(ax.patches) for ax in axes)
    assert len(axes) == 2 and framed == int((cells["p_value"] < 0.05).sum())
    candidates = pd.DataFrame(report["candidates"])
    axes = figures.plot_likelihood_profiles(likelihood_profiles(measured, emulators), candidates)
    assert [ax.get_title() for ax in axes][0] == f"{candidates['effect'][0]} (best)"
    curve = pd.DataFrame({"effect": "steep", "phi": [1.0, 3.0, 1.0, 3.0], "n_trials": [30, 30, 60, 60],
                          "p_named": [0.1, 0.6, 0.3, 0.9], "p_named_low": 0.0, "p_named_high": 1.0})
    axes = figures.plot_power_curve(curve, bands={"steep": ((2.0, 4.0),)})
    assert len(axes) == 1 and len(axes[0].get_legend().get_texts()) == 2
    table = pd.DataFrame({"model": ["nominal", "extended"], "log_loss": [0.5, 0.2], "log_loss_low": [0.4, 0.1],
                          "log_loss_high": [0.6, 0.3]})
    ax = figures.plot_model_scores(table)
    assert {t.get_text() for t in ax.get_yticklabels()} == {"nominal", "extended"}
    plt.close("all")


def test_diagnose_replays_what_the_emulators_do_not_see_unless_told_not_to(emulators, monkeypatch, tmp_path, capsys):
    """The CLI's --no-replay reaches explain; the replay (a stand-in here) runs only when the emulators see nothing."""
    import json

    from attainment_lite import cli
    import importlib

    explain_module = importlib.import_module("attainment_lite.discrepancy.explain")

    calls = []

    def fake_replay(measured, **kwargs):
        calls.append(len(measured))
        return {"p_value": 0.001, "pooled_p": 0.001, "cells_p": 0.5, "n_points": len(measured),
                "measured_counts": {"success": 1}, "replayed_counts": {"success": 2}, "reasons": False,
                "scatter_p": 0.002, "odd_counts": {"measured": 9, "replay": 1, "second_replay": 0}}

    monkeypatch.setattr(emulator_module, "load_emulators", lambda: emulators)
    monkeypatch.setattr(explain_module, "replay_test", fake_replay)
    path = tmp_path / "nominal.csv"
    draw_measured(150, seed=8).to_csv(path, index=False)
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "a.json"), "--n-boot", "300", "--no-gain",
                     "--no-replay"]) == 0
    assert calls == [] and json.loads((tmp_path / "a.json").read_text())["verdict"] == "no_discrepancy"
    assert cli.main(["diagnose", str(path), "--json", str(tmp_path / "b.json"), "--n-boot", "300", "--no-gain"]) == 0
    data = json.loads((tmp_path / "b.json").read_text())
    assert calls == [150] and data["detection"]["replay"]["n_points"] == 150
    assert data["verdict"] != "no_discrepancy" and data["p_value"] == 0.003  # three legs, Bonferroni
    out = capsys.readouterr().out
    assert "replayed on the nominal simulator at 150 measured points" in out
    assert "the scatter, replayed twice: p = 0.002, the odd one out at 9 points for the measured, 1 and 0" in out
    # a shift the emulators see is not replayed
    draw_measured(200, seed=6, shifts={"steep": 3.0}).to_csv(path, index=False)
    assert cli.main(["diagnose", str(path), "--n-boot", "300", "--no-gain", "--no-time-check"]) == 0
    assert calls == [150]


def test_diagnose_reads_a_set_of_one_outcome_and_skips_only_the_gain(emulators, monkeypatch, tmp_path, capsys):
    """Successes only: where the simulator fails they name what would succeed there, where it succeeds they say nothing."""
    import json

    from attainment_lite import cli

    monkeypatch.setattr(emulator_module, "load_emulators", lambda: emulators)
    monkeypatch.setattr(held_out_module, "gain", lambda *a, **k: pytest.fail("the gain needs both outcomes"))
    pool = sobol_design(4096, seed=12)[list(AXES)]
    logit, p = true_logit(pool, {}), emulators.nominal_p(pool)
    # on ice, low gains, nominal p of 0.5 to 0.8: successes every time are slip = -3's (p of 0.95 to 0.99)
    slipless = pool[(pool["ice"] == 1) & (pool["kp"] < 0.9) & (logit > 0) & (logit < 1.5)].iloc[:40]
    for name, points, expected in (("slipless", slipless, "explained"), ("easy", pool[p > 0.99].iloc[:40],
                                                                           "no_discrepancy")):
        path = tmp_path / f"{name}.csv"
        points.assign(success=True).to_csv(path, index=False)
        assert cli.main(["diagnose", str(path), "--json", str(tmp_path / f"{name}.json"), "--n-boot", "300",
                         "--no-replay"]) == 0
        data = json.loads((tmp_path / f"{name}.json").read_text())
        assert data["verdict"] == expected, data["reason"]
        assert data["gain"] is None
    assert json.loads((tmp_path / "slipless.json").read_text())["effect"] == "slip"
    assert "the gain is not measured: every measured trial succeeded" in capsys.readouterr().err


def test_a_mixture_of_posteriors_weights_the_models_not_their_likelihoods():
    from attainment_lite.discrepancy.evidence import hpd_interval, mixture_log_density

    phi = np.linspace(0.0, 10.0, 2001)
    sharp, broad = -(phi - 3) ** 2 / (2 * 0.1 ** 2), -(phi - 6) ** 2 / (2 * 1.0 ** 2)
    half = mixture_log_density(phi, [sharp + 50.0, broad], [0.5, 0.5])  # a likelihood's constant changes nothing
    mass = np.exp(half - half.max())
    near_sharp = mass[np.abs(phi - 3) < 0.5].sum() / mass.sum()
    assert near_sharp == pytest.approx(0.5, abs=0.01)
    assert hpd_interval(phi, mixture_log_density(phi, [sharp, broad], [1.0, 0.0]), 0.9) == \
        pytest.approx(hpd_interval(phi, sharp, 0.9))
    with pytest.raises(ValueError, match="weights"):
        mixture_log_density(phi, [sharp, broad], [0.7, 0.7])
