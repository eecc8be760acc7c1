"""The physical image domain: the twin's world as the physical robot's camera would see it.

The committed Beta-VAE learned its latents from simulated on-board images. The paper
reads the same latents off the physical robot's camera, whose pictures differ in the
*scene* and in the *camera*. This module renders that domain:

- the scene (:class:`PhysicalScene`): another light (direction, warm colour, shadows
  on), the ice sheet's real look (off-white polyethylene, scratched: a speckled
  texture) and the plank's (wood grain), each seeded and parameterised;
- the camera (:class:`~attainment_lite.mapping.camera.PhysicalCamera`): its pose,
  optics and sensor;
- the world: the *twin's* (:class:`~attainment_lite.sim.effects.Twin`), at the true ramp
  angle, so an angle bias hidden in measured data shows in the pictures as it would
  on a real ramp -- the angle read from images is a second witness of it.

:meth:`PhysicalScene.neutral` with :meth:`PhysicalCamera.neutral
<attainment_lite.mapping.camera.PhysicalCamera.neutral>` and a nominal twin gives
back the simulated image exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import hashlib
import json
from pathlib import Path
import tempfile

from PIL import Image
import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ..atomic import atomic_write
from ..features.images import draw_factors
from ..paths import CACHE_DIR
from ..sim.effects import Twin
from ..sim.world import render
from ..validation import check_positive_int, check_real, check_seed
from .camera import PhysicalCamera, apply_sensor, camera_pose

__all__ = ["PhysicalScene", "render_physical", "physical_images", "physical_set"]

_TEXTURE_PX = 64  # texture side: finer than a 64 × 64 image resolves the tile


def _check_rgb(value, name: str) -> None:
    if not (isinstance(value, (tuple, list)) and len(value) == 3):
        raise ValueError(f"{name} must be three numbers (red, green, blue) in [0, 1]; got {value!r}")
    for channel, v in zip(("red", "green", "blue"), value):
        check_real(v, f"{name} {channel}", low=0.0, high=1.0)


@dataclass(frozen=True)
class PhysicalScene:
    """Light and surfaces of the physical ramp (defaults: a lab lit from a window on one side).

    Parameters
    ----------
    light_direction : 3 numbers
        Towards the light, world frame (the simulated scene: (0.4, −0.3, 1.0)).
    light_colour : RGB in [0, 1], or None
        The light's colour (None: white, as simulated); warm lamps are red-heavy.
    shadows : bool
        Cast shadows (the simulated images have none).
    ice_rgb : RGB in [0, 1] or None
        Mean colour of the ice sheet (None: the simulated flat white, no texture);
        real synthetic ice is an off-white, slightly blue-grey.
    ice_speckle : float
        Standard deviation of the sheet's brightness from pixel to pixel of its
        texture (scratches and scuffs), as a fraction of its colour.
    ice_glare : float
        Share of the texture's pixels at full white: specular glints.
    plank_rgb : RGB in [0, 1] or None
        Mean colour of the plank (None: the simulated flat brown, no texture).
    plank_grain : float
        Amplitude of the wood grain's stripes, as a fraction of the plank's colour.
    """

    light_direction: tuple = (-0.5, 0.6, 1.0)
    light_colour: tuple | None = (1.0, 0.93, 0.82)
    shadows: bool = True
    ice_rgb: tuple | None = (0.88, 0.90, 0.93)
    ice_speckle: float = 0.06
    ice_glare: float = 0.02
    plank_rgb: tuple | None = (0.58, 0.40, 0.24)
    plank_grain: float = 0.10

    def __post_init__(self):
        d = self.light_direction
        if not (isinstance(d, (tuple, list)) and len(d) == 3) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in d) or not any(d):
            raise ValueError(f"light_direction must be three numbers, not all 0; got {d!r}")
        for name in ("light_colour", "ice_rgb", "plank_rgb"):
            if getattr(self, name) is not None:
                _check_rgb(getattr(self, name), name)
        if not isinstance(self.shadows, bool):
            raise ValueError(f"shadows must be True or False; got {self.shadows!r}")
        check_real(self.ice_speckle, "ice_speckle", low=0.0, high=0.5)
        check_real(self.ice_glare, "ice_glare", low=0.0, high=0.5)
        check_real(self.plank_grain, "plank_grain", low=0.0, high=0.5)

    @classmethod
    def neutral(cls) -> "PhysicalScene":
        """The simulated scene: the renderer's default light, flat colours, no shadows."""
        return cls(light_direction=(0.4, -0.3, 1.0), light_colour=None, shadows=False, ice_rgb=None,
                   ice_speckle=0.0, ice_glare=0.0, plank_rgb=None, plank_grain=0.0)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def light(self) -> dict:
        """The light, as :func:`attainment_lite.sim.world.render` takes it."""
        return {"direction": tuple(float(v) for v in self.light_direction), "colour": self.light_colour,
                "shadow": self.shadows}

    def textures(self, seed: int, directory) -> dict:
        """Seeded texture images of the ice and the plank, written as PNG under ``directory``."""
        rng = np.random.default_rng(check_seed(seed))
        out = {}
        if self.ice_rgb is not None:
            shade = 1.0 + self.ice_speckle * rng.standard_normal((_TEXTURE_PX, _TEXTURE_PX, 1))
            ice = np.clip(shade * np.asarray(self.ice_rgb, float), 0, 1)
            ice[rng.random((_TEXTURE_PX, _TEXTURE_PX)) < self.ice_glare] = 1.0
            out["ice"] = ice
        if self.plank_rgb is not None:
            x = np.linspace(0, 1, _TEXTURE_PX)
            phase = rng.uniform(0, 2 * np.pi)
            stripes = np.sin(2 * np.pi * 9 * x + 0.8 * np.sin(2 * np.pi * 2 * x[:, None] + phase))
            shade = 1.0 + self.plank_grain * stripes
            out["plank"] = np.clip(shade[..., None] * np.asarray(self.plank_rgb, float), 0, 1)
        paths = {}
        for name, image in out.items():
            path = Path(directory) / f"{name}.png"
            Image.fromarray(np.rint(image * 255).astype(np.uint8)).save(path)
            paths["ice" if name == "ice" else "ramp"] = path
        return paths


