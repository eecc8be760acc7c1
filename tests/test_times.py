"""The trial-time check: a name whose re-simulated successes are slower (or faster) everywhere is withdrawn.

A stand-in runner makes the times: each trial succeeds below a fixed angle and takes
``base + slope · angle`` seconds plus noise from its seed, with ``base`` set by the
"effect" φ; the measured robot is the same stand-in at its own φ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from attainment_lite.discrepancy.times import MIN_PAIRS, has_times, time_check
from attainment_lite.runs.designs import sobol_design
from attainment_lite.runs.sweep import run_sweep
from attainment_lite.space import AXES


@dataclass(frozen=True)
class TimedRunner:
    """Succeeds below 20°; the time is φ + 0.1 s a degree, with noise of 0.3 s from the trial's seed."""

    phi: float

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        ok = bool(angle_deg < 20.0)
        t = self.phi + 0.1 * angle_deg + 0.3 * np.random.default_rng(seed).standard_normal()
        return TrialResult(ok, "none" if ok else "stalled", float(t), 1.0, 1.0 if ok else 0.4, 0.0)


def _measured(phi: float, n: int = 80, seed: int = 3) -> pd.DataFrame:
    trials = run_sweep(sobol_design(n, seed=seed), runner=TimedRunner(phi), n_jobs=1, progress=False)
    return trials[[*AXES, "success", "failure_reason", "time_s"]]


def _runner(effect, phi):
    return TimedRunner(float(phi))


def test_the_times_of_the_right_cause_agree():
    result = time_check(_measured(5.0), "payload", [4.9, 5.0, 5.1], runner=_runner, n_jobs=1)
    assert result["agrees"], result["reason"]
    assert all(v >= MIN_PAIRS for v in result["n_pairs"].values())


def test_the_check_stops_at_the_first_phi_that_agrees():
    asked = []

    def counting(effect, phi):
        asked.append(float(phi))
        return TimedRunner(float(phi))

    result = time_check(_measured(5.0), "payload", [5.0, 7.0, 9.0], runner=counting, n_jobs=1)
    assert result["agrees"] and asked == [5.0] and set(result["p_values"]) == {"5"}, result
    # a φ that rejects is followed by the next; the one that agrees ends it
    asked.clear()
    result = time_check(_measured(5.0), "payload", [3.0, 5.0, 9.0], runner=counting, n_jobs=1)
    assert result["agrees"] and asked == [3.0, 5.0] and result["p_values"]["3"] < 0.05, result


def test_a_right_cause_whose_interval_straddles_the_truth_is_not_withdrawn():
    # every end rejects on its own (0.5 s off with ~40 pairs), but the shifts change sign: some φ between agrees
    result = time_check(_measured(5.0), "payload", [4.5, 5.5, 6.0], runner=_runner, n_jobs=1)
    assert all(p < 0.05 for p in result["p_values"].values())
    assert result["agrees"], result["reason"]
    assert set(result["p_values"]) == {"4.5", "5.5"}  # once they disagree both ways, the rest cannot withdraw it


def test_a_cause_slower_everywhere_is_withdrawn():
    result = time_check(_measured(5.0), "torque_limit", [5.6, 6.0, 6.5], runner=_runner, n_jobs=1)
    assert not result["agrees"]
    assert "faster than torque_limit makes them" in result["reason"]
    assert all(s > 0 for s in result["median_shift_s"].values())


@dataclass(frozen=True)
class FailsAboveRunner(TimedRunner):
    """As :class:`TimedRunner`, but fails above ``limit_deg``: few of the measured successes succeed again."""

    limit_deg: float = 20.0

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        result = super().__call__(ice, angle_deg, kp, ki, kd, seed)
        ok = result.success and angle_deg < self.limit_deg
        return TrialResult(ok, "none" if ok else "stalled", result.time_s, 1.0, 1.0 if ok else 0.4, 0.0)


def test_a_phi_with_too_few_pairs_cannot_decide_so_the_next_is_tried():
    asked = []

    def runner(effect, phi):
        asked.append(float(phi))
        return FailsAboveRunner(float(phi), limit_deg=3.0) if phi == 1.0 else TimedRunner(float(phi))

    result = time_check(_measured(5.0), "payload", [1.0, 5.0], runner=runner, n_jobs=1)
    assert asked == [1.0, 5.0] and result["n_pairs"]["1"] < MIN_PAIRS <= result["n_pairs"]["5"], result
    assert result["agrees"] and result["decided"]


def test_too_few_successes_say_nothing_and_times_are_needed():
    small = _measured(5.0, n=12)
    result = time_check(small, "payload", [9.0], runner=_runner, n_jobs=1)
    assert result["agrees"] and not result["decided"]
    assert has_times(small) and not has_times(small.drop(columns="time_s"))
    assert not has_times(small.assign(time_s=np.nan))
    with pytest.raises(ValueError, match="max_points"):
        time_check(small, "payload", [5.0], runner=_runner, max_points=0)


@dataclass(frozen=True)
class SlowRunner:
    """Succeeds everywhere, 60 s a trial plus noise: slower than any measured success."""

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        return TrialResult(True, "none", 60.0 + np.random.default_rng(seed).random(), 1.0, 1.0, 0.0)


def test_a_name_whose_times_disagree_everywhere_is_withdrawn_by_the_diagnosis():
    from attainment_lite.discrepancy import explain, load_emulators
    from attainment_lite.discrepancy.report import report_json, report_text
    from attainment_lite.runs.datasets import load_dataset

    measured = load_dataset("measured")   # a twin with an angle bias, named when the times are not checked
    emulators = load_emulators()
    unchecked = explain(measured, emulators, n_boot=200, seed=0, pairs=False, check_times=False)
    assert unchecked["verdict"] == "explained" and unchecked["time_check"] is None
    checked = explain(measured, emulators, n_boot=200, seed=0, pairs=False, time_runner=lambda e, v: SlowRunner(),
                      n_jobs=1)
    assert checked["verdict"] == "unexplained" and checked["named"] is None
    assert not checked["time_check"]["agrees"] and "faster than angle_bias makes them" in checked["reason"]
    assert "the name is withdrawn" in report_text(checked)
    assert '"time_check"' in report_json(checked)
