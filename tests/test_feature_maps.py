"""Physical feature maps: the paper's lines, the line and ridge maps on synthetic latents with a known
code, the four-image construction, and bad input named.

No rendering: the latents are drawn with numpy, so the true map is known.
"""

import numpy as np
import pandas as pd
import pytest
from sklearn.exceptions import NotFittedError

from attainment_lite.mapping.maps import (ICE_MIDPOINT, PhysicalFeatureMap, calibration_factors,
    four_image_map, paper_lines)

D = 10            # latent columns
ICE, ANGLE = 1, 3  # the chosen latents
SLOPE, OFFSET = -0.06, 0.095  # angle latent = SLOPE·angle + OFFSET + noise (the paper's sign: it falls with angle)
NOISE = 0.02


def _factors(n, rng):
    ice = rng.integers(0, 2, n)
    ice[:2] = (0, 1)  # both states, whatever the draw
    return pd.DataFrame({"ice": ice, "angle_deg": rng.uniform(0.0, 30.0, n)})


def line_code(n, seed, noise=NOISE):
    """Latents with ice in latent 1 and the angle in latent 3 as a line plus Gaussian noise."""
    rng = np.random.default_rng(seed)
    f = _factors(n, rng)
    z = rng.normal(size=(n, D))
    z[:, ICE] = 0.35 + 0.91 * f["ice"] + 0.05 * rng.normal(size=n)
    z[:, ANGLE] = SLOPE * f["angle_deg"] + OFFSET + noise * rng.normal(size=n)
    return z, f


def rotated_code(n, seed, theta=np.pi / 4):
    """The angle and a nuisance factor (a light, say) rotated together into latents 3 and 4: latent 3 alone
    reads the angle badly, a combination of latents 3 and 4 reads it almost exactly."""
    rng = np.random.default_rng(seed)
    f = _factors(n, rng)
    z = rng.normal(size=(n, D))
    z[:, ICE] = 0.35 + 0.91 * f["ice"] + 0.05 * rng.normal(size=n)
    s = (f["angle_deg"].to_numpy() - 15.0) / 8.0
    v = rng.normal(size=n)
    z[:, 3] = np.cos(theta) * s + np.sin(theta) * v + 0.01 * rng.normal(size=n)
    z[:, 4] = -np.sin(theta) * s + np.cos(theta) * v + 0.01 * rng.normal(size=n)
    return z, f


# ------------------------------------------------------------------------ (a) the paper's lines


def test_paper_lines_recover_the_papers_equations():
    lines = paper_lines()
    assert set(lines) == {"ice", "angle_deg"}
    ice, angle = lines["ice"], lines["angle_deg"]
    assert ice.coef_[0] == pytest.approx(1.10, abs=0.005)
    assert ice.intercept_[0] == pytest.approx(-0.38, abs=0.005)
    assert angle.coef_[0] == pytest.approx(-17.39, abs=0.005)
    assert angle.intercept_[0] == pytest.approx(1.65, abs=0.005)
    assert ice.describe() == ["ice = 1.10·x − 0.38"]
    # describe() writes a negative slope with an ASCII hyphen and a negative intercept with "−": accept either
    assert [s.replace("-", "−") for s in angle.describe()] == ["angle_deg = −17.39·x + 1.65"]
    # and the lines pass through the paper's four latents
    assert ice.transform([[1.26], [0.35]])[:, 0] == pytest.approx([1.0, 0.0])
    assert angle.transform([[0.095], [-1.63]])[:, 0] == pytest.approx([0.0, 30.0])


# ------------------------------------------------------------------------ (b) line and ridge maps


def test_line_map_recovers_the_line_and_its_residual_spread():
    z, f = line_code(400, seed=0)
    m = PhysicalFeatureMap(ICE, ANGLE, method="line").fit(z, f)
    # the angle line inverts the code: angle = (z - OFFSET) / SLOPE
    assert m.angle_line_.coef_[0] == pytest.approx(1 / SLOPE, rel=0.01)
    assert m.angle_line_.intercept_[0] == pytest.approx(-OFFSET / SLOPE, abs=0.1)
    # the latent's noise, in degrees
    assert m.angle_sd_ == pytest.approx(NOISE / abs(SLOPE), rel=0.1)
    assert not hasattr(m, "angle_ridge_")
    z_test, f_test = line_code(300, seed=1)
    score = m.score(z_test, f_test)
    assert score["ice_accuracy"] == 1.0 and score["n_images"] == 300
    assert score["angle_mae_deg"] == pytest.approx(np.sqrt(2 / np.pi) * NOISE / abs(SLOPE), rel=0.15)


def test_line_map_spread_grows_with_the_noise():
    sds = [PhysicalFeatureMap(ICE, ANGLE, method="line").fit(*line_code(300, seed=2, noise=s)).angle_sd_
           for s in (0.01, 0.04, 0.16)]
    assert sds == pytest.approx([s / abs(SLOPE) for s in (0.01, 0.04, 0.16)], rel=0.15)


