"""The committed Beta-VAE: its recipe, retraining it (``make model``), loading it checked.

Training the paper's Beta-VAE takes about 25 minutes on one CPU thread, too long for a
chapter run in class or in CI, so one trained model is committed as
``data/vae.pt`` (weights, about 2 MB) with a provenance sidecar
``data/vae.pt.provenance.json`` that records the recipe below, the versions, the
latent choice made on held-out images, the held-out scores and the file's SHA-256.
:func:`train_pretrained` regenerates it from :data:`RECIPE`; :func:`load_pretrained`
refuses a file whose hash does not match its sidecar.
"""

from __future__ import annotations

import os
from pathlib import Path
import time

from ..paths import CACHE_DIR, DATA_DIR
from ..runs.provenance import write_provenance
from .images import load_or_make_images
from .readout import readout_on_halves

__all__ = ["RECIPE", "MODEL_PATH", "train_pretrained", "load_pretrained", "training_images",
           "heldout_images"]

#: Where the committed model lives.
MODEL_PATH = DATA_DIR / "vae.pt"

#: How the committed model is made: the paper's architecture, β and dropout, trained at
#: β throughout, on the images of the mast camera (see book/features.md).
RECIPE: dict = {
    "n_images": 8000,         # images of load_or_make_images(n_images, image_seed)
    "image_seed": 0,
    "n_train": 6000,          # the first n_train train the model, the rest choose its latents
    "latent_dim": 32,
    "beta": 20.0,
    "dropout": 0.5,
    "dropout_layers": "all",  # 0.5 after every hidden layer, as in the paper
    "beta_warmup_epochs": 0,  # the paper trains at β throughout
    "epochs": 60,
    "batch_size": 64,
    "lr": 1e-3,
    "seed": 0,
    "threads": 1,             # one thread: the run is reproducible on one machine
}


def training_images(cache_dir: str | os.PathLike = CACHE_DIR, n_jobs: int = 2):
    """The recipe's image set (images, factors), rendered once and cached."""
    return load_or_make_images(RECIPE["n_images"], RECIPE["image_seed"], cache_dir, n_jobs=n_jobs)


def heldout_images(n: int, seed: int = 1, cache_dir: str | os.PathLike = CACHE_DIR, n_jobs: int = 1):
    """Fresh images (another seed than training) for scoring a model: (images, factors)."""
    if seed == RECIPE["image_seed"]:
        raise ValueError(f"seed must differ from the training images' seed {RECIPE['image_seed']}")
    return load_or_make_images(n, seed, cache_dir, n_jobs=n_jobs)


def train_pretrained(path: str | os.PathLike | None = None, *, recipe: dict | None = None,
                     cache_dir: str | os.PathLike = CACHE_DIR, progress: bool = True) -> Path:
    """Train a Beta-VAE by ``recipe`` (default :data:`RECIPE`) and write it with its sidecar.

    After training, the latents are chosen automatically on the recipe's held-out
    images (:func:`attainment_lite.features.vae.choose_latents`), and the chosen ice and
    angle latents are scored there; choice and scores go into the checkpoint's
    ``meta`` and the sidecar.
    """
    # deferred: torch costs about 2 s at import
    import torch

    # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
    from . import vae

    path = MODEL_PATH if path is None else path
    given = {} if recipe is None else dict(recipe)
    unknown = set(given) - set(RECIPE)
    if unknown:
        raise ValueError(f"recipe has unknown key(s) {sorted(unknown)}; known: {sorted(RECIPE)}")
    r = {**RECIPE, **given}
    torch.set_num_threads(int(r["threads"]))
    images, factors = load_or_make_images(int(r["n_images"]), int(r["image_seed"]), cache_dir, n_jobs=2)
    n_train = int(r["n_train"])
    t0 = time.perf_counter()
    model, history = vae.train_vae(images[:n_train], epochs=int(r["epochs"]), batch_size=int(r["batch_size"]),
                                   lr=float(r["lr"]), seed=int(r["seed"]), latent_dim=int(r["latent_dim"]),
                                   beta=float(r["beta"]), dropout=float(r["dropout"]),
                                   dropout_layers=r["dropout_layers"],
                                   beta_warmup_epochs=int(r["beta_warmup_epochs"]), progress=progress)
    train_s = time.perf_counter() - t0
    held_images, held = images[n_train:], factors.iloc[n_train:].reset_index(drop=True)
    z, logvar = vae.encode(model, held_images, return_logvar=True)
    mi = vae.mutual_information_matrix(z, held[["ice", "angle_deg"]], seed=0)
    choice = vae.choose_latents(z, held[["ice", "angle_deg"]], mi=mi)
    scores: dict = {}
    if choice["ice"] is not None and choice["angle_deg"] is not None:
        _, scores = readout_on_halves(z, held, choice)
    meta = {"recipe": r, "choice": choice, "heldout_scores": scores,
            "collapsed_latents": vae.collapsed_latents(z, logvar=logvar).tolist(),
            "mi": {c: mi[c].round(4).tolist() for c in mi.columns},
            "train_seconds": train_s, "train_images_per_s": len(history) * n_train / train_s,
            "history": history.to_dict(orient="list")}
    path = vae.save_checkpoint(model, path, meta=meta)
    write_provenance(path, generator="attainment_lite.features.pretrained.train_pretrained / make model",
                     arguments={"recipe": r, "choice": choice, "heldout_scores": scores},
                     seed=int(r["seed"]))
    return path


def load_pretrained(path: str | os.PathLike = MODEL_PATH):
    """The committed model (eval mode, CPU) and its meta, after checking its sidecar's SHA-256.

    :func:`attainment_lite.features.vae.load_checkpoint` does the check (and refuses NaN weights
    or a foreign file); here the sidecar is required, so a model without one is refused
    with a FileNotFoundError.
    """
    # deferred: imports torch (about 2 s): only the work that needs the encoder pays for it
    from . import vae

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing; retrain it with `make model`")
    return vae.load_checkpoint(path, require_sidecar=True)
