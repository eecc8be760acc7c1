"""On-board camera images of the ramp, with their generating factors, for the Beta-VAE.

Each image is the Husky's front camera at the foot of the ramp (see
:func:`attainment_lite.sim.world.onboard_camera_pose`), rendered 64 × 64 by PyBullet's
software renderer.  The factors are drawn from a seeded generator: ice 50/50, angle
uniform in [0, 30]°, and a small jitter of the camera pose (lateral ±0.1 m, heading
±3°) as the robot is never placed twice at exactly the same spot.  The paper's
augmentation is applied on top: a brightness scaling and Gaussian pixel noise.
Images are deterministic for a seed and regenerable, so they are cached, not committed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import atomic_write
from ..paths import CACHE_DIR
from ..sim.world import WorldConfig, onboard_camera_pose, render
from ..validation import check_positive_int

__all__ = ["FACTOR_COLUMNS", "draw_factors", "render_factors", "augment_images", "make_images",
           "images_for_features", "load_or_make_images", "white_pixel_count"]

#: Columns of the factor table returned with the images, in this order.
FACTOR_COLUMNS = ("ice", "angle_deg", "lateral_m", "heading_deg", "brightness")

# Augmentation sizes: ±20 % brightness spans a cloudy to a bright lab; a pixel noise
# of 4 grey levels (of 255) is a cheap webcam's sensor noise at indoor light.
_BRIGHTNESS_RANGE = (0.8, 1.2)
_NOISE_SD = 4.0
_LATERAL_M = 0.1
_HEADING_DEG = 3.0


def draw_factors(n: int, seed: int, *, augment: bool = True) -> pd.DataFrame:
    """Draw ``n`` rows of generating factors from a generator seeded with ``seed``.

    With ``augment=False`` the pose jitter is zero and the brightness 1, so the
    images differ only in ice and angle.
    """
    n = check_positive_int(n, "n", why="number of images")
    # one row of uniforms per image (row-major), so the first k rows do not depend on n
    u = np.random.default_rng(seed).random((n, 5))
    ice = (u[:, 0] < 0.5).astype(np.int64)
    angle = 30.0 * u[:, 1]
    lateral = _LATERAL_M * (2.0 * u[:, 2] - 1.0)
    heading = _HEADING_DEG * (2.0 * u[:, 3] - 1.0)
    lo, hi = _BRIGHTNESS_RANGE
    brightness = lo + (hi - lo) * u[:, 4]
    if not augment:
        lateral[:] = 0.0
        heading[:] = 0.0
        brightness[:] = 1.0
    return pd.DataFrame({"ice": ice, "angle_deg": angle, "lateral_m": lateral,
                         "heading_deg": heading, "brightness": brightness}, columns=list(FACTOR_COLUMNS))


def _render_rows(args) -> np.ndarray:
    rows, size = args

    config = WorldConfig()
    out = np.empty((len(rows), size, size, 3), dtype=np.uint8)
    for k, (ice, angle, lateral, heading) in enumerate(rows):
        pose = onboard_camera_pose(angle, config, lateral_m=lateral, heading_deg=heading)
        out[k] = render(angle, int(ice), config, view="onboard", width=size, height=size, camera=pose)
    return out


def render_factors(factors: pd.DataFrame, *, size: int = 64, n_jobs: int = 1) -> np.ndarray:
    """Render the clean (unaugmented) on-board image of every row of ``factors``.

    ``n_jobs`` worker processes share the rows in contiguous chunks; the result does
    not depend on ``n_jobs`` since rendering is deterministic.
    """
    check_positive_int(n_jobs, "n_jobs")
    rows = list(zip(factors["ice"].astype(int), factors["angle_deg"].astype(float),
                    factors["lateral_m"].astype(float), factors["heading_deg"].astype(float)))
    if n_jobs == 1 or len(rows) < 2 * n_jobs:
        return _render_rows((rows, size))
    import multiprocessing as mp

    chunks = [c.tolist() for c in np.array_split(np.arange(len(rows)), 8 * n_jobs) if len(c)]
    with mp.get_context("fork" if os.name == "posix" else "spawn").Pool(n_jobs) as pool:
        parts = pool.map(_render_rows, [([rows[i] for i in c], size) for c in chunks])
    return np.concatenate(parts)


def augment_images(images: np.ndarray, brightness, seed: int, *, noise_sd: float = _NOISE_SD) -> np.ndarray:
    """Scale each image's brightness and add Gaussian pixel noise (seeded), as uint8."""
    x = images.astype(np.float32) * np.asarray(brightness, dtype=np.float32)[:, None, None, None]
    if noise_sd > 0:
        x += np.random.default_rng(seed).normal(0.0, noise_sd, size=x.shape).astype(np.float32)
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def make_images(n: int, seed: int, *, size: int = 64, augment: bool = True,
                n_jobs: int = 1) -> tuple[np.ndarray, pd.DataFrame]:
    """On-board images and their factors, deterministic for ``seed``.

    Parameters
    ----------
    n : int
        Number of images.
    seed : int
        Seeds the factors and the pixel noise.
    size : int, default 64
        Side of the square image in pixels (the VAE expects 64).
    augment : bool, default True
        Pose jitter, brightness scaling and pixel noise; ``False`` gives clean images
        at the nominal pose.
    n_jobs : int, default 1
        Rendering processes.

    Returns
    -------
    images : numpy.ndarray
        Shape (n, size, size, 3), uint8.
    factors : pandas.DataFrame
        Columns :data:`FACTOR_COLUMNS`; ``ice`` is 0/1.
    """
    factors = draw_factors(n, seed, augment=augment)
    return _render_and_augment(factors, seed, size=size, augment=augment, n_jobs=n_jobs), factors


