"""The replay on the nominal simulator: exact under H0, and it sees what the emulators cannot.

A stand-in simulator makes the outcomes: a trial succeeds with probability
``sigmoid((20 − angle) / 3)`` and fails by sliding back on ice and by stalling off it; a
success takes 5 s plus a tenth of a second a degree, times a seed's noise of about 2 %; a
"robot" is the same stand-in with one thing changed. A sharp stand-in (a boundary 0.3° wide)
is nearly fixed at a point, as the real simulator is; a robot whose boundary moves from run
to run (a friction varying per run) scatters about it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from attainment_lite.discrepancy.replay import odd_one_out, replay_test, time_resolution, time_statistic, with_replay
from attainment_lite.runs.designs import sobol_design
from attainment_lite.runs.sweep import run_sweep
from attainment_lite.space import AXES


@dataclass(frozen=True)
class StandIn:
    """Succeeds below about 20° (a shift moves it); fails by ``reason_ice`` on ice, ``reason_dry`` off it."""

    shift_deg: float = 0.0
    reason_ice: str = "slid_back"
    reason_dry: str = "stalled"
    shift_where_kp_below: float | None = None  # the shift only where Kp < this, its opposite elsewhere
    slower_on_ice: float = 0.0  # a success on ice takes this share longer (the successes unchanged)
    fixed_time_s: float | None = None  # every success takes exactly this long (a simulator's time step)
    scale_deg: float = 3.0  # the boundary's width
    jitter_deg: float = 0.0  # the boundary moves by a uniform draw of ± this in every run


    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        shift = self.shift_deg
        if self.shift_where_kp_below is not None and kp >= self.shift_where_kp_below:
            shift = -shift
        rng = np.random.default_rng(seed)
        if self.jitter_deg:
            shift += rng.uniform(-self.jitter_deg, self.jitter_deg)
        p = 1.0 / (1.0 + np.exp(-(20.0 + shift - angle_deg) / self.scale_deg))
        ok = bool(rng.random() < p)
        reason = "none" if ok else (self.reason_ice if ice else self.reason_dry)
        time_s = (5.0 + angle_deg / 10.0) * (1.0 + self.slower_on_ice * ice) * np.exp(0.02 * rng.normal())
        if self.fixed_time_s is not None:
            time_s = self.fixed_time_s
        return TrialResult(ok, reason, float(time_s), 1.0, 1.0 if ok else 0.4, 0.0)


def _measured(robot: StandIn, n: int, seed: int) -> pd.DataFrame:
    trials = run_sweep(sobol_design(n, seed=seed), runner=robot, n_jobs=1, progress=False)
    table = trials[[*AXES, "success", "failure_reason", "time_s"]].copy()
    table["failure_reason"] = table["failure_reason"].astype(str)
    return table


def test_a_robot_that_is_the_simulator_is_rejected_at_about_the_level():
    p = np.array([replay_test(_measured(StandIn(), 60, seed=s), runner=StandIn(), n_boot=200, seed=s,
                              n_jobs=1)["p_value"] for s in range(30)])
    # exact: P(p ≤ α) ≤ α for each leg; Bonferroni makes the pair conservative
    assert np.mean(p < 0.05) <= 0.1 and 0.35 <= np.mean(p) <= 0.9, np.round(p, 3)


def test_a_robot_that_fails_more_often_is_detected():
    result = replay_test(_measured(StandIn(shift_deg=-5.0), 150, seed=1), runner=StandIn(), n_boot=500, seed=0,
                         n_jobs=1)
    assert result["p_value"] < 0.01, result
    assert result["measured_counts"]["success"] < result["replayed_counts"]["success"]


def test_reasons_that_differ_are_seen_only_when_the_reasons_are_compared():
    robot = StandIn(reason_ice="slipped_off_side")  # fails as often, but slips off the side on ice
    with_reasons, success_only = [], []
    for s in range(8):
        measured = _measured(robot, 150, seed=s)
        with_reasons.append(replay_test(measured, runner=StandIn(), n_boot=500, seed=s, n_jobs=1))
        success_only.append(replay_test(measured, runner=StandIn(), n_boot=500, seed=s, n_jobs=1, use_reasons=False))
    assert all(r["reasons"] and r["p_value"] < 0.01 for r in with_reasons), [r["p_value"] for r in with_reasons]
    p = np.array([r["p_value"] for r in success_only])  # success alone: uniform-ish, as under H0
    assert not any(r["reasons"] for r in success_only) and np.mean(p) > 0.25 and np.sum(p < 0.05) <= 2, p


def test_a_robot_that_climbs_slower_on_ice_is_seen_by_the_times_alone():
    robot = StandIn(slower_on_ice=0.02)  # as often successful; on ice about one seed's noise slower
    with_times, without = [], []
    for s in range(6):
        measured = _measured(robot, 150, seed=s)
        with_times.append(replay_test(measured, runner=StandIn(), n_boot=500, seed=s, n_jobs=1))
        without.append(replay_test(measured, runner=StandIn(), n_boot=500, seed=s, n_jobs=1, use_times=False))
    assert all(r["times"] and r["times_p"] < 0.01 and r["p_value"] < 0.05 for r in with_times), with_times
    assert all(r["n_time_pairs"] > 20 for r in with_times)
    p = np.array([r["p_value"] for r in without])
    assert not any(r["times"] or r["times_p"] is not None for r in without) and np.mean(p) > 0.25, p


def test_a_robot_whose_outcomes_scatter_more_is_seen_by_the_scatter_leg():
    sharp = StandIn(scale_deg=0.3)  # the simulator: nearly fixed at a point
    robot = StandIn(scale_deg=0.3, jitter_deg=4.0)  # the same boundary on average, moved in every run
    kwargs = dict(runner=sharp, n_boot=500, n_jobs=1, use_times=False)
    with_scatter, without = [], []
    for s in range(6):
        measured = _measured(robot, 200, seed=s)
        with_scatter.append(replay_test(measured, seed=s, **kwargs))
        without.append(replay_test(measured, seed=s, scatter=False, **kwargs))
    assert all(r["scatter_p"] < 0.02 and r["scatter_p"] < min(r["pooled_p"], r["cells_p"]) and r["p_value"] < 0.05
               for r in with_scatter), with_scatter
    assert all(r["odd_counts"]["measured"] > r["odd_counts"]["replay"] + r["odd_counts"]["second_replay"]
               for r in with_scatter), [r["odd_counts"] for r in with_scatter]
    # one replay: the rates agree, the cells see some (p 0.02–0.54 here); the second replay sees it better
    assert not any(r["scatter_p"] is not None or r["odd_counts"] is not None for r in without)
    assert all(a["p_value"] < b["p_value"] for a, b in zip(with_scatter, without)), \
        [(a["p_value"], b["p_value"]) for a, b in zip(with_scatter, without)]
    nominal = [replay_test(_measured(sharp, 200, seed=10 + s), seed=s, **kwargs)["scatter_p"] for s in range(6)]
    assert sum(p < 0.05 for p in nominal) <= 1, nominal


def test_the_odd_one_out_is_the_draw_that_differs_from_two_that_agree():
    codes = np.array([[-1, 0, 0], [0, -1, 0], [-1, -1, -1], [0, 1, 2], [3, 3, 1]])
    assert odd_one_out(codes).tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 0], [0, 0, 1]]
    with pytest.raises(ValueError, match="codes.*points, 3"):
        odd_one_out(np.zeros((4, 2)))


def test_the_times_statistic_ranks_within_ice_and_dry_and_drops_ties():
    d = np.array([0.0, 0.3, -0.1, 0.2, 0.0, 0.5, 0.4])
    on_ice = np.array([False, False, False, False, True, True, True])
    statistic, signs, keep = time_statistic(d, on_ice)
    assert keep.tolist() == [False, True, True, True, False, True, True]
    # dry: ranks 3, 1, 2 with signs +, −, + -> sum 4 over Σ R² = 14; ice: ranks 2, 1, both + -> 3 over 5
    assert statistic(signs) == pytest.approx(4 ** 2 / 14 + 3 ** 2 / 5)
    assert statistic(np.ones(5)) == pytest.approx(6 ** 2 / 14 + 3 ** 2 / 5)  # the largest any signs give
    assert time_statistic(np.zeros(4), np.array([True, False, True, False])) is None


def test_a_log_that_rounds_its_times_is_compared_at_its_own_resolution():
    robot = StandIn(fixed_time_s=191 / 24)  # 7.958333… s, as the simulator's time step writes it
    measured = _measured(robot, 120, seed=2)
    written = measured.assign(time_s=measured["time_s"].round(2))  # the lab's log: 7.96 s
    result = replay_test(written, runner=robot, n_boot=500, seed=0, n_jobs=1)
    assert result["time_resolution_s"] == pytest.approx(0.01)
    assert result["n_time_pairs"] == 0 and result["times_p"] == 1.0, result
    assert time_resolution([7.958333333, 7.0]) is None and time_resolution([7.5, 8.0, 12.25]) == pytest.approx(0.01)
    assert time_resolution([7.0, 12.0]) == 1.0


def test_a_change_that_cancels_over_x_is_seen_by_the_cells():
    # easier at low Kp, harder at high Kp: about as many successes in all, different ones per cell
    robot = StandIn(shift_deg=6.0, shift_where_kp_below=1.0)
    result = replay_test(_measured(robot, 200, seed=3), runner=StandIn(), n_boot=500, seed=0, n_jobs=1,
                         use_reasons=False)
    assert result["cells_p"] < 0.01 and result["cells_p"] < result["pooled_p"], result


def test_many_trials_are_replayed_on_a_subset_and_the_legs_combine_by_bonferroni():
    result = replay_test(_measured(StandIn(), 80, seed=4), runner=StandIn(), n_boot=100, seed=0, n_jobs=1,
                         max_points=50)
    assert result["n_points"] == 50 and sum(result["replayed_counts"].values()) == 50
    detection = {"deviance_p": 0.2, "catalogue_lr_p": 0.5, "p_value": 0.4}
    assert with_replay(detection, {"p_value": 0.01})["p_value"] == pytest.approx(0.03)
    assert with_replay(detection, None)["p_value"] == pytest.approx(0.6) and with_replay(detection, None)["replay"] is None
    with pytest.raises(ValueError, match="max_points"):
        replay_test(_measured(StandIn(), 20, seed=4), runner=StandIn(), max_points=0)
    with pytest.raises(ValueError, match="n_boot"):
        replay_test(_measured(StandIn(), 20, seed=4), runner=StandIn(), n_boot=10)
    with pytest.raises(ValueError, match="use_times.*time_s"):
        replay_test(_measured(StandIn(), 20, seed=4).drop(columns="time_s"), runner=StandIn(), use_times=True)


def test_a_name_is_confirmed_by_replaying_it_and_withdrawn_when_no_phi_replays_the_outcomes():
    from attainment_lite.discrepancy.replay import confirm_by_replay

    measured = _measured(StandIn(shift_deg=-5.0), 150, seed=5)
    make = lambda effect, phi: StandIn(shift_deg=float(phi))  # noqa: E731  (the "effect" shifts the boundary)
    right = confirm_by_replay(measured, "angle_bias", [-6.0, -5.0, -4.0], runner=make, n_boot=500, n_jobs=1)
    assert right["agrees"] and len(right["p_values"]) <= 3 and "replays the measured outcomes (" in right["reason"]
    wrong = confirm_by_replay(measured, "angle_bias", [2.0, 3.0, 4.0], runner=make, n_boot=500, n_jobs=1)
    assert not wrong["agrees"] and len(wrong["p_values"]) == 3 and max(wrong["p_values"].values()) < 0.05
    assert "differently at every φ" in wrong["reason"]


def test_a_names_replay_tries_phi_hat_first_then_its_interval_nearest_first():
    from types import SimpleNamespace

    from attainment_lite.discrepancy.explain import _interval_phis

    phis = _interval_phis(SimpleNamespace(phi=50.0, check_low=41.2, check_high=62.3))
    assert phis == pytest.approx([50.0, 51.75, 46.475, 57.025, 41.2, 62.3])  # the lab's torque limit: truth 57.9
    assert _interval_phis(SimpleNamespace(phi=2.0, check_low=2.0, check_high=2.0)) == [2.0]
    assert _interval_phis(SimpleNamespace(phi=1.0, check_low=1.0, check_high=3.0), k=3) == [1.0, 2.0, 3.0]


@dataclass(frozen=True)
class _Lookup:
    """A "simulator" that gives, at each measured point, the outcome a table holds there."""

    table: pd.DataFrame

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record=False):
        from attainment_lite.sim.trial import TrialResult

        key = np.isclose(self.table["angle_deg"], angle_deg) & np.isclose(self.table["kp"], kp) \
            & np.isclose(self.table["ki"], ki) & np.isclose(self.table["kd"], kd) & (self.table["ice"] == ice)
        row = self.table[key].iloc[0]
        return TrialResult(bool(row["success"]), str(row["failure_reason"]), 5.0, 1.0, 1.0, 0.0)


def test_a_name_the_reason_model_refutes_is_decided_by_replaying_it():
    """The reasons' check reads the reason model (an emulator); the replay of the name decides.

    The committed payload = 40 run with its failures' reasons swapped (slid back ↔ stalled)
    fits ``torque_limit`` best on success, and the reason model refutes it. A stand-in
    simulator that replays the swapped outcomes lets the name stand; one that replays the
    run's own reasons withdraws it, and says so.
    """
    from attainment_lite.discrepancy import explain, load_emulators
    from attainment_lite.discrepancy.reasons import load_reason_model
    from attainment_lite.runs.datasets import load_dataset

    runs = load_dataset("emulators")
    run = runs[(runs["effect"] == "payload") & (runs["effect_value"] == 40.0)].head(200)
    truth = run[[*AXES, "success", "failure_reason"]].astype({"failure_reason": str}).reset_index(drop=True)
    swap = {"slid_back": "stalled", "stalled": "slid_back"}
    measured = truth.assign(failure_reason=truth["failure_reason"].map(lambda r: swap.get(r, r)))
    emulators, reasons = load_emulators(), load_reason_model()
    kwargs = dict(n_boot=300, reasons=reasons, pairs=False, n_jobs=1)
    refuted = explain(measured, emulators, replay=False, **kwargs)
    assert refuted["verdict"] == "unexplained" and "reasons disagree" in refuted["reason"]
    assert refuted["replay_check"] is None  # without the replay, the reason model decides

    same = _Lookup(measured)
    stands = explain(measured, emulators, replay=True, replay_runner=same, time_runner=lambda e, phi: same, **kwargs)
    assert stands["named"] == refuted["candidates"][0]["effect"] and stands["replay_check"]["agrees"]
    assert "the simulator, not its reason model, decides" in stands["reason"]

    own = _Lookup(truth)
    withdrawn = explain(measured, emulators, replay=True, replay_runner=same, time_runner=lambda e, phi: own, **kwargs)
    assert withdrawn["verdict"] == "unexplained" and not withdrawn["replay_check"]["agrees"]
    assert "reasons disagree" in withdrawn["reason"] and "differently at every φ" in withdrawn["reason"]
