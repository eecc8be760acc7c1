"""Searches for the nearest point of a box where a smooth margin is ≥ 0: the engines of the fixes.

Everything here works in *scaled* coordinates: each free axis divided by its design
range, so the box is [0, 1]^d and distance is Euclidean in design ranges (a move across
the whole Kp range and one across the whole angle range count the same). ``margin(U)``
takes an (m, d) array and returns m numbers, ≥ 0 exactly where the target is reached;
:mod:`attainment_lite.fixes.fix` builds it from a performance model.

Three searches, all returning the nearest valid point found, or (when none is found)
the point of largest margin:

- :func:`oracle_search`: brute force -- a dense grid, then each of the nearest valid grid
  points pulled along its ray towards the start to where the ray enters the region;
  the reference for distances (its resolution is the grid's along the boundary);
- :func:`optimise_search`: SLSQP on ||u − u0||² subject to margin(u) ≥ 0, the margin's
  gradient by central differences batched into one model call, several starts;
- :func:`sis_search`: sequential importance sampling and resampling (the paper's
  method), particles proposed from an attribution prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

__all__ = ["SearchResult", "ray_entry", "oracle_search", "optimise_search", "sis_search", "attribution"]

_FD_STEP = 1e-4  # central-difference step, in design ranges
_SLACK = 1e-7  # the optimiser's constraint asks for margin ≥ this, so its answer is valid, not borderline


@dataclass
class SearchResult:
    """The search's answer in scaled coordinates: ``u``, whether it reaches the target, and its cost."""

    u: np.ndarray
    valid: bool
    margin: float
    n_evaluations: int


class _Counted:
    """A margin function that counts the points it is asked about."""

    def __init__(self, margin):
        self.margin, self.n = margin, 0

    def __call__(self, U: np.ndarray) -> np.ndarray:
        U = np.atleast_2d(np.asarray(U, float))
        self.n += len(U)
        return np.asarray(self.margin(U), float).reshape(len(U))


def _grid(d: int, per_axis: int) -> np.ndarray:
    axes = np.meshgrid(*([np.linspace(0.0, 1.0, per_axis)] * d), indexing="ij")
    return np.column_stack([a.ravel() for a in axes])


def _answer(u0, U, m, f: _Counted) -> SearchResult:
    """The nearest valid row of U, or the row of largest margin when none is valid."""
    valid = m >= 0
    if valid.any():
        d = np.linalg.norm(U - u0, axis=1)
        i = int(np.flatnonzero(valid)[np.argmin(d[valid])])
        return SearchResult(U[i].copy(), True, float(m[i]), f.n)
    i = int(np.argmax(m))
    return SearchResult(U[i].copy(), False, float(m[i]), f.n)


def ray_entry(u0, u_valid, margin, *, n_samples: int = 64) -> np.ndarray:
    """Where the segment from ``u0`` to the valid point ``u_valid`` first enters the region.

    Two passes of ``n_samples`` points (each one model call): the first valid sample
    along the segment, then the same between it and the sample before. The answer is
    valid and no farther from ``u0`` than ``u_valid``.
    """
    u0, end = np.asarray(u0, float), np.asarray(u_valid, float)
    lo, hi, best = 0.0, 1.0, end
    for _ in range(2):
        t = np.linspace(lo, hi, n_samples)
        pts = u0 + t[:, None] * (end - u0)
        ok = np.flatnonzero(margin(pts) >= 0)
        if len(ok) == 0:  # only the end point itself is valid (the last sample is it, up to rounding)
            return best
        j = int(ok[0])
        best = pts[j].copy()
        if j == 0:
            return best
        lo, hi = float(t[j - 1]), float(t[j])
    return best


