"""The factors table of labelled images, and what every latent-to-feature estimator shares.

A read-out (:class:`~attainment_lite.features.readout.LatentReadout`) and a
sim-to-physical map (:class:`~attainment_lite.mapping.maps.PhysicalFeatureMap`) are both
fitted on latents ``z`` of images whose *factors* -- ``ice`` (0/1) and ``angle_deg`` --
are known, and scored against them. One definition of each check and of the score, so
that the estimators cannot drift apart in what they accept or how they are judged.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import sparse

__all__ = ["FACTORS", "check_latent_index", "check_latents", "check_factors", "feature_scores", "FactorsTargetMixin"]

#: The factors a latent-to-feature estimator reads: ice (0/1) and the ramp angle (°).
FACTORS = ("ice", "angle_deg")


def check_latent_index(value, latent_dim: int, name: str) -> int:
    """``value`` as a latent index (an integer in [0, latent_dim)), or a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value < latent_dim:
        raise ValueError(f"{name} must be a latent index, an integer in [0, {latent_dim}); got {value!r}")
    return int(value)


def check_latents(z, indices: dict[str, int]) -> np.ndarray:
    """``z`` as a finite, non-empty 2-D float array (images, latents) holding each of ``indices``.

    ``indices`` maps an estimator's parameter name to its latent index (``{"ice_latent": 3}``),
    so an index out of range is named as the parameter the user set.
    """
    if sparse.issparse(z):
        raise ValueError("z is a sparse matrix; latent values must be a dense array (.toarray())")
    z = np.asarray(z)
    if np.iscomplexobj(z):
        raise ValueError("Complex data not supported: z must be real latent values")
    try:
        z = z.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"z must be numeric latent values; got dtype {z.dtype}") from None
    if z.ndim != 2 or len(z) == 0 or not np.isfinite(z).all():
        raise ValueError(f"z must be a finite 2-D array (images, latents), with no NaN or inf; got shape {z.shape}")
    for name, index in indices.items():
        check_latent_index(index, z.shape[1], name)
    return z


def check_factors(factors, n: int, *, fitting: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The factors table's ``ice`` (0/1 ints) and ``angle_deg`` (floats), one row per image.

    For fitting (``fitting=True``) both ice values and two distinct angles must occur: a
    line through one point is not a calibration; for scoring any labelled rows will do.
    """
    if factors is None:
        raise ValueError("the factors table (the known ice and angle_deg of each image) is required; got None")
    if not isinstance(factors, pd.DataFrame) or len(factors) != n:
        raise ValueError(f"factors must be a DataFrame with one row per image ({n}); "
                         f"got {type(factors).__name__} of length {len(factors) if hasattr(factors, '__len__') else '?'}")
    missing = [c for c in FACTORS if c not in factors.columns]
    if missing:
        raise ValueError(f"factors lacks column(s) {missing}; latent-to-feature estimators need known ice and angle_deg")
    ice = factors["ice"].to_numpy()
    if not np.isin(ice, (0, 1)).all():
        raise ValueError("factors column 'ice' must be 0/1 (ice patch absent or present)")
    angle = factors["angle_deg"].to_numpy(dtype=float)
    if not np.isfinite(angle).all():
        raise ValueError("factors column 'angle_deg' must be finite")
    if fitting and len(np.unique(ice)) < 2:
        raise ValueError("factors column 'ice' must be 0/1 with both values present (an ice reading needs both)")
    if fitting and np.ptp(angle) == 0:
        raise ValueError("factors column 'angle_deg' must hold at least two distinct angles")
    return ice.astype(int), angle


def feature_scores(features: pd.DataFrame, factors: pd.DataFrame) -> dict:
    """How well read features match the factors: ice accuracy, angle R² and mean absolute error (°)."""
    ice, angle = check_factors(factors, len(features), fitting=False)
    read = features["angle_deg"].to_numpy(dtype=float)
    residual = float(np.sum((angle - read) ** 2))
    total = float(np.sum((angle - angle.mean()) ** 2))
    return {"ice_accuracy": float((features["ice"].to_numpy() == ice).mean()),
            "angle_r2": 1.0 - residual / total if total > 0 else float("nan"),
            "angle_mae_deg": float(np.abs(read - angle).mean()),
            "n_images": int(len(features))}


class FactorsTargetMixin:
    """What a scikit-learn estimator fitted on a factors table shares: its score and its tags.

    Mixed in before ``TransformerMixin``: ``fit(z, factors)`` needs its target (scikit-learn's
    transformers default to none), and ``score(z, factors)`` is :func:`feature_scores` of
    ``transform(z)``.
    """

    def score(self, z, factors: pd.DataFrame) -> dict:
        """Held-out quality: ice accuracy, angle R² and mean absolute error (°), and the image count."""
        return feature_scores(self.transform(z), factors)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags
