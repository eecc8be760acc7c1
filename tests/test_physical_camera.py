"""The physical camera's optics and sensor: neutral is the identity, each effect does what it says, seeded."""

import numpy as np
import pytest

from attainment_lite.mapping.camera import PhysicalCamera, apply_sensor, camera_pose
from attainment_lite.sim.world import onboard_camera_pose


def _images(n=3, size=16, seed=0):
    return np.random.default_rng(seed).integers(40, 216, size=(n, size, size, 3)).astype(np.uint8)


def test_the_neutral_camera_changes_nothing_and_sits_where_the_simulated_one_does():
    images = _images()
    assert np.array_equal(apply_sensor(images, PhysicalCamera.neutral(), seed=0), images)
    ours, simulated = camera_pose(PhysicalCamera.neutral()), onboard_camera_pose(10.0)
    assert set(ours) == set(simulated) and ours["fov_deg"] == simulated["fov_deg"]
    for key in ("eye", "target", "up"):
        assert ours[key] == pytest.approx(simulated[key])


def test_the_default_physical_camera_is_seeded_and_differs_from_the_simulated_one():
    images = _images()
    cam = PhysicalCamera()
    a, b = apply_sensor(images, cam, seed=1), apply_sensor(images, cam, seed=1)
    assert np.array_equal(a, b) and not np.array_equal(a, apply_sensor(images, cam, seed=2))
    assert a.dtype == np.uint8 and a.shape == images.shape
    assert not np.array_equal(a, images)
    assert apply_sensor(images[0], cam, seed=1).shape == images[0].shape  # one image too
    pose = camera_pose(cam)
    assert pose["eye"][2] == cam.height_m and pose["fov_deg"] == cam.fov_deg


def _only(**kw):
    return PhysicalCamera(**{**PhysicalCamera.neutral().as_dict(), **kw})


def test_each_effect_on_its_own_does_what_it_stands_for():
    flat = np.full((1, 33, 33, 3), 128, np.uint8)
    # vignetting darkens the corners, not the centre
    v = apply_sensor(flat, _only(vignette=0.5), seed=0).astype(int)
    assert v[0, 16, 16, 0] == 128 and v[0, 0, 0, 0] < 128 * 0.6
    # a warm white balance raises red and lowers blue
    wb = apply_sensor(flat, _only(white_balance=(1.1, 1.0, 0.9)), seed=0)[0, 16, 16]
    assert wb[0] > 128 == wb[1] > wb[2]
    # gamma below 1 darkens the mid-tones
    assert apply_sensor(flat, _only(gamma=0.8), seed=0)[0, 16, 16, 1] < 128
    # blur smooths an edge; noise has the stated spread
    edge = np.zeros((1, 16, 16, 3), np.uint8)
    edge[:, :, 8:] = 200
    blurred = apply_sensor(edge, _only(blur_px=1.5), seed=0)
    assert 0 < blurred[0, 5, 7, 0] < 200 and 0 < blurred[0, 5, 8, 0] < 200
    noisy = apply_sensor(np.full((4, 32, 32, 3), 128, np.uint8), _only(noise_sd=6.0), seed=0).astype(float)
    assert noisy.std() == pytest.approx(6.0, rel=0.1)


@pytest.mark.parametrize("kw, message", [
    ({"fov_deg": 5.0}, "fov_deg"),
    ({"gamma": 0.0}, "gamma"),
    ({"white_balance": (1.0, 1.0)}, "white_balance"),
    ({"white_balance": (1.0, "1", 1.0)}, "green gain"),
    ({"noise_sd": -1.0}, "noise_sd"),
])
def test_bad_parameters_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        PhysicalCamera(**kw)


def test_images_of_the_wrong_kind_are_refused():
    with pytest.raises(ValueError, match="uint8 RGB"):
        apply_sensor(np.zeros((4, 4, 3), np.float32), PhysicalCamera(), seed=0)
