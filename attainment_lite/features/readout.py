"""Learned features: from the Beta-VAE's chosen latents to feature values, and what they cost.

The paper fits its attainment region over latent values picked from the Beta-VAE.
To compare that region with one fitted on the simulator's true features, each
chosen latent is read out in its feature's units, fitted on labelled simulated
images: the ice latent by a logistic curve (giving P[ice], in [0, 1], thresholded
at 0.5 into the 0/1 ice the performance model takes, as the paper thresholds its
mapped ice at the map's midpoint) and the angle latent by a monotone (isotonic) or
linear fit in degrees, clipped to the schema's [0, 30]°.  :func:`learned_features`
then turns a trials table into the one a
robot that only *sees* would have: every trial's on-board image rendered, encoded
and read out.  :func:`region_cost` scores the two regions on the same held-out
trials.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from ..metrics import brier_score, log_loss
from ..space import X_AXES
from .factors import FactorsTargetMixin, check_factors, check_latents
from .images import images_for_features

__all__ = ["ICE_THRESHOLD", "LatentReadout", "ice_classifier", "angle_regressor", "ice_accuracy", "angle_fit",
           "readout_on_halves", "learned_features", "region_cost"]

_ANGLE_LIMITS = (X_AXES["angle_deg"].low, X_AXES["angle_deg"].high)
#: P[ice] at and above which the read-out says ice: the midpoint, where the paper thresholds its mapped ice.
ICE_THRESHOLD = 0.5


def ice_classifier():
    """The read-out of ice from its latent: a (nearly unregularised) logistic threshold."""
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.linear_model import LogisticRegression

    return LogisticRegression(C=100.0)


def angle_regressor(method: str = "isotonic", name: str = "angle_method"):
    """The read-out of the angle from its latent: monotone (isotonic) or the paper's line."""
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.isotonic import IsotonicRegression
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.linear_model import LinearRegression

    if method == "isotonic":
        return IsotonicRegression(increasing="auto", out_of_bounds="clip")
    if method == "linear":
        return LinearRegression()
    raise ValueError(f"{name} must be 'isotonic' or 'linear'; got {method!r}")


class LatentReadout(FactorsTargetMixin, TransformerMixin, BaseEstimator):
    """Read the chosen latents as features: ``ice`` as 0/1 (and its probability) and ``angle_deg`` in degrees.

    A scikit-learn transformer whose target is the factors table: ``fit(z, factors)``,
    and ``transform(z)`` returns the feature table (a DataFrame, as the performance
    model takes it: ice 0 or 1).

    Parameters
    ----------
    ice_latent, angle_latent : int
        Indices of the latents chosen for ice and for the ramp's angle (by
        :func:`attainment_lite.features.vae.choose_latents` or by hand).
    angle_method : {"isotonic", "linear"}, default "isotonic"
        Monotone fit, or the paper's straight line.

    Attributes
    ----------
    ice_classifier_, angle_regressor_ : fitted scikit-learn estimators
    n_features_in_ : int
        Number of latents (columns of ``z``) seen in ``fit``; ``transform`` takes as many.
    """

    def __init__(self, ice_latent: int, angle_latent: int, *, angle_method: str = "isotonic"):
        self.ice_latent = ice_latent
        self.angle_latent = angle_latent
        self.angle_method = angle_method

    def _check_z(self, z) -> np.ndarray:
        """``z`` as a finite 2-D float array holding both chosen latents, or raise naming the problem."""
        return check_latents(z, {"ice_latent": self.ice_latent, "angle_latent": self.angle_latent})

    def fit(self, z, factors: pd.DataFrame) -> "LatentReadout":
        """Fit both read-outs on latents ``z`` of images whose ``factors`` (ice, angle_deg) are known."""
        if factors is None:
            raise ValueError("LatentReadout requires y to be passed, but the target y is None "
                             "(factors: the known ice and angle_deg of each image)")
        z = self._check_z(z)
        regressor = angle_regressor(self.angle_method)
        ice, angle = check_factors(factors, len(z))
        self.ice_classifier_ = ice_classifier().fit(z[:, [self.ice_latent]], ice)
        self.angle_regressor_ = regressor.fit(z[:, [self.angle_latent]], angle)
        self.n_features_in_ = z.shape[1]
        return self

    def transform(self, z) -> pd.DataFrame:
        """Feature table for latents ``z``: ``ice``, ``ice_probability`` and ``angle_deg``.

        ``ice_probability`` is the logistic read-out's P[ice] in [0, 1]; ``ice`` is 1
        where it reaches :data:`ICE_THRESHOLD` and 0 elsewhere, the indicator a
        performance model is fitted on; ``angle_deg`` is in [0, 30].
        """
        check_is_fitted(self, msg="this LatentReadout is not fitted yet; call fit(z, factors) first")
        z = self._check_z(z)
        if z.shape[1] != self.n_features_in_:
            raise ValueError(f"z has {z.shape[1]} latents; the read-out was fitted on {self.n_features_in_}")
        p_ice = self.ice_classifier_.predict_proba(z[:, [self.ice_latent]])[:, 1]
        angle = self.angle_regressor_.predict(z[:, [self.angle_latent]])
        return pd.DataFrame({"ice": (p_ice >= ICE_THRESHOLD).astype(int), "ice_probability": p_ice,
                             "angle_deg": np.clip(angle, *_ANGLE_LIMITS)})



