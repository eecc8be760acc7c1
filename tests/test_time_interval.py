"""φ from the successes' times, up to a speed factor: right where the stand-in is the robot, and where it is slower.

A stand-in runner makes the times: each trial succeeds below 20° and its log time is
log(2 + 0.1 · angle) + 0.002 · angle · φ plus noise of 0.2 % from the trial's seed, so how
much a point's time moves with φ grows with its angle; the measured robot is the same
stand-in at its own φ, and, for the speed factor, the same with every time 5 % longer.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
import pytest

from attainment_lite.discrepancy.time_interval import (GRID, MAX_POINTS, REFINE, TimeCurves, interval_from_curves,
                                                       raw_interval_from_curves, search_range, time_curves,
                                                       times_interval)
from attainment_lite.runs.designs import sobol_design
from attainment_lite.runs.sweep import run_sweep
from attainment_lite.sim.effects import EFFECTS
from attainment_lite.space import AXES


@dataclass(frozen=True)
class AngleTimedRunner:
    """Succeeds below 20°; log time log(2 + 0.1 · angle) + slope · angle · φ, times ``factor``, 0.2 % noise."""

    phi: float
    slope: float = 0.002
    factor: float = 1.0

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        ok = bool(angle_deg < 20.0)
        noise = 0.002 * np.random.default_rng(seed).standard_normal()
        t = self.factor * np.exp(np.log(2 + 0.1 * angle_deg) + self.slope * angle_deg * self.phi + noise)
        return TrialResult(ok, "none" if ok else "stalled", float(t), 1.0, 1.0 if ok else 0.4, 0.0)


def _measured(runner, n: int = 80, seed: int = 3) -> pd.DataFrame:
    trials = run_sweep(sobol_design(n, seed=seed), runner=runner, n_jobs=1, progress=False)
    return trials[[*AXES, "success", "failure_reason", "time_s"]]


def _stand_in(effect, phi):
    return AngleTimedRunner(float(phi))


def test_the_times_put_phi_in_a_narrow_interval_around_the_truth():
    # The 90 % set misses one time in ten by design (the first form, Spearman's ranks on one stage, covered 5 in
    # 0.883 of 60 seeds of this stand-in, and missed at this seed: 5.04-5.15, and at 99 % too, p = 0.007 at 5): a
    # test that must pass on every run reads the 99.9 % set. (Set after seeing those two misses, 2026-12-25.)
    result = times_interval(_measured(AngleTimedRunner(5.0)), "payload", 3.0, 7.0, level=0.999, runner=_stand_in,
                            n_jobs=1, clock_step_s=0.0)
    assert result["spoke"] and result["n_points"] >= 20
    lo, hi = result["interval"]
    assert lo <= 5.0 <= hi and hi - lo < 0.5, result["reason"]  # a tenth of the 4 searched
    assert not result["open_low"] and not result["open_high"]
    assert abs(result["phi"] - 5.0) < 0.25 and abs(result["speed_factor"] - 1.0) < 0.01
    coarse = np.linspace(3.0, 7.0, GRID)  # then REFINE more around the first set, inside the range
    grid = np.array(result["grid"])
    assert np.isclose(coarse[:, None], grid[None, :]).any(axis=1).all() and len(grid) == GRID + REFINE
    assert np.all(np.diff(grid) > 0) and (np.abs(grid - 5.0) < 1.0).sum() >= REFINE  # a coarse step is 1


def test_a_robot_slower_everywhere_gets_the_same_phi_and_its_speed_factor():
    slower = _measured(AngleTimedRunner(5.0, factor=1.05))
    result = times_interval(slower, "payload", 3.0, 7.0, level=0.999, runner=_stand_in, n_jobs=1, clock_step_s=0.0)
    lo, hi = result["interval"]
    assert lo <= 5.0 <= hi and hi - lo < 0.5, result["reason"]
    assert abs(result["speed_factor"] - 1.05) < 0.01
    assert "up to a speed factor" in result["reason"]
    # read raw (no speed factor), the 5 % is taken for a larger φ: ln 1.05 / (0.002 · a mean angle of ~10°) ≈ 2.4
    curves = time_curves(slower, "payload", 3.0, 9.0, runner=_stand_in, n_jobs=1, clock_step_s=0.0)
    raw = raw_interval_from_curves(curves, level=0.999)
    assert raw is None or raw[0] > 5.5, raw
    as_simulated = raw_interval_from_curves(replace(curves, robot=curves.robot - np.log(1.05)), level=0.999)
    assert as_simulated[0] <= 5.0 <= as_simulated[1], as_simulated


def test_a_range_that_misses_the_truth_gives_no_interval():
    result = times_interval(_measured(AngleTimedRunner(5.0)), "payload", 8.0, 10.0, runner=_stand_in, n_jobs=1,
                            clock_step_s=0.0)
    assert result["spoke"] and result["interval"] is None and result["phi"] is None
    assert "no φ of 8–10 fits" in result["reason"]


def test_times_that_move_alike_at_every_point_say_nothing():
    def flat(effect, phi):  # φ changes no time: a speed factor explains any φ
        return AngleTimedRunner(float(phi), slope=0.0)

    result = times_interval(_measured(AngleTimedRunner(5.0, slope=0.0)), "payload", 3.0, 7.0, runner=flat, n_jobs=1,
                            clock_step_s=0.0)
    assert not result["spoke"] and result["interval"] is None
    assert "cannot narrow it" in result["reason"]


def test_differences_within_two_clock_steps_are_ties():
    # a twin's deterministic points differ from their re-runs by the clock's rounding alone: no evidence
    from attainment_lite.discrepancy.time_interval import _ties_zeroed

    residual = np.array([[0.001, 0.05], [-0.0019, -0.0021]])
    tolerance = np.array([0.002, 0.002])
    assert _ties_zeroed(residual, tolerance).tolist() == [[0.0, 0.05], [0.0, -0.0021]]


def test_points_that_fail_at_some_phi_are_left_out_and_too_few_say_nothing():
    robot = np.log(np.full(12, 3.0))
    simulated = np.tile(np.linspace(1.0, 1.2, GRID), (12, 1))
    ends = simulated[:, [0, -1]].copy()
    simulated[3:, 2] = np.nan  # nine points failed at the third φ
    ends[0, 1] = np.nan        # and one at an end's second re-run
    points = pd.DataFrame({axis: np.zeros(12) for axis in AXES})
    result = interval_from_curves(TimeCurves("payload", np.linspace(0, 1, GRID), simulated, robot, ends, points))
    assert result["n_points"] == 2 and not result["spoke"] and "only 2 measured successes" in result["reason"]


def test_the_search_range_widens_the_checks_range_and_stays_valid():
    assert search_range("payload", 10.0, 20.0) == (5.0, 25.0)
    assert search_range("payload", 1.0, 9.0)[0] == EFFECTS["payload"].valid[0]  # a payload is never negative
    lo, hi = search_range("torque_limit", 50.0, 50.0)  # a range of one value
    assert lo < 50.0 < hi and hi - lo == pytest.approx((90.0 - 20.0) / 10)


def test_bad_input_names_the_field():
    measured = _measured(AngleTimedRunner(5.0), n=30)
    with pytest.raises(ValueError, match="low and high"):
        times_interval(measured, "payload", 7.0, 3.0, runner=_stand_in)
    with pytest.raises(ValueError, match="level"):
        times_interval(measured, "payload", 3.0, 7.0, level=1.5, runner=_stand_in)
    with pytest.raises(ValueError, match="grid"):
        times_interval(measured, "payload", 3.0, 7.0, grid=2, runner=_stand_in)
    with pytest.raises(ValueError, match="max_points"):
        times_interval(measured, "payload", 3.0, 7.0, max_points=0, runner=_stand_in)
    with pytest.raises(ValueError, match="clock_step_s"):
        times_interval(measured, "payload", 3.0, 7.0, clock_step_s=-1.0, runner=_stand_in)
    with pytest.raises(ValueError, match="time_s"):
        times_interval(measured.drop(columns="time_s"), "payload", 3.0, 7.0, runner=_stand_in)
    assert MAX_POINTS == 40


def test_the_diagnosis_reports_it_beside_the_interval_when_asked():
    from attainment_lite.discrepancy import explain, load_emulators
    from attainment_lite.discrepancy.report import report_json, report_text
    from attainment_lite.runs.datasets import load_dataset

    measured = load_dataset("measured")   # a twin with an angle bias, named
    emulators = load_emulators()
    kwargs = dict(n_boot=200, seed=0, pairs=False, check_times=False, n_jobs=1, time_runner=_stand_in)
    report = explain(measured, emulators, times_interval=True, **kwargs)
    assert report["verdict"] == "explained" and report["times_interval"] is not None
    best = next(c for c in report["candidates"] if c["effect"] == report["effect"])
    assert report["times_interval"]["grid"][0] == pytest.approx(
        search_range(report["effect"], best["check_low"], best["check_high"])[0])
    assert "φ from the trial times, up to a speed factor" in report_text(report)
    assert '"times_interval"' in report_json(report)
    import inspect  # only when asked: off by default (a second diagnosis to show it would cost seconds)

    assert inspect.signature(explain).parameters["times_interval"].default is False


def test_diagnose_passes_the_flag_and_prints_the_interval(tmp_path, monkeypatch, capsys):
    import importlib
    import json

    from attainment_lite import cli
    from attainment_lite.runs.datasets import dataset_path

    explain_module = importlib.import_module("attainment_lite.discrepancy.explain")  # the package's name is the function
    real_explain, asked = explain_module.explain, []

    def fake_interval(measured, effect, low, high, **kwargs):
        """The flag's plumbing, not the re-simulation (the tests above run it on a stand-in)."""
        return {"interval": [2.9, 3.1], "spoke": True, "reason": f"the successes' times put {effect} at 2.9–3.1"}

    def spy(*args, **kwargs):  # the CLI's call, without the pairs (tested elsewhere; a quarter of a minute)
        asked.append(kwargs["times_interval"])
        return real_explain(*args, **{**kwargs, "pairs": False})

    monkeypatch.setattr(explain_module, "read_times_interval", fake_interval)
    monkeypatch.setattr(explain_module, "explain", spy)
    assert cli.main(["diagnose", str(dataset_path("measured")), "--no-gain", "--no-replay", "--no-time-check",
                     "--n-boot", "200", "--n-jobs", "1", "--times-interval", "--json", str(tmp_path / "r.json")]) == 0
    assert asked == [True]
    assert "φ from the trial times, up to a speed factor: the successes' times put angle_bias at 2.9–3.1" \
        in capsys.readouterr().out
    assert json.loads((tmp_path / "r.json").read_text())["times_interval"]["interval"] == [2.9, 3.1]
