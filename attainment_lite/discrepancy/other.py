"""The explicit "other" explanation: the nominal simulator plus a free-form discrepancy δ(x).

Kennedy and O'Hagan's model of a simulator that is wrong in a way nobody has named:
the probit of the robot's success probability is the nominal emulator's latent plus
δ(x), a zero-mean Gaussian process. Its evidence -- the marginal likelihood of the
measured outcomes with the emulator's error *and* δ integrated
(:func:`~attainment_lite.discrepancy.uncertainty.marginal_log_likelihood`, the extra
directions stacked onto the nominal model's) -- competes with every catalogue name: a
name that explains the trials no better than "something else" is not a name.

δ's prior is fixed, not fitted, as Brynjarsdóttir and O'Hagan (2014) advise: a δ whose
scale is fitted to the data explains anything and says nothing. It is a squared
exponential over x scaled to the design ranges (:func:`~attainment_lite.space.unit_scaled`),
averaged with equal weights over :data:`AMPLITUDES` (probit units: a shift of 0.5 moves
p = 0.5 to 0.69) and :data:`LENGTHSCALES` (fractions of each range; the ice axis is 0/1,
so ice and no ice get nearly separate δ). The grid was chosen before its first use on
any measured set: from a small change to a large one, smooth over a band of angles or gains.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp
from scipy.spatial.distance import cdist

from ..space import unit_scaled
from .uncertainty import ErrorBasis, error_basis, marginal_log_likelihood

__all__ = ["AMPLITUDES", "LENGTHSCALES", "delta_basis", "other_log_evidence"]

#: Prior standard deviations of δ, probit units, given equal weight.
AMPLITUDES = (0.5, 1.0, 2.0)
#: Prior length-scales of δ, as fractions of each axis's design range, given equal weight.
LENGTHSCALES = (0.25, 0.5)


def delta_basis(X, amplitude: float, lengthscale: float) -> ErrorBasis:
    """δ's prior at the points X as a zero-mean basis (low rank plus a per-trial rest)."""
    if not (np.isfinite(amplitude) and amplitude > 0 and np.isfinite(lengthscale) and lengthscale > 0):
        raise ValueError(f"amplitude and lengthscale must be positive; got {amplitude!r} and {lengthscale!r}")
    Z = unit_scaled(X)
    K = amplitude ** 2 * np.exp(-0.5 * cdist(Z, Z, "sqeuclidean") / lengthscale ** 2)
    return error_basis(np.zeros(len(Z)), K)


def other_log_evidence(y, X, nominal: ErrorBasis) -> float:
    """log p(y | nominal + δ): δ and the nominal emulator's error integrated, averaged over δ's prior grid.

    ``nominal`` is the nominal model's basis at the measured points (``bases[("nominal", None)]``).
    """
    bases = []
    for ls in LENGTHSCALES:
        unit = delta_basis(X, 1.0, ls)
        for amp in AMPLITUDES:
            bases.append(ErrorBasis(nominal.mu, np.hstack([nominal.L, amp * unit.L]), nominal.d + amp ** 2 * unit.d))
    return float(logsumexp(marginal_log_likelihood(y, bases)) - np.log(len(bases)))