def test_ridge_reads_a_rotated_angle_code_far_better_than_the_line():
    z, f = rotated_code(60, seed=3)
    z_test, f_test = rotated_code(400, seed=4)
    line = PhysicalFeatureMap(ICE, ANGLE, method="line").fit(z, f)
    ridge = PhysicalFeatureMap(ICE, ANGLE, method="ridge").fit(z, f)
    mae_line = line.score(z_test, f_test)["angle_mae_deg"]
    mae_ridge = ridge.score(z_test, f_test)["angle_mae_deg"]
    assert mae_ridge < 1.0 < 3.0 < mae_line
    assert 5 * mae_ridge < mae_line
    # each map's angle_sd_ is honest about its own error: near the held-out RMSE
    for m in (line, ridge):
        rmse = np.sqrt(np.mean((m.transform(z_test)["angle_deg"] - f_test["angle_deg"]) ** 2))
        assert m.angle_sd_ == pytest.approx(rmse, rel=0.5)
    assert ridge.angle_sd_ < line.angle_sd_ / 5
    # the ridge uses latents 3 and 4 with opposite signs (the rotation), and hardly any other
    coef = ridge.angle_ridge_.coef_
    assert coef[3] > 0 > coef[4] and abs(coef[3]) == pytest.approx(abs(coef[4]), rel=0.1)
    assert np.abs(np.delete(coef[:D], [3, 4])).max() < 0.1 * abs(coef[3])


def test_transform_columns_types_and_angle_clipping():
    z, f = line_code(100, seed=5)
    m = PhysicalFeatureMap(ICE, ANGLE, method="line").fit(z, f)
    zq = z[:7].copy()
    zq[5, ANGLE] = 10.0    # far beyond 0° (the code falls with angle)
    zq[6, ANGLE] = -10.0   # far beyond 30°
    out = m.transform(zq)
    assert list(out.columns) == ["ice", "ice_value", "ice_probability", "angle_deg"]
    assert len(out) == 7 and isinstance(out.index, pd.RangeIndex)
    assert np.issubdtype(out["ice"].dtype, np.integer) and set(out["ice"]) <= {0, 1}
    for col in ("ice_value", "ice_probability", "angle_deg"):
        assert out[col].dtype == np.float64
    assert out["angle_deg"].iloc[5] == 0.0 and out["angle_deg"].iloc[6] == 30.0
    assert out["ice"].tolist()[:5] == f["ice"].tolist()[:5]


@pytest.mark.parametrize("method", ["line", "ridge"])
def test_ice_is_the_ice_line_thresholded_at_the_midpoint(method):
    z, f = line_code(100, seed=6)
    m = PhysicalFeatureMap(ICE, ANGLE, method=method).fit(z, f)
    at_midpoint = m.ice_line_.inverse_transform([[ICE_MIDPOINT]])[0, 0]
    zq = np.repeat(z[:1], 4, axis=0)
    zq[:, ICE] = at_midpoint + np.array([-1e-6, 1e-6, -0.3, 0.3]) / m.ice_line_.coef_[0]
    out = m.transform(zq)
    assert out["ice_value"].to_numpy() == pytest.approx(ICE_MIDPOINT + np.array([-1e-6, 1e-6, -0.3, 0.3]))
    assert out["ice"].tolist() == [0, 1, 0, 1]


def test_ice_probability_is_strictly_inside_0_1_and_rises_with_the_ice_latent():
    z, f = line_code(40, seed=7)  # perfectly separated classes: the prior keeps the curve finite
    m = PhysicalFeatureMap(ICE, ANGLE, method="line").fit(z, f)
    zq = np.zeros((50, D))
    zq[:, ICE] = np.linspace(-3.0, 5.0, 50)
    p = m.transform(zq)["ice_probability"].to_numpy()
    assert np.all((p > 0) & (p < 1))
    assert np.all(np.diff(p) > 0)
    dry, iced = m.transform(z)["ice_probability"].groupby(f["ice"]).mean()
    assert dry < 0.5 < iced
    # a weaker prior (larger C) makes the curve steeper
    sharp = PhysicalFeatureMap(ICE, ANGLE, method="line", ice_prior_c=100.0).fit(z, f)
    ps = sharp.transform(z)["ice_probability"].groupby(f["ice"]).mean()
    assert ps[0] < dry and ps[1] > iced


# ------------------------------------------------------------------------ (c) the four-image map


def _four(seed=8):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(4, D)), calibration_factors()


def test_four_image_map_passes_exactly_through_its_points():
    z4, f4 = _four()
    m = four_image_map(z4, f4, ICE, ANGLE)
    assert m.method == "line"
    out = m.transform(z4)
    assert out["angle_deg"].iloc[:2].to_numpy() == pytest.approx([0.0, 30.0], abs=1e-9)
    assert out["ice_value"].iloc[2:].to_numpy() == pytest.approx([1.0, 0.0], abs=1e-12)
    assert out["ice"].iloc[2:].tolist() == [1, 0]
    assert m.angle_line_.coef_[0] == pytest.approx(30.0 / (z4[1, ANGLE] - z4[0, ANGLE]))
    assert m.ice_line_.coef_[0] == pytest.approx(1.0 / (z4[2, ICE] - z4[3, ICE]))
    # its spread: the two ice images (at 15°) off the angle line, with 4 - 2 degrees of freedom
    resid = 15.0 - m.angle_line_.transform(z4[2:, [ANGLE]])[:, 0]
    assert m.angle_sd_ == pytest.approx(np.sqrt(np.sum(resid ** 2) / 2))


