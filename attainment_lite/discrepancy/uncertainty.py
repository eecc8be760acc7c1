"""The emulators' own error at the measured points, and the likelihood that counts it.

An emulator's p̂(x | φ) is a GP fitted to finitely many simulated trials, so it is
wrong -- by an amount its posterior knows, and wrong *together* at nearby points: an
error in where the boundary lies moves every trial near it at once. Treating p̂ as
exact makes the evidence against the simulator grow with every measured trial, even
when the robot is the simulator. Here the latent f of each emulated model at the
measured points is kept as its joint posterior N(μ, Σ), and the evidence integrates it:

- :func:`error_basis`: μ and a low-rank factor L of Σ (its leading eigenvectors, which
  carry the shared errors), the rest d kept per trial, Σ ≈ L Lᵀ + diag(d);
- :func:`blend`: between two emulated values of φ the latent's mean and covariance
  blend linearly, so the likelihood moves smoothly with φ;
- :func:`marginal_log_likelihood`: log ∫ Π Bernoulli(y_i | Φ(f_i)) N(f; μ, LLᵀ + diag d) df,
  by Laplace's method in the low-rank weights (the diagonal part integrated exactly
  per trial: Φ(f/√(1 + d))), for many φ at once;
- :func:`draw_outcomes`: outcomes from function draws of the posterior -- a null that
  holds the emulator's error as well as the Bernoulli noise.

The scale ``error_scale`` (κ, multiplying Σ) is calibrated on nominal trials the
emulators never saw (:meth:`~attainment_lite.discrepancy.emulator.EffectEmulators.calibrate_error`).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, special

__all__ = ["ErrorBasis", "error_basis", "blend", "marginal_log_likelihood", "draw_outcomes", "predictive", "MAX_RANK"]

#: Leading directions of Σ kept per emulated model; the rest is integrated per trial.
MAX_RANK = 24
#: Share of Σ's trace the kept directions must reach (fewer suffice when Σ is smooth).
_TRACE_SHARE = 0.995
_NEWTON_STEPS = 30
_NEWTON_TOL = 1e-8


class ErrorBasis(tuple):
    """(μ, L, d) of one model at n points: mean (n,), factor (n, r), per-trial rest (n,)."""

    __slots__ = ()

    def __new__(cls, mu, L, d):
        return super().__new__(cls, (np.asarray(mu, float), np.asarray(L, float), np.asarray(d, float)))

    @property
    def mu(self):
        return self[0]

    @property
    def L(self):
        return self[1]

    @property
    def d(self):
        return self[2]


def error_basis(mu: np.ndarray, cov: np.ndarray, *, max_rank: int = MAX_RANK, scale: float = 1.0) -> ErrorBasis:
    """μ and Σ (scaled by ``scale``) as a low-rank factor of the leading eigen-directions plus a per-trial rest.

    Only the ``max_rank`` leading eigenpairs are computed (LAPACK's ``evr`` on a subset; the
    trace gives the share they hold): at 150 points that is tens of times faster than the
    full decomposition, at 1000 about fifteen times. Each direction's sign is fixed (its
    largest entry positive) so that function draws from a seed do not depend on the LAPACK build.
    """
    cov = np.asarray(cov, float) * float(scale)
    n = len(mu)
    k = max(1, min(max_rank, n))
    values, vectors = linalg.eigh(cov, subset_by_index=[n - k, n - 1], driver="evr")
    values, vectors = values[::-1].clip(min=0.0), vectors[:, ::-1]
    total = max(float(np.trace(cov)), float(values.sum()))
    if total <= 0:
        return ErrorBasis(mu, np.zeros((n, 0)), np.zeros(n))
    r = int(np.searchsorted(np.cumsum(values) / total, _TRACE_SHARE) + 1)
    r = max(1, min(r, k))
    vectors = vectors[:, :r] * np.sign(vectors[np.argmax(np.abs(vectors[:, :r]), axis=0), np.arange(r)])
    L = vectors * np.sqrt(values[:r])
    d = np.clip(np.diag(cov) - np.einsum("ij,ij->i", L, L), 0.0, None)
    return ErrorBasis(mu, L, d)


def blend(low: ErrorBasis, high: ErrorBasis, w: float) -> ErrorBasis:
    """The latent a fraction ``w`` of the way from one emulated φ to the next: means and covariances blend.

    The mean is the probit interpolation the point predictions use; the covariance is
    (1 − w)Σ_low + wΣ_high (the factors stacked with weights √(1 − w) and √w). Blending
    the two posteriors as independent variables instead would shrink the error midway
    between emulated values -- exactly where the emulator knows least -- and put dips in
    the likelihood at every midpoint.
    """
    return ErrorBasis((1 - w) * low.mu + w * high.mu, np.hstack([np.sqrt(1 - w) * low.L, np.sqrt(w) * high.L]),
                      (1 - w) * low.d + w * high.d)


def _stack(bases: list[ErrorBasis]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J, n), (J, n, R) and (J, n): bases padded to one rank R with zero columns."""
    R = max(b.L.shape[1] for b in bases)
    n = len(bases[0].mu)
    L = np.zeros((len(bases), n, R))
    for j, b in enumerate(bases):
        L[j, :, :b.L.shape[1]] = b.L
    return np.stack([b.mu for b in bases]), L, np.stack([b.d for b in bases])


