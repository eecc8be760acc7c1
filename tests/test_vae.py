"""Tests of the Beta-VAE: training, encoding, checkpoints, latent choice and evaluation.

Training runs at tiny sizes through the same code path as the book's full run.
"""

import argparse
import json
import math
import pickle
import re
import struct
import zipfile

import numpy as np
import pytest
import torch

from attainment_lite.features.images import make_images
from attainment_lite.runs.provenance import provenance_path, write_provenance
from attainment_lite.features.vae import (BetaVAE, by_hand, choose_latents, collapsed_latents, decode,
    encode, load_checkpoint, mutual_information_matrix, save_checkpoint, train_vae, traverse)

from conftest import synthetic_latents


@pytest.fixture(scope="module")
def images():
    return make_images(48, seed=11)


@pytest.fixture(scope="module")
def trained(images):
    return train_vae(images[0], epochs=4, batch_size=16, lr=2e-3, seed=0, progress=False, device="cpu")


def test_architecture_maps_64_pixels_to_the_latent_and_back():
    m = BetaVAE(latent_dim=8).eval()
    x = torch.rand(2, 3, 64, 64)
    logits, mu, logvar = m(x)
    assert logits.shape == x.shape and mu.shape == logvar.shape == (2, 8)
    convs = [l for l in m.encoder if isinstance(l, torch.nn.Conv2d)]
    deconvs = [l for l in m.decoder if isinstance(l, torch.nn.ConvTranspose2d)]
    assert len(convs) == 5 and len(deconvs) == 5
    assert sum(isinstance(l, torch.nn.BatchNorm2d) for l in m.encoder) == 5
    assert all(l.p == 0.5 for l in m.modules() if isinstance(l, torch.nn.Dropout))


def test_dropout_can_sit_next_to_the_code_only_with_the_same_state_dict_keys():
    ends = BetaVAE(latent_dim=8, dropout_layers="ends")
    rates = [l.p for l in ends.modules() if isinstance(l, torch.nn.Dropout)]
    assert rates == [0, 0, 0, 0, 0.5, 0.5, 0, 0, 0]  # encoder's last, decoder's first
    assert ends.state_dict().keys() == BetaVAE(latent_dim=8).state_dict().keys()
    with pytest.raises(ValueError, match="dropout_layers"):
        BetaVAE(dropout_layers="middle")


def test_kl_warm_up_raises_beta_linearly_and_the_callback_sees_each_epoch(images):
    seen = []
    _, hist = train_vae(images[0][:32], epochs=4, batch_size=16, seed=3, beta=8.0, beta_warmup_epochs=2,
                        progress=False, device="cpu",
                        on_epoch_end=lambda epoch, model, row: seen.append((epoch, model.training, row["beta"])))
    assert hist["beta"].tolist() == [4.0, 8.0, 8.0, 8.0]
    assert seen == [(1, False, 4.0), (2, False, 8.0), (3, False, 8.0), (4, False, 8.0)]
    with pytest.raises(ValueError, match="beta_warmup_epochs"):
        train_vae(images[0][:32], epochs=1, seed=0, beta_warmup_epochs=-1, progress=False)


def test_a_few_training_steps_lower_the_loss(trained):
    _, hist = trained
    assert list(hist.columns[:5]) == ["epoch", "beta", "loss", "recon", "kl"]
    assert len(hist) == 4
    assert hist["loss"].iloc[-1] < hist["loss"].iloc[0]


def test_training_is_reproducible_for_a_seed(images):
    _, h1 = train_vae(images[0][:32], epochs=1, batch_size=16, seed=3, progress=False, device="cpu")
    _, h2 = train_vae(images[0][:32], epochs=1, batch_size=16, seed=3, progress=False, device="cpu")
    np.testing.assert_allclose(h1["loss"], h2["loss"], rtol=1e-6)


