"""The physical predictor: image → latents → features → p̂, with the angle's uncertainty propagated;
``read_image``'s refusals; and the ``predict`` command.

The encoder is replaced by a fake (``attainment_lite.features.vae.encode`` patched) that reads an image's first
pixel as the row of a chosen latent table, and the performance model by a logistic curve in the angle
and kp, so each test knows its answer. One CLI test runs the real chain on a rendered image.
"""

import json

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from scipy.special import expit

import attainment_lite.features.vae
from attainment_lite import cli
from attainment_lite.mapping import predictor as predictor_module  # "predictor" is the fixture below
from attainment_lite.mapping.maps import PhysicalFeatureMap
from attainment_lite.mapping.predictor import PhysicalPredictor, read_image

GAINS = {"kp": 0.5, "ki": 1e-5, "kd": 0.0}
JSON_KEYS = {"ice", "ice_probability", "ice_value", "angle_deg", "angle_interval_deg", "p_hat", "p_interval",
             "in_region", "gains", "method", "ice_reading", "note"}


def p_true(ice, angle, kp):
    """The fake model's success probability: falls with the angle, is lower on ice, rises with kp."""
    return expit(0.8 * (18.0 - np.asarray(angle) - 8.0 * np.asarray(ice) + 4.0 * np.asarray(kp)))


class FakeModel:
    """``predict_success(X, ice=...)`` of :func:`p_true`; records each call."""

    def __init__(self):
        self.calls = []

    def predict_success(self, X, *, ice="binary"):
        self.calls.append((ice, X.copy()))
        q, a, kp = X["ice"].to_numpy(), X["angle_deg"].to_numpy(), X["kp"].to_numpy()
        if ice == "binary":
            assert np.isin(q, (0.0, 1.0)).all(), "binary ice reading given a fraction"
            return p_true(q, a, kp)
        assert ice == "probability"
        return (1 - q) * p_true(0, a, kp) + q * p_true(1, a, kp)


class FakeMap:
    """A fitted feature map whose latents are its features: (ice_value, ice_probability, angle_deg)."""

    def __init__(self, angle_sd=2.0):
        self.angle_sd_ = angle_sd

    def transform(self, z):
        z = np.asarray(z, float)
        return pd.DataFrame({"ice": (z[:, 0] >= 0.5).astype(int), "ice_value": z[:, 0],
                             "ice_probability": z[:, 1], "angle_deg": z[:, 2]})


@pytest.fixture
def encoder(monkeypatch):
    """The fake encoder: image i (first pixel value i) → row i of ``encoder.table``; records what it sees."""

    class Encoder:
        table = None
        seen = []

        def __call__(self, model, images):
            self.seen.append(images)
            return self.table[images[:, 0, 0, 0].astype(int)]

    enc = Encoder()
    monkeypatch.setattr(attainment_lite.features.vae, "encode", enc)
    return enc


def images(n):
    """n uint8 images, image i filled with the value i."""
    return np.repeat(np.arange(n, dtype=np.uint8), 64 * 64 * 3).reshape(n, 64, 64, 3)


def predictor(angle_sd=2.0, model=None, **kwargs):
    return PhysicalPredictor(None, FakeMap(angle_sd), FakeModel() if model is None else model, **kwargs)


# ------------------------------------------------------------------------ p̂ from features


def test_one_sample_gives_p_hat_at_the_mapped_angle(encoder):
    encoder.table = np.array([[0.1, 0.2, 15.0], [0.9, 0.8, 5.0], [0.2, 0.1, 25.0]])
    out = predictor(n_samples=1).predict(images(3), GAINS)
    assert len(encoder.seen) == 1 and encoder.seen[0].shape == (3, 64, 64, 3)
    assert out["ice"].tolist() == [0, 1, 0]
    assert out["p_hat"].to_numpy() == pytest.approx(p_true([0, 1, 0], [15.0, 5.0, 25.0], 0.5), rel=1e-12)
    assert (out["p_low"] == out["p_hat"]).all() and (out["p_high"] == out["p_hat"]).all()
    # the angle's 90 % interval: ± 1.645 angle_sd_
    assert out["angle_low_deg"].to_numpy() == pytest.approx([15 - 3.2898, 5 - 3.2898, 25 - 3.2898])
    assert out["angle_high_deg"].to_numpy() == pytest.approx([15 + 3.2898, 5 + 3.2898, 25 + 3.2898])
    for name, value in GAINS.items():
        assert (out[name] == value).all()