def render_physical(angle_deg: float, ice: int, *, scene: PhysicalScene = PhysicalScene(),
                    camera: PhysicalCamera = PhysicalCamera(), twin=None, seed: int = 0, size: int = 64,
                    lateral_m: float = 0.0, heading_deg: float = 0.0) -> np.ndarray:
    """One on-board image of the twin's world at the *reported* angle, as the physical camera takes it.

    The twin (default: the nominal world) gives the world and the true angle (its
    ``angle_bias`` included, clipped to the buildable [0, 40]°); the scene's textures and
    the sensor's noise are seeded by ``seed``. Returns an RGB uint8 image (size, size, 3).
    """

    seed = check_seed(seed)
    if ice not in (0, 1) or isinstance(ice, bool):
        raise ValueError(f"ice must be 0 or 1; got {ice!r}")
    twin = Twin() if twin is None else twin
    world, _, true_angle = twin.resolved(check_real(angle_deg, "angle_deg", low=0.0, high=30.0))
    true_angle = min(max(true_angle, 0.0), 40.0)
    with tempfile.TemporaryDirectory() as tmp:
        textures = scene.textures(seed, tmp)
        image = render(true_angle, ice, world, view="onboard", width=size, height=size, seed=seed,
                       camera=camera_pose(camera, lateral_m=lateral_m, heading_deg=heading_deg),
                       light=scene.light(), textures=textures)
    return apply_sensor(image, camera, seed)


def physical_images(factors, *, scene: PhysicalScene = PhysicalScene(), camera: PhysicalCamera = PhysicalCamera(),
                    twin=None, seed: int = 0, size: int = 64, progress: bool = False) -> np.ndarray:
    """The physical camera's image of each row of a factor table (:func:`attainment_lite.features.images.draw_factors`).

    Rows carry ``ice``, ``angle_deg`` (reported) and the pose jitter ``lateral_m`` and
    ``heading_deg``; image k is seeded by ``seed + k`` (textures and sensor noise), so
    the first rows do not depend on how many are asked for. Returns (n, size, size, 3) uint8.
    """
    seed = check_seed(seed)
    missing = [c for c in ("ice", "angle_deg", "lateral_m", "heading_deg") if c not in factors.columns]
    if missing:
        raise ValueError(f"factors is missing column(s) {missing}; draw them with images.draw_factors")
    rows = zip(factors["ice"], factors["angle_deg"], factors["lateral_m"], factors["heading_deg"])
    out = [render_physical(float(a), int(i), scene=scene, camera=camera, twin=twin, seed=seed + k, size=size,
                           lateral_m=float(lat), heading_deg=float(head))
           for k, (i, a, lat, head) in enumerate(tqdm(list(rows), desc="physical images", disable=not progress))]
    return np.stack(out) if out else np.empty((0, size, size, 3), np.uint8)


def _domain_key(scene, camera, twin) -> str:
    parts = {"scene": scene.as_dict(), "camera": camera.as_dict(), "twin": None if twin is None else repr(twin)}
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:12]


def physical_set(n: int, seed: int, *, scene=None, camera=None, twin=None, factors: pd.DataFrame | None = None,
                 cache_dir=None, progress: bool = True) -> tuple[np.ndarray, pd.DataFrame]:
    """``n`` labelled physical images and their factors (:func:`attainment_lite.features.images.draw_factors`),
    cached as ``.npz`` in :data:`~attainment_lite.paths.CACHE_DIR` keyed by the domain; ``factors`` given: those rows instead of a draw."""
    seed = check_seed(seed)
    cache_dir = CACHE_DIR if cache_dir is None else cache_dir
    scene = PhysicalScene() if scene is None else scene
    camera = PhysicalCamera() if camera is None else camera
    if factors is None:
        factors = draw_factors(check_positive_int(n, "n", why="number of images"), seed)
    key = _domain_key(scene, camera, twin)
    rows = hashlib.sha256(pd.util.hash_pandas_object(factors[["ice", "angle_deg", "lateral_m", "heading_deg"]],
                                                     index=False).values.tobytes()).hexdigest()[:12]
    path = Path(cache_dir) / f"physical_{key}_{rows}_seed{seed}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as f:
                if f["images"].shape[0] == len(factors):
                    return f["images"], factors.reset_index(drop=True)
        except (OSError, KeyError, ValueError):
            pass  # a broken cache file is regenerated below
    images = physical_images(factors, scene=scene, camera=camera, twin=twin, seed=seed, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh:
        np.savez_compressed(fh, images=images)
    return images, factors.reset_index(drop=True)
