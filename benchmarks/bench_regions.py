"""GP performance model: fit/predict time and held-out log-loss, Brier, ECE by size and method.

Rows (``n``, ``method``, ``data``, ``fit_s``, ``predict_s``, ``log_loss``, ``brier``, ``ece``):

* n = 400: the committed ``sweep400`` trials; held-out metrics on the 2048 ``sweep2000``
  trials. ``predict_s`` is a 100 × 100 slice (Kp vs angle on ice, 10^4 points).
  ``fit_s`` and ``predict_s`` are medians of :data:`REPEATS` runs, for every method.
  ``sklearn_gpr`` is scikit-learn's ``GaussianProcessRegressor`` with
  ``ConstantKernel * RBF(length_scale=np.ones(5)) + WhiteKernel`` on the same
  [0, 1]-scaled inputs, predictions clipped to [0, 1] like the Gaussian model;
  ``speedup_vs_sklearn`` is its fit + slice time over the Bernoulli model's.
  ``sklearn_gpc`` is scikit-learn's Laplace ``GaussianProcessClassifier`` with the
  same kernel less the noise term: the like-for-like classifier, for context
  (``speedup_vs_sklearn_gpc``).
* n = 2048: ``sweep2000``; held-out metrics on ``sweep400`` (disjoint Sobol designs).
  The Bernoulli row's ``fit_s`` is the median of :data:`REPEATS_2048` fits; it is
  repeated in the ``summary`` row as ``fit_s_2048`` and ``log_loss_2048``.
* ``scaling`` rows: fit time and held-out log-loss of the default Bernoulli model
  against n, across its inference paths (``inference`` is the fitted ``method_``):
  n = 1000, 1500, 2048 on seeded subsets of ``sweep2000`` (held out on ``sweep400``),
  n = 3000, 5000, 20 000 on synthetic outcomes (below; held out on 20 000 synthetic
  points): 20 000 is past ``performance_model.EXACT_MAX_N``, on the minibatch path.
* n = 10^4 (the full-batch variational path's largest size, ``performance_model.EXACT_MAX_N``)
  and 10^5 (the minibatch sparse path): **synthetic** outcomes, not simulated: y ~ Bernoulli(σ(2 g(x)))
  with g a smooth function shaped like the simulator's (success needs Kp above a
  threshold that rises with the angle, falls with the angle and with ice; Ki, Kd
  inert), inputs uniform over the design ranges, seeded. Held-out metrics on 20 000
  fresh synthetic points; ``oracle_log_loss`` is the log-loss of the true σ(2 g).
  Each is fitted in a fresh process: ``fit_mem_mb`` is the growth of its peak resident
  memory during ``fit`` (linear in n when no n × n matrix is formed: one at
  n = 10^5 would need 80 GB).
* ``predict_1e6``: p̂ of the 400-trial Bernoulli model at 10^6 points.
* ``summary``: the headline figures under their own keys: ``fit_s_2048`` and
  ``log_loss_2048`` (the n = 2048 Bernoulli row) with ``method_2048``, and
  ``fit_s_400`` and ``log_loss_400``.

Every row of a fitted :class:`PerformanceModel` names the inference it used
(``inference``, its ``method_``).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from scipy import special

from attainment_lite import metrics
from attainment_lite.regions import performance_model
from attainment_lite.runs.datasets import load_dataset
from attainment_lite.regions.performance_model import PerformanceModel
from attainment_lite.space import AXES

#: n = 400 timings are the median of this many runs: single runs on a shared
#: two-core machine vary by ±30 %.
REPEATS = 5
#: The n = 2048 Bernoulli fit time is the median of this many fits.
REPEATS_2048 = 3
#: Sizes of the ``scaling`` rows: subsets of sweep2000 up to its 2048 trials, synthetic above.
SCALING_SIZES = (1000, 1500, 2048, 3000, 5000, 20_000)


def synthetic_trials(n: int, seed: int) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """Synthetic trials (X, success, true p) with the simulator's structure; not simulated."""
    rng = np.random.default_rng(seed)
    X = pd.DataFrame({
        "ice": rng.integers(0, 2, n), "angle_deg": rng.uniform(0, 30, n), "kp": rng.uniform(0.01, 2, n),
        "ki": rng.uniform(0, 0.05, n), "kd": rng.uniform(0, 0.01, n)})
    a = X["angle_deg"].to_numpy() / 30
    kp = X["kp"].to_numpy()
    ice = X["ice"].to_numpy()
    g = 3.0 * np.tanh(4 * (kp - 0.15 - 0.6 * a)) + 2.5 * (0.75 - a) - ice * (1.5 + 4 * a) + 0.3 * np.sin(3 * kp)
    p = special.expit(2 * g)
    return X, rng.random(n) < p, p


