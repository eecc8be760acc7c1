"""From a physical camera image and the gains to p̂: encoder → chosen latents → map → performance model.

:class:`PhysicalPredictor` chains the committed Beta-VAE's encoder, a calibrated
:class:`~attainment_lite.mapping.maps.PhysicalFeatureMap` and a fitted
:class:`~attainment_lite.regions.performance_model.PerformanceModel`. The mapped angle is uncertain
(the map's residual spread ``angle_sd_``), so p̂ is averaged over ``n_samples``
angles drawn around it (common draws for every image, seeded), and the spread of
those p̂ is reported as the feature-uncertainty interval. Ice is read either the
paper's way (``ice="threshold"``: the ice line at its midpoint, 0 or 1) or as a
probability (``ice="probability"``: P[ice | image] mixes the model's ice = 0 and
ice = 1 predictions). :func:`read_image` loads a user's picture with clear errors.
"""

from __future__ import annotations

from pathlib import Path
import warnings

from PIL import Image, UnidentifiedImageError
import numpy as np
import pandas as pd

from ..regions.reference_model import reference_model
from ..space import GAIN_AXES, X_AXES
from ..validation import check_positive_int, check_probability, check_real, check_seed
from .domain import physical_set
from .maps import PhysicalFeatureMap
from .novelty import ReconstructionNovelty

__all__ = ["PhysicalPredictor", "ICE_READINGS", "read_image", "IMAGE_SIZE", "MAX_IMAGE_PIXELS", "default_predictor",
           "CALIBRATION_SEED", "CALIBRATION_K"]

ICE_READINGS = ("threshold", "probability")
IMAGE_SIZE = 64
_MIN_SIDE = 32
_MAX_ASPECT_ERROR = 0.1
#: The largest picture read, in pixels (a 4096² photo; more is refused before it is decoded).
MAX_IMAGE_SIDE = 4096
MAX_IMAGE_PIXELS = MAX_IMAGE_SIDE ** 2