def readout_on_halves(z, factors: pd.DataFrame, choice: dict) -> tuple[LatentReadout, dict]:
    """Fit a :class:`LatentReadout` of ``choice`` on the first half of the images, score it on the second.

    ``choice`` maps ``"ice"`` and ``"angle_deg"`` to latent indices (as
    :func:`attainment_lite.features.vae.choose_latents` returns).  Returns the fitted
    read-out and its held-out :meth:`LatentReadout.score`.
    """
    half = len(z) // 2
    readout = LatentReadout(choice["ice"], choice["angle_deg"]).fit(z[:half], factors.iloc[:half])
    return readout, readout.score(z[half:], factors.iloc[half:])


def learned_features(trials: pd.DataFrame, model, readout: LatentReadout, *, seed: int,
                     n_jobs: int = 1) -> pd.DataFrame:
    """The trials as a camera-only robot sees them: ice and angle from each trial's image.

    Every row's on-board image is rendered (:func:`attainment_lite.features.images.images_for_features`,
    pose jitter and noise from ``seed``), encoded by ``model`` and read out by
    ``readout``.  The result is ``trials`` with ``ice`` (0 or 1, P[ice] thresholded
    at :data:`ICE_THRESHOLD`) and ``angle_deg`` replaced by the learned values, the
    read-out's P[ice] added as ``ice_probability``, and the true values kept as
    ``ice_true`` and ``angle_deg_true``.  A performance model fits on it as on
    trials; ``ice_probability`` is for its ``ice="probability"`` reading.
    """
    # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
    from .vae import encode

    images, _ = images_for_features(trials[["ice", "angle_deg"]], seed, n_jobs=n_jobs)
    seen = readout.transform(encode(model, images))
    out = trials.copy()
    out["ice_true"] = trials["ice"]
    out["angle_deg_true"] = trials["angle_deg"]
    out["ice"] = seen["ice"].to_numpy()
    out["ice_probability"] = seen["ice_probability"].to_numpy()
    out["angle_deg"] = seen["angle_deg"].to_numpy()
    return out