def _slice_points() -> np.ndarray:
    """The paper's Kp-vs-angle slice on ice, 100 × 100, Ki and Kd at mid-range."""
    kp, angle = np.meshgrid(np.linspace(0.01, 2, 100), np.linspace(0, 30, 100))
    return np.column_stack([np.ones(kp.size), angle.ravel(), kp.ravel(),
                            np.full(kp.size, 0.025), np.full(kp.size, 0.005)])


def _metrics(y, p) -> dict:
    return {"log_loss": round(metrics.log_loss(y, p), 4), "brier": round(metrics.brier_score(y, p), 4),
            "ece": round(metrics.expected_calibration_error(y, p), 4)}


def _median_time(fn, repeats: int):
    """Median wall-clock seconds of ``fn()`` over ``repeats`` calls, and its last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def _row(n, method, data, model, fit_s, X_test, y_test, grid, repeats: int = 1) -> dict:
    """A fitted model's row: its fit time, the (median) time of its slice prediction, held-out scores."""
    predict_s, _ = _median_time(lambda: model.predict_success(grid), repeats)
    return {"n": n, "method": method, "data": data, "inference": model.method_, "fit_s": round(fit_s, 3),
            "predict_s": round(predict_s, 3), **_metrics(y_test, model.predict_success(X_test))}


def _fitted_row(n, method, data, fit, X_test, y_test, grid, repeats: int = 1):
    """Time ``fit()`` (it returns a fitted model) over ``repeats`` runs; its row and the model."""
    fit_s, model = _median_time(fit, repeats)
    return _row(n, method, data, model, fit_s, X_test, y_test, grid, repeats), model


def _sklearn_row(method, X, y, X_test, y_test, grid, repeats: int) -> dict:
    """scikit-learn on the same [0, 1]-scaled inputs: ``sklearn_gpr`` (the paper's GP
    regression, predictions clipped to [0, 1]) or ``sklearn_gpc`` (its Laplace GP
    classifier, like for like with the Bernoulli model; for context)."""
    from sklearn.gaussian_process import GaussianProcessClassifier, GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    scale = lambda A: performance_model._scale(performance_model._check_X(A))  # noqa: E731 - the model's own scaling
    ard = ConstantKernel() * RBF(length_scale=np.ones(5))
    if method == "sklearn_gpr":
        fit = lambda: GaussianProcessRegressor(ard + WhiteKernel(), random_state=0).fit(  # noqa: E731
            scale(X), np.asarray(y, dtype=float))
        predict = lambda est, A: np.clip(est.predict(scale(A)), 0, 1)  # noqa: E731
        predict_grid = lambda est: est.predict(scale(grid), return_std=True)  # noqa: E731
    else:
        fit = lambda: GaussianProcessClassifier(ard, random_state=0).fit(scale(X), np.asarray(y))  # noqa: E731
        predict = lambda est, A: est.predict_proba(scale(A))[:, 1]  # noqa: E731
        predict_grid = lambda est: predict(est, grid)  # noqa: E731
    fit_s, est = _median_time(fit, repeats)
    predict_s, _ = _median_time(lambda: predict_grid(est), repeats)
    return {"n": len(y), "method": method, "data": "sweep400", "fit_s": round(fit_s, 3),
            "predict_s": round(predict_s, 3), **_metrics(y_test, predict(est, X_test))}