def read_image(path, *, size: int = IMAGE_SIZE) -> tuple[np.ndarray, str | None]:
    """A picture file as an RGB uint8 array (size, size, 3), and a note when it was resized.

    Refused, with the reason: a file that is not an image, an image that is not RGB
    (greyscale, palette, with an alpha channel: convert it first, so that nothing is
    guessed), one whose sides differ by more than 10 % (the encoder sees a square
    view; cropping would change the scene), one under 32 pixels a side, one of more than
    :data:`MAX_IMAGE_PIXELS` pixels (checked from the header, before decoding).
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"--image {path} is a folder; give a picture file (PNG, JPEG)")
    if not path.is_file():
        raise FileNotFoundError(f"--image {path}: no such file")
    too_big = ValueError(f"--image {path} has more than {MAX_IMAGE_PIXELS:,} pixels ({MAX_IMAGE_SIDE}² at most; "
                         f"the encoder sees {size}×{size}): scale it down first")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)  # PIL's own limit, raised as ours
            with Image.open(path) as im:
                mode, (w, h) = im.mode, im.size  # the header only: nothing decoded yet
                if w * h > MAX_IMAGE_PIXELS:
                    raise too_big
                im.load()
                picture = im.copy()
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise too_big from None
    except (UnidentifiedImageError, OSError) as err:
        raise ValueError(f"--image {path} is not an image PIL can read ({err})") from None
    if mode != "RGB":
        raise ValueError(f"--image {path} is {mode}, not RGB; save it as an 8-bit RGB image "
                         "(e.g. PIL: Image.open(p).convert('RGB').save(q))")
    if min(w, h) < _MIN_SIDE:
        raise ValueError(f"--image {path} is {w}×{h} pixels; at least {_MIN_SIDE}×{_MIN_SIDE} is needed")
    if max(w, h) / min(w, h) - 1.0 > _MAX_ASPECT_ERROR:
        raise ValueError(f"--image {path} is {w}×{h}; the encoder takes a square view (sides within 10 %), "
                         "crop it to the ramp first")
    note = None
    if (w, h) != (size, size):
        picture = picture.resize((size, size), Image.Resampling.LANCZOS)
        note = f"resized from {w}×{h} to {size}×{size} pixels"
    return np.array(picture, dtype=np.uint8), note  # a writable copy: torch warns on a read-only array


def _check_images(images) -> np.ndarray:
    x = np.asarray(images)
    if x.ndim == 3:
        x = x[None]
    if x.dtype != np.uint8 or x.ndim != 4 or x.shape[1:] != (IMAGE_SIZE, IMAGE_SIZE, 3):
        raise ValueError(f"images must be uint8 RGB of shape (n, {IMAGE_SIZE}, {IMAGE_SIZE}, 3) or one "
                         f"({IMAGE_SIZE}, {IMAGE_SIZE}, 3); got {x.dtype} {x.shape} (read_image resizes a file)")
    return x


def _check_gains(gains, n: int) -> np.ndarray:
    """The gains as an (n, 3) float array (kp, ki, kd), one row broadcast to n; each value checked."""
    if isinstance(gains, dict):
        gains = pd.DataFrame([gains])
    if not isinstance(gains, pd.DataFrame):
        raise ValueError(f"gains must be a DataFrame (or one dict) with columns {list(GAIN_AXES)}")
    missing = [c for c in GAIN_AXES if c not in gains.columns]
    if missing:
        raise ValueError(f"gains lacks column(s) {missing}")
    if len(gains) not in (1, n):
        raise ValueError(f"gains has {len(gains)} rows for {n} images; give one row, or one per image")
    columns = []
    for name in GAIN_AXES:
        spec = X_AXES[name]
        values = gains[name].to_numpy()
        as_float = values.astype(float) if values.dtype.kind in "iuf" else None
        if as_float is None or not (np.isfinite(as_float).all() and (as_float >= spec.low).all()
                                    and (as_float <= spec.high).all()):
            for row, value in enumerate(values.tolist()):  # name the first bad value, with the field's own message
                check_real(value, f"gains {name!r} (row {row})", low=spec.low, high=spec.high, hint=spec.hint)
        columns.append(as_float)
    out = np.column_stack(columns)
    return np.repeat(out, n, axis=0) if len(out) == 1 and n > 1 else out


class PhysicalPredictor:
    """p̂ and the region's verdict from physical images and gains.

    Parameters
    ----------
    encoder_model : BetaVAE
        The committed model (:func:`attainment_lite.features.pretrained.load_pretrained`).
    feature_map : PhysicalFeatureMap
        Calibrated on labelled physical images.
    performance_model : PerformanceModel
        Fitted on true features (e.g. :func:`attainment_lite.regions.reference_model.reference_model`).
    ice : {"threshold", "probability"}, default "threshold"
    n_samples : int, default 64
        Angles drawn per image from N(mapped angle, angle_sd_²), clipped to [0, 30]°
        (1: no propagation, the mapped angle itself).
    eta : float, default 0.8
    seed : int, default 0
    novelty : ReconstructionNovelty or None
        Fitted on the calibration images: each image's reconstruction error and conformal
        p-value of being like them (``reconstruction_error``, ``domain_p``, ``in_domain``
        columns); None: no such check.
    """

    def __init__(self, encoder_model, feature_map, performance_model, *, ice: str = "threshold",
                 n_samples: int = 64, eta: float = 0.8, seed: int = 0, novelty=None):
        if ice not in ICE_READINGS:
            raise ValueError(f"ice must be one of {ICE_READINGS}; got {ice!r}")
        self.encoder_model, self.feature_map, self.performance_model = encoder_model, feature_map, performance_model
        self.ice, self.eta = ice, check_probability(eta, "eta")
        self.n_samples = check_positive_int(n_samples, "n_samples")
        self.seed = check_seed(seed)
        self.novelty = novelty

    def features(self, images) -> pd.DataFrame:
        """The mapped features of each image, with the angle's 90 % interval (°)."""
        # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
        from ..features.vae import encode

        images = _check_images(images)
        z = encode(self.encoder_model, images)
        out = self.feature_map.transform(z)
        half = 1.6449 * self.feature_map.angle_sd_
        angle = out["angle_deg"].to_numpy()
        out = out.assign(angle_low_deg=np.clip(angle - half, 0.0, 30.0), angle_high_deg=np.clip(angle + half, 0.0, 30.0))
        if self.novelty is not None:
            error, p = self.novelty.p_values(images, z)  # the same latents: encoded once
            out = out.assign(reconstruction_error=error, domain_p=p, in_domain=p >= self.novelty.alpha)
        return out

    def predict(self, images, gains) -> pd.DataFrame:
        """One row per image (or per row of gains, for one image): its features, p̂ (averaged over the
        angle's uncertainty), the 5–95 % range of p̂ across the drawn angles, and ``in_region`` (p̂ ≥ η)."""
        feats = self.features(images)
        return self.predict_from_features(feats, gains)

    def predict_from_features(self, feats: pd.DataFrame, gains) -> pd.DataFrame:
        """:meth:`predict` from a table of mapped features (as :meth:`features` returns).

        One image with several rows of gains is asked at each of them.
        """
        if len(feats) == 1 and isinstance(gains, pd.DataFrame) and len(gains) > 1:
            feats = pd.concat([feats] * len(gains), ignore_index=True)
        n, m = len(feats), self.n_samples
        gains = _check_gains(gains, n)
        draws = np.zeros(1) if m == 1 else np.random.default_rng(self.seed).standard_normal(m)
        angles = np.clip(feats["angle_deg"].to_numpy()[:, None] + self.feature_map.angle_sd_ * draws[None, :],
                         0.0, 30.0)
        ice = feats["ice_probability" if self.ice == "probability" else "ice"].to_numpy(dtype=float)
        g = gains  # (n, 3): kp, ki, kd
        X = pd.DataFrame(np.column_stack([np.repeat(ice, m), angles.ravel(), np.repeat(g, m, axis=0)]),
                         columns=["ice", "angle_deg", *GAIN_AXES])
        p = self.performance_model.predict_success(X, ice="probability" if self.ice == "probability" else "binary")
        p = np.asarray(p).reshape(n, m)
        p_hat = p.mean(axis=1)
        extra = pd.DataFrame({**{name: g[:, j] for j, name in enumerate(GAIN_AXES)}, "p_hat": p_hat,
                              "p_low": np.quantile(p, 0.05, axis=1), "p_high": np.quantile(p, 0.95, axis=1),
                              "in_region": p_hat >= self.eta})
        out = pd.concat([feats.reset_index(drop=True), extra], axis=1)
        return out


#: The book's calibration: k labelled physical images of this seed (:func:`default_predictor`).
CALIBRATION_SEED = 4242
CALIBRATION_K = 32


def default_predictor(*, method: str = "ridge", k: int = CALIBRATION_K, ice: str = "threshold",
                      n_samples: int = 64, seed: int = 0, progress: bool = False) -> PhysicalPredictor:
    """The book's predictor: the committed VAE and latent choice, a map calibrated on ``k`` labelled
    physical images of the book's domain (seed :data:`CALIBRATION_SEED`, cached), the reference GP, and
    the conformal check that an image is like those calibration images."""
    # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
    from ..features.pretrained import load_pretrained
    # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
    from ..features.vae import encode

    model, meta = load_pretrained()
    images, factors = physical_set(k, CALIBRATION_SEED, progress=progress)
    choice = meta["choice"]
    fmap = PhysicalFeatureMap(choice["ice"], choice["angle_deg"], method=method).fit(encode(model, images), factors)
    novelty = ReconstructionNovelty().fit(model, images)
    return PhysicalPredictor(model, fmap, reference_model(), ice=ice, n_samples=n_samples, seed=seed, novelty=novelty)
