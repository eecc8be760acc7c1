"""The physical robot's camera, as far as it differs from the simulated one in its optics and sensor.

The paper trains its Beta-VAE on simulated images and reads features off the physical
robot's camera (a Multisense on the Husky's mast), whose pictures differ: the camera
sits elsewhere and sees more, its lens blurs and darkens the corners, its sensor adds
noise and its own colour balance, and the images are gamma-encoded. This module is
that part of the *physical camera domain*: a seeded, parameterised chain applied to a
rendered image, and the camera's pose, each parameter named for what it stands for.
(Light, the ice sheet's look and the plank's texture belong to the scene, not the
camera; they are rendered by :mod:`attainment_lite.sim.world`.)

Every parameter at its neutral value (:meth:`PhysicalCamera.neutral`) leaves an image
unchanged, so each effect on the committed VAE's latents can be measured on its own.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..sim.world import onboard_camera_pose
from ..validation import check_real, check_seed

__all__ = ["PhysicalCamera", "apply_sensor", "camera_pose"]


@dataclass(frozen=True)
class PhysicalCamera:
    """Optics and sensor of a physical camera (defaults: a mast-mounted stereo head indoors).

    Parameters
    ----------
    height_m : float
        Lens height above the floor (the simulated camera: 1.0 m). A Multisense on the
        Husky's mast sits higher.
    pitch_deg : float
        Tilt below the horizontal, negative down (simulated: −15°).
    fov_deg : float
        Vertical field of view (simulated: 55°); a wider lens sees more floor and wall.
    blur_px : float
        Standard deviation (pixels of the output image) of the lens's Gaussian blur:
        defocus and the demosaicing filter. 0: sharp.
    vignette : float
        Fraction of brightness lost at the image's corners (cos⁴-like fall-off). 0: none.
    gamma : float
        Exponent of the encoding, out = in^(1/gamma): a camera's gamma curve against
        the renderer's linear output. 1: linear.
    white_balance : tuple of 3 floats
        Gains on red, green, blue: the sensor's colour balance under indoor light
        (a warm cast: red up, blue down). (1, 1, 1): neutral.
    noise_sd : float
        Standard deviation of the sensor's Gaussian read noise, in grey levels of 255.
    """

    height_m: float = 1.25
    pitch_deg: float = -20.0
    fov_deg: float = 62.0
    blur_px: float = 0.7
    vignette: float = 0.25
    gamma: float = 0.85
    white_balance: tuple = (1.06, 1.0, 0.9)
    noise_sd: float = 5.0

    def __post_init__(self):
        check_real(self.height_m, "height_m", low=0.2, high=3.0)
        check_real(self.pitch_deg, "pitch_deg", low=-60.0, high=10.0)
        check_real(self.fov_deg, "fov_deg", low=20.0, high=120.0, hint="(degrees, vertical)")
        check_real(self.blur_px, "blur_px", low=0.0, high=5.0)
        check_real(self.vignette, "vignette", low=0.0, high=0.9)
        check_real(self.gamma, "gamma", low=0.3, high=3.0, low_open=False)
        check_real(self.noise_sd, "noise_sd", low=0.0, high=50.0)
        wb = self.white_balance
        if not (isinstance(wb, (tuple, list)) and len(wb) == 3):
            raise ValueError(f"white_balance must be three gains (red, green, blue); got {wb!r}")
        for name, gain in zip(("red", "green", "blue"), wb):
            check_real(gain, f"white_balance {name} gain", low=0.3, high=3.0)

    @classmethod
    def neutral(cls) -> "PhysicalCamera":
        """The simulated camera's pose and a perfect sensor: :func:`apply_sensor` changes nothing."""
        return cls(height_m=1.0, pitch_deg=-15.0, fov_deg=55.0, blur_px=0.0, vignette=0.0, gamma=1.0,
                   white_balance=(1.0, 1.0, 1.0), noise_sd=0.0)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def camera_pose(camera: PhysicalCamera, *, distance_before_ramp_m: float = 0.4, lateral_m: float = 0.0,
                heading_deg: float = 0.0) -> dict:
    """The camera's pose at the foot of the ramp, in the form :func:`attainment_lite.sim.world.render` takes.

    The robot stands where the simulated camera's robot stands (its mast 0.45 m ahead of
    its centre); only the lens's height, pitch and field of view are the physical camera's.
    """
    return onboard_camera_pose(0.0, lateral_m=lateral_m, heading_deg=heading_deg,
                               distance_before_ramp_m=distance_before_ramp_m, height_m=camera.height_m,
                               pitch_deg=camera.pitch_deg, fov_deg=camera.fov_deg)


def apply_sensor(images: np.ndarray, camera: PhysicalCamera, seed: int) -> np.ndarray:
    """The camera's optics and sensor applied to rendered RGB images (n, h, w, 3) or (h, w, 3), uint8 out.

    In the order light meets them: lens blur, vignetting, the sensor's colour balance,
    its read noise (seeded), then the gamma encoding and 8-bit quantisation.
    """
    # deferred: scipy.stats costs about 1 s at import
    from scipy import ndimage

    seed = check_seed(seed)
    x = np.asarray(images)
    if x.dtype != np.uint8 or x.ndim not in (3, 4) or x.shape[-1] != 3:
        raise ValueError(f"images must be uint8 RGB of shape (n, h, w, 3) or (h, w, 3); got {x.dtype} {x.shape}")
    single = x.ndim == 3
    x = (x[None] if single else x).astype(np.float64) / 255.0
    if camera.blur_px > 0:
        x = ndimage.gaussian_filter(x, sigma=(0, camera.blur_px, camera.blur_px, 0), mode="nearest")
    if camera.vignette > 0:
        h, w = x.shape[1:3]
        yy, xx = np.meshgrid(np.linspace(-1, 1, h), np.linspace(-1, 1, w), indexing="ij")
        r2 = (xx ** 2 + yy ** 2) / 2.0  # 0 at the centre, 1 at the corners
        x = x * (1.0 - camera.vignette * r2 ** 2)[None, :, :, None]
    x = x * np.asarray(camera.white_balance, float)[None, None, None, :]
    if camera.noise_sd > 0:
        x = x + np.random.default_rng(seed).normal(0.0, camera.noise_sd / 255.0, size=x.shape)
    x = np.clip(x, 0.0, 1.0) ** (1.0 / camera.gamma)
    out = np.clip(np.rint(x * 255.0), 0, 255).astype(np.uint8)
    return out[0] if single else out
