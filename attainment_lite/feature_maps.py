"""Maps from the chosen latents of *physical* images to feature values, calibrated on a few labelled images.

The committed Beta-VAE learned its latents on simulated images; a physical camera's
images move them (:mod:`attainment_lite.physical_domain`). The paper re-reads the
chosen latents with straight lines fitted to four physical images whose features are
known: the lowest and the highest ramp angle (the angle line) and ice and no ice (the
ice line). This module holds that construction and the alternatives the mapping
chapter measures against it, all as one scikit-learn estimator,
:class:`PhysicalFeatureMap`, fitted on labelled physical images (``fit(z, factors)``):

- ``method="line"``: one least-squares line per feature, ice on the ice latent and
  the angle on the angle latent -- the paper's map, from any number of images
  (:func:`four_image_map` builds it exactly from the paper's four);
- ``method="ridge"``: the angle from *all* latents and the read ice by ridge
  regression (its penalty chosen by leave-one-out), because a domain shift need
  not keep the angle in one latent: it can rotate the latent space.

Both read ice the paper's way, a line through the ice latent thresholded at the
map's midpoint 0.5, and also as a probability, P[ice | image], from a regularised
logistic curve on the same latent, for the performance model's ``ice="probability"``
reading. Each map knows its angle's residual spread on the calibration images
(``angle_sd_``), which :class:`attainment_lite.physical_predictor.PhysicalPredictor`
propagates into p̂.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from .mapping import LinearFeatureMap
from .space import X_AXES

__all__ = ["PAPER_LATENTS", "paper_lines", "PAPER_CALIBRATION", "calibration_factors", "PhysicalFeatureMap",
           "four_image_map", "MAP_METHODS", "ICE_MIDPOINT"]

#: The paper's four calibration latents (§III-B): the ice latent on an iced and a dry
#: image, the angle latent at the lowest and the highest angle.
PAPER_LATENTS = {"ice": {1.0: 1.26, 0.0: 0.35}, "angle_deg": {0.0: 0.095, 30.0: -1.63}}
#: The four calibration images, as factor rows: the angle pair on the dry ramp at
#: the ends of the range, the ice pair at mid-range; centred pose (row order = roles).
PAPER_CALIBRATION = (("angle low", 0, 0.0), ("angle high", 0, 30.0), ("ice", 1, 15.0), ("no ice", 0, 15.0))
MAP_METHODS = ("line", "ridge")
#: Where a line that maps dry to 0 and ice to 1 says ice: its midpoint (the paper's threshold).
ICE_MIDPOINT = 0.5
_ANGLE_LIMITS = (X_AXES["angle_deg"].low, X_AXES["angle_deg"].high)


def paper_lines() -> dict:
    """The paper's two lines, refitted from its four latent values: ``{"ice": map, "angle_deg": map}``.

    Each is a :class:`~attainment_lite.mapping.LinearFeatureMap` through two points;
    ``describe()`` gives ``ice = 1.10·x − 0.38`` and ``angle_deg = −17.39·x + 1.65``.
    """
    out = {}
    for feature, points in PAPER_LATENTS.items():
        values, latents = zip(*points.items())
        out[feature] = LinearFeatureMap([feature]).fit(np.array(latents)[:, None], np.array(values)[:, None])
    return out


def calibration_factors() -> pd.DataFrame:
    """The four calibration images' factors (:data:`PAPER_CALIBRATION`), with a ``role`` column."""
    roles, ice, angle = zip(*PAPER_CALIBRATION)
    return pd.DataFrame({"role": roles, "ice": ice, "angle_deg": angle, "lateral_m": 0.0, "heading_deg": 0.0})


def _check_factors(factors, n: int) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(factors, pd.DataFrame) or len(factors) != n:
        raise ValueError(f"factors must be a DataFrame with one row per image ({n})")
    missing = [c for c in ("ice", "angle_deg") if c not in factors.columns]
    if missing:
        raise ValueError(f"factors lacks column(s) {missing}; a map is fitted on images of known ice and angle_deg")
    ice = factors["ice"].to_numpy()
    if not np.isin(ice, (0, 1)).all() or len(np.unique(ice)) < 2:
        raise ValueError("factors column 'ice' must be 0/1 with both values present (the ice line needs both)")
    angle = factors["angle_deg"].to_numpy(dtype=float)
    if not np.isfinite(angle).all() or np.ptp(angle) == 0:
        raise ValueError("factors column 'angle_deg' must be finite with at least two distinct angles")
    return ice.astype(int), angle


