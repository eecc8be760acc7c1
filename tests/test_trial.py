"""Tests of one trial: determinism, validation, outcomes, latency, paper cases."""

import numpy as np
import pytest

from attainment_lite import trials_table
from attainment_lite.sim.controller import PIDGains
from attainment_lite.sim.trial import (FAILURE_REASONS, TrialConfig, TrialResult, make_controller, run_trial,
    trial_step_rates)
from attainment_lite.sim.world import WorldConfig


def test_same_seed_gives_identical_result_and_trajectory():
    a = run_trial(1, 12.0, 0.7, 0.01, 0.002, seed=5, record=True)
    b = run_trial(1, 12.0, 0.7, 0.01, 0.002, seed=5, record=True)
    assert a == b
    assert a.trajectory.equals(b.trajectory)


def test_different_seeds_give_different_trajectories():
    a = run_trial(0, 8.0, 0.7, 0.0, 0.0, seed=1, record=True)
    b = run_trial(0, 8.0, 0.7, 0.0, 0.0, seed=2, record=True)
    assert not np.allclose(a.trajectory["lateral_m"].to_numpy()[:50], b.trajectory["lateral_m"].to_numpy()[:50])


@pytest.mark.parametrize("args,name", [
    ((1, 31.0, 0.5, 0.0, 0.0, 0), "angle_deg"),
    ((1, -1.0, 0.5, 0.0, 0.0, 0), "angle_deg"),
    ((1, float("nan"), 0.5, 0.0, 0.0, 0), "angle_deg"),
    ((2, 10.0, 0.5, 0.0, 0.0, 0), "ice"),
    ((0.5, 10.0, 0.5, 0.0, 0.0, 0), "ice"),
    ((1, 10.0, -0.5, 0.0, 0.0, 0), "kp"),
    ((1, 10.0, 0.5, -1e-3, 0.0, 0), "ki"),
    ((1, 10.0, 0.5, 0.0, float("nan"), 0), "kd"),
    ((1, 10.0, 0.5, 0.0, 0.0, -1), "seed"),
])
def test_bad_inputs_raise_value_error_naming_the_argument(args, name):
    with pytest.raises(ValueError, match=name):
        run_trial(*args)


@pytest.mark.parametrize("kwargs,name", [
    ({"control_hz": 50}, "control_hz"),
    ({"time_limit_s": 0.0}, "time_limit_s"),
    ({"control_latency_s": -0.01}, "control_latency_s"),
    ({"physics_hz": 240.5}, "physics_hz"),
])
def test_bad_trial_config_raises_naming_the_field(kwargs, name):
    with pytest.raises(ValueError, match=name):
        TrialConfig(**kwargs)


def test_failure_reason_is_none_exactly_when_success():
    for args in [(0, 5.0, 0.8, 0.0, 0.0), (0, 28.0, 0.8, 0.0, 0.0)]:
        r = run_trial(*args, seed=0)
        assert r.failure_reason in FAILURE_REASONS
        assert r.success == (r.failure_reason == "none")
    with pytest.raises(ValueError, match="failure_reason"):
        TrialResult(True, "stalled", 1.0, 1.0, 0.5, 0.0)


def test_gentle_ramp_with_mid_gains_reaches_the_top():
    r = run_trial(0, 5.0, 0.8, 0.0, 0.0, seed=0)
    assert r.success and r.progress_fraction == 1.0


def test_too_steep_ramp_without_ice_is_not_climbed():
    r = run_trial(0, 29.0, 0.8, 0.0, 0.0, seed=0)
    assert not r.success and r.failure_reason in {"slid_back", "stalled", "timeout"}


def test_to_dict_has_scalars_but_no_trajectory():
    d = run_trial(0, 5.0, 0.8, 0.0, 0.0, seed=0, record=True).to_dict()
    assert "trajectory" not in d
    assert set(d) == {"success", "failure_reason", "time_s", "progress_m", "progress_fraction", "lateral_m"}


def test_recorded_trajectory_has_the_documented_columns():
    traj = run_trial(0, 5.0, 0.8, 0.0, 0.0, seed=0, record=True).trajectory
    for col in ["time_s", "progress_m", "lateral_m", "speed_m_s", "yaw_deg", "roll_deg", "pitch_deg",
                "omega_fl_rad_s", "torque_rr_nm"]:
        assert col in traj.columns
    assert traj["time_s"].is_monotonic_increasing


def _replay_torques(traj, gains, delay_rows, world, config):
    """Torques the trial's PID gives when fed the recorded speeds delayed by ``delay_rows``."""
    omega = traj[["omega_fl_rad_s", "omega_fr_rad_s", "omega_rl_rad_s", "omega_rr_rad_s"]].to_numpy()
    pid = make_controller(gains, world, config)
    out = []
    for k in range(len(omega)):
        out.append(pid.update(omega[k - delay_rows] if k >= delay_rows else np.zeros(4)))
    return np.array(out)


@pytest.mark.parametrize("latency_rows", [0, 2])
def test_controller_sees_wheel_speeds_delayed_by_the_latency(latency_rows):
    tc = TrialConfig(time_limit_s=3.0, control_latency_s=latency_rows / 48)
    gains = PIDGains(0.7, 0.01, 0.002)
    r = run_trial(1, 10.0, gains.kp, gains.ki, gains.kd, seed=3, config=tc, record=True)
    torques = r.trajectory[["torque_fl_nm", "torque_fr_nm", "torque_rl_nm", "torque_rr_nm"]].to_numpy()
    np.testing.assert_allclose(torques, _replay_torques(r.trajectory, gains, latency_rows, WorldConfig(), tc),
                               atol=1e-9)


