"""What the commands write: a user's file only with --force and never a read-only one, a one-outcome
measured file kept (with a warning), and messages that count and sign their numbers right."""

from __future__ import annotations

import os

import pandas as pd
import pytest

from attainment_lite import cli
from attainment_lite.validation import check_output_path
from attainment_lite.validation import count, fixed


def test_a_one_trial_measurement_is_written_with_a_warning_not_refused(tmp_path, capsys):
    out = tmp_path / "existing.csv"
    out.write_text("the user's old file")
    assert cli.main(["measure", "--n", "1", "--seed", "7", "--out", str(out), "--n-jobs", "1"]) == 2
    assert out.read_text() == "the user's old file"  # refused: it exists
    assert cli.main(["measure", "--n", "1", "--seed", "7", "--out", str(out), "--n-jobs", "1", "--force"]) == 0
    captured = capsys.readouterr()
    assert "1 measured trial (" in captured.out and "1 trials" not in captured.out + captured.err
    assert "warning: every trial" in captured.err and "without both outcomes" in captured.err
    assert len(pd.read_csv(out)) == 1


def test_force_replaces_a_writable_file_and_keeps_its_mode(tmp_path):
    out = tmp_path / "plan.csv"
    out.write_text("old plan")
    out.chmod(0o640)
    assert cli.main(["next-trials", "--start", "--k", "3", "--out", str(out), "--force"]) == 0
    assert "old plan" not in out.read_text() and (out.stat().st_mode & 0o777) == 0o640


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in any folder: the check cannot be seen to refuse")
def test_an_unwritable_folder_is_refused_before_any_work(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    with pytest.raises(ValueError, match="folder .*locked is not writable"):
        check_output_path(locked / "m.csv", "--out", (".csv",))


def test_a_suffix_in_capitals_is_the_same_suffix(tmp_path):
    assert check_output_path(tmp_path / "R.JSON", "--json", (".json",), force=False).name == "R.JSON"


def test_counts_and_signs_read_as_words():
    assert count(1, "trial") == "1 trial" and count(2, "trial") == "2 trials" and count(0, "trial") == "0 trials"
    assert count(1, "success", "successes") == "1 success" and count(3, "success", "successes") == "3 successes"
    assert fixed(-0.04) == "0.0" and fixed(-0.04, sign=True) == "+0.0" and fixed(-0.06) == "-0.1"
    assert fixed(2.25, 2) == "2.25"


def test_a_report_never_prints_minus_zero():
    from attainment_lite.discrepancy.report import report_text

    cells = pd.DataFrame(columns=["ice", "angle_deg", "kp", "measured_rate", "measured_low", "measured_high",
                                  "simulated_rate", "n", "p_value"])
    candidate = {"effect": "payload", "phi": 1.0, "phi_low": 0.0, "phi_high": 5.0, "nominal_phi": 0.0,
                 "loglik_gain": -0.01, "log_bf": -0.04, "cv_gain": -0.02}
    report = {"verdict": "no_discrepancy", "reason": "nothing detected", "n_trials": 150, "p_value": 0.5,
              "detection": {"cells": cells}, "candidates": [candidate], "other_log_bf": -0.03}
    text = report_text(report)
    assert "log Bayes factor 0.0" in text and "-0.0" not in text


def test_a_name_whose_times_could_not_decide_says_which_trials_would_let_them():
    from attainment_lite.discrepancy.report import report_text

    cells = pd.DataFrame(columns=["ice", "angle_deg", "kp", "measured_rate", "measured_low", "measured_high",
                                  "simulated_rate", "n", "p_value"])
    candidate = {"effect": "torque_limit", "phi": 40.0, "phi_low": 35.0, "phi_high": 45.0, "nominal_phi": 90.0,
                 "loglik_gain": 9.0, "log_bf": 6.0, "cv_gain": 0.05}
    timing = {"agrees": True, "decided": False, "n_points": 6, "reason": "the measured successes' times agree"}
    report = {"verdict": "explained", "effect": "torque_limit", "phi": 40.0, "reason": "torque_limit = 40",
              "n_trials": 20, "p_value": 0.001, "detection": {"cells": cells}, "candidates": [candidate],
              "time_check": timing}
    assert "next-trials --confirm torque_limit=40" in report_text(report)
    assert "could not decide" not in report_text({**report, "time_check": {**timing, "decided": True}})


def test_the_radians_hint_names_nothing_the_command_line_cannot_pass(tmp_path, capsys):
    path = tmp_path / "radians.csv"
    pd.DataFrame({"ice": [0, 1, 0, 1], "angle_deg": [0.1, 0.2, 0.3, 0.4], "kp": 0.5, "ki": 0.0, "kd": 0.0,
                  "success": [1, 0, 1, 0]}).to_csv(path, index=False)
    assert cli.main(["diagnose", str(path), "--no-gain"]) == 2
    err = capsys.readouterr().err
    assert "looks like radians" in err and "180/π" in err and "check_radians" not in err