def _render_and_augment(factors: pd.DataFrame, seed: int, *, size, augment: bool, n_jobs: int) -> np.ndarray:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 8 <= size <= 512:
        raise ValueError(f"size must be an integer in [8, 512]; got {size!r}")
    images = render_factors(factors, size=int(size), n_jobs=n_jobs)
    if augment:
        # a second stream for the noise, drawn row-major: the first k images do not depend on n
        images = augment_images(images, factors["brightness"].to_numpy(), seed=np.random.SeedSequence(
            [int(seed), 1]).generate_state(1)[0])
    return images


def images_for_features(features: pd.DataFrame, seed: int, *, size: int = 64, augment: bool = True,
                        n_jobs: int = 1) -> tuple[np.ndarray, pd.DataFrame]:
    """On-board images of given (ice, angle_deg) pairs, e.g. the rows of a trials table.

    The ramp in image i has ``features``' ice and angle of row i; pose jitter,
    brightness and pixel noise are drawn as in :func:`make_images` from ``seed``.
    This is how a trial is *seen*: the chapter on features encodes these images to
    fit a region on learned features instead of the simulator's true ones.

    Returns
    -------
    images : numpy.ndarray
        Shape (len(features), size, size, 3), uint8.
    factors : pandas.DataFrame
        Columns :data:`FACTOR_COLUMNS`, one row per image, index of ``features``.
    """
    if not isinstance(features, pd.DataFrame):
        raise ValueError(f"features must be a DataFrame with columns ice, angle_deg; got {type(features).__name__}")
    missing = [c for c in ("ice", "angle_deg") if c not in features.columns]
    if missing:
        raise ValueError(f"features lacks column(s) {missing}; images need ice (0/1) and angle_deg (0-30)")
    ice = features["ice"].to_numpy()
    angle = features["angle_deg"].to_numpy(dtype=float)
    if not np.isin(ice, (0, 1)).all():
        raise ValueError("features column 'ice' must be 0 or 1 in every row")
    if not (np.isfinite(angle).all() and (angle >= 0).all() and (angle <= 30).all()):
        raise ValueError("features column 'angle_deg' must lie in [0, 30] degrees in every row")
    factors = draw_factors(len(features), seed, augment=augment)
    factors["ice"] = ice.astype(np.int64)
    factors["angle_deg"] = angle
    images = _render_and_augment(factors, seed, size=size, augment=augment, n_jobs=n_jobs)
    factors.index = features.index
    return images, factors


def load_or_make_images(n: int, seed: int, cache_dir: str | os.PathLike = CACHE_DIR, *,
                        size: int = 64, augment: bool = True,
                        n_jobs: int = 1) -> tuple[np.ndarray, pd.DataFrame]:
    """:func:`make_images`, cached as ``.npz`` in ``cache_dir`` (regenerable, git-ignored)."""
    n = check_positive_int(n, "n", why="number of images")
    path = Path(cache_dir) / f"images_n{n}_seed{seed}_s{size}_aug{int(bool(augment))}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as f:
                images = f["images"]
                factors = pd.DataFrame({c: f[c] for c in FACTOR_COLUMNS}, columns=list(FACTOR_COLUMNS))
            if images.shape == (n, size, size, 3) and len(factors) == n:
                return images, factors
        except (OSError, KeyError, ValueError):
            pass  # a broken cache file is regenerated below
    images, factors = make_images(n, seed, size=size, augment=augment, n_jobs=n_jobs)
    with atomic_write(path, "wb") as fh:
        np.savez_compressed(fh, images=images, **{c: factors[c].to_numpy() for c in FACTOR_COLUMNS})
    return images, factors


def white_pixel_count(images: np.ndarray, *, min_level: int = 170, max_spread: int = 40) -> np.ndarray:
    """Per image, pixels that are bright and nearly grey (the ice sheet, and the sky)."""
    x = np.asarray(images).astype(np.int16)
    bright = x.min(axis=-1) >= min_level
    grey = (x.max(axis=-1) - x.min(axis=-1)) <= max_spread
    return (bright & grey).reshape(len(x), -1).sum(axis=1)
