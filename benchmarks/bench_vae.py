"""Beta-VAE: training and encoding throughput, and the committed model's held-out feature accuracy."""

from __future__ import annotations

import time

import torch

from attainment_lite.features import vae
from attainment_lite.features.readout import readout_on_halves
from attainment_lite.features.pretrained import RECIPE, heldout_images, load_pretrained, training_images


def run() -> dict:
    threads = torch.get_num_threads()
    # Training throughput: two epochs of the committed recipe on 2048 of its images (the
    # first epoch includes warm-up of the allocator; the rate is over both).
    images, _ = training_images()
    sample = images[:2048]
    torch.manual_seed(0)
    model = vae.BetaVAE(latent_dim=RECIPE["latent_dim"], beta=RECIPE["beta"], dropout=RECIPE["dropout"],
                        dropout_layers=RECIPE["dropout_layers"])
    t0 = time.perf_counter()
    vae.train_vae(sample, epochs=2, batch_size=RECIPE["batch_size"], lr=RECIPE["lr"], seed=0, model=model,
                  progress=False, device="cpu")
    train_rate = 2 * len(sample) / (time.perf_counter() - t0)

    # The committed model on 2000 fresh images: encoding rate, and the chosen latents' accuracy.
    committed, meta = load_pretrained()
    held, factors = heldout_images(2000, seed=1, n_jobs=2)
    vae.encode(committed, held[:256])  # warm-up
    t0 = time.perf_counter()
    z = vae.encode(committed, held)
    encode_rate = len(held) / (time.perf_counter() - t0)
    choice = vae.choose_latents(z, factors[["ice", "angle_deg"]])
    row = {"threads": threads, "train_images_per_s": round(train_rate, 1),
           "encode_images_per_s": round(encode_rate, 1),
           "ice_latent": choice["ice"], "angle_latent": choice["angle_deg"]}
    if choice["ice"] is None or choice["angle_deg"] is None:
        row.update(ice_accuracy=float("nan"), angle_mae_deg=float("nan"), angle_r2=float("nan"))
        return row
    _, scores = readout_on_halves(z, factors, choice)
    row.update(ice_accuracy=round(scores["ice_accuracy"], 4), angle_mae_deg=round(scores["angle_mae_deg"], 3),
               angle_r2=round(scores["angle_r2"], 4))
    return row
