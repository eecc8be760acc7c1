"""The trial-time model on trials it has not seen: calibration, and how much evidence the times would carry.

The premise of putting the successes' times into the diagnosis's likelihood (issue #24)
is a time model whose spread is honest where the truth lies *between* the emulated φ
values and at points and seeds it was not fitted on. Measured here, with no simulation
(the trust cases' trials, :mod:`benchmarks.trust_cases`, cached by the discrepancy bench):

- ``nominal_sweeps``: the committed nominal sweeps' successes (``sweep2000`` + ``sweep400``)
  under the nominal model; ``nominal_pool``: the first 3000 trials of the trust cases' fresh
  nominal pool (seeds shared with nothing the model saw);
- ``catalogue``: the 30 + 30 hidden catalogue cases at n = 150 and 300, their successes under
  the true effect at the *true* φ (mostly between grid values);
- per group: the 90 % predictive interval's coverage of the log time (the blend's own
  quantiles, by its CDF), the mean log density (nats a success) beside a constant normal's
  (the nominal run's successes' mean and spread);
- the evidence the times would carry: for each catalogue case the time log-likelihood
  ratio of the true effect at the true φ over nominal (``true_over_nominal``), the
  largest ratio of a *wrong* effect at its best φ over the true one at the true φ
  (``wrong_over_true``), and over the true one at *its* best φ (``wrong_best_over_true_best``:
  the naming a likelihood of the times alone would do), φ on a grid of :data:`PHI_STEPS`;
  for each of the 21 causes off the catalogue, the best effect's ratio over nominal.

:data:`TARGETS` were written down (and committed) before the catalogue and off-catalogue
groups first ran. The nominal figures of the model's shape (k, shrinkage) were seen
before, on ``nominal_sweeps``, when k was chosen (0.94 at k = 8).

First run (2026-12-24; the same figures on 8969de5): 90 % coverage 0.942 on the sweeps, 0.945 on the fresh pool
(target met), 0.953 on the catalogue cases at their true φ (target missed by 0.003: a little
conservative); 1.25 nats a success over the constant normal. The evidence: the true effect at the
true φ over nominal, median 58 nats (torque limit 195, payload 84, angle bias 61; the ice's friction
−9.8 and the latency −6.7, below nominal at the truth); each effect at its best φ, a wrong one ahead
of the true one in 21 of 60 cases, by more than ln 20 in 6. Off the catalogue, the slower motor's
times favour a torque limit of 20 N·m by 160-170 nats, and the other six causes' favour some effect
by 1-14 nats (ice friction at its range's end in most). So the times do not go into the likelihood.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from attainment_lite.discrepancy.emulator import NOMINAL
from attainment_lite.discrepancy.time_model import load_time_model, success_log_times, time_profiles
from attainment_lite.runs.datasets import load_dataset

from . import trust_cases

#: Written before the catalogue and off-catalogue groups first ran.
TARGETS = {"coverage_90_nominal_pool": "in [0.85, 0.95]", "coverage_90_catalogue": "in [0.85, 0.95]",
           "log_density_gain_over_constant": "> 0"}
PHI_STEPS = 41
LEVEL = 0.90


def _calibration(model, tables, effects_phis) -> dict:
    """Coverage of the central 90 % predictive interval and the mean log density, over every table's successes."""
    u, dens, const = [], [], []
    nominal = model.runs_[(NOMINAL, None)]
    c_mu, c_sd = float(nominal.log_t.mean()), float(nominal.log_t.std())
    for table, (effect, phi) in zip(tables, effects_phis):
        X, log_t = success_log_times(table)
        if not len(log_t):
            continue
        u.append(model.cdf(X, log_t, effect, phi))
        dens.append(model.log_density(X, log_t, effect, phi))
        const.append(stats.norm.logpdf(log_t, c_mu, c_sd))
    u, dens, const = map(np.concatenate, (u, dens, const))
    tail = (1 - LEVEL) / 2
    return {"n_successes": int(len(u)), "coverage_90": float(np.mean((u > tail) & (u < 1 - tail))),
            "below_share": float(np.mean(u <= tail)), "above_share": float(np.mean(u >= 1 - tail)),
            "log_density": float(dens.mean()), "log_density_constant": float(const.mean())}


