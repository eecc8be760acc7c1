"""Is a picture like the physical images the map was calibrated on? A conformal check on the encoder's
reconstruction error.

The Beta-VAE reconstructs pictures of the ramp it was trained for; random noise, a flat
grey frame or a photo of something else come back as a ramp and so reconstruct badly
(measured on the book's domain: calibration images at most 0.03 mean squared error per
pixel, noise and flat frames 0.06–0.18). The score of a new image is ranked among the
scores of the ``n`` calibration images (split-conformal novelty detection, Vovk et al.
2005): the p-value ``(1 + #{calibration scores ≥ score}) / (n + 1)`` is uniform for an
image exchangeable with them, so an image of the domain is called unlike it with
probability at most ``alpha`` (with 32 calibration images, 1/33 ≈ 3 %: a score above
all of theirs).
"""

from __future__ import annotations

import numpy as np

from ..validation import check_probability

__all__ = ["ReconstructionNovelty", "reconstruction_error"]


def reconstruction_error(encoder_model, images, z=None) -> np.ndarray:
    """Mean squared error per pixel (RGB in [0, 1]) between each image and its decoded posterior mean.

    ``z``: the images' posterior means when the caller has encoded them already.
    """
    # deferred: imports torch (about 2 s)
    from ..features.vae import decode, encode

    images = np.asarray(images)
    x = images.astype(np.float64) / 255.0
    z = encode(encoder_model, images) if z is None else z
    return np.mean((x - decode(encoder_model, z)) ** 2, axis=(1, 2, 3))


class ReconstructionNovelty:
    """Conformal p-values of "this image is like the calibration images" from the reconstruction error.

    Parameters
    ----------
    alpha : float, default 0.05
        An image whose p-value lies below ``alpha`` is called unlike the domain.

    Attributes
    ----------
    scores_ : ndarray
        The calibration images' reconstruction errors.
    """

    def __init__(self, alpha: float = 0.05):
        self.alpha = check_probability(alpha, "alpha")

    def fit(self, encoder_model, images) -> "ReconstructionNovelty":
        """Score the calibration images: at least ⌈1/alpha⌉ of them, or no image could be called unlike them."""
        need = int(np.ceil(1.0 / self.alpha - 1e-9))
        if len(images) < need:
            raise ValueError(f"images must hold at least {need} calibration images at alpha = {self.alpha:g} "
                             f"(the smallest p-value is 1/(n + 1)); got {len(images)}")
        self.encoder_model = encoder_model
        self.scores_ = np.sort(reconstruction_error(encoder_model, images))
        return self

    def p_values(self, images, z=None) -> tuple[np.ndarray, np.ndarray]:
        """(reconstruction errors, conformal p-values) of ``images`` (``z``: their latents, if encoded already)."""
        if not hasattr(self, "scores_"):
            raise RuntimeError("ReconstructionNovelty is not fitted; call fit(encoder_model, images) first")
        score = reconstruction_error(self.encoder_model, images, z)
        at_least = len(self.scores_) - np.searchsorted(self.scores_, score, side="left")
        return score, (1.0 + at_least) / (len(self.scores_) + 1.0)