def test_many_samples_average_p_hat_over_the_angles_uncertainty(encoder):
    sd = 2.0
    encoder.table = np.array([[0.0, 0.0, 15.0], [0.0, 0.0, 25.0]])  # dry: p ≈ 0.98 (concave), ≈ 0.02 (convex)
    out = predictor(sd, n_samples=4000).predict(images(2), GAINS)
    point = p_true(0, [15.0, 25.0], 0.5)
    # Jensen: the average falls below the point value where the curve is concave, above where it is convex
    assert out["p_hat"][0] < point[0] - 0.005 and out["p_hat"][1] > point[1] + 0.005
    # ... and equals E[p(angle + sd·Z)] (Gauss-Hermite quadrature), within the Monte Carlo error
    x, w = np.polynomial.hermite_e.hermegauss(60)
    expected = [np.sum(w * p_true(0, a + sd * x, 0.5)) / np.sum(w) for a in (15.0, 25.0)]
    assert out["p_hat"].to_numpy() == pytest.approx(expected, abs=0.003)
    # p falls with the angle: its 5 % point is at the angle's 95 % point and the other way round
    assert out["p_low"].to_numpy() == pytest.approx(p_true(0, np.array([15.0, 25.0]) + 1.6449 * sd, 0.5), abs=0.01)
    assert out["p_high"].to_numpy() == pytest.approx(p_true(0, np.array([15.0, 25.0]) - 1.6449 * sd, 0.5),
                                                     abs=0.01)
    assert (out["p_low"] < out["p_hat"]).all() and (out["p_hat"] < out["p_high"]).all()
    # seeded: the same draws again; no spread: the point value
    again = predictor(sd, n_samples=4000).predict(images(2), GAINS)
    assert again["p_hat"].tolist() == out["p_hat"].tolist()
    flat = predictor(0.0, n_samples=50).predict(images(2), GAINS)
    assert flat["p_hat"].to_numpy() == pytest.approx(point, rel=1e-12)


def test_drawn_angles_are_clipped_to_the_ramps_range(encoder):
    encoder.table = np.array([[0.0, 0.0, 0.5]])
    model = FakeModel()
    out = predictor(3.0, model, n_samples=200).predict(images(1), GAINS)
    angles = model.calls[-1][1]["angle_deg"]
    assert angles.min() == 0.0 and angles.max() <= 30.0 and (angles == 0.0).mean() > 0.3
    assert out["angle_low_deg"][0] == 0.0


def test_the_probability_reading_mixes_the_ice_states(encoder):
    encoder.table = np.array([[0.1, 0.3, 12.0]])  # the ice line says dry; P[ice | image] = 0.3
    model = FakeModel()
    prob = predictor(model=model, ice="probability", n_samples=1).predict(images(1), GAINS)
    ice_kw, X = model.calls[-1]
    assert ice_kw == "probability" and (X["ice"] == 0.3).all()
    assert prob["p_hat"][0] == pytest.approx(0.7 * p_true(0, 12.0, 0.5) + 0.3 * p_true(1, 12.0, 0.5), rel=1e-12)
    thr = predictor(model=model, ice="threshold", n_samples=1).predict(images(1), GAINS)
    ice_kw, X = model.calls[-1]
    assert ice_kw == "binary" and (X["ice"] == 0.0).all()
    assert thr["p_hat"][0] == pytest.approx(p_true(0, 12.0, 0.5), rel=1e-12)
    assert thr["p_hat"][0] - prob["p_hat"][0] > 0.05  # the chance of ice costs success