def test_encoding_is_deterministic_in_eval_mode(trained, images):
    model, _ = trained
    z1 = encode(model, images[0])
    z2 = encode(model, images[0], batch_size=7)
    assert z1.shape == (48, 32)
    np.testing.assert_allclose(z1, z2, rtol=1e-5, atol=1e-6)
    assert not model.training


def test_decode_and_traverse_give_images_in_unit_range(trained, images):
    model, _ = trained
    out = decode(model, np.zeros((3, 32)))
    assert out.shape == (3, 64, 64, 3) and out.min() >= 0 and out.max() <= 1
    tr = traverse(model, images[0][0], [0, 5], np.linspace(-2, 2, 4))
    assert tr.shape == (2, 4, 64, 64, 3)
    with pytest.raises(ValueError, match="latent index"):
        traverse(model, images[0][0], [40], [0.0])


def test_checkpoint_round_trips_weights_and_meta(trained, images, tmp_path):
    model, _ = trained
    path = save_checkpoint(model, tmp_path / "m.pt", meta={"seed": 0, "n_images": 48, "note": "tiny"})
    loaded, meta = load_checkpoint(path)
    assert meta == {"seed": 0, "n_images": 48, "note": "tiny"}
    assert loaded.config() == model.config()
    np.testing.assert_allclose(encode(loaded, images[0]), encode(model, images[0]), rtol=1e-5, atol=1e-6)


class _Foreign:
    pass


@pytest.mark.parametrize("kind", ["corrupt", "empty", "foreign_pickle", "other_state_dict", "missing_keys",
                                  "wrong_shapes"])
def test_a_file_that_is_not_a_checkpoint_is_refused_naming_it(tmp_path, kind):
    path = tmp_path / f"{kind}.pt"
    if kind == "corrupt":
        path.write_bytes(b"\x80\x04not a checkpoint at all" * 10)
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "foreign_pickle":
        path.write_bytes(pickle.dumps(argparse.Namespace(a=1)))
    elif kind == "other_state_dict":
        torch.save(torch.nn.Linear(3, 2).state_dict(), path)
    elif kind == "missing_keys":
        save_checkpoint(BetaVAE(latent_dim=4), path, meta={})
        blob = torch.load(path, weights_only=True)
        del blob["state_dict"]["to_stats.weight"]
        torch.save(blob, path)
    elif kind == "wrong_shapes":
        save_checkpoint(BetaVAE(latent_dim=4), path, meta={})
        blob = torch.load(path, weights_only=True)
        blob["config"]["latent_dim"] = 8
        torch.save(blob, path)
    with pytest.raises(ValueError, match=kind) as info:
        load_checkpoint(path)
    assert "expected a Beta-VAE checkpoint" in str(info.value)


def test_meta_that_cannot_be_loaded_safely_is_refused(tmp_path):
    with pytest.raises(ValueError, match="meta"):
        save_checkpoint(BetaVAE(latent_dim=4), tmp_path / "m.pt", meta={"x": _Foreign()})


# -- integrity of checkpoints: structure, finite weights, the sidecar's checksum --------------


def _small_checkpoint(path, meta=None):
    torch.manual_seed(0)
    return save_checkpoint(BetaVAE(latent_dim=4), path, meta={"note": "small"} if meta is None else meta)


def _rewrite(path, change):
    """Load a checkpoint's raw dict, let ``change`` edit it, save it back (no checks on the way)."""
    blob = torch.load(path, weights_only=True)
    change(blob)
    torch.save(blob, path)


