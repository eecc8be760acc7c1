"""The physical image domain: neutral gives the simulated image, the twin's true angle is what the camera sees."""

import numpy as np
import pytest

from attainment_lite.sim.effects import Twin
from attainment_lite.mapping.camera import PhysicalCamera
from attainment_lite.mapping.domain import PhysicalScene, render_physical
from attainment_lite.sim.world import render


def test_the_neutral_scene_and_camera_give_back_the_simulated_image_exactly():
    for ice in (0, 1):
        simulated = render(13.5, ice, view="onboard", width=32, height=32)
        neutral = render_physical(13.5, ice, scene=PhysicalScene.neutral(), camera=PhysicalCamera.neutral(), size=32)
        assert np.array_equal(neutral, simulated)


def test_physical_images_are_seeded_and_differ_from_the_simulated_ones():
    a, b = render_physical(13.5, 1, seed=3, size=32), render_physical(13.5, 1, seed=3, size=32)
    assert np.array_equal(a, b) and a.shape == (32, 32, 3) and a.dtype == np.uint8
    assert not np.array_equal(a, render_physical(13.5, 1, seed=4, size=32))
    simulated = render(13.5, 1, view="onboard", width=32, height=32)
    assert np.abs(a.astype(int) - simulated).mean() > 10  # another light, surfaces, camera and sensor
    assert not np.array_equal(a, render_physical(13.5, 0, seed=3, size=32))  # the ice is seen


def test_a_biased_angle_shows_in_the_picture_as_the_true_angle():
    """The twin reports 13.5 deg on a ramp that is 17.5: the camera sees the 17.5-deg ramp."""
    biased = render_physical(13.5, 1, twin=Twin({"angle_bias": 4.0}), seed=0, size=32)
    assert np.array_equal(biased, render_physical(17.5, 1, seed=0, size=32))
    assert not np.array_equal(biased, render_physical(13.5, 1, seed=0, size=32))


def test_each_scene_part_changes_the_image_on_its_own():
    base = PhysicalScene.neutral().as_dict()
    neutral = render_physical(13.5, 1, scene=PhysicalScene.neutral(), camera=PhysicalCamera.neutral(), size=32)
    for change in ({"light_colour": (1.0, 0.8, 0.6)}, {"light_direction": (-0.5, 0.6, 1.0)},
                   {"ice_rgb": (0.85, 0.88, 0.92), "ice_speckle": 0.1}, {"plank_rgb": (0.6, 0.4, 0.25)}):
        image = render_physical(13.5, 1, scene=PhysicalScene(**{**base, **change}), camera=PhysicalCamera.neutral(),
                                size=32)
        assert not np.array_equal(image, neutral), change


@pytest.mark.parametrize("kw, message", [
    ({"light_direction": (0, 0, 0)}, "light_direction"),
    ({"light_colour": (1.0, 1.2, 1.0)}, "light_colour green"),
    ({"ice_rgb": (1.0, 1.0)}, "ice_rgb"),
    ({"shadows": 1}, "shadows"),
    ({"plank_grain": 0.9}, "plank_grain"),
])
def test_bad_scene_parameters_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        PhysicalScene(**kw)


def test_bad_render_inputs_are_refused():
    with pytest.raises(ValueError, match="ice must be 0 or 1"):
        render_physical(13.5, 0.5)
    with pytest.raises(ValueError, match="angle_deg"):
        render_physical(31.0, 1)
    with pytest.raises(ValueError, match="light takes"):
        render(10.0, 1, view="onboard", width=16, height=16, light={"colour": None, "glow": 1})
    with pytest.raises(ValueError, match="textures takes"):
        render(10.0, 1, view="onboard", width=16, height=16, textures={"floor": "x.png"})


def test_a_table_of_factors_gives_one_seeded_image_per_row_independent_of_its_length():
    from attainment_lite.features.images import draw_factors
    from attainment_lite.mapping.domain import physical_images

    factors = draw_factors(3, seed=5)
    images = physical_images(factors, seed=7, size=16)
    assert images.shape == (3, 16, 16, 3) and images.dtype == np.uint8
    assert np.array_equal(physical_images(factors.iloc[:2], seed=7, size=16), images[:2])
    row = factors.iloc[1]
    assert np.array_equal(images[1], render_physical(float(row.angle_deg), int(row.ice), seed=8, size=16,
                                                     lateral_m=float(row.lateral_m),
                                                     heading_deg=float(row.heading_deg)))
    with pytest.raises(ValueError, match="lateral_m"):
        physical_images(factors.drop(columns="lateral_m"))