def test_four_image_map_on_the_papers_latents_gives_the_papers_lines():
    z4 = np.zeros((4, D))
    z4[:, ANGLE] = [0.095, -1.63, 0.0, 0.0]
    z4[:, ICE] = [0.0, 0.0, 1.26, 0.35]
    m = four_image_map(z4, calibration_factors(), ICE, ANGLE)
    assert m.ice_line_.coef_[0] == pytest.approx(paper_lines()["ice"].coef_[0])
    assert m.angle_line_.intercept_[0] == pytest.approx(paper_lines()["angle_deg"].intercept_[0])


def test_four_image_map_refuses_factors_out_of_order_or_a_wrong_count():
    z4, f4 = _four()
    with pytest.raises(ValueError, match="factors4 must be the four calibration images in order"):
        four_image_map(z4, f4.iloc[[1, 0, 2, 3]].reset_index(drop=True), ICE, ANGLE)
    with pytest.raises(ValueError, match="factors4 must be the four calibration images in order"):
        four_image_map(z4, f4.iloc[[0, 1, 3, 2]].reset_index(drop=True), ICE, ANGLE)
    with pytest.raises(ValueError, match="exactly 4 images; got 5"):
        four_image_map(np.r_[z4, z4[:1]], f4, ICE, ANGLE)
    with pytest.raises(ValueError, match="exactly 4 images; got 3"):
        four_image_map(z4[:3], f4.iloc[:3], ICE, ANGLE)
    with pytest.raises(ValueError, match=r"one row per image \(4\)"):
        four_image_map(z4, f4.iloc[:3], ICE, ANGLE)


# ------------------------------------------------------------------------ (d) bad input named


def test_bad_input_is_named():
    z, f = line_code(20, seed=9)
    with pytest.raises(ValueError, match=r"method must be one of \('line', 'ridge'\); got 'spline'"):
        PhysicalFeatureMap(ICE, ANGLE, method="spline").fit(z, f)
    with pytest.raises(ValueError, match="'ice' must be 0/1 with both values present"):
        PhysicalFeatureMap(ICE, ANGLE).fit(z, f.assign(ice=0))
    with pytest.raises(ValueError, match="'ice' must be 0/1"):
        PhysicalFeatureMap(ICE, ANGLE).fit(z, f.assign(ice=np.where(f["ice"] == 1, 2, 0)))
    with pytest.raises(ValueError, match="'ridge' needs at least 6 calibration images; got 5"):
        PhysicalFeatureMap(ICE, ANGLE, method="ridge").fit(z[:5], f.iloc[:5])
    with pytest.raises(ValueError, match="'line' needs at least 4 calibration images; got 3"):
        PhysicalFeatureMap(ICE, ANGLE, method="line").fit(z[:3], f.iloc[:3])
    bad = z.copy()
    bad[4, 7] = np.nan
    with pytest.raises(ValueError, match="z must be a finite 2-D array"):
        PhysicalFeatureMap(ICE, ANGLE).fit(bad, f)
    with pytest.raises(ValueError, match=r"angle_latent must be a latent index, an integer in \[0, 10\); got 10"):
        PhysicalFeatureMap(ICE, D).fit(z, f)
    with pytest.raises(ValueError, match=r"ice_latent must be a latent index.*got -1"):
        PhysicalFeatureMap(-1, ANGLE).fit(z, f)
    with pytest.raises(ValueError, match="one row per image"):
        PhysicalFeatureMap(ICE, ANGLE).fit(z, f.iloc[:-1])
    with pytest.raises(ValueError, match="requires y"):
        PhysicalFeatureMap(ICE, ANGLE).fit(z, None)
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['angle_deg'\]"):
        PhysicalFeatureMap(ICE, ANGLE).fit(z, f[["ice"]])
    with pytest.raises(ValueError, match="ice_prior_c"):
        PhysicalFeatureMap(ICE, ANGLE, ice_prior_c=0.0).fit(z, f)


@pytest.mark.parametrize("method", ["line", "ridge"])
def test_transform_before_fit_and_with_the_wrong_latent_count(method):
    z, f = line_code(20, seed=10)
    with pytest.raises(NotFittedError, match="not fitted"):
        PhysicalFeatureMap(ICE, ANGLE, method=method).transform(z)
    m = PhysicalFeatureMap(ICE, ANGLE, method=method).fit(z, f)
    with pytest.raises(ValueError, match="z has 12 latents; the map was fitted on 10"):
        m.transform(np.c_[z, z[:, :2]])
    with pytest.raises(ValueError, match="z has 8 latents; the map was fitted on 10"):
        m.transform(z[:, :8])
    with pytest.raises(ValueError, match="z must be a finite 2-D array"):
        m.transform(z[0])
