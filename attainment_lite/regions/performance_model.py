"""Gaussian-process performance model p̂(x) and attainment regions {x : p̂(x) ≥ η}.

:class:`PerformanceModel` fits the probability of success over the
feature-parameter point x = (ice, angle_deg, kp, ki, kd) from a table of trials,
with an ARD RBF kernel whose hyper-parameters are fitted, and reads the region in
the paper's two ways: by the mean (p̂(x) ≥ η) and probabilistically
(P[p̂(x) > η] ≥ confidence, from the latent posterior).

Inference, by likelihood and size
---------------------------------
``likelihood="bernoulli"`` (default): GP classification, probit link,
p(success | f) = Φ(f).

* n ≤ :data:`LAPLACE_MAX_N` (and neither ``n_inducing < n`` nor ``batch_size`` given):
  the Laplace approximation with every trial in the model (R&W, *Gaussian
  Processes for Machine Learning*, Alg. 3.1, 3.2 and 5.1). Kernel
  hyper-parameters maximise the Laplace marginal likelihood by L-BFGS-B with
  exact gradients. This is the path of the paper-size data: a 400-trial fit takes
  about 0.3 s. Trials far on the right side of the boundary, whose |∇log p| and √W
  are below 1e-12, add nothing above rounding to the posterior, its marginal
  likelihood or its gradient: every cubic step of the fit, and every prediction,
  works on the others only.
* LAPLACE_MAX_N < n ≤ :data:`EXACT_MAX_N`: a variational GP on the full batch, warm
  started. The kernel's hyper-parameters start where the Laplace fit of a seeded
  subset of LAPLACE_MAX_N trials puts them; 256 inducing points start on a seeded
  subset of the trials; then q(u) moves by natural gradients (step 0.5, the
  full-batch ELBO being exact) and the hyper-parameters and inducing locations by
  Adam, until the ELBO stops falling (at most 200 steps; typically 20--50). Memory
  is linear in n (the n × 256 cross-covariance, no n × n matrix). A 2048-trial fit
  takes a few seconds, most of them the warm start's Laplace fit. The Laplace
  posterior alone is over-cautious on the near-deterministic simulator outcomes: at
  the same hyper-parameters its mode is shrunk towards the prior mean, and on the
  2048-trial sweep its held-out log-loss is 0.085 where the variational posterior's
  is 0.043 (0.047 from the Laplace fit of 1000 of the trials). The Laplace marginal
  likelihood's hyper-parameters are good ones: they are what is kept.
* otherwise (or forced by ``n_inducing < n`` or ``batch_size``): a sparse variational GP (gpytorch ``ApproximateGP`` +
  ``VariationalStrategy`` with learned inducing locations, a
  ``NaturalVariationalDistribution`` moved by ``gpytorch.optim.NGD`` and the
  kernel and inducing locations by Adam, ``BernoulliLikelihood``,
  ``VariationalELBO``) trained on minibatches: memory is linear in n (no n × n
  matrix is ever formed), time linear in the number of iterations.

Either way the latent posterior at x is Gaussian, f ~ N(μ, σ²), so
p̂(x) = E[Φ(f)] = Φ(μ / √(1 + σ²)) and P[Φ(f) > η] = Φ((μ − Φ⁻¹(η)) / σ).

``likelihood="gaussian"``: the paper's GP regression on the 0/1 outcomes (gpytorch
``ExactGP``, ``GaussianLikelihood``, constant mean, hyper-parameters by Adam on the
exact marginal likelihood); p̂ is the posterior mean clipped to [0, 1] and
P[f > η] = Φ((μ − η) / σ). It is exact only: n > :data:`GAUSSIAN_MAX_N` raises.

Scaling
-------
Each feature is mapped to [0, 1] by the *design ranges* of the trials schema
(:data:`attainment_lite.trials_table.TRIALS_SCHEMA`: angle_deg / 30, kp / 2, ki / 0.05,
kd / 0.01; ice stays 0/1), not by the data's min/max, so a model's length-scales
mean the same thing whatever sample it saw. :attr:`PerformanceModel.lengthscales_`
reports them back in each feature's own units.

Ice is an indicator
-------------------
ice is 0 or 1 (:data:`attainment_lite.space.X_AXES`), and the GP over it is only
defined there: asked at ice = 0.5 it would interpolate the indicator and return a p̂
that need not lie between its values at 0 and 1. So ``fit`` and every predicting
method refuse any other value. Where the ice state is uncertain -- P[ice] = q, as a
camera's read-out gives it -- the predicting methods take ``ice="probability"`` and
return the mixture of the two states, (1 − q)·p̂(x | ice = 0) + q·p̂(x | ice = 1): the
success probability when the ramp is iced with probability q. There is no fit-time
option: a model is fitted on observed 0/1 ice.

A scikit-learn classifier
-------------------------
:class:`PerformanceModel` is a binary classifier in scikit-learn's sense
(``classes_ = [False, True]``, ``predict_proba`` columns in that order, ``score``
the accuracy), so that ``clone``, ``cross_val_score(..., scoring="neg_log_loss")``,
``GridSearchCV`` and ``CalibrationDisplay.from_estimator`` take it. Its inputs stay
those of the space X: exactly the five axes, within their limits, with 0/1 outcomes.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import time
import warnings

import numpy as np
from scipy import linalg, optimize, sparse, special
from scipy.linalg import lapack
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import DataConversionWarning
from sklearn.utils.validation import check_is_fitted
from tqdm.auto import tqdm

from ..metrics import check_outcomes
from ..space import AXES, X_AXES
from ..validation import check_positive_int, check_probability, check_real
from .expectation_propagation import ep_posterior

__all__ = [
    "LAPLACE_MAX_N",
    "EXACT_MAX_N",
    "LENGTHSCALE_BOUNDS",
    "GAUSSIAN_MAX_N",
    "PerformanceModel",
    "LatentMean",
]

#: Largest n fitted by the Laplace approximation with every trial in the model; above
#: it, the variational paths start their kernel at the Laplace fit of this many trials.
LAPLACE_MAX_N = 1000
#: Largest n fitted by the full-batch variational GP (warm started from Laplace, stopped
#: early on the ELBO); above it the minibatch sparse path. Near here the two take about
#: the same time (the full batch's steps grow with n, the minibatch path's do not), so
#: fit time has no step at the switch; memory is linear in n on both.
EXACT_MAX_N = 10_000
#: Largest n the exact Gaussian-likelihood GP accepts (its cost is cubic in n).
GAUSSIAN_MAX_N = 5000

_LOW = np.array([X_AXES[f].low for f in AXES], dtype=float)
_HIGH = np.array([X_AXES[f].high for f in AXES], dtype=float)
_SPAN = _HIGH - _LOW
_ICE = AXES.index("ice")
_ICE_READINGS = ("binary", "probability")
_MIN_TRIALS = 10
_ACTIVE_TOL = 1e-12  # |∇log p| and √W below this: the trial does not move the Laplace posterior
# The full-batch variational path: inducing points, step cap, and its early stop (the
# loss falling by less than _ELBO_TOL, relative, over _ELBO_WINDOW steps).
_VARIATIONAL_M = 256
_VARIATIONAL_MAX_ITER = 200
_ELBO_WINDOW = 10
_ELBO_TOL = 1e-3

#: Bounds of the Laplace path's length-scales, in units of each axis's design range: a
#: length-scale of 50 spans the range fifty times over (p̂ is flat along the axis: the
#: feature does not matter); one of 0.02 resolves a fiftieth of it.
LENGTHSCALE_BOUNDS = (0.02, 50.0)
_LOG_LS_BOUNDS = tuple(math.log(b) for b in LENGTHSCALE_BOUNDS)
_LOG_OS_BOUNDS = (math.log(0.05), math.log(400.0))


# ---------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------


def _check_ice_reading(ice) -> str:
    if not isinstance(ice, str) or ice not in _ICE_READINGS:
        raise ValueError(f"ice must be 'binary' or 'probability'; got {ice!r}")
    return ice


def _check_X(X, what: str = "X", *, binary_ice: bool = True,
             hint: str = "for a probability of ice pass ice='probability'") -> np.ndarray:
    """Return X as an (n, 5) float array in :data:`AXES` order, or raise naming the problem.

    With ``binary_ice`` the ice column must be exactly 0 or 1; ``hint`` follows the
    error (what to do with a probability of ice instead: by default, the predicting
    methods' option). Without it, ice may be any probability in its limits [0, 1].
    """
    if sparse.issparse(X):
        raise ValueError(f"{what} is a sparse matrix; a performance model needs a dense X (X.toarray())")
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - pandas is a dependency
        pd = None
    if pd is not None and isinstance(X, pd.DataFrame):
        missing = [f for f in AXES if f not in X.columns]
        if missing:
            raise ValueError(
                f"{what} lacks column(s) {', '.join(map(repr, missing))}; "
                f"a performance model needs the columns {', '.join(AXES)}"
            )
        frame = X.loc[:, list(AXES)]
        for f in AXES:
            dtype = frame[f].dtype
            if pd.api.types.is_complex_dtype(dtype) or not (
                    pd.api.types.is_numeric_dtype(dtype) or pd.api.types.is_bool_dtype(dtype)):
                raise ValueError(f"{what} column {f!r} must be numeric and real; it has dtype {dtype}")
        arr = frame.to_numpy(dtype=float, na_value=np.nan)
        labels = X.index
    else:
        arr = np.asarray(X)
        if np.iscomplexobj(arr):
            raise ValueError(f"Complex data not supported: {what} must be real numbers")
        if arr.dtype == object:  # e.g. a mixed-dtype table's .to_numpy(): numbers are read as such
            odd = next((v for v in arr.flat if not isinstance(v, numbers.Real)), None)
            if odd is not None:
                raise ValueError(f"{what} must be numeric; its object array holds {odd!r}")
        elif not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
            raise ValueError(f"{what} must be numeric; got an array of dtype {arr.dtype}")
        arr = arr.astype(float)
        if arr.ndim != 2 or arr.shape[1] != len(AXES):
            raise ValueError(
                f"{what} must have shape (n, {len(AXES)}) with columns in the order "
                f"{', '.join(AXES)} (or be a DataFrame with those columns); got shape {arr.shape}"
            )
        labels = None
    if arr.shape[0] == 0:
        raise ValueError(f"{what} has no rows")
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        label = labels[row] if labels is not None else row
        raise ValueError(f"{what} must be finite; column {AXES[col]!r}, row {label} has {float(arr[row, col])!r} "
                         "(NaN or inf)")
    out = (arr < _LOW) | (arr > _HIGH)
    if out.any():
        row, col = np.argwhere(out)[0]
        label = labels[row] if labels is not None else row
        spec = X_AXES[AXES[col]]
        raise ValueError(
            f"{what} column {AXES[col]!r} must lie in [{spec.low:g}, {spec.high:g}] (the trials "
            f"schema's range); row {label} has {float(arr[row, col])!r} {spec.hint}".rstrip()
        )
    if binary_ice:
        fractional = (arr[:, _ICE] != 0) & (arr[:, _ICE] != 1)
        if fractional.any():
            row = int(np.argmax(fractional))
            label = labels[row] if labels is not None else row
            raise ValueError(f"{what} column 'ice' must be 0 or 1 (ice patch absent or present); "
                             f"row {label} has {float(arr[row, _ICE])!r} — {hint}")
    return arr


def _scale(X: np.ndarray) -> np.ndarray:
    return (X - _LOW) / _SPAN


# ---------------------------------------------------------------------------
# the ARD RBF kernel and the Laplace approximation (exact Bernoulli path)
# ---------------------------------------------------------------------------


def _rbf(A: np.ndarray, B: np.ndarray, lengthscale: np.ndarray, outputscale: float) -> np.ndarray:
    """k(a, b) = s² exp(-½ Σ_d (a_d - b_d)² / ℓ_d²), by one matrix product."""
    a = A / lengthscale
    b = B / lengthscale
    sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * (a @ b.T)
    np.maximum(sq, 0.0, out=sq)
    sq *= -0.5
    np.exp(sq, out=sq)
    sq *= outputscale
    return sq


def _probit_derivatives(f: np.ndarray, ys: np.ndarray):
    """log Φ(y f) and its first three derivatives in f (y = ±1), computed stably in the tails."""
    z = ys * f
    logp = special.log_ndtr(z)
    r = np.exp(-0.5 * z * z - 0.5 * math.log(2 * math.pi) - logp)  # φ(z) / Φ(z)
    d1 = ys * r
    w = np.maximum(r * (r + z), 0.0)  # -d²/df² ∈ (0, 1): the Newton weights (clip rounding)
    d3 = ys * ((z + r) * (2 * r * r + z * r) - r)
    return logp, d1, w, d3


class _Laplace:
    """The Laplace approximation of GP classification for fixed hyper-parameters.

    Trials far on the right side of the boundary have |∇log p| and √W below
    :data:`_ACTIVE_TOL`: their terms in the posterior, its marginal likelihood and its
    gradient are below rounding, so every cubic step works on the block of the other
    ("active") trials only (tested against the dense computation).
    """

    def __init__(self, Z: np.ndarray, ys: np.ndarray, mean: float):
        self.Z, self.ys, self.mean = Z, ys, mean
        self.a = np.zeros(len(ys))  # warm start: the previous mode's K⁻¹(f - m)

    def _psi(self, a: np.ndarray, f: np.ndarray, logp: np.ndarray) -> float:
        """Ψ(f) = log p(y | f) - ½ (f - m)ᵀ K⁻¹ (f - m), with K⁻¹(f - m) = a."""
        return -0.5 * a @ (f - self.mean) + logp.sum()

    @staticmethod
    def _factor(K: np.ndarray, w: np.ndarray, d1: np.ndarray):
        """The active trials, their √W, K's block on them and the Cholesky factor of B = I + √W K √W there."""
        sw = np.sqrt(w)
        act = np.flatnonzero((sw > _ACTIVE_TOL) | (np.abs(d1) > _ACTIVE_TOL))
        if act.size == 0:
            act = np.array([int(np.argmax(sw))])
        swa = sw[act]
        Ka = K if act.size == len(w) else K[np.ix_(act, act)]
        B = Ka * swa[:, None]
        B *= swa[None, :]
        B.flat[::act.size + 1] += 1.0
        return act, swa, Ka, linalg.cholesky(B, lower=True, overwrite_a=True, check_finite=False)

    def mode(self, K: np.ndarray, tol: float = 1e-10, max_iter: int = 100):
        """Newton's method for the posterior mode (R&W Alg. 3.1), with step halving.

        It stops when the Newton decrement says a full step would raise Ψ by less
        than ``tol`` (relative), or when step halving finds no ascent. Returns
        a = K⁻¹(f̂ - m), f̂, the likelihood's derivatives at f̂, and :meth:`_factor`'s
        (active trials, √W, K block, factor of B) at f̂, which the marginal likelihood
        and its gradient reuse.
        """
        a = self.a
        f = self.mean + K @ a
        der = _probit_derivatives(f, self.ys)
        psi = self._psi(a, f, der[0])
        for it in range(max_iter + 1):
            _, d1, w, _ = der
            act, swa, Ka, L = self._factor(K, w, d1)
            if it == max_iter:
                break
            b = w * (f - self.mean) + d1
            K_act = K if act.size == len(f) else K[act]
            c = linalg.cho_solve((L, True), swa * (K_act @ b), check_finite=False)
            da = b - a  # the Newton step in a, and in f = m + K a
            da[act] -= swa * c
            df = K @ da
            # Ψ is concave with Hessian -(K⁻¹ + W): a full step gains ½ dfᵀ(K⁻¹ + W)df.
            if 0.5 * (da @ df + w @ (df * df)) <= tol * max(1.0, abs(psi)):
                break
            step, floor = 1.0, psi - 1e-12 * abs(psi)
            while True:
                a_try, f_try = a + step * da, f + step * df
                der_try = _probit_derivatives(f_try, self.ys)
                psi_try = self._psi(a_try, f_try, der_try[0])
                if psi_try >= floor or step < 1e-4:
                    break
                step *= 0.5
            if psi_try < floor:
                break  # no ascent along the Newton direction: as close as rounding allows
            a, f, der, psi = a_try, f_try, der_try, psi_try
        self.a = a
        return a, f, der, (act, swa, Ka, L)

    def objective(self, theta: np.ndarray):
        """-log q(y | θ) and its gradient in θ = (log s², log ℓ_1..5) (R&W Alg. 3.1 and 5.1)."""
        outputscale = math.exp(theta[0])
        ls = np.exp(theta[1:])
        K = _rbf(self.Z, self.Z, ls, outputscale)
        a, f, (logp, d1, _, d3), (act, swa, Ka, L) = self.mode(K)
        log_q = self._psi(a, f, logp) - np.log(np.diag(L)).sum()
        # Gradient on the active block (elsewhere a, ∇log p and ∇³log p vanish):
        # explicit part plus the implicit change of the mode with θ.
        aa, d1a, Za = a[act], d1[act], self.Z[act]
        Binv, info = lapack.dpotri(L, lower=1)
        if info != 0:  # pragma: no cover - L is a Cholesky factor of a matrix ≥ I
            raise linalg.LinAlgError(f"dpotri failed (info={info})")
        Binv += Binv.T  # dpotri fills the lower triangle; L's upper one is zero
        Binv.flat[::act.size + 1] *= 0.5
        R = swa[:, None] * Binv * swa[None, :]  # (K + W⁻¹)⁻¹ on the active block
        KR = Ka @ R
        # ∂log q/∂f̂ = -½ ∂log|B|/∂f̂ = +½ diag(Σ) ∇³log p, Σ = K - K R K (GPML's infLaplace).
        s2 = 0.5 * (np.diag(Ka) - np.einsum("ij,ij->i", KR, Ka)) * d3[act]
        # Per hyper-parameter, with C = ∂K/∂θ: ½ aᵀCa - ½ tr(RC) + s2ᵀ (I - KR) C ∇log p.
        # C = K for log s²; C = K ∘ (d_i - d_k)² for log ℓ, d = z / ℓ. The squares expand
        # into products with K and R∘K, so every length-scale costs matrix-vector work.
        D = Za / ls
        Ka_a, Kd1 = Ka @ aa, Ka @ d1a
        KP = Ka @ np.hstack([aa[:, None] * D, d1a[:, None] * D, d1a[:, None] * D * D])
        Ka_aD, Kd1D, Kd1DD = np.hsplit(KP, 3)
        M = R * Ka
        aCa = np.concatenate([[aa @ Ka_a], 2 * (aa * Ka_a) @ (D * D) - 2 * np.sum(aa[:, None] * D * Ka_aD, 0)])
        trRC = np.concatenate([[M.sum()], 2 * M.sum(1) @ (D * D) - 2 * np.sum(D * (M @ D), 0)])
        Cd1 = np.column_stack([Kd1, D * D * Kd1[:, None] - 2 * D * Kd1D + Kd1DD])
        grad = 0.5 * aCa - 0.5 * trRC + s2 @ (Cd1 - KR @ Cd1)
        self._last = {"theta": theta.copy(), "a": a, "active": act, "R": R}
        return -log_q, -grad


# ---------------------------------------------------------------------------
# gpytorch models (imported only when used: torch is heavy)
# ---------------------------------------------------------------------------


_GPYTORCH_CLASSES: dict[str, type] = {}


def _gpytorch_classes():
    """The gpytorch model classes, built on first use and kept by their module names.

    They are named ``_SparseBernoulliGP`` and ``_ExactRegressionGP`` in this module
    (:func:`__getattr__` resolves them), so that a fitted model pickles.
    """
    if _GPYTORCH_CLASSES:
        return _GPYTORCH_CLASSES["_SparseBernoulliGP"], _GPYTORCH_CLASSES["_ExactRegressionGP"]
    # deferred: gpytorch costs about 2 s at import
    import gpytorch

    class SparseBernoulliGP(gpytorch.models.ApproximateGP):
        """Sparse variational GP with learned inducing locations and a natural-gradient q(u)."""

        def __init__(self, inducing):
            q_u = gpytorch.variational.NaturalVariationalDistribution(inducing.shape[0])
            strategy = gpytorch.variational.VariationalStrategy(
                self, inducing, q_u, learn_inducing_locations=True)
            super().__init__(strategy)
            self.mean_module = gpytorch.means.ConstantMean()
            self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=len(AXES)))

        def forward(self, x):
            return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

    class ExactRegressionGP(gpytorch.models.ExactGP):
        """The paper's GP regression: exact GP, constant mean, ARD RBF kernel."""

        def __init__(self, x, y, likelihood):
            super().__init__(x, y, likelihood)
            self.mean_module = gpytorch.means.ConstantMean()
            self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=len(AXES)))

        def forward(self, x):
            return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

    for cls in (SparseBernoulliGP, ExactRegressionGP):
        cls.__qualname__ = cls.__name__ = f"_{cls.__name__}"
        _GPYTORCH_CLASSES[cls.__name__] = cls
    return SparseBernoulliGP, ExactRegressionGP