def test_gains_broadcast_and_per_image_gains(encoder):
    encoder.table = np.array([[0.0, 0.0, 18.0], [0.0, 0.0, 18.0], [0.0, 0.0, 18.0]])
    model = FakeModel()
    one = predictor(model=model, n_samples=1).predict(images(3), GAINS)
    assert len(one) == 3 and (model.calls[-1][1]["kp"] == 0.5).all()
    assert one["p_hat"].nunique() == 1
    per_image = pd.DataFrame({"kp": [0.2, 0.5, 1.0], "ki": 0.0, "kd": 0.0})
    each = predictor(model=model, n_samples=1).predict(images(3), per_image)
    assert each["kp"].tolist() == [0.2, 0.5, 1.0]
    assert each["p_hat"].to_numpy() == pytest.approx(p_true(0, 18.0, np.array([0.2, 0.5, 1.0])), rel=1e-12)
    # one image asked at several gains
    sweep = predictor(model=model, n_samples=1).predict(images(1), per_image)
    assert sweep["p_hat"].tolist() == each["p_hat"].tolist() and sweep["angle_deg"].tolist() == [18.0] * 3
    with pytest.raises(ValueError, match="gains has 2 rows for 3 images"):
        predictor(n_samples=1).predict(images(3), per_image.iloc[:2])


def test_gains_out_of_range_or_missing_are_named_before_the_model_is_asked(encoder):
    encoder.table = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 10.0]])
    model = FakeModel()
    p = predictor(model=model)
    with pytest.raises(ValueError, match=r"gains 'kp' \(row 0\) must be a finite number in \[0, 2\]; got 2.5"):
        p.predict(images(2), dict(GAINS, kp=2.5))
    with pytest.raises(ValueError, match=r"gains 'ki' \(row 1\) must be a finite number in \[0, 0.05\]"):
        p.predict(images(2), pd.DataFrame({"kp": [0.5, 0.5], "ki": [0.0, 0.1], "kd": [0.0, 0.0]}))
    with pytest.raises(ValueError, match=r"gains 'kd' \(row 0\) must be a finite number"):
        p.predict(images(2), dict(GAINS, kd=float("nan")))
    with pytest.raises(ValueError, match=r"gains lacks column\(s\) \['kd'\]"):
        p.predict(images(2), {"kp": 0.5, "ki": 0.0})
    with pytest.raises(ValueError, match="gains must be a DataFrame"):
        p.predict(images(2), [0.5, 0.0, 0.0])
    assert model.calls == []


@pytest.mark.parametrize("bad", [images(2).astype(float), images(2)[:, :32, :32], images(1)[0, :, :, :2],
                                 images(1)[0, :, :, 0], np.zeros((64, 64, 3), np.int64)],
                         ids=["float", "32x32", "2 channels", "2-D", "int64"])
def test_wrong_image_shape_or_dtype_is_named(encoder, bad):
    with pytest.raises(ValueError, match=r"images must be uint8 RGB of shape \(n, 64, 64, 3\)"):
        predictor().predict(bad, GAINS)
    assert encoder.seen == []


def test_in_region_is_p_hat_at_least_eta(encoder):
    encoder.table = np.array([[0.0, 0.0, 20.0], [0.0, 0.0, 10.0], [0.0, 0.0, 25.0]])
    eta = float(p_true(0, 20.0, 0.5))  # image 0 sits exactly on the threshold
    out = predictor(n_samples=1, eta=eta).predict(images(3), GAINS)
    assert out["p_hat"][0] == eta
    assert out["in_region"].tolist() == [True, True, False]
    assert out["in_region"].tolist() == (out["p_hat"] >= eta).tolist()


def test_constructor_refuses_bad_settings():
    with pytest.raises(ValueError, match=r"ice must be one of \('threshold', 'probability'\); got 'binary'"):
        predictor(ice="binary")
    with pytest.raises(ValueError, match="n_samples must be a positive integer"):
        predictor(n_samples=0)
    with pytest.raises(ValueError, match="eta"):
        predictor(eta=1.0)