def _flip_a_weight_byte(path):
    """Flip one byte in the middle of the largest tensor record of the zip; return that record's name."""
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        big = max(zf.infolist(), key=lambda i: i.file_size)
    assert big.compress_type == zipfile.ZIP_STORED and "/data/" in big.filename
    name_len, extra_len = struct.unpack("<HH", raw[big.header_offset + 26:big.header_offset + 30])
    start = big.header_offset + 30 + name_len + extra_len
    raw[start + big.file_size // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    return big.filename


@pytest.mark.parametrize("key, value, word", [("encoder.0.weight", math.nan, "NaN"),
                                              ("to_stats.bias", math.inf, "inf"),
                                              ("encoder.1.running_var", -math.inf, "inf")])
def test_checkpoint_with_non_finite_weights_is_refused_naming_the_tensor(tmp_path, key, value, word):
    path = _small_checkpoint(tmp_path / "bad.pt")

    def poison(blob):
        blob["state_dict"][key].view(-1)[0] = value
        blob["state_dict"]["decoder.9.weight"].view(-1)[0] = math.nan  # a later one: the first is named

    _rewrite(path, poison)
    with pytest.raises(ValueError, match=re.escape(str(path))) as info:
        load_checkpoint(path)
    assert f"weights must be finite; {key} holds {word}" in str(info.value)
    assert "decoder.9.weight" not in str(info.value)


def test_checkpoint_with_nan_weights_is_refused_naming_the_tensor(tmp_path):
    path = _small_checkpoint(tmp_path / "nan.pt")
    _rewrite(path, lambda blob: blob["state_dict"]["encoder.0.weight"].view(-1).__setitem__(3, math.nan))
    with pytest.raises(ValueError, match=r"nan\.pt.*weights must be finite; encoder\.0\.weight holds NaN"):
        load_checkpoint(path)


@pytest.mark.parametrize("meta, expected", [([1, 2], "meta must be a dict"),
                                            ("a note", "meta must be a dict"),
                                            ({1: "a"}, "meta keys must be strings"),
                                            ({"w": torch.zeros(2)}, "got Tensor")])
def test_checkpoint_whose_meta_is_not_a_dict_of_plain_data_is_refused_naming_the_file(tmp_path, meta, expected):
    path = _small_checkpoint(tmp_path / "meta.pt")
    _rewrite(path, lambda blob: blob.__setitem__("meta", meta))
    with pytest.raises(ValueError, match=re.escape(str(path))) as info:
        load_checkpoint(path)
    assert expected in str(info.value)


@pytest.mark.parametrize("change, expected", [
    (lambda sd: sd.__setitem__("to_stats.bias", [0.0] * 8), "to_stats.bias is a list, not a tensor"),
    (lambda sd: sd.__setitem__("encoder.0.extra", torch.zeros(1)), "unexpected key(s) ['encoder.0.extra']"),
    (lambda sd: sd.pop("from_z.bias"), "missing key(s) ['from_z.bias']"),
    (lambda sd: sd.__setitem__("from_z.bias", torch.zeros(3)), "from_z.bias has shape (3,), expected (512,)"),
])
def test_checkpoint_whose_state_dict_is_not_this_architectures_is_refused_naming_the_file(tmp_path, change,
                                                                                         expected):
    path = _small_checkpoint(tmp_path / "sd.pt")
    _rewrite(path, lambda blob: change(blob["state_dict"]))
    with pytest.raises(ValueError, match=re.escape(str(path))) as info:
        load_checkpoint(path)
    assert expected in str(info.value)


def test_a_good_checkpoint_with_its_sidecar_loads(tmp_path):
    path = _small_checkpoint(tmp_path / "good.pt", meta={"seed": 0, "scores": [0.5, 1.0]})
    write_provenance(path, generator="test", arguments={}, seed=0)
    model, meta = load_checkpoint(path)
    assert meta == {"seed": 0, "scores": [0.5, 1.0]} and model.latent_dim == 4 and not model.training
    assert load_checkpoint(path, require_sidecar=True)[1] == meta


def test_a_checkpoint_changed_after_its_sidecar_was_written_is_refused(tmp_path):
    path = _small_checkpoint(tmp_path / "m.pt")
    write_provenance(path, generator="test", arguments={}, seed=0)
    _flip_a_weight_byte(path)
    with pytest.raises(ValueError, match=re.escape(str(path))) as info:
        load_checkpoint(path)
    assert "sha256" in str(info.value) and "changed after it was made" in str(info.value)
    # the checksum is checked before the content: a replaced file is refused for that, not for its NaNs
    _small_checkpoint(path)
    _rewrite(path, lambda blob: blob["state_dict"]["encoder.0.weight"].view(-1).__setitem__(0, math.nan))
    with pytest.raises(ValueError, match="changed after it was made"):
        load_checkpoint(path)


@pytest.mark.parametrize("kind", ["truncated", "list", "no_sha256", "sha256_not_a_digest", "binary"])
def test_a_corrupt_sidecar_is_refused_naming_it(tmp_path, kind):
    path = _small_checkpoint(tmp_path / "m.pt")
    side = write_provenance(path, generator="test", arguments={}, seed=0)
    record = json.loads(side.read_text())
    if kind == "truncated":
        side.write_text(side.read_text()[:40])
    elif kind == "list":
        side.write_text(json.dumps([record]))
    elif kind == "no_sha256":
        del record["sha256"]
        side.write_text(json.dumps(record))
    elif kind == "sha256_not_a_digest":
        record["sha256"] = 12
        side.write_text(json.dumps(record))
    elif kind == "binary":
        side.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match=re.escape(str(side))):
        load_checkpoint(path)