def _log_phi_and_derivatives(z: np.ndarray):
    """log Φ(z), its first derivative λ(z) = φ(z)/Φ(z) and minus its second, λ(z)(z + λ(z)) (stable in the tails)."""
    log_cdf = special.log_ndtr(z)
    lam = np.exp(-0.5 * z * z - 0.5 * np.log(2 * np.pi) - log_cdf)
    return log_cdf, lam, lam * (z + lam)


def marginal_log_likelihood(y: np.ndarray, bases: list[ErrorBasis]) -> np.ndarray:
    """log p(y | model j) for each basis j, the latent integrated over its joint posterior (Laplace in the weights).

    With L = 0 this is Σ_i log Φ(±μ_i/√(1 + d_i)), the per-trial predictive; the shared
    directions L make it smaller the more the data lean on what the emulator is unsure of.
    Newton's method runs for all models at once; a model whose Ψ has converged leaves the
    batch (its Hessian, the cost, is no longer built), so the slowest model no longer sets
    every model's number of steps.
    """
    s = np.where(np.asarray(y, bool), 1.0, -1.0)
    mu, L, d = _stack(bases)
    a = s / np.sqrt(1.0 + d)  # z = a (μ + L w)
    J, n, R = L.shape
    w = np.zeros((J, R))
    eye = np.eye(R)

    def z_of(a, mu, L, w):
        return a * (mu + (L @ w[..., None])[..., 0])

    def psi(a, mu, L, w):
        return special.log_ndtr(z_of(a, mu, L, w)).sum(axis=1) - 0.5 * np.sum(w * w, axis=1)

    def hessian(a, L, curv):
        return eye + np.matmul(L.transpose(0, 2, 1), L * (curv * a * a)[..., None])

    current = psi(a, mu, L, w)
    active = np.arange(J) if R else np.arange(0)
    a_r, mu_r, L_r = a, mu, L  # the rows still stepping
    for _ in range(_NEWTON_STEPS):
        if not len(active):
            break
        w_r = w[active]
        _, lam, curv = _log_phi_and_derivatives(z_of(a_r, mu_r, L_r, w_r))
        grad = (L_r.transpose(0, 2, 1) @ (a_r * lam)[..., None])[..., 0] - w_r
        step = np.linalg.solve(hessian(a_r, L_r, curv), grad[..., None])[..., 0]
        t = np.ones(len(active))
        for _ in range(20):  # Ψ is concave: halve the steps that do not ascend
            trial = psi(a_r, mu_r, L_r, w_r + t[:, None] * step)
            worse = trial < current[active] - 1e-12
            if not worse.any():
                break
            t = np.where(worse, t / 2, t)
        w[active] = w_r = w_r + t[:, None] * step
        new = psi(a_r, mu_r, L_r, w_r)
        done = np.abs(new - current[active]) < _NEWTON_TOL * np.maximum(1.0, np.abs(new))
        current[active] = new
        if done.any():  # the converged leave the batch (a copy of the rest, once per step)
            active, a_r, mu_r, L_r = active[~done], a_r[~done], mu_r[~done], L_r[~done]
    _, _, curv = _log_phi_and_derivatives(z_of(a, mu, L, w))
    _, logdet = np.linalg.slogdet(hessian(a, L, curv))
    return current - 0.5 * logdet


def predictive(basis: ErrorBasis) -> np.ndarray:
    """Each trial's success probability under the basis, E[Φ(f_i)] = Φ(μ_i / √(1 + Var f_i)): the draws' marginals."""
    mu, L, d = basis
    return special.ndtr(mu / np.sqrt(1.0 + np.einsum("ij,ij->i", L, L) + d))


def draw_outcomes(basis: ErrorBasis, n_draws: int, rng: np.random.Generator) -> np.ndarray:
    """``n_draws`` outcome vectors (n_draws, n): a latent function drawn from the posterior, then Bernoulli outcomes."""
    mu, L, d = basis
    f = mu + rng.standard_normal((n_draws, L.shape[1])) @ L.T + rng.standard_normal((n_draws, len(mu))) * np.sqrt(d)
    return rng.random((n_draws, len(mu))) < special.ndtr(f)