def test_features_through_a_fitted_line_map(encoder):
    rng = np.random.default_rng(0)
    f = pd.DataFrame({"ice": np.tile([0, 1], 20), "angle_deg": rng.uniform(0, 30, 40)})
    z = rng.normal(size=(40, 6))
    z[:, 1] = f["ice"] + 0.05 * rng.normal(size=40)
    z[:, 3] = -0.05 * f["angle_deg"] + 0.03 * rng.normal(size=40)
    fmap = PhysicalFeatureMap(1, 3, method="line").fit(z, f)
    encoder.table = z
    feats = PhysicalPredictor(None, fmap, FakeModel()).features(images(40))
    assert feats["ice"].tolist() == f["ice"].tolist()
    assert np.abs(feats["angle_deg"] - f["angle_deg"]).max() < 3.0
    half = 1.6449 * fmap.angle_sd_
    assert feats["angle_low_deg"].to_numpy() == pytest.approx(np.clip(feats["angle_deg"] - half, 0, 30))
    assert feats["angle_high_deg"].to_numpy() == pytest.approx(np.clip(feats["angle_deg"] + half, 0, 30))


# ------------------------------------------------------------------------ read_image


def _save(path, mode, size, value=100):
    Image.new(mode, size, value if mode in ("L", "P") else (value,) * len(mode)).save(path)
    return path


def test_read_image_takes_a_64_pixel_rgb_file_as_is(tmp_path):
    rgb = (np.arange(64 * 64 * 3) % 251).astype(np.uint8).reshape(64, 64, 3)
    Image.fromarray(rgb).save(tmp_path / "a.png")
    image, note = read_image(tmp_path / "a.png")
    assert note is None and image.dtype == np.uint8 and image.shape == (64, 64, 3)
    assert np.array_equal(image, rgb)
    assert image.flags.writeable  # torch warns about a read-only array


def test_read_image_resizes_a_larger_square_and_says_so(tmp_path):
    image, note = read_image(_save(tmp_path / "big.png", "RGB", (128, 128), value=77))
    assert image.shape == (64, 64, 3) and (image == 77).all()
    assert note == "resized from 128×128 to 64×64 pixels"
    _, near_square = read_image(_save(tmp_path / "near.png", "RGB", (68, 64)))
    assert near_square == "resized from 68×64 to 64×64 pixels"


@pytest.mark.parametrize("make, message", [
    (lambda p: _save(p / "grey.png", "L", (64, 64)), "is L, not RGB"),
    (lambda p: _save(p / "alpha.png", "RGBA", (64, 64)), "is RGBA, not RGB"),
    (lambda p: _save(p / "palette.png", "P", (64, 64)), "is P, not RGB"),
    (lambda p: _save(p / "tiny.png", "RGB", (20, 20)), "is 20×20 pixels; at least 32×32 is needed"),
    (lambda p: _save(p / "wide.png", "RGB", (64, 128)), "is 64×128; the encoder takes a square view"),
    (lambda p: (p / "notes.png").write_text("not a picture") and p / "notes.png", "is not an image PIL can read"),
], ids=["greyscale", "rgba", "palette", "20x20", "64x128", "text file"])
def test_read_image_refuses_what_it_cannot_use(tmp_path, make, message):
    path = make(tmp_path)
    with pytest.raises(ValueError, match=message) as info:
        read_image(path)
    assert str(path) in str(info.value)


def test_read_image_refuses_a_missing_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_image(tmp_path / "nowhere.png")
    with pytest.raises(ValueError, match="is a folder; give a picture file"):
        read_image(tmp_path)