def _status_mb(field: str) -> float:
    """A memory field of /proc/self/status (VmRSS: resident now, VmHWM: its peak), in MB."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024  # kB
    raise RuntimeError(f"/proc/self/status has no {field}")


def _large_row(n: int, seed: int) -> dict:
    """A large synthetic fit, run in its own process so its peak memory is its own.

    (VmHWM, not getrusage's ru_maxrss: Linux carries ru_maxrss across the exec that
    starts a spawned process, so it would report the parent's size.)
    """
    import torch  # noqa: F401 - imported before the baseline, so the fit's growth is the fit's

    Xt, yt, pt = synthetic_trials(20_000, seed=1)
    X, y, _ = synthetic_trials(n, seed=seed)
    rss_before_mb = _status_mb("VmRSS")
    model = PerformanceModel().fit(X, y)
    peak_mb = _status_mb("VmHWM")  # before any prediction allocates
    row = _row(n, "bernoulli", "synthetic", model, model.fit_time_s_, Xt, yt, _slice_points())
    row["oracle_log_loss"] = round(metrics.log_loss(yt, pt), 4)
    row["n_iter"] = model.n_iter_
    row["fit_mem_mb"] = round(max(peak_mb - rss_before_mb, 0.0), 1)
    return row


def run() -> list[dict]:
    s400 = load_dataset("sweep400")
    s2000 = load_dataset("sweep2000")
    F = list(AXES)
    grid = _slice_points()
    rows = []

    # n = 400, the paper's size; held out on the 2048 other trials. Timings are the
    # median of REPEATS runs (fit and predict each), for the baseline as for ours.
    X, y, Xt, yt = s400[F], s400["success"], s2000[F], s2000["success"]
    ours, b400 = _fitted_row(400, "bernoulli", "sweep400", lambda: PerformanceModel().fit(X, y), Xt, yt, grid,
                             REPEATS)
    gaussian, _ = _fitted_row(400, "gaussian", "sweep400", lambda: PerformanceModel("gaussian").fit(X, y),
                              Xt, yt, grid, REPEATS)
    gpr, gpc = (_sklearn_row(m, X, y, Xt, yt, grid, REPEATS) for m in ("sklearn_gpr", "sklearn_gpc"))
    rows += [ours, gaussian, gpr, gpc]
    for r in (ours, gpr, gpc):
        r["fit_predict_s"] = round(r["fit_s"] + r["predict_s"], 3)
    # The figure is against the regression; the classifier's is context.
    ours["speedup_vs_sklearn"] = round(gpr["fit_predict_s"] / ours["fit_predict_s"], 2)
    ours["speedup_vs_sklearn_gpc"] = round(gpc["fit_predict_s"] / ours["fit_predict_s"], 2)
    ours["const_log_loss"] = round(metrics.log_loss(yt, np.full(len(yt), y.mean())), 4)

    # n = 2048; held out on sweep400 (another Sobol design, other seeds).
    X, y, Xt, yt = s2000[F], s2000["success"], s400[F], s400["success"]
    ours = _fitted_row(2048, "bernoulli", "sweep2000", lambda: PerformanceModel().fit(X, y), Xt, yt, grid,
                       REPEATS_2048)[0]
    ours["const_log_loss"] = round(metrics.log_loss(yt, np.full(len(yt), y.mean())), 4)
    rows += [ours, _fitted_row(2048, "gaussian", "sweep2000", lambda: PerformanceModel("gaussian").fit(X, y),
                               Xt, yt, grid)[0]]
    summary = {"method": "summary", "fit_s_2048": ours["fit_s"], "log_loss_2048": ours["log_loss"],
               "method_2048": ours["inference"], "fit_s_400": rows[0]["fit_s"], "log_loss_400": rows[0]["log_loss"]}

    # Scaling: fit time and held-out log-loss of the default model across its paths.
    Xs, ys, _ = synthetic_trials(20_000, seed=1)
    for n in SCALING_SIZES:
        if n <= len(s2000):
            sub = s2000.sample(n, random_state=0) if n < len(s2000) else s2000
            data, fit_X, fit_y, test_X, test_y = "sweep2000", sub[F], sub["success"], Xt, yt
        else:
            data, (fit_X, fit_y, _), test_X, test_y = "synthetic", synthetic_trials(n, seed=n), Xs, ys
        model = PerformanceModel().fit(fit_X, fit_y)
        rows.append({"n": n, "method": "scaling", "data": data, "inference": model.method_,
                     "fit_s": round(model.fit_time_s_, 3), "n_iter": model.n_iter_,
                     "log_loss": round(metrics.log_loss(test_y, model.predict_success(test_X)), 4)})

    # Large n: synthetic outcomes (see the module docstring), the full-batch variational
    # path at 10^4 and the minibatch path at 10^5, each in a fresh process for its memory figure.
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        for n, seed in ((10_000, 10), (100_000, 11)):
            rows.append(pool.apply(_large_row, (n, seed)))

    # 10^6 predictions with the paper-size model.
    big = synthetic_trials(1_000_000, seed=2)[0]
    t0 = time.perf_counter()
    b400.predict_success(big)
    rows.append({"method": "predict_1e6", "predict_s": round(time.perf_counter() - t0, 3)})
    rows.append(summary)
    return rows
