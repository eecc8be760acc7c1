"""Tests of learned features: trial images, the latent read-out, and the region comparison."""

import numpy as np
import pandas as pd
import pytest
from sklearn.exceptions import NotFittedError

from attainment_lite.features.readout import LatentReadout, angle_fit, ice_accuracy, region_cost
from attainment_lite.features.images import images_for_features, make_images

from conftest import synthetic_latents


def _synthetic_latents(n=600, seed=0):
    """Latents where z2 carries ice and z5 the angle (monotone, non-linear); the rest is noise."""
    rng = np.random.default_rng(seed)
    factors = pd.DataFrame({"ice": rng.integers(0, 2, n), "angle_deg": rng.uniform(0, 30, n)})
    z = rng.normal(0, 1, (n, 8))
    z[:, 2] = 2.0 * factors["ice"] - 1.0 + rng.normal(0, 0.2, n)
    z[:, 5] = np.tanh((factors["angle_deg"] - 15) / 10) + rng.normal(0, 0.01, n)
    return z, factors


def test_readout_recovers_ice_and_angle_from_their_latents():
    z, f = _synthetic_latents()
    r = LatentReadout(ice_latent=2, angle_latent=5).fit(z[:300], f.iloc[:300])
    out = r.transform(z[300:])
    assert list(out.columns) == ["ice", "ice_probability", "angle_deg"]
    assert out["ice_probability"].between(0, 1).all() and out["angle_deg"].between(0, 30).all()
    s = r.score(z[300:], f.iloc[300:])
    assert s["ice_accuracy"] > 0.99 and s["angle_mae_deg"] < 1.0 and s["angle_r2"] > 0.98
    # a noise latent read as the angle scores near zero: the score can fail
    bad = LatentReadout(ice_latent=0, angle_latent=1).fit(z[:300], f.iloc[:300]).score(z[300:], f.iloc[300:])
    assert bad["ice_accuracy"] < 0.65 and bad["angle_r2"] < 0.2


def test_readout_rejects_bad_input_naming_it():
    z, f = _synthetic_latents(50)
    with pytest.raises(ValueError, match="ice_latent"):
        LatentReadout(ice_latent=9, angle_latent=5).fit(z, f)
    with pytest.raises(ValueError, match="angle_method"):
        LatentReadout(2, 5, angle_method="spline").fit(z, f)
    with pytest.raises(ValueError, match="angle_deg"):
        LatentReadout(2, 5).fit(z, f[["ice"]])
    with pytest.raises(ValueError, match="both values"):
        LatentReadout(2, 5).fit(z, f.assign(ice=1))
    with pytest.raises(NotFittedError, match="not fitted"):
        LatentReadout(2, 5).transform(z)
    with pytest.raises(ValueError, match="z has 9 latents; the read-out was fitted on 8"):
        LatentReadout(2, 5).fit(z, f).transform(np.hstack([z, z[:, :1]]))


def test_images_for_features_show_each_rows_ice_and_angle():
    feats = pd.DataFrame({"ice": [1, 0, 1], "angle_deg": [25.0, 25.0, 5.0]}, index=[10, 11, 12])
    images, factors = images_for_features(feats, seed=4, augment=False)
    assert images.shape == (3, 64, 64, 3) and list(factors.index) == [10, 11, 12]
    assert factors["ice"].tolist() == [1, 0, 1] and factors["angle_deg"].tolist() == [25.0, 25.0, 5.0]
    # clean images at one pose: the iced and the plain ramp at 25° differ, a render of the same row does not
    assert np.abs(images[0].astype(int) - images[1].astype(int)).sum(-1).astype(bool).sum() > 50
    again, _ = images_for_features(feats.iloc[[0]], seed=4, augment=False)
    np.testing.assert_array_equal(again[0], images[0])
    with pytest.raises(ValueError, match="'ice'"):
        images_for_features(feats.assign(ice=2), seed=0)
    with pytest.raises(ValueError, match="angle_deg"):
        images_for_features(feats.assign(angle_deg=31.0), seed=0)


