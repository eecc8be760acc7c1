"""Maps from the chosen latents of *physical* images to feature values, calibrated on a few labelled images.

The committed Beta-VAE learned its latents on simulated images; a physical camera's
images move them (:mod:`attainment_lite.mapping.domain`). The paper re-reads the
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
(``angle_sd_``), which :class:`attainment_lite.mapping.predictor.PhysicalPredictor`
propagates into p̂.

Under both lies :class:`LinearFeatureMap`, one least-squares line per feature
(exact for two points, a regression for more), a scikit-learn transformer:
``fit(latents, physical)`` takes the known physical values as its target, one line per
column, and ``transform`` re-expresses latents in physical units.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import sparse
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from ..features.factors import FactorsTargetMixin, check_factors, check_latents
from ..space import X_AXES
from ..validation import check_real

__all__ = ["LinearFeatureMap", "PAPER_LATENTS", "paper_lines", "PAPER_CALIBRATION", "calibration_factors", "PhysicalFeatureMap",
           "four_image_map", "MAP_METHODS", "ICE_MIDPOINT"]

_NOT_FITTED = "LinearFeatureMap is not fitted; call fit first"


class LinearFeatureMap(TransformerMixin, BaseEstimator):
    """One straight line per feature: ``physical = coef_ * latent + intercept_``.

    Parameters
    ----------
    feature_names : sequence of str, optional
        Names of the features (columns), used in error messages and ``describe``.

    Attributes
    ----------
    coef_, intercept_ : ndarray of shape (n_features,)
        Each feature's slope and intercept.
    n_features_in_ : int
        Number of features (columns) seen in ``fit``.
    feature_names_ : list of str
        ``feature_names``, or ``z1, z2, ...`` when none were given.
    """

    def __init__(self, feature_names=None):
        self.feature_names = feature_names

    def fit(self, latents, physical):
        """Fit each column's line from paired (latent, physical value) samples.

        Parameters
        ----------
        latents, physical : array-like of shape (n_images, n_features)
            Latent value of each calibration image and its known physical value;
            ``physical`` may be 1-d when there is one feature.
        """
        if physical is None:
            raise ValueError("LinearFeatureMap requires y to be passed, but the target y is None "
                             "(physical: the known value of each calibration image)")
        X = self._as_2d(latents, "latents")
        Y = self._as_2d(physical, "physical", one_feature_1d=True)
        if X.shape != Y.shape:
            raise ValueError(f"latents has shape {X.shape} but physical has {Y.shape}; they must match")
        names = self._names(X.shape[1])
        coef, intercept = np.empty(X.shape[1]), np.empty(X.shape[1])
        for j, name in enumerate(names):
            x, y = X[:, j], Y[:, j]
            if np.ptp(x) == 0:
                raise ValueError(
                    f"feature {name!r}: the calibration images share one latent value {x[0]!r}; "
                    "a line needs at least two distinct latent values"
                )
            coef[j], intercept[j] = np.polyfit(x, y, 1)
        self.coef_, self.intercept_ = coef, intercept
        self.n_features_in_ = X.shape[1]
        self.feature_names_ = names
        return self

    def transform(self, latents):
        """Map latent values, shape (n, n_features), to physical feature values."""
        return self._checked(latents, "latents") * self.coef_ + self.intercept_

    def inverse_transform(self, physical):
        """Map physical feature values, shape (n, n_features), back to latent values."""
        return (self._checked(physical, "physical") - self.intercept_) / self.coef_

    def describe(self, decimals: int = 2) -> list[str]:
        """Each feature's line as text, e.g. ``'ice = 1.10·x − 0.38'``."""
        check_is_fitted(self, msg=_NOT_FITTED)
        lines = []
        for name, a, b in zip(self.feature_names_, self.coef_, self.intercept_):
            sign = "−" if b < 0 else "+"
            slope = f"{a:.{decimals}f}".replace("-", "−")
            lines.append(f"{name} = {slope}·x {sign} {abs(b):.{decimals}f}")
        return lines

    def __sklearn_tags__(self):
        """Fitting needs its target, the physical values (scikit-learn's transformers default to none)."""
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags

    def _names(self, n):
        if self.feature_names is None:
            return [f"z{j + 1}" for j in range(n)]
        names = list(self.feature_names)
        if len(names) != n:
            raise ValueError(f"feature_names has {len(names)} names for {n} feature columns")
        return names

    def _checked(self, values, field):
        """``values`` as a 2-D float array with the fitted number of columns."""
        check_is_fitted(self, msg=_NOT_FITTED)
        arr = self._as_2d(values, field)
        if arr.shape[1] != self.n_features_in_:
            raise ValueError(f"{field} has {arr.shape[1]} columns; the map was fitted on {self.n_features_in_}")
        return arr

    @staticmethod
    def _as_2d(values, field, one_feature_1d=False):
        """``values`` as a non-empty, finite 2-D float array, or raise naming ``field``.

        A 1-d array is refused (one image of many features, or many images of one?)
        unless ``one_feature_1d``: then it is one feature's column.
        """
        if sparse.issparse(values):
            raise ValueError(f"{field} is a sparse matrix; the map needs a dense array (.toarray())")
        arr = np.asarray(values)
        if np.iscomplexobj(arr):
            raise ValueError(f"Complex data not supported: {field} must be real numbers")
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError):
            raise ValueError(f"{field} must be numeric; got values of dtype {arr.dtype}") from None
        if arr.ndim == 1 and one_feature_1d:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[0] == 0:
            raise ValueError(f"{field} must be a non-empty 2-D array (n_images, n_features); got shape {arr.shape}"
                             + (". Reshape your data: .reshape(-1, 1) for one feature" if arr.ndim == 1 else ""))
        if arr.shape[1] == 0:
            raise ValueError(f"{field} has 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required.")
        if not np.all(np.isfinite(arr)):
            row = int(np.argwhere(~np.isfinite(arr))[0, 0])
            raise ValueError(f"{field} must be finite; row {row} has {arr[row].tolist()} (NaN or inf)")
        return arr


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


