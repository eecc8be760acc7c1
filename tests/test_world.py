"""Tests of the PyBullet world: configuration, geometry, masses, rendering."""

import dataclasses

import numpy as np
import pybullet as p
import pytest

from attainment_lite.sim.world import (MAX_BUILD_ANGLE_DEG, WHEEL_NAMES, WorldConfig, build_world,
    check_angle_deg, onboard_camera_pose, render)


@pytest.fixture
def client():
    c = p.connect(p.DIRECT)
    yield c
    p.disconnect(c)


@pytest.mark.parametrize("field,value", [
    ("ramp_friction", -0.1), ("ice_friction", 0.0), ("torque_limit_nm", float("nan")),
    ("robot_mass_kg", 5.0), ("ice_side", "middle"), ("payload_kg", -1.0), ("friction_spread", 0.9),
])
def test_bad_world_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        WorldConfig(**{field: value})


def test_world_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        WorldConfig().ramp_friction = 0.1


def test_robot_starts_at_the_configured_progress_with_seeded_offset(client):
    cfg = WorldConfig()
    w = build_world(client, 20.0, True, cfg, np.random.default_rng(4))
    pos, _ = p.getBasePositionAndOrientation(w.robot_id, physicsClientId=client)
    x, y, z = w.to_ramp(pos)
    assert abs(x - cfg.start_progress_m) < 1e-6
    assert abs(y - w.start_lateral_m) < 1e-6 and w.start_lateral_m != 0.0
    assert abs(z) < 1e-6  # tyres touching the ramp: the robot is not dropped onto it
    np.testing.assert_allclose(w.to_ramp(w.from_ramp(1.3, -0.2, 0.1)), [1.3, -0.2, 0.1], atol=1e-12)


def test_ice_tile_is_slippery_only_with_ice(client):
    cfg = WorldConfig(friction_spread=0.0)
    w = build_world(client, 10.0, True, cfg, np.random.default_rng(0))
    mu_ice = p.getDynamicsInfo(w.ice_id, -1, physicsClientId=client)[1]
    assert mu_ice == pytest.approx(cfg.ice_friction)
    c2 = p.connect(p.DIRECT)
    try:
        w2 = build_world(c2, 10.0, False, cfg, np.random.default_rng(0))
        assert p.getDynamicsInfo(w2.ice_id, -1, physicsClientId=c2)[1] == pytest.approx(cfg.ramp_friction)
    finally:
        p.disconnect(c2)


def test_ice_covers_the_left_half_over_the_middle_stretch(client):
    cfg = WorldConfig()
    w = build_world(client, 15.0, True, cfg, np.random.default_rng(0))
    lo, hi = p.getAABB(w.ice_id, physicsClientId=client)
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    lateral = corners @ w.rotation[:, 1]
    assert lateral.min() == pytest.approx(0.0, abs=1e-6)
    assert lateral.max() == pytest.approx(cfg.ramp_width_m / 2, abs=1e-6)


def test_robot_mass_matches_config_and_payload_adds_mass(client):
    cfg = WorldConfig(payload_kg=10.0, payload_offset_m=(0.1, 0.0, 0.2))
    w = build_world(client, 5.0, False, cfg, np.random.default_rng(0))
    robot = sum(p.getDynamicsInfo(w.robot_id, j, physicsClientId=client)[0]
                for j in range(-1, p.getNumJoints(w.robot_id, physicsClientId=client)))
    assert robot == pytest.approx(cfg.robot_mass_kg, rel=1e-6)
    masses = [p.getDynamicsInfo(b, -1, physicsClientId=client)[0] for b in range(p.getNumBodies(physicsClientId=client))]
    assert any(m == pytest.approx(10.0) for m in masses)


def test_default_velocity_motors_are_off_so_unpowered_robot_rolls_back(client):
    w = build_world(client, 15.0, False, WorldConfig(), np.random.default_rng(0))
    x0 = w.to_ramp(p.getBasePositionAndOrientation(w.robot_id, physicsClientId=client)[0])[0]
    for _ in range(240):
        p.stepSimulation(physicsClientId=client)
    x1 = w.to_ramp(p.getBasePositionAndOrientation(w.robot_id, physicsClientId=client)[0])[0]
    assert x1 < x0 - 0.2


