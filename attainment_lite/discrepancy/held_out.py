"""Measure the gain: does the extended simulator predict measured trials it has not seen better?

The measured trials are split once (seeded): the *training* part fits φ̂ and the two
models that learn from measurements, the *test* part scores every model. Four
models of p̂(x), each an answer a practitioner could give:

- ``nominal``: the nominal simulator's model (no measurements used);
- ``extended``: the simulator extended by the named effect at φ̂ (fitted on the
  training part), re-simulated and refitted (:func:`~attainment_lite.discrepancy.extension.extend`);
- ``correction``: the nominal model plus a GP on its probit-scale residual, fitted to
  the training trials -- the Kennedy–O'Hagan style baseline (probit rather than logit,
  the performance model's link);
- ``extended_correction``: the full Kennedy–O'Hagan model, the *extended* simulator plus
  a discrepancy GP on its probit residual, fitted to the training trials;
- ``measured_only``: a performance model fitted to the training trials alone.

Scores on the test part: log-loss and Brier score with percentile bootstrap intervals
over test trials, and each model's log-loss gain over the nominal one with a paired
bootstrap interval (the same resampled trials for both). With a model of the truth
(e.g. fitted to a dense sweep of the twin), also the agreement of each attainment
region with the true one.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..metrics import check_outcomes, trial_log_losses
from ..regions.performance_model import LatentMean, PerformanceModel
from ..runs.designs import sobol_design
from ..space import AXES
from ..validation import check_positive_int, check_probability, check_seed
from .explain import fit_effects
from .extension import extend
from .pairs import fit_pairs

__all__ = ["MODELS", "split_measured", "score_models", "region_agreement", "gain"]

#: The models :func:`gain` compares, in the order of its table.
MODELS = ("nominal", "extended", "correction", "extended_correction", "measured_only")


def split_measured(measured: pd.DataFrame, test_fraction: float = 1 / 3, seed: int = 0):
    """A seeded random split of the measured trials into (train, test); both parts need both outcomes."""
    test_fraction = check_probability(test_fraction, "test_fraction")
    seed = check_seed(seed)
    n = len(measured)
    n_test = int(round(test_fraction * n))
    if n_test < 10 or n - n_test < 10:
        raise ValueError(f"test_fraction {test_fraction:g} of {n} measured trials leaves {n - n_test} to train on "
                         f"and {n_test} to test; each part needs at least 10")
    order = np.random.default_rng(seed).permutation(n)
    test = np.zeros(n, bool)
    test[order[:n_test]] = True
    train, held = measured[~test].reset_index(drop=True), measured[test].reset_index(drop=True)
    for name, part in (("training", train), ("test", held)):
        if part["success"].all() or not part["success"].any():
            raise ValueError(f"the {name} part of the measured trials holds one outcome only; "
                             "more measured trials (or another seed) are needed to measure a gain")
    return train, held


def score_models(models: dict, test: pd.DataFrame, *, reference: str = "nominal", n_boot: int = 2000,
                 seed: int = 0) -> pd.DataFrame:
    """Log-loss and Brier score (per trial, with 95 % bootstrap intervals) of each model on the test trials.

    ``log_loss_gain`` is the reference model's log-loss minus the model's (nats per
    trial; > 0: better than the reference), with a paired bootstrap interval.
    """
    check_positive_int(n_boot, "n_boot")
    if reference not in models:
        raise ValueError(f"reference {reference!r} is not one of the models {list(models)}")
    X = test[list(AXES)]
    y = check_outcomes(test["success"].to_numpy(), len(test))
    idx = np.random.default_rng(check_seed(seed)).integers(0, len(y), size=(n_boot, len(y)))
    losses = {}
    for name, model in models.items():
        p = np.asarray(model.predict_success(X), float)
        losses[name] = (trial_log_losses(y.astype(float), p), (y - p) ** 2)
    ref = losses[reference][0]
    rows = []
    for name, (ll, sq) in losses.items():
        boot_ll, boot_sq, boot_gain = ll[idx].mean(1), sq[idx].mean(1), (ref - ll)[idx].mean(1)
        rows.append({
            "model": name, "log_loss": ll.mean(), "log_loss_low": np.quantile(boot_ll, 0.025),
            "log_loss_high": np.quantile(boot_ll, 0.975), "brier": sq.mean(),
            "brier_low": np.quantile(boot_sq, 0.025), "brier_high": np.quantile(boot_sq, 0.975),
            "log_loss_gain": (ref - ll).mean(), "gain_low": np.quantile(boot_gain, 0.025),
            "gain_high": np.quantile(boot_gain, 0.975),
        })
    return pd.DataFrame(rows)


def region_agreement(model, truth, *, eta: float = 0.8, n_points: int = 4096, seed: int = 0) -> float:
    """Fraction of a Sobol design over X where ``model``'s attainment region (p̂ ≥ η) agrees with ``truth``'s."""
    X = sobol_design(n_points, seed=seed)[list(AXES)]
    return float(np.mean(model.in_region(X, eta) == truth.in_region(X, eta)))


def gain(measured: pd.DataFrame, emulators, effect: str, *, test_fraction: float = 1 / 3, n_design: int = 256,
         seed: int = 0, n_boot: int = 2000, n_jobs: int = 2, progress: bool = True, truth=None,
         runner=None) -> dict:
    """Extend the simulator by ``effect`` fitted on a training part, and score the four models on the rest.

    Parameters
    ----------
    measured : a checked measured table
    emulators : fitted :class:`~attainment_lite.discrepancy.emulator.EffectEmulators` (φ̂ on the training part)
    effect : the effect to extend by (normally the one :func:`~attainment_lite.discrepancy.explain.explain` named),
        or two at once (a named pair, :func:`~attainment_lite.discrepancy.pairs.explain_pair`), fitted jointly
    test_fraction, seed : the split of the measured trials (and the seed of the fits and bootstrap)
    n_design, n_jobs, progress, runner : passed to :func:`~attainment_lite.discrepancy.extension.extend`
    truth : PerformanceModel, optional
        A model of the true world (e.g. fitted to a dense sweep of the twin): adds each
        model's ``region_agreement`` with it.

    Returns
    -------
    dict
        ``effect`` (two joined by "+"), ``phi_train`` (φ̂ on the training part; a pair's as a tuple), ``n_train``, ``n_test``,
        ``n_design``, ``log_loss_gain`` and ``log_loss_gain_interval`` (the extended
        model over the nominal one, nats per test trial), ``table`` (:func:`score_models`'s
        rows, with ``region_agreement`` when ``truth`` is given) and ``extension``.
    """
    names = [effect] if isinstance(effect, str) else list(effect)
    unknown = [e for e in names if e not in emulators.grids_]
    if unknown or not 1 <= len(names) <= 2 or len(set(names)) != len(names):
        raise ValueError(f"effect must be one of the catalogue's {list(emulators.grids_)}, or two different ones; "
                         f"got {effect!r}")
    train, test = split_measured(measured, test_fraction, seed)
    if len(names) == 1:
        fitted = fit_effects(train, emulators, seed=seed).set_index("effect")
        effects = {effect: float(fitted.loc[effect, "phi"])}
    else:
        pairs = fit_pairs(train, emulators)
        row = pairs[pairs["effect_a"].isin(names) & pairs["effect_b"].isin(names)].iloc[0]
        effects = {row.effect_a: float(row.phi_a), row.effect_b: float(row.phi_b)}
    ext = extend(effects, n_design=n_design, seed=seed, n_jobs=n_jobs, progress=progress, runner=runner)
    phi = ext.phi
    Xt, yt = train[list(AXES)], train["success"].to_numpy(bool)
    models = {
        "nominal": ext.nominal_model,
        "extended": ext.model,
        "correction": PerformanceModel(seed=seed, prior_mean=LatentMean(ext.nominal_model)).fit(Xt, yt),
        # the full Kennedy–O'Hagan model: the extended simulator and a discrepancy δ(x) on top
        "extended_correction": PerformanceModel(seed=seed, prior_mean=LatentMean(ext.model)).fit(Xt, yt),
        "measured_only": PerformanceModel(seed=seed).fit(Xt, yt),
    }
    table = score_models(models, test, n_boot=n_boot, seed=seed)
    if truth is not None:
        table["region_agreement"] = [region_agreement(models[m], truth, seed=seed) for m in table["model"]]
    row = table.set_index("model").loc["extended"]
    return {"effect": ext.effect, "phi_train": phi, "n_train": len(train), "n_test": len(test), "n_design": n_design,
            "log_loss_gain": float(row["log_loss_gain"]),
            "log_loss_gain_interval": [float(row["gain_low"]), float(row["gain_high"])],
            "table": table, "fitted": models, "extension": ext}