class PhysicalFeatureMap(TransformerMixin, BaseEstimator):
    """Features (ice, angle) from latents of physical images, calibrated on labelled ones.

    Parameters
    ----------
    ice_latent, angle_latent : int
        The chosen latents (the committed model's choice is in its provenance).
    method : {"line", "ridge"}, default "ridge"
        The angle's map: the paper's line on the angle latent, or ridge regression on
        all latents and the read ice (see the module's docstring). Ice is read by
        the ice line in both.
    ice_prior_c : float, default 1.0
        Inverse strength of the Gaussian prior on the logistic curve's slope that gives
        P[ice | image]: with a few images the classes separate perfectly and an
        unregularised fit would say 0 or 1 everywhere.

    Attributes
    ----------
    ice_line_, angle_line_ : LinearFeatureMap
        The ice line; the angle line (``method="line"``).
    angle_ridge_ : sklearn.linear_model.RidgeCV
        The angle's ridge regression (``method="ridge"``).
    angle_sd_ : float
        Residual standard deviation of the angle (°) on the calibration images:
        leave-one-out for ridge, with n − 2 degrees of freedom for the line (for the
        four-image map, the residuals of the two images not on the angle line).
    n_features_in_ : int
    """

    def __init__(self, ice_latent: int, angle_latent: int, *, method: str = "ridge", ice_prior_c: float = 1.0):
        self.ice_latent = ice_latent
        self.angle_latent = angle_latent
        self.method = method
        self.ice_prior_c = ice_prior_c

    # -- fitting -------------------------------------------------------------------------------
    def _check_z(self, z) -> np.ndarray:
        from .vae import check_latent_index

        z = np.asarray(z, dtype=float) if not isinstance(z, np.ndarray) or z.dtype != float else z
        if z.ndim != 2 or len(z) == 0 or not np.isfinite(z).all():
            raise ValueError(f"z must be a finite 2-D array (images, latents); got shape {np.shape(z)}")
        for name in ("ice_latent", "angle_latent"):
            check_latent_index(getattr(self, name), z.shape[1], name)
        return z

    def fit(self, z, factors: pd.DataFrame) -> "PhysicalFeatureMap":
        """Calibrate on latents ``z`` of physical images whose ``factors`` (ice, angle_deg) are known."""
        from .validation import check_real

        if self.method not in MAP_METHODS:
            raise ValueError(f"method must be one of {MAP_METHODS}; got {self.method!r}")
        check_real(self.ice_prior_c, "ice_prior_c", low=0.0, low_open=True)
        if factors is None:
            raise ValueError("PhysicalFeatureMap requires y to be passed, but the target y is None "
                             "(factors: the known ice and angle_deg of each calibration image)")
        z = self._check_z(z)
        ice, angle = _check_factors(factors, len(z))
        need = 4 if self.method == "line" else 6
        if len(z) < need:
            raise ValueError(f"method {self.method!r} needs at least {need} calibration images; got {len(z)}")
        ice_line = LinearFeatureMap(["ice"]).fit(z[:, [self.ice_latent]], ice[:, None].astype(float))
        if self.method == "line":
            angle_line = LinearFeatureMap(["angle_deg"]).fit(z[:, [self.angle_latent]], angle[:, None])
            self._set_lines(ice_line, angle_line, z, ice, angle)
        else:
            self._set_lines(ice_line, None, z, ice, angle)
            self._fit_ridge(z, ice, angle)
        return self

    def _fit_ridge(self, z, ice, angle) -> None:
        from sklearn.linear_model import RidgeCV

        alphas = np.logspace(-3, 2, 16)
        self.angle_ridge_ = RidgeCV(alphas=alphas, store_cv_results=True).fit(np.c_[z, ice], angle)
        best = int(np.flatnonzero(alphas == self.angle_ridge_.alpha_)[0])
        self.angle_sd_ = float(np.sqrt(self.angle_ridge_.cv_results_[:, best].mean()))

    def _set_lines(self, ice_line: LinearFeatureMap, angle_line: LinearFeatureMap | None, z, ice, angle) -> None:
        """Install the ice line (and the angle line, with its residual spread on ``z``) and P[ice | image]."""
        from sklearn.linear_model import LogisticRegression

        self.ice_line_ = ice_line
        self.ice_logistic_ = LogisticRegression(C=float(self.ice_prior_c)).fit(z[:, [self.ice_latent]], ice)
        if angle_line is not None:
            self.angle_line_ = angle_line
            resid = angle - angle_line.transform(z[:, [self.angle_latent]])[:, 0]
            self.angle_sd_ = float(np.sqrt(np.sum(resid ** 2) / max(len(z) - 2, 1)))
        self.n_features_in_ = z.shape[1]

    # -- reading -------------------------------------------------------------------------------
    def transform(self, z) -> pd.DataFrame:
        """Features of latents ``z``: ``ice`` (0/1), ``ice_value`` (the ice line's reading),
        ``ice_probability`` (P[ice | image]) and ``angle_deg`` (clipped to [0, 30]°)."""
        check_is_fitted(self, msg="this PhysicalFeatureMap is not fitted yet; call fit(z, factors) first")
        if np.ndim(z) == 2 and np.shape(z)[1] != self.n_features_in_:
            raise ValueError(f"z has {np.shape(z)[1]} latents; the map was fitted on {self.n_features_in_}")
        z = self._check_z(z)
        ice_value = self.ice_line_.transform(z[:, [self.ice_latent]])[:, 0]
        ice = (ice_value >= ICE_MIDPOINT).astype(int)
        if hasattr(self, "angle_ridge_"):
            angle = self.angle_ridge_.predict(np.c_[z, ice])
        else:
            angle = self.angle_line_.transform(z[:, [self.angle_latent]])[:, 0]
        return pd.DataFrame({"ice": ice, "ice_value": ice_value,
                             "ice_probability": self.ice_logistic_.predict_proba(z[:, [self.ice_latent]])[:, 1],
                             "angle_deg": np.clip(angle, *_ANGLE_LIMITS)})

    def score(self, z, factors: pd.DataFrame) -> dict:
        """Held-out feature error: ice accuracy and angle mean absolute error (°)."""
        out = self.transform(z)
        if not isinstance(factors, pd.DataFrame) or len(factors) != len(out):
            raise ValueError(f"factors must be a DataFrame with one row per image ({len(out)})")
        ice = factors["ice"].to_numpy()
        angle = factors["angle_deg"].to_numpy(dtype=float)
        if not np.isin(ice, (0, 1)).all() or not np.isfinite(angle).all():
            raise ValueError("factors must hold 0/1 ice and finite angle_deg to score a map")
        return {"ice_accuracy": float((out["ice"].to_numpy() == ice).mean()),
                "angle_mae_deg": float(np.abs(out["angle_deg"].to_numpy() - angle).mean()),
                "n_images": int(len(out))}

    def __sklearn_tags__(self):
        """Fitting needs its target, the factors table."""
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags


