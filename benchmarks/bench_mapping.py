"""Sim-to-physical mapping: held-out feature error of each map, the learning curve, end-to-end log-loss and cost.

Physical images of the book's domain (:mod:`attainment_lite.mapping.domain`), factors
drawn with the bench's seed: a calibration pool of :data:`N_POOL` and :data:`N_TEST`
held-out images. Read-outs (all on the committed VAE's chosen latents):

- ``*_unmapped``: the simulated read-out of the features chapter (fitted on simulated
  held-out images), applied to physical images unchanged;
- ``ice_accuracy``, ``angle_mae_deg``: the paper's four-image map
  (:func:`attainment_lite.mapping.maps.four_image_map`);
- ``learning_curve``: least-squares lines and ridge on k = 8, 16, 32 images from the
  pool, each k drawn :data:`REPEATS` times (mean, and the 5–95 % range of the angle MAE);
- ``log_loss_images`` / ``log_loss_true``: :data:`N_TRIALS` held-out trials of the
  committed 2048-trial sweep (the nominal twin), each with the physical image of its
  ramp, through :class:`~attainment_lite.mapping.predictor.PhysicalPredictor` (the
  book's default: ridge, k = 32, threshold ice, 64 angle draws) against the reference
  GP at the true features; also the other readings;
- ``ms_per_image``: encode + map + predict for one image at a time (median of
  :data:`N_TIMED` calls, after a warm-up), and batched;
- ``ablation``: the four-image map's, a least-squares line's and ridge's angle MAE on
  the simulated domain, with each part of the physical domain alone (camera pose,
  sensor, light, surfaces), and with all of them.

``ATTAINMENT_BENCH_QUICK=1``: small sizes.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from attainment_lite.mapping import evaluation, maps
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.features.readout import LatentReadout
from attainment_lite.features.images import draw_factors
from attainment_lite.mapping.camera import PhysicalCamera
from attainment_lite.mapping.domain import PhysicalScene, physical_images, physical_set
from attainment_lite.mapping.predictor import PhysicalPredictor
from attainment_lite.features.pretrained import heldout_images, load_pretrained
from attainment_lite.regions.reference_model import reference_model
from attainment_lite.features.vae import encode

BENCH_SEED = 20261217  # not a seed the tests or the chapter draw from
QUICK = os.environ.get("ATTAINMENT_BENCH_QUICK") == "1"
N_POOL = 100 if QUICK else 300
N_TEST = 100 if QUICK else 600
N_TRIALS = 100 if QUICK else 400
REPEATS = 5 if QUICK else 30
N_TIMED = 20 if QUICK else 200
N_ABLATION = 80 if QUICK else 300


def _ablation(model, ice, angle, factors, four) -> list[dict]:
    c, n = PhysicalCamera(), PhysicalCamera.neutral()
    s, ns = PhysicalScene(), PhysicalScene.neutral()
    parts = {
        "none (the simulated domain)": (ns, n),
        "camera pose": (ns, replace(n, height_m=c.height_m, pitch_deg=c.pitch_deg, fov_deg=c.fov_deg)),
        "sensor": (ns, replace(c, height_m=n.height_m, pitch_deg=n.pitch_deg, fov_deg=n.fov_deg)),
        "light": (replace(ns, light_direction=s.light_direction, light_colour=s.light_colour, shadows=True), n),
        "surfaces": (replace(ns, ice_rgb=s.ice_rgb, ice_speckle=s.ice_speckle, ice_glare=s.ice_glare,
                             plank_rgb=s.plank_rgb, plank_grain=s.plank_grain), n),
        "all": (s, c),
    }
    rows = []
    for name, (scene, camera) in parts.items():
        z = encode(model, physical_set(len(factors), BENCH_SEED + 5, scene=scene, camera=camera,
                                                          factors=factors)[0])
        z4 = encode(model, physical_images(four, scene=scene, camera=camera, seed=BENCH_SEED + 7))
        half = len(z) // 2
        four_map = maps.four_image_map(z4, four, ice, angle)
        line = maps.PhysicalFeatureMap(ice, angle, method="line").fit(z[:half], factors.iloc[:half])
        ridge = maps.PhysicalFeatureMap(ice, angle, method="ridge").fit(z[:half], factors.iloc[:half])
        test = factors.iloc[half:]
        four_score = four_map.score(z[half:], test)
        rows.append({"domain part": name, "four_image_mae_deg": four_score["angle_mae_deg"],
                     "four_image_ice_accuracy": four_score["ice_accuracy"],
                     "line_mae_deg": line.score(z[half:], test)["angle_mae_deg"],
                     "ridge_mae_deg": ridge.score(z[half:], test)["angle_mae_deg"], "k": half})
    return rows


def run() -> dict:
    model, meta = load_pretrained()
    ice, angle = meta["choice"]["ice"], meta["choice"]["angle_deg"]
    factors = draw_factors(N_POOL + N_TEST, BENCH_SEED)
    images, factors = physical_set(len(factors), BENCH_SEED, factors=factors)
    z = encode(model, images)
    z_pool, f_pool = z[:N_POOL], factors.iloc[:N_POOL].reset_index(drop=True)
    z_test, f_test = z[N_POOL:], factors.iloc[N_POOL:].reset_index(drop=True)

    sim_images, sim_factors = heldout_images(2000, seed=1, n_jobs=2)
    sim_readout = LatentReadout(ice, angle).fit(encode(model, sim_images), sim_factors)
    four = maps.calibration_factors()
    z4 = encode(model, physical_images(four, seed=BENCH_SEED + 7))
    four_map = maps.four_image_map(z4, four, ice, angle)
    rng = np.random.default_rng(BENCH_SEED)
    while True:
        k32 = rng.choice(N_POOL, 32, replace=False)
        if 2 <= f_pool.ice.iloc[k32].sum() <= 30:
            break
    ridge32 = maps.PhysicalFeatureMap(ice, angle, method="ridge").fit(z_pool[k32], f_pool.iloc[k32])
    line32 = maps.PhysicalFeatureMap(ice, angle, method="line").fit(z_pool[k32], f_pool.iloc[k32])
    errors = evaluation.feature_errors({"unmapped": sim_readout, "four": four_map, "ridge32": ridge32,
                                                "line32": line32}, z_test, f_test, seed=BENCH_SEED)
    curve = evaluation.learning_curve(z_pool, f_pool, z_test, f_test, ks=(8, 16, 32), repeats=REPEATS,
                                              ice_latent=ice, angle_latent=angle, seed=BENCH_SEED)

    gp = reference_model()
    trials = load_dataset("sweep2000").iloc[-N_TRIALS:].reset_index(drop=True)
    tf = draw_factors(N_TRIALS, BENCH_SEED + 11)
    tf["ice"], tf["angle_deg"] = trials["ice"].to_numpy(), trials["angle_deg"].to_numpy()
    trial_images, _ = physical_set(N_TRIALS, BENCH_SEED + 11, factors=tf)
    gains = trials[["kp", "ki", "kd"]]
    default = PhysicalPredictor(model, ridge32, gp, seed=BENCH_SEED)
    readings = {"ridge32 threshold": default,
                "ridge32 probability": PhysicalPredictor(model, ridge32, gp, ice="probability", seed=BENCH_SEED),
                "ridge32 threshold, no propagation": PhysicalPredictor(model, ridge32, gp, n_samples=1),
                "four-image threshold": PhysicalPredictor(model, four_map, gp, seed=BENCH_SEED),
                "four-image probability": PhysicalPredictor(model, four_map, gp, ice="probability", seed=BENCH_SEED),
                "line32 threshold": PhysicalPredictor(model, line32, gp, seed=BENCH_SEED)}
    cost = evaluation.end_to_end(trials, {k: p.predict(trial_images, gains)["p_hat"] for k, p in readings.items()},
                                         gp, seed=BENCH_SEED)

    default.predict(trial_images[:1], gains.iloc[:1])  # warm-up
    times = []
    for i in range(N_TIMED):
        t0 = time.perf_counter()
        default.predict(trial_images[i % N_TRIALS], gains.iloc[[i % N_TRIALS]])
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    default.predict(trial_images, gains)
    batched_ms = 1000 * (time.perf_counter() - t0) / N_TRIALS

    ablation = _ablation(model, ice, angle, draw_factors(N_ABLATION, BENCH_SEED + 5), four)
    e = errors
    return {
        "ice_accuracy": float(e.loc["four", "ice_accuracy"]),
        "angle_mae_deg": float(e.loc["four", "angle_mae_deg"]),
        "ice_accuracy_unmapped": float(e.loc["unmapped", "ice_accuracy"]),
        "angle_mae_deg_unmapped": float(e.loc["unmapped", "angle_mae_deg"]),
        "feature_errors": e.reset_index().to_dict("records"),
        "learning_curve": curve.to_dict("records"),
        "log_loss_images": float(cost.loc["ridge32 threshold", "log_loss"]),
        "log_loss_true": float(cost.loc["true", "log_loss"]),
        "end_to_end": cost.reset_index().to_dict("records"),
        "ms_per_image": float(1000 * np.median(times)),
        "ms_per_image_batched": float(batched_ms),
        "ablation": ablation,
        "n_test_images": int(len(z_test)), "n_trials": int(N_TRIALS), "quick": QUICK,
    }