def _profiles(model, table) -> tuple[float, dict]:
    """The nominal time log-likelihood, and each effect's (φ grid, profile) over :data:`PHI_STEPS` values."""
    phis = {e: np.linspace(g[0], g[-1], PHI_STEPS) for e, g in model.grids_.items()}
    out = time_profiles(table, model, phis)
    return out["l0"], {e: (phis[e], ll) for e, ll in out["profiles"].items()}


def _evidence(model, cases) -> dict:
    rows = []
    for case, table in cases:
        X, log_t = success_log_times(table)
        if not len(log_t):
            continue
        l0, profiles = _profiles(model, table)
        l_true = model.log_density(X, log_t, case.effect, case.phi).sum()
        best = {e: float(ll.max()) for e, (_, ll) in profiles.items()}
        worst = max((e for e in best if e != case.effect), key=best.get)
        phis, ll = profiles[case.effect]
        rows.append({"effect": case.effect, "phi": float(case.phi), "n_successes": int(len(log_t)),
                     "true_over_nominal": float(l_true - l0), "wrong_over_true": float(best[worst] - l_true),
                     "wrong_best_over_true_best": float(best[worst] - best[case.effect]),
                     "phi_hat_from_times": float(phis[np.argmax(ll)]), "wrong_effect": worst})
    frame = pd.DataFrame(rows)
    by_effect = frame.groupby("effect")
    return {"cases": rows,
            "true_over_nominal_median": float(frame["true_over_nominal"].median()),
            "true_over_nominal_positive": float((frame["true_over_nominal"] > 0).mean()),
            "wrong_over_true_median": float(frame["wrong_over_true"].median()),
            "wrong_over_true_above_ln20": float((frame["wrong_over_true"] > np.log(20)).mean()),
            # the naming a likelihood of the times alone would do: each effect at its own best φ
            "true_best_is_top": float((frame["wrong_best_over_true_best"] < 0).mean()),
            "wrong_best_over_true_best_above_ln20": float((frame["wrong_best_over_true_best"] > np.log(20)).mean()),
            "by_effect_true_over_nominal_median": by_effect["true_over_nominal"].median().to_dict(),
            "by_effect_wrong_best_over_true_best_median": by_effect["wrong_best_over_true_best"].median().to_dict()}


def _off_catalogue(model) -> dict:
    rows = []
    for cause, table in trust_cases.off_catalogue_cases():
        X, log_t = success_log_times(table)
        if not len(log_t):
            continue
        l0, best = _profiles(model, table)
        effect = max(best, key=lambda e: best[e][1].max())
        phis, ll = best[effect]
        rows.append({"cause": cause, "n_successes": int(len(log_t)), "best_effect": effect,
                     "best_phi": float(phis[np.argmax(ll)]), "best_over_nominal": float(ll.max() - l0),
                     "nominal_log_density": float(l0 / len(log_t))})
    return {"cases": rows}


def run() -> dict:
    model = load_time_model()
    sweeps = pd.concat([load_dataset("sweep2000"), load_dataset("sweep400")], ignore_index=True)
    pool = trust_cases.nominal_pool().iloc[:3000]
    catalogue = [c for n in (150, 300) for c in trust_cases.catalogue_cases(n)]
    out = {"targets": TARGETS}
    for name, tables, at in (("nominal_sweeps", [sweeps], [(NOMINAL, None)]),
                             ("nominal_pool", [pool], [(NOMINAL, None)]),
                             ("catalogue", [t for _, t in catalogue], [(c.effect, c.phi) for c, _ in catalogue])):
        for key, value in _calibration(model, tables, at).items():
            out[f"{key}_{name}"] = value
    out["log_density_gain_over_constant"] = out["log_density_nominal_pool"] - out["log_density_constant_nominal_pool"]
    out["evidence"] = _evidence(model, catalogue)
    out["off_catalogue"] = _off_catalogue(model)
    return out