def __getattr__(name: str):
    """Module attributes built on first use (PEP 562): the gpytorch classes, as unpickling asks for them."""
    if name in ("_SparseBernoulliGP", "_ExactRegressionGP"):
        _gpytorch_classes()
        return _GPYTORCH_CLASSES[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _progress_bar(enabled: bool, total: int, desc: str):
    if not enabled:
        return None

    return tqdm(total=total, desc=desc, unit="it")


def _optimise(step, n_iter: int, progress: bool, desc: str, tol: float | None = None) -> list[float]:
    """Call ``step()`` (one optimiser step, returning the loss) up to ``n_iter`` times; return the losses.

    With ``tol``, stop once the loss has fallen by less than ``tol`` × |loss| over the
    last :data:`_ELBO_WINDOW` steps (or risen): the optimum, as far as it is worth going.
    """
    bar = _progress_bar(progress, n_iter, desc)
    losses = []
    try:
        for _ in range(n_iter):
            losses.append(float(step().detach()))
            if bar is not None:
                bar.update(1)
            if (tol is not None and len(losses) > 2 * _ELBO_WINDOW
                    and losses[-1 - _ELBO_WINDOW] - losses[-1] < tol * abs(losses[-1])):
                break
    finally:
        if bar is not None:
            bar.close()
    return losses


# ---------------------------------------------------------------------------
# the estimator
# ---------------------------------------------------------------------------


class PerformanceModel(ClassifierMixin, BaseEstimator):
    """GP model of the probability of success p̂(x) over x = (ice, angle_deg, kp, ki, kd).

    Parameters
    ----------
    likelihood : {"bernoulli", "gaussian"}, default "bernoulli"
        ``"bernoulli"``: GP classification (probit). ``"gaussian"``: the paper's GP
        regression on 0/1 outcomes, predictions clipped to [0, 1].
    n_inducing : int or None
        Bernoulli only. None: every trial is in the model (Laplace) when
        n ≤ :data:`LAPLACE_MAX_N`, 256 learned inducing points above. An integer
        smaller than n forces the sparse minibatch path with that many.
    batch_size : int or None
        Bernoulli sparse path's minibatch (default ``min(n, 1024)``); giving it
        forces the sparse path.
    n_iter : int or None
        Iterations: L-BFGS-B iterations of the Laplace path (default 100), the most
        optimiser steps of the full-batch variational path (200; it stops earlier once
        the ELBO stops falling), steps of the sparse path (500) and of the Gaussian
        path (100).
    learning_rate : float or None
        Adam's step on the hyper-parameters (and inducing locations): default 0.02
        full batch (the kernel starts at a Laplace fit), 0.03 on the sparse path, 0.1
        on the Gaussian path; the natural-gradient step on q(u) is fixed, 0.5 full
        batch and 0.1 on minibatches. Unused by the Laplace path.
    seed : int, default 0
        Seeds the warm-start subset, the inducing-point draw and the minibatch order
        (a local generator: the global random state is left untouched); a fit is
        deterministic in it.
    progress : bool, default False
        Show a tqdm bar over iterations.
    prior_mean : callable or None, default None
        The GP's prior mean as a function of x: called with an (n, 5) array in the
        axes' units (columns :data:`AXES`), it returns the latent (probit) mean at each
        row, e.g. :class:`LatentMean` of another model. The GP then models the
        *correction* to that function (Kennedy & O'Hagan's discrepancy term), and far
        from the trials p̂ returns to it. None: a constant, the probit of the observed
        success rate. Bernoulli Laplace path only (n ≤ :data:`LAPLACE_MAX_N`).
    kernel_of : PerformanceModel or None, default None
        A fitted Laplace model whose kernel hyper-parameters (signal variance and
        length-scales) are held fixed: only the latent posterior is fitted, not the
        kernel. Emulators of one simulator over a grid of an effect's values share one
        kernel this way, so that their predictions move with the effect and not with
        each fit's own hyper-parameters. Bernoulli Laplace path only.
    posterior : {"laplace", "ep"}, default "laplace"
        Bernoulli path with every trial in the model (n ≤ :data:`LAPLACE_MAX_N`): the
        kernel's hyper-parameters always maximise the Laplace marginal likelihood; the
        latent posterior at them is the Laplace approximation's or expectation
        propagation's (:mod:`attainment_lite.regions.expectation_propagation`), which
        lets a confidently right trial narrow f where Laplace ignores it. Active
        sampling, which reads the posterior variance, uses ``"ep"``.
    lengthscale_prior : (float, float) or None, default None
        ``(mean, sd)`` of a normal prior on each log length-scale of the inputs scaled
        to their design ranges: the Laplace path's kernel then maximises the evidence
        times this prior (MAP-II, as AEPsych and BoTorch put priors on their
        length-scales) instead of the evidence alone. On few trials chosen by an
        acquisition, the evidence alone can send a length-scale to its bound (an axis
        that matters read as irrelevant) or to a sliver; ``(0, 1.5)`` -- a median of one
        design range, 95 % within 0.05 to 19 of them -- keeps both away (active
        sampling's model uses it). None: the evidence alone, within the bounds.

    Attributes
    ----------
    classes_ : ndarray ``[False, True]``
    n_features_in_ : int (5)
    feature_names_in_ : ndarray of str, :data:`AXES`
    method_ : str, ``"laplace"``, ``"variational"`` (full batch), ``"sparse_variational"`` or ``"exact_gaussian"``
    lengthscales_ : dict feature → length-scale in the feature's own units
    outputscale_ : float, the kernel's signal variance s²
    n_iter_ : int, iterations run (of the final optimisation: the full-batch variational
        path's warm-start Laplace fit is not counted)
    fit_time_s_ : float, wall-clock seconds of ``fit``
    """

    def __init__(self, likelihood: str = "bernoulli", *, n_inducing: int | None = None,
                 batch_size: int | None = None, n_iter: int | None = None,
                 learning_rate: float | None = None, seed: int = 0, progress: bool = False,
                 prior_mean=None, kernel_of=None, posterior: str = "laplace", lengthscale_prior=None):
        self.likelihood = likelihood
        self.n_inducing = n_inducing
        self.batch_size = batch_size
        self.n_iter = n_iter
        self.learning_rate = learning_rate
        self.seed = seed
        self.progress = progress
        self.prior_mean = prior_mean
        self.kernel_of = kernel_of
        self.posterior = posterior
        self.lengthscale_prior = lengthscale_prior

    # -- fitting -----------------------------------------------------------

    def fit(self, X, y) -> "PerformanceModel":
        """Fit p̂ to trials: X a table with :data:`AXES` columns (or an (n, 5) array), y the outcomes."""
        t0 = time.perf_counter()
        if y is None:
            raise ValueError("PerformanceModel requires y to be passed, but the target y is None")
        if self.likelihood not in ("bernoulli", "gaussian"):
            raise ValueError(f"likelihood must be 'bernoulli' or 'gaussian'; got {self.likelihood!r}")
        for name in ("n_inducing", "batch_size", "n_iter"):
            v = getattr(self, name)
            if v is not None:
                check_positive_int(v, name, why="or None")
        if self.posterior not in ("laplace", "ep"):
            raise ValueError(f"posterior must be 'laplace' or 'ep'; got {self.posterior!r}")
        if self.lengthscale_prior is not None:
            prior = self.lengthscale_prior
            if not isinstance(prior, (tuple, list)) or len(prior) != 2:
                raise ValueError(f"lengthscale_prior must be (mean, sd) of the log length-scales, or None; "
                                 f"got {prior!r}")
            check_real(prior[0], "lengthscale_prior mean")
            check_real(prior[1], "lengthscale_prior sd", low=0.0, low_open=True)
        if self.learning_rate is not None:
            check_real(self.learning_rate, "learning_rate", low=0.0, low_open=True, hint="(or None for the default)")
        Xa = _check_X(X, hint="a model is fitted on observed ice; threshold a probability of ice first "
                                "(e.g. ice = P[ice] ≥ 0.5)")
        n = Xa.shape[0]
        y = np.asarray(y)
        if y.ndim == 2 and y.shape[1] == 1:
            warnings.warn("A column-vector y was passed when a 1d array was expected; it is ravelled",
                          DataConversionWarning, stacklevel=2)
        ya = check_outcomes(y, n)
        if n < _MIN_TRIALS:
            raise ValueError(f"too few trials to fit a performance model: {n} (at least {_MIN_TRIALS} needed)")
        if ya.all() or not ya.any():
            only = "successes" if ya.all() else "failures"
            raise ValueError(f"y holds one class only ({n} {only}); a performance model needs both "
                             "successes and failures")
        Z = _scale(Xa)
        offset = self._prior_mean_at(Xa, n) if self.prior_mean is not None else None
        if self.kernel_of is not None:
            source = self.kernel_of
            if getattr(source, "method_", None) != "laplace":
                raise ValueError("kernel_of must be a PerformanceModel fitted on the Laplace path; got "
                                 f"{type(source).__name__} with method {getattr(source, 'method_', None)!r}")
            if self.likelihood != "bernoulli" or n > LAPLACE_MAX_N or self.n_inducing is not None \
                    or self.batch_size is not None:
                raise ValueError(f"kernel_of holds the Laplace path's kernel fixed: likelihood='bernoulli', at most "
                                 f"{LAPLACE_MAX_N} trials, no n_inducing/batch_size; got {n} trials")
        if self.likelihood == "gaussian":
            if self.n_inducing is not None or self.batch_size is not None:
                raise ValueError("n_inducing and batch_size apply to likelihood='bernoulli' only; "
                                 "the gaussian model is an exact GP")
            if n > GAUSSIAN_MAX_N:
                raise ValueError(f"likelihood='gaussian' is an exact GP, limited to {GAUSSIAN_MAX_N} trials "
                                 f"(cubic cost); got {n}. Use likelihood='bernoulli', whose sparse path scales")
            self._fit_gaussian(Z, ya)
        else:
            forced = self.batch_size is not None or (self.n_inducing is not None and self.n_inducing < n)
            if offset is not None:
                if forced or n > LAPLACE_MAX_N:
                    raise ValueError(f"prior_mean is supported on the Laplace path only (at most {LAPLACE_MAX_N} "
                                     f"trials, no n_inducing/batch_size); got {n} trials")
                self._fit_laplace(Z, ya, offset)
            elif forced or n > EXACT_MAX_N:
                self._fit_sparse(Z, ya, m=min(self.n_inducing or 256, n), batch=min(self.batch_size or 1024, n),
                                 n_iter=self.n_iter or 500, lr=self.learning_rate or 0.03)
            elif n > LAPLACE_MAX_N and self.n_inducing is None:
                self._fit_variational(Z, ya)
            else:
                self._fit_laplace(Z, ya)
        self.classes_ = np.array([False, True])
        self.n_features_in_ = len(AXES)
        self.feature_names_in_ = np.array(AXES, dtype=object)
        self.lengthscales_ = {f: float(l * s) for f, l, s in zip(AXES, self._ls_scaled, _SPAN)}
        self.fit_time_s_ = time.perf_counter() - t0
        return self

    def _prior_mean_at(self, Xa: np.ndarray, n: int) -> np.ndarray:
        """The ``prior_mean`` function at the rows of Xa, checked: n finite numbers."""
        if self.likelihood != "bernoulli":
            raise ValueError("prior_mean applies to likelihood='bernoulli' only")
        if not callable(self.prior_mean):
            raise ValueError(f"prior_mean must be a callable of an (n, 5) array, or None; got "
                             f"{type(self.prior_mean).__name__}")
        m = np.asarray(self.prior_mean(Xa), dtype=float)
        if m.shape != (n,) or not np.all(np.isfinite(m)):
            raise ValueError(f"prior_mean must return {n} finite latent values (one per row); got shape "
                             f"{m.shape}" + ("" if m.shape != (n,) else " with non-finite values"))
        return m

    def _laplace_theta(self, Z: np.ndarray, y: np.ndarray, max_iter: int, offset: np.ndarray | None = None):
        """Laplace hyper-parameters θ = (log s², log ℓ_1..5) by L-BFGS-B; the optimiser's result, the state, the mean."""
        ys = np.where(y, 1.0, -1.0)
        # Prior mean: the probit of the observed success rate, so that far from the data
        # p̂ returns to the base rate rather than to one half (or the given function).
        mean = offset if offset is not None else float(special.ndtri(np.clip(y.mean(), 0.02, 0.98)))
        lap = _Laplace(Z, ys, mean)
        theta0 = np.array([math.log(4.0)] + [math.log(0.5)] * len(AXES))
        bounds = [_LOG_OS_BOUNDS] + [_LOG_LS_BOUNDS] * len(AXES)
        objective = lap.objective
        if self.lengthscale_prior is not None:
            mu, sd = (float(v) for v in self.lengthscale_prior)

            def penalised(theta):  # -log q(y | θ) - log p(θ): the normal prior on the log length-scales
                value, grad = lap.objective(theta)
                t = theta[1:]
                grad = grad.copy()
                grad[1:] += (t - mu) / sd ** 2
                return value + float(np.sum((t - mu) ** 2)) / (2 * sd ** 2), grad

            objective = penalised
        bar = _progress_bar(self.progress, max_iter, "laplace L-BFGS")
        callback = (lambda _x: bar.update(1)) if bar is not None else None
        # Small matrices factor faster on one BLAS thread than on two (thread hand-off
        # costs more than the work); large ones use every thread.
        try:
            from threadpoolctl import threadpool_limits  # comes with scikit-learn

            limit = threadpool_limits(1 if len(y) <= 1000 else None, user_api="blas")
        except ImportError:  # pragma: no cover - only slower without it
            limit = contextlib.nullcontext()
        try:
            with limit:
                res = optimize.minimize(objective, theta0, jac=True, method="L-BFGS-B", bounds=bounds,
                                        callback=callback,
                                        options={"maxiter": max_iter, "ftol": 1e-7, "gtol": 1e-4})
                if self.lengthscale_prior is not None:  # the evidence itself, without the prior's term
                    res.fun = float(lap.objective(res.x)[0])
                elif not np.array_equal(lap._last["theta"], res.x):
                    lap.objective(res.x)
        finally:
            if bar is not None:
                bar.close()
        return res, lap, mean

    def _laplace_fixed(self, Z: np.ndarray, y: np.ndarray, offset: np.ndarray | None = None):
        """The Laplace posterior at ``kernel_of``'s hyper-parameters: one mode, no kernel search."""
        ys = np.where(y, 1.0, -1.0)
        mean = offset if offset is not None else float(special.ndtri(np.clip(y.mean(), 0.02, 0.98)))
        lap = _Laplace(Z, ys, mean)
        theta = np.r_[math.log(self.kernel_of.outputscale_), np.log(self.kernel_of._ls_scaled)]
        value, _ = lap.objective(theta)
        return optimize.OptimizeResult(x=theta, fun=value, nit=0), lap, mean

    def _fit_laplace(self, Z: np.ndarray, y: np.ndarray, offset: np.ndarray | None = None) -> None:
        if self.kernel_of is not None:
            res, lap, mean = self._laplace_fixed(Z, y, offset)
        else:
            res, lap, mean = self._laplace_theta(Z, y, self.n_iter or 100, offset)
        if offset is not None:
            mean = None  # the prior mean is the function, evaluated at each prediction
        theta = res.x
        last = lap._last
        self._ls_scaled = np.exp(theta[1:])
        self.outputscale_ = float(math.exp(theta[0]))
        self.n_iter_ = int(res.nit)
        self.log_marginal_likelihood_ = float(-res.fun)
        self.method_ = "laplace"
        # Predictive: μ* = m + k*ᵀ ∇log p(y|f̂), σ*² = s² - k*ᵀ (K + W⁻¹)⁻¹ k*, on the
        # active trials only (the others add nothing to either).
        act = last["active"]
        self.n_active_ = int(act.size)
        self._state = {"Z": Z[act], "alpha": last["a"][act], "A": last["R"], "mean": mean}
        if self.posterior == "ep":
            K = _rbf(Z, Z, self._ls_scaled, self.outputscale_)
            K.flat[::len(Z) + 1] += 1e-8  # jitter: B's factor stays clean at tiny site precisions
            alpha, A, self.n_ep_iter_ = ep_posterior(K, np.where(y, 1.0, -1.0), offset if offset is not None else mean)
            self.n_active_ = len(Z)
            self._state = {"Z": Z, "alpha": alpha, "A": A, "mean": mean}

    def _fit_variational(self, Z: np.ndarray, y: np.ndarray) -> None:
        """Full-batch variational GP, its kernel started at the Laplace fit of a seeded subset.

        The Laplace marginal likelihood picks good hyper-parameters, but its posterior is
        over-cautious on near-separable outcomes (the mode shrinks towards the prior
        mean); the variational posterior is not. So the Laplace fit of
        :data:`LAPLACE_MAX_N` trials (at most a few seconds) gives the kernel, and the
        full-batch ELBO, exact and so safe for large natural-gradient steps, then
        refines q(u), the kernel and the inducing locations until it stops falling.
        """
        n = len(y)
        rng = np.random.default_rng(self.seed)
        sub = np.sort(rng.choice(n, size=min(n, LAPLACE_MAX_N), replace=False))
        # One class only in the subset cannot happen in practice (n > 1000 trials, both
        # classes); guard it anyway by starting from the defaults.
        if y[sub].all() or not y[sub].any():
            init = None
        else:
            res, _, _ = self._laplace_theta(Z[sub], y[sub], 100)
            init = (np.exp(res.x[1:]), float(math.exp(res.x[0])))
        self._fit_sparse(Z, y, m=min(_VARIATIONAL_M, n), batch=n, n_iter=self.n_iter or _VARIATIONAL_MAX_ITER,
                         lr=self.learning_rate or 0.02, ngd_lr=0.5, init=init, tol=_ELBO_TOL)
        self.method_ = "variational"

    def _fit_sparse(self, Z: np.ndarray, y: np.ndarray, *, m: int, batch: int, n_iter: int, lr: float,
                    ngd_lr: float = 0.1, init: tuple[np.ndarray, float] | None = None,
                    tol: float | None = None) -> None:
        """Sparse variational GP by NGD on q(u) (step ``ngd_lr``) and Adam (step ``lr``) on the rest.

        ``init``: the kernel's starting (length-scales on the scaled inputs, signal
        variance); by default 0.5 each and 4. ``tol``: stop early once the loss has
        fallen by less than this (relative) over :data:`_ELBO_WINDOW` steps; for a full
        batch only, where the loss is exact.
        """
        # deferred: gpytorch costs about 2 s at import
        import gpytorch
        # deferred: torch costs about 2 s at import
        import torch

        n = len(y)
        rng = np.random.default_rng(self.seed)
        SparseBernoulliGP, _ = _gpytorch_classes()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            gen = torch.Generator().manual_seed(self.seed)
            x_t = torch.as_tensor(Z, dtype=torch.float64)
            y_t = torch.tensor(y, dtype=torch.float64)
            # Inducing points start on a seeded random subset of the trials (the designs
            # are space-filling, so a subset covers X) and then move with the ELBO.
            start = x_t[np.sort(rng.choice(n, size=m, replace=False))].clone()
            model = SparseBernoulliGP(start).double()
            ls0, os0 = init if init is not None else (np.full(len(AXES), 0.5), 4.0)
            model.covar_module.base_kernel.lengthscale = torch.as_tensor(
                np.asarray(ls0, dtype=float).reshape(1, len(AXES)), dtype=torch.float64)
            model.covar_module.outputscale = torch.tensor(float(os0), dtype=torch.float64)
            model.mean_module.constant.data.fill_(float(special.ndtri(np.clip(y.mean(), 0.02, 0.98))))
            lik = gpytorch.likelihoods.BernoulliLikelihood().double()
            elbo = gpytorch.mlls.VariationalELBO(lik, model, num_data=n)
            ngd = gpytorch.optim.NGD(model.variational_parameters(), num_data=n, lr=ngd_lr)
            adam = torch.optim.Adam(model.hyperparameters(), lr=lr)
            model.train()
            lik.train()
            def epochs():  # full batches of a fresh permutation each epoch
                while True:
                    perm = torch.randperm(n, generator=gen)
                    for lo in range(0, n - batch + 1, batch):
                        yield perm[lo:lo + batch]

            next_batch = epochs().__next__

            def step():
                idx = next_batch()
                ngd.zero_grad()
                adam.zero_grad()
                loss = -elbo(model(x_t[idx]), y_t[idx])
                loss.backward()
                ngd.step()
                adam.step()
                return loss

            losses = _optimise(step, n_iter, self.progress, "sparse GP" if batch < n else "variational GP", tol=tol)
            model.eval()
            lik.eval()
        self._read_kernel(model)
        self.n_iter_ = len(losses)
        self.loss_curve_ = np.array(losses)
        self.inducing_points_ = model.variational_strategy.inducing_points.detach().numpy() * _SPAN + _LOW
        self.method_ = "sparse_variational"
        self._state = {"model": model}

    def _fit_gaussian(self, Z: np.ndarray, y: np.ndarray) -> None:
        # deferred: gpytorch costs about 2 s at import
        import gpytorch
        # deferred: torch costs about 2 s at import
        import torch

        n_iter = self.n_iter or 100
        lr = self.learning_rate or 0.1
        _, ExactRegressionGP = _gpytorch_classes()
        with torch.random.fork_rng(devices=[]), gpytorch.settings.max_cholesky_size(GAUSSIAN_MAX_N + 1):
            torch.manual_seed(self.seed)
            x_t = torch.as_tensor(Z, dtype=torch.float64)
            y_t = torch.tensor(y, dtype=torch.float64)
            lik = gpytorch.likelihoods.GaussianLikelihood().double()
            lik.noise = torch.tensor(0.1, dtype=torch.float64)
            model = ExactRegressionGP(x_t, y_t, lik).double()
            model.covar_module.base_kernel.lengthscale = torch.full((1, len(AXES)), 0.5, dtype=torch.float64)
            model.covar_module.outputscale = torch.tensor(0.25, dtype=torch.float64)
            model.mean_module.constant.data.fill_(float(y.mean()))
            mll = gpytorch.mlls.ExactMarginalLogLikelihood(lik, model)
            opt = torch.optim.Adam(model.parameters(), lr=lr)
            model.train()
            lik.train()

            def step():
                opt.zero_grad()
                loss = -mll(model(x_t), y_t)
                loss.backward()
                opt.step()
                return loss

            losses = _optimise(step, n_iter, self.progress, "exact GP")
            model.eval()
            lik.eval()
        self._read_kernel(model)
        self.noise_ = float(lik.noise.detach())
        self.n_iter_ = n_iter
        self.loss_curve_ = np.array(losses)
        self.method_ = "exact_gaussian"
        self._state = {"model": model}

    # -- prediction --------------------------------------------------------

    def _read_kernel(self, model) -> None:
        """Keep a fitted gpytorch model's ARD length-scales (scaled units) and signal variance."""
        self._ls_scaled = model.covar_module.base_kernel.lengthscale.detach().numpy().ravel().copy()
        self.outputscale_ = float(model.covar_module.outputscale.detach())

    def latent(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and variance of the latent f at X (probit scale for Bernoulli, outcome scale for Gaussian).

        ice must be 0 or 1: over an uncertain ice state the latent is a mixture of two
        Gaussians, not one, so there is no ``ice="probability"`` reading here.
        """
        check_is_fitted(self, msg="this PerformanceModel is not fitted yet; call fit(X, y) first")
        return self._latent(_check_X(X, hint="the latent takes 0/1 ice only; for a probability of ice use "
                                              "predict_success(X, ice='probability')"))

    def latent_cov(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and *joint* covariance of the latent f at the rows of X (Laplace path).

        The covariance says how the model's errors at the rows go together: what an
        emulator's own error does to many measured trials at once (0/1 ice only).
        """
        Z, base, Ks = self._laplace_rows(X, "X", "latent_cov")
        cov = _rbf(Z, Z, self._ls_scaled, self.outputscale_) - (Ks @ self._state["A"]) @ Ks.T
        return base + Ks @ self._state["alpha"], 0.5 * (cov + cov.T)

    def _laplace_rows(self, X, what: str, caller: str):
        """X checked and scaled, the prior mean at its rows and their kernel against the trials (Laplace path)."""
        check_is_fitted(self, msg="this PerformanceModel is not fitted yet; call fit(X, y) first")
        if self.method_ != "laplace":
            raise ValueError(f"{caller} needs the Laplace path (at most {LAPLACE_MAX_N} trials); "
                             f"this model is {self.method_!r}")
        Xa = _check_X(X, what, hint="the latent takes 0/1 ice only")
        Z = _scale(Xa)
        st = self._state
        base = st["mean"] if st["mean"] is not None else self._prior_mean_at(Xa, len(Xa))
        return Z, base, _rbf(Z, st["Z"], self._ls_scaled, self.outputscale_)

    def latent_blocks(self, X, Y) -> dict[str, np.ndarray]:
        """The latent posterior at two sets of rows: X's joint covariance, Y's variances, their cross-covariance.

        What a look-ahead acquisition needs (Laplace path, 0/1 ice): how one more trial
        at a row of X (a candidate) would move f at each row of Y (the volume the region
        is judged on), without Y's own joint covariance. Keys ``mu_x``, ``cov_x``,
        ``mu_y``, ``var_y``, ``cov_xy``.
        """
        Zx, base_x, Kx = self._laplace_rows(X, "X", "latent_blocks")
        Zy, base_y, Ky = self._laplace_rows(Y, "Y", "latent_blocks")
        st = self._state
        ls, s2 = self._ls_scaled, self.outputscale_
        KxA = Kx @ st["A"]
        cov_x = _rbf(Zx, Zx, ls, s2) - KxA @ Kx.T
        var_y = s2 - np.einsum("ij,ij->i", Ky @ st["A"], Ky)
        return {"mu_x": base_x + Kx @ st["alpha"], "cov_x": 0.5 * (cov_x + cov_x.T),
                "mu_y": base_y + Ky @ st["alpha"], "var_y": np.maximum(var_y, 1e-12),
                "cov_xy": _rbf(Zx, Zy, ls, s2) - KxA @ Ky.T}

    #: The arrays :meth:`laplace_arrays` writes and :meth:`from_laplace_arrays` reads.
    LAPLACE_ARRAYS = ("Z", "alpha", "A", "mean", "ls_scaled", "outputscale")

    def laplace_arrays(self) -> dict[str, np.ndarray]:
        """The fitted Laplace posterior as plain arrays (an ``.npz`` file, no pickle): all that predicting needs."""
        check_is_fitted(self, msg="this PerformanceModel is not fitted yet; call fit(X, y) first")
        st = self._state if self.method_ == "laplace" else None
        if st is None or st["mean"] is None:
            raise ValueError("laplace_arrays needs a Laplace fit with a constant prior mean (no prior_mean function)")
        return {"Z": st["Z"], "alpha": st["alpha"], "A": st["A"], "mean": np.array(st["mean"]),
                "ls_scaled": self._ls_scaled, "outputscale": np.array(self.outputscale_)}

    @classmethod
    def from_laplace_arrays(cls, arrays, **params) -> "PerformanceModel":
        """A fitted model from :meth:`laplace_arrays`' arrays (``params``: the constructor's, as fitted)."""
        missing = [k for k in cls.LAPLACE_ARRAYS if k not in arrays]
        if missing:
            raise ValueError(f"arrays lack {missing}; expected those of PerformanceModel.laplace_arrays")
        model = cls(**params)
        model._state = {"Z": np.asarray(arrays["Z"], float), "alpha": np.asarray(arrays["alpha"], float),
                        "A": np.asarray(arrays["A"], float), "mean": float(arrays["mean"])}
        model._ls_scaled = np.asarray(arrays["ls_scaled"], float)
        model.outputscale_ = float(arrays["outputscale"])
        model.method_ = "laplace"
        model.n_active_ = int(len(model._state["alpha"]))
        model.classes_ = np.array([False, True])
        model.n_features_in_ = len(AXES)
        model.feature_names_in_ = np.array(AXES, dtype=object)
        model.lengthscales_ = {f: float(l * s) for f, l, s in zip(AXES, model._ls_scaled, _SPAN)}
        return model

    def _latent(self, Xa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Z = _scale(Xa)
        if self.method_ == "laplace":
            return self._latent_laplace(Z, Xa)
        return self._latent_gpytorch(Z)

    def _latent_laplace(self, Z: np.ndarray, Xa: np.ndarray):
        st = self._state
        base = st["mean"] if st["mean"] is not None else self._prior_mean_at(Xa, len(Xa))
        Ztr, alpha, A = st["Z"], st["alpha"], st["A"]
        # Blocks of ~2 MB of kernel values stay in cache and reuse their memory: twice as
        # fast as one large block (which page-faults its fresh allocation every call).
        rows = max(256, (1 << 18) // len(alpha))
        mu = np.empty(len(Z))
        var = np.empty(len(Z))
        for lo in range(0, len(Z), rows):
            Ks = _rbf(Z[lo:lo + rows], Ztr, self._ls_scaled, self.outputscale_)
            mu[lo:lo + rows] = (base if np.ndim(base) == 0 else base[lo:lo + rows]) + Ks @ alpha
            var[lo:lo + rows] = self.outputscale_ - np.einsum("ij,ij->i", Ks @ A, Ks)
        return mu, np.maximum(var, 1e-12)

    def _latent_gpytorch(self, Z: np.ndarray):
        # deferred: gpytorch costs about 2 s at import
        import gpytorch
        # deferred: torch costs about 2 s at import
        import torch

        model = self._state["model"]
        rows = 16384
        mu = np.empty(len(Z))
        var = np.empty(len(Z))
        with torch.no_grad(), gpytorch.settings.fast_pred_var(), \
                gpytorch.settings.max_cholesky_size(GAUSSIAN_MAX_N + 1):
            for lo in range(0, len(Z), rows):
                post = model(torch.as_tensor(Z[lo:lo + rows], dtype=torch.float64))
                mu[lo:lo + rows] = post.mean.numpy()
                var[lo:lo + rows] = post.variance.numpy()
        return mu, np.maximum(var, 1e-12)

    def _mixture(self, X, ice: str, value) -> np.ndarray:
        """``value`` (of a checked (n, 5) array) at X; for ``ice="probability"`` its mixture over the ice state.

        Under ``"probability"`` the ice column is q = P[ice] and the result
        (1 − q)·value(x, ice = 0) + q·value(x, ice = 1): the model is only ever asked at 0 and 1.
        """
        check_is_fitted(self, msg="this PerformanceModel is not fitted yet; call fit(X, y) first")
        binary = _check_ice_reading(ice) == "binary"
        Xa = _check_X(X, binary_ice=binary)
        if binary:
            return value(Xa)

        def at(level: float) -> np.ndarray:
            state = Xa.copy()
            state[:, _ICE] = level
            return value(state)

        q = Xa[:, _ICE]
        return (1.0 - q) * at(0.0) + q * at(1.0)

    def predict_success(self, X, *, ice: str = "binary") -> np.ndarray:
        """p̂(x): E[Φ(f)] = Φ(μ/√(1+σ²)) for Bernoulli; the clipped posterior mean for Gaussian.

        Parameters
        ----------
        X : DataFrame with the :data:`AXES` columns, or an (n, 5) array
        ice : {"binary", "probability"}, default "binary"
            ``"binary"``: ice is 0 or 1 (anything else raises). ``"probability"``: the
            ice column is q = P[ice] ∈ [0, 1], and p̂ is the success probability when
            the ramp is iced with probability q, (1 − q)·p̂(x | ice = 0) + q·p̂(x | ice = 1).
        """
        return self._mixture(X, ice, lambda Xa: self._p_from_latent(*self._latent(Xa)))

    def _p_from_latent(self, mu, var):
        if self.likelihood == "gaussian":
            return np.clip(mu, 0.0, 1.0)
        return special.ndtr(mu / np.sqrt(1.0 + var))

    def predict_proba(self, X, *, ice: str = "binary") -> np.ndarray:
        """Columns [P(failure), P(success)], in the order of :attr:`classes_`.

        ``ice`` as in :meth:`predict_success`.
        """
        p = self.predict_success(X, ice=ice)
        return np.column_stack([1.0 - p, p])

    def predict(self, X, *, ice: str = "binary") -> np.ndarray:
        """Predicted outcome: True where p̂(x) ≥ 0.5; ``ice`` as in :meth:`predict_success`."""
        return self.predict_success(X, ice=ice) >= 0.5

    def prob_above(self, X, eta: float = 0.8, *, ice: str = "binary") -> np.ndarray:
        """The paper's probabilistic reading P[p̂(x) > η] from the latent posterior.

        Bernoulli: P[Φ(f) > η] = Φ((μ - Φ⁻¹(η)) / σ); Gaussian: P[f > η] = Φ((μ - η) / σ).
        With ``ice="probability"`` (see :meth:`predict_success`) the same mixture of the
        two ice states' readings, (1 − q)·P[p̂(x | ice = 0) > η] + q·P[p̂(x | ice = 1) > η]:
        the chance that the state the ramp is in attains.
        """
        eta = check_probability(eta, "eta")
        threshold = special.ndtri(eta) if self.likelihood == "bernoulli" else eta

        def above(Xa):
            mu, var = self._latent(Xa)
            return special.ndtr((mu - threshold) / np.sqrt(var))

        return self._mixture(X, ice, above)

    def in_region(self, X, eta: float = 0.8, reading: str = "mean", confidence: float = 0.95, *,
                  ice: str = "binary") -> np.ndarray:
        """Membership of the attainment region: ``"mean"`` p̂ ≥ η; ``"probabilistic"`` P[p̂ > η] ≥ confidence.

        With ``ice="probability"`` each reading is of the mixtures of :meth:`predict_success`
        and :meth:`prob_above`: the region for a ramp iced with probability q.
        """
        eta = check_probability(eta, "eta")
        if reading == "mean":
            return self.predict_success(X, ice=ice) >= eta
        if reading == "probabilistic":
            if not 0.0 < confidence < 1.0:
                raise ValueError(f"confidence must lie strictly between 0 and 1; got {confidence!r}")
            return self.prob_above(X, eta, ice=ice) >= confidence
        raise ValueError(f"reading must be 'mean' or 'probabilistic'; got {reading!r}")

    def score(self, X, y) -> float:
        """Accuracy of :meth:`predict` on trials, whose ice is 0 or 1 (scikit-learn's classifier convention)."""
        Xa = _check_X(X, hint="score takes trials, whose ice is observed")
        ya = check_outcomes(y, Xa.shape[0])
        return float(np.mean(self.predict(Xa) == ya))

    def __sklearn_tags__(self):
        """Binary (failure or success), and X ≥ 0: every axis of the space has a lower limit of 0."""
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        tags.input_tags.positive_only = True
        return tags


class LatentMean:
    """A fitted model's latent mean as a function of x: a ``prior_mean`` for a correction GP.

    ``PerformanceModel(prior_mean=LatentMean(nominal))`` fitted to measured trials is
    the nominal model plus a GP on its probit-scale residual (Kennedy & O'Hagan): where
    measured trials are, they correct it; elsewhere the nominal model stands.
    """

    def __init__(self, model: PerformanceModel):
        check_is_fitted(model, msg="LatentMean needs a fitted PerformanceModel")
        self.model = model

    def __call__(self, X) -> np.ndarray:
        return self.model.latent(X)[0]