def four_image_map(z4, factors4: pd.DataFrame, ice_latent: int, angle_latent: int, **kwargs) -> PhysicalFeatureMap:
    """The paper's construction: the angle line through the two angle images, the ice line through the ice pair.

    ``z4`` are the latents of the four images of :func:`calibration_factors`, in its
    row order (angle low, angle high, ice, no ice); ``factors4`` their factors.
    Both lines pass exactly through their two points, as in the paper.
    """
    m = PhysicalFeatureMap(ice_latent, angle_latent, method="line", **kwargs)
    z4 = m._check_z(z4)
    if len(z4) != len(PAPER_CALIBRATION):
        raise ValueError(f"the four-image map takes the latents of exactly 4 images; got {len(z4)}")
    ice, angle = _check_factors(factors4, 4)
    expected = [(i, a) for _, i, a in PAPER_CALIBRATION]
    if [(int(i), float(a)) for i, a in zip(ice, angle)] != expected:
        raise ValueError(f"factors4 must be the four calibration images in order {expected} (calibration_factors())")
    angle_line = LinearFeatureMap(["angle_deg"]).fit(z4[:2, [angle_latent]], angle[:2, None])
    ice_line = LinearFeatureMap(["ice"]).fit(z4[2:, [ice_latent]], ice[2:, None].astype(float))
    m._set_lines(ice_line, angle_line, z4, ice, angle)
    return m
