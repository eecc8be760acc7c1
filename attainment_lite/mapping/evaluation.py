"""Measurements of the sim-to-physical feature maps, one definition for the mapping chapter and its bench.

- :func:`feature_errors`: held-out ice accuracy and angle error of fitted maps, with
  bootstrap intervals over the held-out images;
- :func:`learning_curve`: the same against the number k of labelled calibration
  images, over repeated random draws of the k;
- :func:`end_to_end`: the cost of reading features from images: held-out log-loss
  and region agreement on trials, features from images against true features;
- :func:`angle_witness`: the angle read from images against the reported one, the
  witness of a hidden angle bias.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..metrics import brier_score, log_loss, log_loss_difference
from ..space import AXES
from ..validation import check_positive_int, check_seed
from .maps import PhysicalFeatureMap

__all__ = ["feature_errors", "learning_curve", "end_to_end", "angle_witness"]


def _bootstrap(values: np.ndarray, n_boot: int, rng) -> tuple[float, float]:
    idx = rng.integers(0, len(values), size=(n_boot, len(values)))
    boot = values[idx].mean(axis=1)
    return float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))


def feature_errors(readouts: dict, z, factors: pd.DataFrame, *, n_boot: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Held-out ice accuracy and angle mean absolute error (°) of each fitted read-out, with 95 % intervals.

    ``readouts`` maps a name to anything whose ``transform(z)`` gives ``ice`` and
    ``angle_deg`` (a :class:`~attainment_lite.mapping.maps.PhysicalFeatureMap`, or the
    simulated :class:`~attainment_lite.features.readout.LatentReadout`); intervals are
    percentile bootstraps over the images.
    """
    rng = np.random.default_rng(check_seed(seed))
    ice = factors["ice"].to_numpy().astype(int)
    angle = factors["angle_deg"].to_numpy(dtype=float)
    rows = []
    for name, readout in readouts.items():
        out = readout.transform(z)
        hit = (out["ice"].to_numpy() == ice).astype(float)
        err = np.abs(out["angle_deg"].to_numpy() - angle)
        (il, ih), (al, ah) = _bootstrap(hit, n_boot, rng), _bootstrap(err, n_boot, rng)
        rows.append({"read-out": name, "ice_accuracy": hit.mean(), "ice_low": il, "ice_high": ih,
                     "angle_mae_deg": err.mean(), "angle_low_deg": al, "angle_high_deg": ah, "n_images": len(z)})
    return pd.DataFrame(rows).set_index("read-out")


def learning_curve(z_pool, f_pool: pd.DataFrame, z_test, f_test: pd.DataFrame, *, ks=(8, 16, 32),
                   methods=("line", "ridge"), repeats: int = 20, ice_latent: int, angle_latent: int,
                   seed: int = 0) -> pd.DataFrame:
    """Held-out feature error against k labelled images: each k drawn ``repeats`` times from the pool.

    A draw holds both ice states (at least two images of each). One row per (method,
    k): the mean over draws of ice accuracy and angle MAE, and the 5–95 % range of
    the angle MAE across draws (how much it depends on *which* k images).
    """
    rng = np.random.default_rng(check_seed(seed))
    repeats = check_positive_int(repeats, "repeats")
    ice_pool = f_pool["ice"].to_numpy()
    rows = []
    for k in ks:
        k = check_positive_int(k, "k", minimum=6, why="a map needs images of both ice states")
        if k > len(z_pool):
            raise ValueError(f"k = {k} is more than the pool's {len(z_pool)} images")
        draws = []
        while len(draws) < repeats:
            idx = rng.choice(len(z_pool), k, replace=False)
            if 2 <= ice_pool[idx].sum() <= k - 2:
                draws.append(idx)
        for method in methods:
            scores = [PhysicalFeatureMap(ice_latent, angle_latent, method=method)
                      .fit(z_pool[idx], f_pool.iloc[idx]).score(z_test, f_test) for idx in draws]
            mae = np.array([s["angle_mae_deg"] for s in scores])
            rows.append({"method": method, "k": k, "ice_accuracy": float(np.mean([s["ice_accuracy"] for s in scores])),
                         "angle_mae_deg": float(mae.mean()), "angle_mae_p5": float(np.quantile(mae, 0.05)),
                         "angle_mae_p95": float(np.quantile(mae, 0.95)), "repeats": repeats})
    return pd.DataFrame(rows)


def end_to_end(trials: pd.DataFrame, predictions: dict, performance_model, *, eta: float = 0.8,
               n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Held-out log-loss, Brier score and region agreement on trials: each reading of images against true features.

    ``predictions`` maps a name to p̂ for each trial (e.g. a
    :class:`~attainment_lite.mapping.predictor.PhysicalPredictor`'s ``p_hat``); the
    performance model's p̂ at the trials' true features is the reference. Columns:
    ``log_loss``, ``brier``, ``extra_log_loss`` (this reading minus true features, nats
    per trial, with a paired bootstrap 95 % interval) and ``region_agreement`` (share
    of trials both put on the same side of η).
    """
    y = trials["success"].to_numpy().astype(int)
    p_true = performance_model.predict_success(trials[list(AXES)])
    rows = [{"features": "true", "log_loss": log_loss(y, p_true), "brier": brier_score(y, p_true),
             "extra_log_loss": 0.0, "extra_low": 0.0, "extra_high": 0.0, "region_agreement": 1.0}]
    for name, p in predictions.items():
        p = np.asarray(p, dtype=float)
        d = log_loss_difference(y, p, p_true, n_boot=n_boot, seed=seed)  # reference p, model p_true: p − true
        rows.append({"features": name, "log_loss": log_loss(y, p), "brier": brier_score(y, p),
                     "extra_log_loss": d["difference"], "extra_low": d["low"], "extra_high": d["high"],
                     "region_agreement": float(((p >= eta) == (p_true >= eta)).mean())})
    out = pd.DataFrame(rows).set_index("features")
    out.attrs["n_trials"] = len(trials)
    return out


def angle_witness(reported_deg, read_deg) -> dict:
    """What the images say about the reported angles: the mean offset read − reported (°) with a 95 % interval.

    A twin whose ramp is steeper than reported (``angle_bias``) shows here as a
    positive offset, independent of the trial outcomes the diagnosis uses; the
    map's own bias is the offset on a nominal twin, to be subtracted.
    """
    # deferred: scipy.stats costs about 1 s at import
    from scipy import stats

    d = np.asarray(read_deg, float) - np.asarray(reported_deg, float)
    if d.ndim != 1 or len(d) < 3:
        raise ValueError("angle_witness needs at least 3 images with a reported and a read angle each")
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
    return {"offset_deg": float(d.mean()), "low": float(d.mean() - half), "high": float(d.mean() + half),
            "n": int(len(d))}