def region_cost(model_true, model_learned, test_true: pd.DataFrame, test_learned: pd.DataFrame, *,
                eta: float = 0.8) -> pd.DataFrame:
    """Score a region fitted on true features against one fitted on learned features.

    Both models are asked about the same held-out trials, each in its own features
    (``test_true`` and ``test_learned`` hold the same rows, in order, with the
    outcome column ``success``).  Reported per model: log-loss, Brier score,
    accuracy of p̂ ≥ 0.5 against the outcome, and the share of trials inside the
    region (p̂ ≥ η); and for the learned model its agreement with the true-feature
    region (the share of trials both regions classify alike) and the two
    regions' intersection over union.
    """
    if len(test_true) != len(test_learned) or not (test_true.index == test_learned.index).all():
        raise ValueError("test_true and test_learned must hold the same trials in the same order")
    y = test_true["success"].to_numpy().astype(int)
    p_true = model_true.predict_success(test_true)
    p_learned = model_learned.predict_success(test_learned)
    in_true, in_learned = p_true >= eta, p_learned >= eta
    rows = []
    for name, p, inside in (("true features", p_true, in_true), ("learned features", p_learned, in_learned)):
        rows.append({"features": name, "log_loss": log_loss(y, p), "brier": brier_score(y, p),
                     "accuracy": float(((p >= 0.5) == y).mean()), "share_in_region": float(inside.mean())})
    union = (in_true | in_learned).sum()
    rows[1]["region_agreement"] = float((in_true == in_learned).mean())
    rows[1]["region_iou"] = float((in_true & in_learned).sum() / union) if union else 1.0
    rows[0]["region_agreement"] = 1.0
    rows[0]["region_iou"] = 1.0
    return pd.DataFrame(rows).set_index("features")


# ---------------------------------------------------------------------------------------------
# evaluation of a chosen latent


def _one_column(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 2 and x.shape[1] == 1:
        x = x[:, 0]
    if x.ndim != 1 or not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be one finite latent per image (1-D); got shape {x.shape}")
    return x


def ice_accuracy(z_ice, ice, *, cv: int = 5, seed: int = 0) -> float:
    """Cross-validated accuracy of a logistic threshold on the one ice latent.

    Stratified ``cv``-fold; each fold's classifier is fitted on the other folds only,
    so the number is a held-out accuracy.  The classifier is the ice read-out of
    :class:`LatentReadout`.
    """
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.model_selection import StratifiedKFold, cross_val_score

    x = _one_column(z_ice, "z_ice")
    y = np.asarray(ice).astype(int)
    if len(y) != len(x) or not set(np.unique(y)) <= {0, 1}:
        raise ValueError("ice must be 0/1 with one value per row of z_ice")
    folds = StratifiedKFold(n_splits=cv, shuffle=True, random_state=seed)
    scores = cross_val_score(ice_classifier(), x[:, None], y, cv=folds, scoring="accuracy")
    return float(scores.mean())


def angle_fit(z_angle, angle, *, method: str = "isotonic", test_size: float = 0.25, seed: int = 0) -> dict:
    """Held-out fit of the angle from its one latent.

    ``method="linear"`` is the paper's linear feature map; ``"isotonic"`` a monotone
    fit (the latent need not be linear in degrees); both are the angle read-outs of
    :class:`LatentReadout`.  Fitted on a random
    ``1 − test_size`` share, scored on the rest.

    Returns
    -------
    dict
        ``r2``, ``mae_deg`` on the held-out share, ``method``, ``n_test``.
    """
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.metrics import mean_absolute_error, r2_score
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.model_selection import train_test_split

    x = _one_column(z_angle, "z_angle")
    y = np.asarray(angle, dtype=float)
    if y.shape != x.shape:
        raise ValueError(f"angle must have one value per row of z_angle ({len(x)}); got shape {y.shape}")
    regressor = angle_regressor(method, name="method")
    xtr, xte, ytr, yte = train_test_split(x[:, None], y, test_size=test_size, random_state=seed)
    pred = regressor.fit(xtr, ytr).predict(xte)
    return {"r2": float(r2_score(yte, pred)), "mae_deg": float(mean_absolute_error(yte, pred)),
            "method": method, "n_test": int(len(yte))}
