"""How much measured points can say about φ: Fisher information and the Cramér–Rao width of an interval.

A trial at x under an effect at φ succeeds with p(x, φ) and, when it fails, fails for
reason r with q_r(x, φ). Its expected Fisher information about φ is

    I(x) = p'² / (p (1 − p))  +  (1 − p) Σ_r q_r'² / q_r,

the first term the success's, the second the failure reasons' (the cross term vanishes
because Σ_r q_r' = 0). Summed over the measured points, I gives the narrowest a calibrated
interval of φ can be when the model is right: a central ``credible`` interval of an
efficient estimate is 2 z / √I wide (z the normal quantile), and a posterior from a
flat prior is as wide asymptotically. It is a *lower* bound on the diagnosis's own intervals,
which also carry the emulators' error; the benchmark reads it to tell a width target
that the trials cannot support from one the diagnosis misses.

p and q are the emulators' (derivatives by central differences in φ, one-sided at the
prior's ends), so the bound is the information *the emulators say* the points carry.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from ..space import AXES
from ..validation import check_probability, check_real

__all__ = ["fisher_information", "cramer_rao_width"]

_REL_STEP = 1e-3   # the finite difference's step, as a fraction of the prior's range


def fisher_information(X, emulators, effect: str, phi: float, *, reasons=None) -> dict:
    """The Fisher information about ``effect``'s φ at ``phi`` of the trials at the points ``X``.

    ``emulators``: p̂(x | effect, φ) (:meth:`~attainment_lite.discrepancy.emulator.EffectEmulators.p_matrix`,
    whose ``grids_`` give the prior's range); ``reasons``: optionally a reason model with
    ``profile(X, effect, phis)`` (:class:`~attainment_lite.discrepancy.reasons.ReasonModel`).
    Returns ``success`` and ``reasons`` (0 without a reason model), in 1/φ² units, summed
    over the points.
    """
    if effect not in emulators.grids_:
        raise ValueError(f"effect must be one of {list(emulators.grids_)}; got {effect!r}")
    grid = np.asarray(emulators.grids_[effect], float)
    lo, hi = float(grid[0]), float(grid[-1])
    phi = check_real(phi, "phi", low=lo, high=hi, hint=f"(the prior of {effect})")
    X = X[list(AXES)]
    h = _REL_STEP * (hi - lo)
    phis = np.array([max(lo, phi - h), phi, min(hi, phi + h)])
    step = phis[2] - phis[0]
    P = np.clip(emulators.p_matrix(X, effect, phis), 1e-9, 1 - 1e-9)
    p, dp = P[1], (P[2] - P[0]) / step
    out = {"success": float(np.sum(dp**2 / (p * (1 - p)))), "reasons": 0.0}
    if reasons is not None:
        Q = np.asarray(reasons.profile(X, effect, phis), float)
        q, dq = np.clip(Q[1], 1e-9, None), (Q[2] - Q[0]) / step
        out["reasons"] = float(np.sum((1 - p) * np.sum(dq**2 / q, axis=1)))
    return out


def cramer_rao_width(information: float, credible: float = 0.9) -> float:
    """The width, in φ's units, of a central ``credible`` interval of an efficient estimate: 2 z / √I (∞ at I = 0)."""
    credible = check_probability(credible, "credible")
    information = check_real(information, "information", low=0.0)
    z = stats.norm.ppf(0.5 + credible / 2)
    return float("inf") if information == 0 else float(2 * z / np.sqrt(information))