class PhysicalFeatureMap(FactorsTargetMixin, TransformerMixin, BaseEstimator):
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
        return check_latents(z, {"ice_latent": self.ice_latent, "angle_latent": self.angle_latent})

    def fit(self, z, factors: pd.DataFrame) -> "PhysicalFeatureMap":
        """Calibrate on latents ``z`` of physical images whose ``factors`` (ice, angle_deg) are known."""
        if self.method not in MAP_METHODS:
            raise ValueError(f"method must be one of {MAP_METHODS}; got {self.method!r}")
        check_real(self.ice_prior_c, "ice_prior_c", low=0.0, low_open=True)
        if factors is None:
            raise ValueError("PhysicalFeatureMap requires y to be passed, but the target y is None "
                             "(factors: the known ice and angle_deg of each calibration image)")
        z = self._check_z(z)
        ice, angle = check_factors(factors, len(z))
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
        # deferred: scikit-learn estimators cost up to 2 s at import
        from sklearn.linear_model import RidgeCV

        alphas = np.logspace(-3, 2, 16)
        self.angle_ridge_ = RidgeCV(alphas=alphas, store_cv_results=True).fit(np.c_[z, ice], angle)
        best = int(np.flatnonzero(alphas == self.angle_ridge_.alpha_)[0])
        self.angle_sd_ = float(np.sqrt(self.angle_ridge_.cv_results_[:, best].mean()))

    def _set_lines(self, ice_line: LinearFeatureMap, angle_line: LinearFeatureMap | None, z, ice, angle) -> None:
        """Install the ice line (and the angle line, with its residual spread on ``z``) and P[ice | image]."""
        # deferred: scikit-learn estimators cost up to 2 s at import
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
    ice, angle = check_factors(factors4, 4)
    expected = [(i, a) for _, i, a in PAPER_CALIBRATION]
    if [(int(i), float(a)) for i, a in zip(ice, angle)] != expected:
        raise ValueError(f"factors4 must be the four calibration images in order {expected} (calibration_factors())")
    angle_line = LinearFeatureMap(["angle_deg"]).fit(z4[:2, [angle_latent]], angle[:2, None])
    ice_line = LinearFeatureMap(["ice"]).fit(z4[2:, [ice_latent]], ice[2:, None].astype(float))
    m._set_lines(ice_line, angle_line, z4, ice, angle)
    return m