def _png_header(path, width, height):
    """A PNG that declares ``width``×``height`` RGB pixels and holds one empty row: opening reads only the header."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0"))
                     + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("side", [5000, 9600, 15000], ids=["above the limit", "PIL warns", "PIL refuses"])
def test_a_huge_image_is_refused_from_its_header_with_the_limit_named(tmp_path, side, recwarn):
    path = _png_header(tmp_path / "huge.png", side, side)
    with pytest.raises(ValueError, match=r"has more than 16,777,216 pixels \(4096² at most"):
        read_image(path)
    assert not [w for w in recwarn if "DecompressionBomb" in type(w.message).__name__]


# ------------------------------------------------------------------------ the predict command


def _argv(image, *extra, kp="0.5", ki="1e-5", kd="0"):
    return ["predict", "--image", str(image), "--kp", kp, "--ki", ki, "--kd", kd, *extra]


def test_cli_predict_on_a_rendered_physical_image(tmp_path, capsys):
    """The real chain: committed VAE, a ridge map calibrated on 32 physical images (cached), the reference GP."""
    from attainment_lite.mapping.domain import render_physical

    Image.fromarray(render_physical(13.5, 1, seed=3)).save(tmp_path / "ramp.png")
    out = tmp_path / "out.json"
    assert cli.main(_argv(tmp_path / "ramp.png", "--json", str(out))) == 0
    captured = capsys.readouterr()
    result = json.loads(out.read_text())
    assert set(result) == JSON_KEYS | {"in_domain", "domain_p", "reconstruction_error"}
    assert result["in_domain"] is True and result["domain_p"] > 0.05 and "unlike" not in captured.err
    assert result["ice"] == 1 and 0.5 < result["ice_probability"] < 1 and result["ice_value"] >= 0.5
    assert abs(result["angle_deg"] - 13.5) <= 5.0
    low, high = result["angle_interval_deg"]
    assert 0.0 <= low < result["angle_deg"] < high <= 30.0
    assert result["p_interval"][0] <= result["p_hat"] <= result["p_interval"][1]
    assert result["in_region"] == (result["p_hat"] >= 0.8)
    assert result["gains"] == {"kp": 0.5, "ki": 1e-5, "kd": 0.0}
    assert (result["method"], result["ice_reading"], result["note"]) == ("ridge", "threshold", None)
    assert f"angle: {result['angle_deg']:.1f}°" in captured.out
    assert ("inside" if result["in_region"] else "outside") + " the attainment region" in captured.out
    assert "Traceback" not in captured.err and "note:" not in captured.err


@pytest.mark.parametrize("make", [
    lambda: np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8),
    lambda: np.full((64, 64, 3), 128, np.uint8),
], ids=["noise", "flat grey"])
def test_cli_predict_says_when_an_image_is_unlike_the_physical_domain(tmp_path, capsys, make):
    """The real chain: noise and a flat grey frame reconstruct far worse than any calibration image."""
    Image.fromarray(make()).save(tmp_path / "odd.png")
    out = tmp_path / "out.json"
    assert cli.main(_argv(tmp_path / "odd.png", "--json", str(out))) == 0
    err = capsys.readouterr().err
    result = json.loads(out.read_text())
    assert result["in_domain"] is False and result["domain_p"] == pytest.approx(1 / 33)
    assert "warning: this image is unlike the 32 physical calibration images" in err and err.count("\n") == 1


def test_conformal_p_values_rank_a_score_among_the_calibration_scores(monkeypatch):
    from attainment_lite.mapping import novelty

    monkeypatch.setattr(novelty, "reconstruction_error", lambda model, images, z=None: np.asarray(images, float))
    check = novelty.ReconstructionNovelty(alpha=0.05).fit(None, np.arange(1.0, 21.0))  # scores 1..20
    scores, p = check.p_values(np.array([0.5, 10.0, 20.0, 25.0]))
    assert list(scores) == [0.5, 10.0, 20.0, 25.0]
    assert p == pytest.approx([21 / 21, 12 / 21, 2 / 21, 1 / 21])
    with pytest.raises(ValueError, match="at least 20 calibration images"):
        novelty.ReconstructionNovelty(alpha=0.05).fit(None, np.arange(19.0))
    with pytest.raises(RuntimeError, match="not fitted"):
        novelty.ReconstructionNovelty().p_values(np.zeros(1))


def test_cli_predict_passes_its_options_and_prints_the_resize_note(tmp_path, capsys, monkeypatch, encoder):
    encoder.table = np.array([[0.2, 0.3, 0.0], [0.9, 0.7, 12.0]])
    asked = {}

    def fake_default_predictor(**kwargs):
        asked.update(kwargs)
        return predictor(angle_sd=1.0, ice=kwargs["ice"], n_samples=kwargs["n_samples"])

    monkeypatch.setattr(predictor_module, "default_predictor", fake_default_predictor)
    _save(tmp_path / "big.png", "RGB", (128, 128), value=1)  # first pixel 1: the table's second row
    out = tmp_path / "sub" / "r.json"
    argv = _argv(tmp_path / "big.png", "--ice", "probability", "--method", "line", "--samples", "1",
                 "--json", str(out), kp="1.0", ki="0.01", kd="0.002")
    assert cli.main(argv) == 0
    assert asked == {"method": "line", "ice": "probability", "n_samples": 1}
    captured = capsys.readouterr()
    assert captured.err == "note: resized from 128×128 to 64×64 pixels\n"
    result = json.loads(out.read_text())
    p = 0.3 * p_true(0, 12.0, 1.0) + 0.7 * p_true(1, 12.0, 1.0)
    assert result["p_hat"] == pytest.approx(p, rel=1e-12) and result["p_interval"] == [result["p_hat"]] * 2
    assert (result["ice"], result["ice_value"], result["ice_probability"]) == (1, 0.9, 0.7)
    assert result["angle_deg"] == 12.0
    assert result["angle_interval_deg"] == pytest.approx([12.0 - 1.6449, 12.0 + 1.6449])
    assert result["in_region"] is bool(p >= 0.8)
    assert result["gains"] == {"kp": 1.0, "ki": 0.01, "kd": 0.002}
    assert (result["method"], result["ice_reading"]) == ("line", "probability")
    assert result["note"] == "resized from 128×128 to 64×64 pixels"
    assert "ice: 1" in captured.out and "P[ice | image] = 0.70" in captured.out
    assert f"p̂ = {p:.3f}" in captured.out


@pytest.fixture
def no_model(monkeypatch):
    def refuse(**kwargs):
        raise AssertionError("default_predictor must not be called on a user error")

    monkeypatch.setattr(predictor_module, "default_predictor", refuse)


@pytest.mark.parametrize("make, message", [
    (lambda p: p / "missing.png", "no such file"),
    (lambda p: (p / "notes.png").write_text("text") and p / "notes.png", "is not an image PIL can read"),
    (lambda p: _save(p / "grey.png", "L", (64, 64)), "is L, not RGB"),
    (lambda p: _save(p / "tiny.png", "RGB", (20, 20)), "at least 32×32"),
    (lambda p: _save(p / "wide.png", "RGB", (64, 128)), "square view"),
], ids=["missing", "text", "greyscale", "tiny", "not square"])
def test_cli_predict_bad_image_is_one_line_and_exit_2(tmp_path, capsys, no_model, make, message):
    assert cli.main(_argv(make(tmp_path))) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("attainment-lite predict: error: --image ")
    assert message in captured.err and captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert captured.out == ""


@pytest.mark.parametrize("change, message", [
    (dict(kp="2.5"), r"--kp must be a finite number in \[0, 2\]; got 2.5"),
    (dict(ki="0.1"), r"--ki must be a finite number in \[0, 0.05\]; got 0.1"),
    (dict(kd="-0.001"), r"--kd must be a finite number in \[0, 0.01\]; got -0.001"),
    (dict(kd="nan"), "--kd must be a finite number"),
    (dict(extra=["--samples", "0"]), "--samples must be a positive integer; got 0"),
    (dict(extra=["--json", "out.txt"]), "--json must end in .json; got 'out.txt'"),
], ids=["kp", "ki", "kd negative", "kd nan", "samples 0", "json suffix"])
def test_cli_predict_bad_value_exits_2_before_any_model_loads(tmp_path, capsys, no_model, change, message):
    image = _save(tmp_path / "ok.png", "RGB", (64, 64))
    change = dict(change)
    extra = change.pop("extra", [])
    assert cli.main(_argv(image, *extra, **change)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("attainment-lite predict: error: ")
    import re

    assert re.search(message, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.png"]


def test_cli_predict_help_and_bad_choice(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["predict", "--help"])
    assert info.value.code == 0 and "--samples" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        cli.main(["predict", "--image", "x.png", "--kp", "0.5", "--ki", "0", "--kd", "0", "--method", "spline"])
    assert info.value.code == 2 and "invalid choice" in capsys.readouterr().err