def test_images_for_features_jitter_as_make_images_does():
    _, drawn = make_images(4, seed=8)
    _, factors = images_for_features(drawn[["ice", "angle_deg"]], seed=8)
    pd.testing.assert_frame_equal(factors, drawn)


class _Fixed:
    """A stand-in performance model that returns given probabilities."""

    def __init__(self, p):
        self.p = np.asarray(p, dtype=float)

    def predict_success(self, X):
        return self.p


def test_region_cost_scores_both_models_on_the_same_trials():
    test = pd.DataFrame({"success": [1, 1, 0, 0]})
    cost = region_cost(_Fixed([0.9, 0.9, 0.1, 0.1]), _Fixed([0.9, 0.6, 0.85, 0.1]), test, test, eta=0.8)
    t, l = cost.loc["true features"], cost.loc["learned features"]
    assert t["accuracy"] == 1.0 and l["accuracy"] == 0.75
    assert t["share_in_region"] == 0.5 and l["share_in_region"] == 0.5
    assert l["region_agreement"] == 0.5  # trials 2 and 3 in one region but not the other
    assert l["region_iou"] == pytest.approx(1 / 3)
    assert l["log_loss"] > t["log_loss"]
    with pytest.raises(ValueError, match="same trials"):
        region_cost(_Fixed([0.5]), _Fixed([0.5]), test, test.iloc[:1])


def test_ice_accuracy_and_angle_fit_on_an_informative_latent_and_a_control():
    z, f = synthetic_latents()
    assert ice_accuracy(z[:, 5], f["ice"]) > 0.95
    assert ice_accuracy(z[:, 0], f["ice"]) < 0.6  # noise latent: chance level (±0.1 at n = 1500 is > 7 sd)
    fit = angle_fit(z[:, 2], f["angle_deg"], method="linear")
    assert fit["r2"] > 0.95 and fit["mae_deg"] < 1.5
    assert angle_fit(z[:, 2], f["angle_deg"])["mae_deg"] < 1.5
    assert angle_fit(z[:, 0], f["angle_deg"], method="linear")["r2"] < 0.05


def test_readout_gives_ice_as_0_or_1_and_its_probability_by_name():
    z, f = _synthetic_latents()
    z[300, 2] = 0.0  # on the boundary between the two clusters: P[ice] near one half
    out = LatentReadout(ice_latent=2, angle_latent=5).fit(z[:300], f.iloc[:300]).transform(z[300:])
    assert set(out["ice"]) == {0, 1} and out["ice"].dtype.kind == "i"
    p = out["ice_probability"]
    assert p.between(0, 1).all() and 0.05 < p.iloc[0] < 0.95
    np.testing.assert_array_equal(out["ice"], (p >= 0.5).astype(int))


def test_learned_features_write_ice_as_0_or_1_and_keep_the_probability_and_the_truth(monkeypatch):
    import attainment_lite.features.images
    import attainment_lite.features.vae
    from attainment_lite.features.readout import learned_features

    z, f = _synthetic_latents()
    readout = LatentReadout(ice_latent=2, angle_latent=5).fit(z[:300], f.iloc[:300])
    trials = f.iloc[300:320].assign(kp=1.0, ki=0.0, kd=0.0, success=True)
    monkeypatch.setattr(attainment_lite.features.images, "images_for_features", lambda feats, seed, n_jobs: (feats, feats))
    monkeypatch.setattr(attainment_lite.features.vae, "encode", lambda model, images: z[300:320])
    seen = learned_features(trials, None, readout, seed=0)
    assert set(seen["ice"]) <= {0, 1} and seen["ice"].dtype.kind == "i"
    np.testing.assert_array_equal(seen["ice"], (seen["ice_probability"] >= 0.5).astype(int))
    pd.testing.assert_series_equal(seen["ice_true"], trials["ice"], check_names=False)
    pd.testing.assert_series_equal(seen["angle_deg_true"], trials["angle_deg"], check_names=False)
    assert (seen["ice"] == seen["ice_true"]).all()  # the synthetic ice latent is clean