def oracle_search(margin, u0, *, per_axis: int | None = None, n_polish: int = 8) -> SearchResult:
    """Brute force: every point of a dense grid over the box, then a ray polish of the nearest valid ones.

    ``per_axis`` defaults to 2001 (one free axis), 201 (two) or 49 (three): about 10⁵
    points. The answer's distance is at most the nearest valid grid point's.
    """
    f = _Counted(margin)
    u0 = np.asarray(u0, float)
    d = len(u0)
    per_axis = per_axis or {1: 2001, 2: 201}.get(d, 49)
    U = _grid(d, per_axis)
    m = np.concatenate([f(U[i:i + 20000]) for i in range(0, len(U), 20000)])
    valid = np.flatnonzero(m >= 0)
    if len(valid) == 0:
        return _answer(u0, U, m, f)
    dist = np.linalg.norm(U[valid] - u0, axis=1)
    nearest = valid[np.argsort(dist)[:n_polish]]
    polished = np.array([ray_entry(np.clip(u0, 0, 1), U[i], f) for i in nearest])
    return _answer(u0, polished, f(polished), f)


def optimise_search(margin, u0, *, n_starts: int = 3, coarse_per_axis: int | None = None,
                    max_iter: int = 30) -> SearchResult:
    """SLSQP polishing the nearest valid points of a coarse grid.

    A coarse grid (one model call) finds valid points; the ``n_starts`` nearest, each
    first pulled along its ray towards u0 to the region's edge (:func:`ray_entry`), start
    SLSQP on ||u − u0||² subject to margin(u) ≥ 0 -- near the answer already, so it needs
    few iterations. The objective has its exact gradient; the margin's is taken by central
    differences (2d extra points in the same model call as the value). With no valid
    coarse point, one start from the coarse point of largest margin, and from u0. Each
    answer is re-checked on the model; the nearest valid one wins.
    """
    f = _Counted(margin)
    u0 = np.asarray(u0, float)
    d = len(u0)
    start0 = np.clip(u0, 0, 1)
    coarse = _grid(d, coarse_per_axis or {1: 31, 2: 13}.get(d, 7))
    m_coarse = f(coarse)
    valid = np.flatnonzero(m_coarse >= 0)
    if len(valid):
        order = valid[np.argsort(np.linalg.norm(coarse[valid] - u0, axis=1))]
        starts = [ray_entry(start0, coarse[i], f, n_samples=16) for i in order[:n_starts]]
    else:  # no valid coarse point: the region, if any, is smaller than a coarse cell
        starts = [coarse[int(np.argmax(m_coarse))], start0]
    eye = np.eye(d) * _FD_STEP
    cache = {}

    def evaluate(u):
        """The margin at u and its gradient (central differences, one-sided at the box's faces): one model call."""
        u = np.clip(u, 0, 1)
        key = u.tobytes()
        if key not in cache:
            up, down = np.clip(u + eye, 0, 1), np.clip(u - eye, 0, 1)
            m = f(np.vstack([u[None, :], up, down]))
            cache.clear()  # SLSQP asks for the value and the gradient at the same point, then moves on
            cache[key] = (m[0], (m[1:d + 1] - m[d + 1:]) / np.maximum((up - down).diagonal(), 1e-12))
        return cache[key]

    answers = [np.vstack(starts)] if len(valid) else []  # the polished starts are valid answers themselves
    for start in starts:
        res = optimize.minimize(
            lambda u: float(np.sum((u - u0) ** 2)), start, jac=lambda u: 2 * (u - u0), method="SLSQP",
            bounds=[(0.0, 1.0)] * d,
            constraints=[{"type": "ineq", "fun": lambda u: evaluate(u)[0] - _SLACK, "jac": lambda u: evaluate(u)[1]}],
            options={"maxiter": max_iter, "ftol": 1e-10})
        answers.append(np.clip(res.x, 0, 1)[None, :])
    U = np.vstack(answers)
    best = _answer(u0, U, f(U), f)
    if best.valid:
        u = ray_entry(start0, best.u, f)
        m = f(u[None, :])[0]
        if m >= 0 and np.linalg.norm(u - u0) < np.linalg.norm(best.u - u0):
            best = SearchResult(u, True, float(m), f.n)
    best.n_evaluations = f.n
    return best


