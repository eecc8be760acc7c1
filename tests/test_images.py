"""Tests of the on-board image generator: determinism, factors, augmentation, ice signal, cache."""

import numpy as np
import pandas as pd
import pytest

from attainment_lite.features import images as images_module
from attainment_lite.features.images import (FACTOR_COLUMNS, draw_factors, load_or_make_images, make_images,
    render_factors, white_pixel_count)


def test_images_are_deterministic_for_a_seed_and_differ_between_seeds():
    a, fa = make_images(6, seed=3)
    b, fb = make_images(6, seed=3)
    c, fc = make_images(6, seed=4)
    assert a.shape == (6, 64, 64, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    pd.testing.assert_frame_equal(fa, fb)
    assert not np.array_equal(a, c)
    assert list(fa.columns) == list(FACTOR_COLUMNS)


def test_factors_lie_in_their_stated_ranges():
    f = draw_factors(2000, seed=0)
    assert set(f["ice"].unique()) == {0, 1}
    assert 0.45 < f["ice"].mean() < 0.55  # 50/50: ±0.05 is > 4 binomial sd at n = 2000
    assert f["angle_deg"].between(0, 30).all()
    assert f["lateral_m"].abs().max() <= 0.1 and f["heading_deg"].abs().max() <= 3.0
    assert f["brightness"].between(0.8, 1.2).all()
    clean = draw_factors(50, seed=0, augment=False)
    assert (clean[["lateral_m", "heading_deg"]] == 0).all().all() and (clean["brightness"] == 1).all()


def test_first_images_do_not_depend_on_n():
    a, fa = make_images(3, seed=5, augment=False)
    b, fb = make_images(5, seed=5, augment=False)
    pd.testing.assert_frame_equal(fa, fb.iloc[:3])
    np.testing.assert_array_equal(a, b[:3])


def test_ice_shows_more_white_pixels_at_every_angle():
    # paired renders, same pose, ice off/on: the white sheet adds bright grey pixels
    angles = np.linspace(2, 28, 6)
    f = pd.DataFrame({"ice": np.repeat([0, 1], len(angles)), "angle_deg": np.tile(angles, 2),
                      "lateral_m": 0.0, "heading_deg": 0.0, "brightness": 1.0})
    w = white_pixel_count(render_factors(f))
    assert (w[len(angles):] > w[:len(angles)]).all(), w


def test_parallel_rendering_gives_the_same_images():
    f = draw_factors(8, seed=1)
    np.testing.assert_array_equal(render_factors(f, n_jobs=1), render_factors(f, n_jobs=2))


def test_augmentation_changes_pixels_but_not_factors():
    clean, fc = make_images(4, seed=2, augment=False)
    aug, fa = make_images(4, seed=2, augment=True)
    pd.testing.assert_series_equal(fc["ice"], fa["ice"])
    pd.testing.assert_series_equal(fc["angle_deg"], fa["angle_deg"])
    assert not np.array_equal(clean, aug)


def test_cache_round_trips_and_is_reused(tmp_path, monkeypatch):
    a, fa = load_or_make_images(4, seed=7, cache_dir=tmp_path)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and not list(tmp_path.glob(".tmp-*"))

    def no_rendering(*args, **kwargs):
        raise AssertionError("the cached images were rendered again")

    monkeypatch.setattr(images_module, "make_images", no_rendering)
    b, fb = load_or_make_images(4, seed=7, cache_dir=tmp_path)
    np.testing.assert_array_equal(a, b)
    pd.testing.assert_frame_equal(fa, fb)


def test_a_broken_cache_file_is_regenerated(tmp_path):
    a, _ = load_or_make_images(4, seed=7, cache_dir=tmp_path)
    (path,) = tmp_path.glob("*.npz")
    path.write_bytes(b"not an npz file")
    b, _ = load_or_make_images(4, seed=7, cache_dir=tmp_path)
    np.testing.assert_array_equal(a, b)


def test_bad_sizes_raise_naming_the_argument():
    with pytest.raises(ValueError, match="n must"):
        make_images(0, seed=0)
    with pytest.raises(ValueError, match="size"):
        make_images(2, seed=0, size=4)