def test_zero_latency_is_exactly_the_undelayed_loop():
    a = run_trial(1, 10.0, 0.7, 0.0, 0.0, seed=3, config=TrialConfig(control_latency_s=0.0))
    b = run_trial(1, 10.0, 0.7, 0.0, 0.0, seed=3)
    assert a == b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_case_low_gain_on_ice_at_13_5_deg_cannot_climb(seed):
    r = run_trial(1, 13.5, 0.05, 1e-6, 0.0, seed=seed)
    assert r.failure_reason in {"stalled", "slid_back", "timeout"}


def test_paper_case_adaptive_fix_kp_0_5_on_ice_at_13_5_deg_climbs():
    # measured on 20 seeds: 20/20 climb; 4 seeds here, all must
    wins = [run_trial(1, 13.5, 0.5, 1e-5, 0.0, seed=s).success for s in range(4)]
    assert all(wins), wins


def test_paper_case_high_gain_on_ice_at_13_5_deg_is_worse_than_lowered_gain():
    # measured on 20 seeds: Kp = 0.8 climbs 20/20, Kp = 1.3 0/20 (its icy side's loop
    # limit-cycles, the plain side cannot carry the robot alone and it stalls)
    lowered = [run_trial(1, 13.5, 0.8, 1e-5, 0.0, seed=s) for s in range(4)]
    high = [run_trial(1, 13.5, 1.3, 1e-5, 0.0, seed=s) for s in range(4)]
    assert all(r.success for r in lowered), [r.failure_reason for r in lowered]
    assert sum(r.success for r in high) <= 1, [r.failure_reason for r in high]


def test_the_two_wheels_of_a_side_turn_at_the_same_speed_during_a_trial():
    # on ice, where the icy side slips and its speed swings most
    traj = run_trial(1, 13.5, 0.8, 1e-5, 0.0, seed=0, record=True).trajectory
    for front, rear in (("omega_fl_rad_s", "omega_rl_rad_s"), ("omega_fr_rad_s", "omega_rr_rad_s")):
        diff = np.abs(traj[front] - traj[rear]).to_numpy()
        assert diff.max() < 0.05 * traj[front].abs().max(), (front, diff.max())
    # yet the sides differ: the coupling is per side, not across the robot
    assert np.abs(traj["omega_fl_rad_s"] - traj["omega_fr_rad_s"]).max() > 0.1


def test_side_wheels_get_equal_torques():
    traj = run_trial(1, 13.5, 0.8, 1e-5, 0.0, seed=0, record=True).trajectory
    np.testing.assert_allclose(traj["torque_fl_nm"], traj["torque_rl_nm"])
    np.testing.assert_allclose(traj["torque_fr_nm"], traj["torque_rr_nm"])


def test_max_angle_deg_admits_steeper_physical_ramps_up_to_40():
    with pytest.raises(ValueError, match="angle_deg"):
        run_trial(0, 33.0, 0.8, 0.0, 0.0, seed=0)
    r = run_trial(0, 33.0, 0.8, 0.0, 0.0, seed=0, max_angle_deg=40.0)
    assert not r.success  # beyond the friction limit
    with pytest.raises(ValueError, match="angle_deg"):
        run_trial(0, 36.0, 0.8, 0.0, 0.0, seed=0, max_angle_deg=35.0)
    for bad in (45.0, 0.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="max_angle_deg"):
            run_trial(0, 10.0, 0.8, 0.0, 0.0, seed=0, max_angle_deg=bad)


def test_failure_reasons_come_from_the_trials_schema():
    assert FAILURE_REASONS is trials_table.FAILURE_REASONS


def test_step_rates_are_positive_and_loop_not_slower_than_half_raw():
    rates = trial_step_rates(seed=0, n_steps=480, repeats=5)
    assert rates["raw_steps_per_s"] > 0 and rates["loop_steps_per_s"] > 0
    # a bound for a gross slowdown only (a loop doing per-step work it should not): the 85 % target is
    # bench_sim's. It was 0.5 until a fresh-clone run beside two benchmarks on the 2 cores measured 0.494
    # (2026-12-24): a timed bound in a unit test must hold on a loaded machine, so it is 0.3 since.
    assert rates["loop_steps_per_s"] > 0.3 * rates["raw_steps_per_s"]


def _successes(ice, angles, kps, seed0):
    return [run_trial(ice, a, k, 1e-5, 0.0, seed=seed0 + i).success for i, (a, k) in enumerate(zip(angles, kps))]


def test_ice_lowers_success_at_15_to_20_deg_fisher_one_sided_at_1_percent():
    from scipy.stats import fisher_exact

    rng = np.random.default_rng(11)
    n = 16
    angles, kps = rng.uniform(15.0, 20.0, n), rng.uniform(0.4, 1.2, n)  # mid gains, the same points both ways
    ice, plain = _successes(1, angles, kps, 100), _successes(0, angles, kps, 100)
    p = fisher_exact([[sum(ice), n - sum(ice)], [sum(plain), n - sum(plain)]], alternative="less")[1]
    assert p < 0.01, (sum(ice), sum(plain), p)


def test_negative_control_ice_does_not_matter_on_a_nearly_flat_ramp():
    from scipy.stats import fisher_exact

    rng = np.random.default_rng(12)
    n = 16
    angles, kps = rng.uniform(0.0, 4.0, n), rng.uniform(0.4, 1.2, n)
    ice, plain = _successes(1, angles, kps, 200), _successes(0, angles, kps, 200)
    p = fisher_exact([[sum(ice), n - sum(ice)], [sum(plain), n - sum(plain)]], alternative="less")[1]
    assert p > 0.05, (sum(ice), sum(plain), p)