def attribution(margin, u0) -> np.ndarray:
    """The attribution of each free axis at u0: |∂ margin / ∂ u_i|, normalised to sum to 1.

    How strongly the model's reading responds to a move of one design range along each
    axis, by central differences. Axes the model ignores (Kd in this book's model) get
    little weight; where the margin is flat in every direction the weights are equal.
    """
    u0 = np.asarray(u0, float)
    d = len(u0)
    h = 0.02  # wide enough to see through the GP's flat regions
    U = np.vstack([np.clip(u0 + h * np.eye(d), 0, 1), np.clip(u0 - h * np.eye(d), 0, 1)])
    m = np.asarray(margin(U), float)
    width = np.maximum(U[:d] - U[d:], 1e-12).diagonal()
    g = np.abs(m[:d] - m[d:]) / width
    return np.full(d, 1.0 / d) if not np.isfinite(g).all() or g.sum() <= 0 else g / g.sum()


def sis_search(margin, u0, *, n_particles: int = 256, n_rounds: int = 10, scale: float = 0.5,
               shrink: float = 0.7, floor: float = 0.1, seed: int = 0) -> SearchResult:
    """Sequential importance sampling and resampling towards the nearest point of the region.

    The *attribution prior*: a move δ ~ N(0, diag(σ²)) with σ_i = ``scale`` · max(w_i /
    max w, ``floor``), w the :func:`attribution` at u0, so the axes that move the model's
    reading most are explored most. Each round proposes particles around the current
    population (the start, in the first round) with a spread that shrinks by ``shrink``
    once a valid particle has been seen (and grows by it, up to the whole box, until then),
    weights each by exp(−d/τ) · Φ(margin / 0.1) (near, and inside or nearly inside the
    region; τ the median distance of the round), and resamples by those weights
    (systematic resampling). The nearest valid particle of all rounds is kept and pulled
    along its ray towards u0 (:func:`ray_entry`).
    """
    f = _Counted(margin)
    u0 = np.asarray(u0, float)
    d = len(u0)
    rng = np.random.default_rng(seed)
    w = attribution(f, u0)
    sigma = scale * np.maximum(w / w.max(), floor)
    population = np.repeat(np.clip(u0, 0, 1)[None, :], n_particles, axis=0)
    best_u, best_d, best_m = None, np.inf, -np.inf
    fallback_u, fallback_m = population[0].copy(), -np.inf
    spread = 1.0
    for _ in range(n_rounds):
        particles = np.clip(population + rng.normal(size=(n_particles, d)) * sigma * spread, 0, 1)
        m = f(particles)
        dist = np.linalg.norm(particles - u0, axis=1)
        ok = np.flatnonzero(m >= 0)
        if len(ok):
            i = ok[np.argmin(dist[ok])]
            if dist[i] < best_d:
                best_u, best_d, best_m = particles[i].copy(), dist[i], m[i]
        # shrink once the region is found; until then search wider (the region may be small or far)
        spread = spread * shrink if best_u is not None else min(spread / shrink, 1.0 / scale)
        if m.max() > fallback_m:
            fallback_u, fallback_m = particles[int(np.argmax(m))].copy(), float(m.max())
        tau = max(float(np.median(dist)), 1e-3)
        logw = -dist / tau + special.log_ndtr(m / 0.1)
        weights = np.exp(logw - logw.max())
        weights /= weights.sum()
        positions = (rng.random() + np.arange(n_particles)) / n_particles
        population = particles[np.minimum(np.searchsorted(np.cumsum(weights), positions), n_particles - 1)]
    if best_u is None:
        return SearchResult(fallback_u, False, fallback_m, f.n)
    u = ray_entry(np.clip(u0, 0, 1), best_u, f)
    m_u = f(u[None, :])[0]
    if m_u < 0:  # pragma: no cover - ray_entry returns valid points
        u, m_u = best_u, best_m
    return SearchResult(u, True, float(m_u), f.n)