def test_render_returns_rgb_uint8_image_of_requested_size():
    img = render(10.0, True, view="overview", width=64, height=48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8


@pytest.mark.parametrize("angle_deg", [0.0, 10.0, 30.0])
def test_onboard_view_shows_the_white_ice_patch(angle_deg):
    with_ice = render(angle_deg, True, view="onboard", width=64, height=64).astype(int)
    without = render(angle_deg, False, view="onboard", width=64, height=64).astype(int)
    # pixels turned light grey-white (all channels brighter) by the ice sheet
    whiter = np.all(with_ice - without > 30, axis=-1) & np.all(with_ice > 150, axis=-1)
    assert whiter.sum() >= 200  # of 4096 pixels; ~240 at 0°, ~460 at 30°


def test_onboard_view_changes_with_ramp_angle():
    flat = render(2.0, False, view="onboard", width=64, height=64).astype(float)
    steep = render(28.0, False, view="onboard", width=64, height=64).astype(float)
    assert np.mean(np.abs(flat - steep)) > 5.0


def test_onboard_camera_pose_looks_up_the_ramp():
    pose = onboard_camera_pose(15.0)
    assert pose["target"][0] > pose["eye"][0]
    with pytest.raises(ValueError, match="angle_deg"):
        onboard_camera_pose(45.0)


def test_render_rejects_unknown_view():
    with pytest.raises(ValueError, match="view"):
        render(10.0, True, view="side")


def test_check_angle_deg_defaults_to_the_feature_range_and_allows_up_to_40():
    assert check_angle_deg(30.0) == 30.0
    with pytest.raises(ValueError, match="angle_deg"):
        check_angle_deg(31.0)
    assert check_angle_deg(35.0, max_deg=40.0) == 35.0
    with pytest.raises(ValueError, match="angle_deg"):
        check_angle_deg(41.0, max_deg=40.0)
    with pytest.raises(ValueError, match="max_deg"):
        check_angle_deg(35.0, max_deg=45.0)  # no bound above 40 is accepted
    assert MAX_BUILD_ANGLE_DEG == 40.0


def test_world_can_be_built_beyond_the_feature_range_but_not_beyond_40(client):
    w = build_world(client, 34.0, False, WorldConfig(), np.random.default_rng(0))
    assert w.angle_deg == 34.0
    with pytest.raises(ValueError, match="angle_deg"):
        build_world(client, 40.5, False, WorldConfig(), np.random.default_rng(0))


def _wheel_speeds(client, w):
    return np.array([st[1] for st in p.getJointStates(w.robot_id, w.wheel_joints, physicsClientId=client)])


def test_each_sides_wheels_are_coupled_to_one_speed(client):
    """Torque on the front-left wheel alone turns the rear-left wheel with it, forward."""
    w = build_world(client, 0.0, False, WorldConfig(), np.random.default_rng(0))
    assert len(w.gear_ids) == 2
    fl = WHEEL_NAMES.index("front_left_wheel")
    torques = [0.0] * 4
    torques[fl] = 15.0
    for _ in range(120):
        p.setJointMotorControlArray(w.robot_id, w.wheel_joints, p.TORQUE_CONTROL, forces=torques,
                                    physicsClientId=client)
        p.stepSimulation(physicsClientId=client)
    omega = _wheel_speeds(client, w)
    fl_, fr_, rl_, rr_ = omega
    assert fl_ > 0.5  # the driven side rolls forward ...
    assert rl_ == pytest.approx(fl_, rel=0.02)  # ... its rear wheel at the same speed
    assert fr_ == pytest.approx(rr_, rel=0.02, abs=0.05)  # the other side's wheels also agree


def test_unpowered_coupled_robot_still_rolls_freely(client):
    """The coupling holds the wheels of a side together, not fixed: no brake."""
    w = build_world(client, 15.0, False, WorldConfig(), np.random.default_rng(0))
    for _ in range(120):
        p.stepSimulation(physicsClientId=client)
    omega = _wheel_speeds(client, w)
    assert np.all(omega < -0.5)  # rolling backwards down the slope


def test_importing_pybullet_through_the_package_prints_no_build_banner():
    """The banner landed in every executed notebook; nothing else pybullet prints is dropped."""
    import subprocess
    import sys

    from attainment_lite.sim.world import PYBULLET_BANNER, without_banner

    code = "from attainment_lite.sim.trial import run_trial; run_trial(0, 5.0, 0.5, 1e-5, 0.0, 0)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert PYBULLET_BANNER not in out.stderr + out.stdout
    text = f"{PYBULLET_BANNER}: Jan 29 2025\nwarning: something real\n"
    assert without_banner(text) == "warning: something real\n"