def test_a_required_sidecar_that_is_missing_is_an_error(tmp_path):
    path = _small_checkpoint(tmp_path / "m.pt")
    assert not provenance_path(path).exists()
    load_checkpoint(path)  # optional by default
    with pytest.raises(FileNotFoundError, match=re.escape(provenance_path(path).name)):
        load_checkpoint(path, require_sidecar=True)


def test_a_flipped_weight_byte_without_a_sidecar_loads_altered_weights_silently(tmp_path):
    """Measured on torch 2.13: the zip's CRC-32 of a tensor record is not checked on load.

    So only a sidecar catches such a change (see the test above); if torch starts
    checking, this test fails and load_checkpoint's docstring must say so instead.
    """
    path = _small_checkpoint(tmp_path / "m.pt")
    before = torch.load(path, weights_only=True)["state_dict"]
    _flip_a_weight_byte(path)
    model, _ = load_checkpoint(path)  # no error: torch does not see it
    after = model.state_dict()
    changed = [k for k in before if not torch.equal(before[k], after[k])]
    assert len(changed) == 1 and torch.isfinite(after[changed[0]]).all()


def test_choice_picks_the_latent_that_carries_each_factor():
    z, f = synthetic_latents()
    mi = mutual_information_matrix(z, f, seed=0)
    assert mi.shape == (8, 2) and mi.to_numpy().min() >= 0 and mi.to_numpy().max() <= 1
    assert mi["ice"].idxmax() == 5 and mi["angle_deg"].idxmax() == 2
    assert choose_latents(z, f, mi=mi) == {"ice": 5, "angle_deg": 2}


def test_choice_returns_none_when_no_latent_is_informative():
    z, f = synthetic_latents(informative=False)
    assert choose_latents(z, f, seed=0) == {"ice": None, "angle_deg": None}


def test_choice_returns_none_when_two_latents_share_the_factor():
    z, f = synthetic_latents()
    z[:, 3] = z[:, 2] + 0.01 * np.random.default_rng(1).normal(size=len(z))  # entangled copy
    assert choose_latents(z, f, seed=0)["angle_deg"] is None


def test_collapsed_latents_are_found_and_never_chosen():
    z, f = synthetic_latents()
    assert collapsed_latents(z).tolist() == [6]
    z[:, 6] = 1e-4 * f["angle_deg"]  # perfectly informative but collapsed in scale
    assert choose_latents(z, f, seed=0)["angle_deg"] == 2


def test_by_hand_checks_indices():
    assert by_hand(ice=3, angle_deg=7) == {"ice": 3, "angle_deg": 7}
    with pytest.raises(ValueError, match="ice"):
        by_hand(ice=40)
