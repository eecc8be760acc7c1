"""Analytic stand-ins for the fitted emulators, shared by the diagnosis's logic tests.

p̂(x | effect, φ) is a logistic curve in x whose shift depends on φ, a different part of X
per effect, so that each effect has its own signature and the truth is known exactly.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import special

from attainment_lite.runs.designs import sobol_design
from attainment_lite.space import AXES

# effect -> (nominal φ, prior); each acts in its own part of X (its signature)
EFFECTS = {
    "steep": (0.0, (-4.0, 4.0)),   # shifts the angle edge, without ice only
    "gain": (0.0, (-2.0, 2.0)),    # moves success at high gains only (Kp > 1)
    "slip": (0.0, (-3.0, 3.0)),    # moves success on ice only
}


def true_logit(X: pd.DataFrame, effects: dict) -> np.ndarray:
    """The 'simulator': success falls with angle, rises with Kp, falls on ice; effects act locally."""
    angle, kp, ice = (X[c].to_numpy(float) for c in ("angle_deg", "kp", "ice"))
    base = 0.6 * (18 - angle) + 3.0 * (kp - 0.3) - 4.0 * ice
    return (base - 0.6 * effects.get("steep", 0.0) * (ice == 0)
            - effects.get("gain", 0.0) * special.expit((kp - 1.0) / 0.05)
            - effects.get("slip", 0.0) * (ice == 1))


class AnalyticEmulators:
    """The interface of EffectEmulators, with exact probabilities."""

    def __init__(self):
        self.grids_ = {e: np.linspace(*prior, 9) for e, (_, prior) in EFFECTS.items()}
        self.nominal_values_ = {e: nominal for e, (nominal, _) in EFFECTS.items()}

    def nominal_p(self, X):
        return np.clip(special.expit(true_logit(X, {})), 1e-6, 1 - 1e-6)

    def p_matrix(self, X, effect, phis):
        return np.vstack([np.clip(special.expit(true_logit(X, {effect: phi})), 1e-6, 1 - 1e-6) for phi in phis])


def draw_measured(n: int, seed: int, shifts: dict | None = None) -> pd.DataFrame:
    X = sobol_design(n, seed=seed)[list(AXES)]
    p = special.expit(true_logit(X, shifts or {}))
    return X.assign(success=np.random.default_rng(seed).random(n) < p)
