"""Linear map from simulated latent features to physical feature values.

The paper calibrates each chosen latent against the physical world with a straight
line fitted through images whose physical value is known: two images per feature
(lowest and highest ramp angle; ice and no ice), four in all. This estimator fits
one line per feature by least squares, which is exact for two points and a
regression for more. It is a scikit-learn transformer: ``fit(latents, physical)``
needs the known physical values as its target, of the latents' shape (one line per
column), and ``transform`` re-expresses latents in physical units.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

__all__ = ["LinearFeatureMap"]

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
