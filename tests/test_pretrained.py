"""Tests of the committed Beta-VAE: provenance check, the automatic choice on it, retraining."""

import json
import shutil

import pytest

from attainment_lite.features import vae
from attainment_lite.features.readout import LatentReadout
from attainment_lite.features.pretrained import (MODEL_PATH, RECIPE, heldout_images, load_pretrained,
    train_pretrained)


@pytest.fixture(scope="module")
def committed():
    return load_pretrained()


def test_the_committed_model_loads_with_its_recipe_and_choice(committed):
    model, meta = committed
    assert isinstance(model, vae.BetaVAE) and not model.training
    assert model.config()["beta"] == RECIPE["beta"] == 20.0 and model.latent_dim == 32
    assert meta["recipe"] == RECIPE
    assert meta["choice"]["ice"] is not None and meta["choice"]["angle_deg"] is not None
    assert MODEL_PATH.stat().st_size < 5e6  # a few MB at most


def test_automatic_choice_finds_the_committed_latents_on_fresh_images(committed):
    model, meta = committed
    # 600 images of another seed than training: the features chapter's CI set, cached for it
    images, factors = heldout_images(600, seed=1, n_jobs=2)
    z = vae.encode(model, images)
    choice = vae.choose_latents(z, factors[["ice", "angle_deg"]])
    assert choice == {"ice": meta["choice"]["ice"], "angle_deg": meta["choice"]["angle_deg"]}
    scores = LatentReadout(choice["ice"], choice["angle_deg"]).fit(z[:300], factors.iloc[:300]).score(
        z[300:], factors.iloc[300:])
    assert scores["ice_accuracy"] >= 0.9 and scores["angle_mae_deg"] <= 3.5


def test_a_changed_model_file_is_refused(tmp_path):
    copy = tmp_path / "vae.pt"
    shutil.copy(MODEL_PATH, copy)
    shutil.copy(MODEL_PATH.with_name(MODEL_PATH.name + ".provenance.json"), tmp_path / "vae.pt.provenance.json")
    load_pretrained(copy)  # the untouched copy loads
    data = bytearray(copy.read_bytes())
    data[len(data) // 2] ^= 0xFF
    copy.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="sha256"):
        load_pretrained(copy)
    with pytest.raises(FileNotFoundError, match="make model"):
        load_pretrained(tmp_path / "missing.pt")


def test_the_committed_model_needs_its_sidecar(tmp_path):
    copy = tmp_path / "vae.pt"
    shutil.copy(MODEL_PATH, copy)
    vae.load_checkpoint(copy)  # a plain checkpoint may lack a sidecar...
    with pytest.raises(FileNotFoundError, match="no provenance sidecar vae.pt.provenance.json"):
        load_pretrained(copy)  # ...the committed model may not


def test_retraining_writes_a_checkpoint_with_its_sidecar(tmp_path):
    recipe = dict(RECIPE, n_images=40, n_train=32, epochs=1, beta_warmup_epochs=1, batch_size=16)
    path = train_pretrained(tmp_path / "tiny.pt", recipe=recipe, cache_dir=tmp_path, progress=False)
    model, meta = load_pretrained(path)
    assert meta["recipe"] == recipe and len(meta["history"]["epoch"]) == 1
    side = json.loads(path.with_name("tiny.pt.provenance.json").read_text())
    assert side["arguments"]["recipe"] == recipe and side["n_rows"] is None
    with pytest.raises(ValueError, match="unknown key"):
        train_pretrained(tmp_path / "x.pt", recipe={"epochs": 1, "betta": 3}, cache_dir=tmp_path)
