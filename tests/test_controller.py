"""Unit tests of the normalised wheel-speed PID."""

import math

import numpy as np
import pytest

from attainment_lite.sim.controller import PIDGains, WheelSpeedPID

W_MAX = 6.0
TAU = 80.0
DT = 1.0 / 48


def make(kp, ki=0.0, kd=0.0, **kw):
    return WheelSpeedPID(PIDGains(kp, ki, kd), W_MAX, TAU, DT, **kw)


def test_pure_proportional_torque_is_kp_times_normalised_error():
    pid = make(0.5)
    omega = np.array([1.2, 2.4, 1.2, 2.4])  # FL, FR, RL, RR: left side 1.2, right 2.4 rad/s
    expected = 0.5 * (0.4 - omega / W_MAX) * TAU
    np.testing.assert_allclose(pid.update(omega), expected, atol=1e-9)


def test_one_loop_per_side_on_the_mean_of_its_wheels():
    pid = make(0.5)
    assert pid.n_loops == 2
    omega = np.array([0.0, 1.2, 2.4, 3.6])  # left wheels 0 and 2.4 -> 1.2; right 1.2 and 3.6 -> 2.4
    left = 0.5 * (0.4 - 1.2 / W_MAX) * TAU
    right = 0.5 * (0.4 - 2.4 / W_MAX) * TAU
    np.testing.assert_allclose(pid.update(omega), [left, right, left, right], atol=1e-9)
    np.testing.assert_allclose(pid.side_speeds(omega), [1.2, 2.4])


def test_per_wheel_loops_when_sides_are_not_coupled():
    pid = make(0.5, coupled_sides=False)
    assert pid.n_loops == 4
    omega = np.array([0.0, 1.2, 2.4, 3.6])
    np.testing.assert_allclose(pid.update(omega), 0.5 * (0.4 - omega / W_MAX) * TAU, atol=1e-9)


def test_coupled_sides_need_four_wheels():
    with pytest.raises(ValueError, match="n_wheels"):
        make(0.5, n_wheels=2)
    assert make(0.5, n_wheels=2, coupled_sides=False).update(np.zeros(2)).shape == (2,)


def test_torque_is_clipped_at_the_torque_limit_both_ways():
    pid = make(50.0)  # left side stopped, right side far over speed
    np.testing.assert_allclose(pid.update(np.array([0.0, 30.0, 0.0, 30.0])), [TAU, -TAU, TAU, -TAU])


def test_anti_windup_freezes_integral_while_saturated():
    pid = make(2.0, ki=5.0)
    stalled = np.zeros(4)  # wheel held: error stays 0.4, command saturates at once
    for _ in range(5):
        pid.update(stalled)
    frozen = pid.integral.copy()
    for _ in range(200):
        pid.update(stalled)
    np.testing.assert_allclose(pid.integral, frozen)
    # the integral holds the command at (not beyond) the limit: 2*0.4 + 5*I <= 1
    assert np.all(5.0 * pid.integral <= 1.0 - 2.0 * 0.4 + 1e-12)
    assert np.all(pid.command > 0.9)


def test_anti_windup_lets_output_leave_saturation_as_soon_as_error_reverses():
    pid = make(2.0, ki=5.0)
    for _ in range(200):
        pid.update(np.zeros(4))
    # overspeed: without anti-windup the wound-up integral would keep full torque on
    torque = pid.update(np.full(4, 0.5 * W_MAX))
    assert np.all(torque < 0)


def test_integral_accumulates_error_times_dt_when_unsaturated():
    pid = make(0.0, ki=0.1)
    omega = np.full(4, 1.2)  # error 0.2
    for _ in range(10):
        torque = pid.update(omega)
    np.testing.assert_allclose(pid.integral, 10 * 0.2 * DT)
    np.testing.assert_allclose(torque, 0.1 * 10 * 0.2 * DT * TAU)


def test_derivative_acts_on_measurement_and_is_low_pass_filtered():
    pid = make(0.0, kd=0.01, derivative_cutoff_hz=5.0)
    assert np.all(pid.update(np.zeros(4)) == 0)  # no history, no derivative kick
    torque = pid.update(np.full(4, 0.6))  # speed rises 0.1 w_max in one step
    raw = 0.01 * (-(0.1) / DT) * TAU
    assert np.all(torque < 0)  # rising speed: derivative opposes it
    assert np.all(np.abs(torque) < abs(raw))  # the filter attenuates a one-step jump


def test_side_loops_are_independent():
    pid = make(1.0, ki=0.5)
    a = pid.update(np.array([0.0, 2.4, 0.0, 2.4]))  # left side stopped, right side on set-point
    np.testing.assert_allclose(a[0], a[2])
    assert a[0] > 0
    np.testing.assert_allclose(a[[1, 3]], 0.0, atol=1e-9)
    np.testing.assert_allclose(pid.integral, [0.4 * DT, 0.0], atol=1e-12)


def test_reset_forgets_state():
    pid = make(0.5, ki=0.5, kd=0.01)
    first = pid.update(np.array([0.0, 1.0, 2.0, 3.0]))
    pid.update(np.array([1.0, 1.0, 1.0, 1.0]))
    pid.reset()
    np.testing.assert_allclose(pid.update(np.array([0.0, 1.0, 2.0, 3.0])), first)


def test_setpoint_ramps_at_the_acceleration_limit():
    rate = 16.0
    pid = make(1.0, setpoint_rate_rad_s2=rate)
    pid.update(np.zeros(4))
    assert math.isclose(pid.current_setpoint_rad_s, rate * DT)
    for _ in range(100):
        pid.update(np.zeros(4))
    assert math.isclose(pid.current_setpoint_rad_s, 0.4 * W_MAX)


@pytest.mark.parametrize("field,value", [("kp", -0.1), ("ki", float("nan")), ("kd", float("inf")), ("kp", "a")])
def test_bad_gains_raise_value_error_naming_the_gain(field, value):
    kwargs = {"kp": 0.5, "ki": 0.0, "kd": 0.0, field: value}
    with pytest.raises(ValueError, match=field):
        PIDGains(**kwargs)


def test_wrong_number_of_wheel_speeds_raises():
    with pytest.raises(ValueError, match="omega_rad_s"):
        make(0.5).update(np.zeros(3))


@pytest.mark.parametrize("name", ["max_wheel_speed_rad_s", "torque_limit_nm", "dt_s"])
def test_bad_controller_constants_raise_naming_them(name):
    kwargs = {"max_wheel_speed_rad_s": W_MAX, "torque_limit_nm": TAU, "dt_s": DT, name: 0.0}
    with pytest.raises(ValueError, match=name):
        WheelSpeedPID(PIDGains(0.5), **kwargs)
