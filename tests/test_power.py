"""Power curves of the diagnosis, on analytic emulators whose truth is known.

The stand-in emulators are those of ``test_discrepancy_logic.py`` (a logistic curve in
x, each effect shifting it in its own part of X), vectorised over φ so that a power
curve of a few hundred diagnoses runs in seconds, and with the ``prior`` the power
curve checks φ against.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import special

from attainment_lite.discrepancy import power_curve, trials_needed

# effect -> (nominal φ, prior); each acts in its own part of X (its signature)
EFFECTS = {
    "steep": (0.0, (-4.0, 4.0)),   # shifts the angle edge, without ice only
    "gain": (0.0, (-2.0, 2.0)),    # moves success at high gains only (Kp > 1)
    "slip": (0.0, (-3.0, 3.0)),    # moves success on ice only
}


class AnalyticEmulators:
    """The interface of EffectEmulators that the diagnosis and the power curve use, with exact p."""

    def __init__(self):
        self.grids_ = {e: np.linspace(*prior, 9) for e, (_, prior) in EFFECTS.items()}
        self.nominal_values_ = {e: nominal for e, (nominal, _) in EFFECTS.items()}

    def prior(self, effect):
        return EFFECTS[effect][1]

    def nominal_p(self, X):
        return self.p_matrix(X, "steep", [0.0])[0]

    def p_matrix(self, X, effect, phis):
        angle, kp, ice = (X[c].to_numpy(float) for c in ("angle_deg", "kp", "ice"))
        base = 0.6 * (18 - angle) + 3.0 * (kp - 0.3) - 4.0 * ice
        signature = {"steep": 0.6 * (ice == 0), "gain": special.expit((kp - 1.0) / 0.05),
                     "slip": 1.0 * (ice == 1)}[effect]
        logit = base - np.asarray(phis, dtype=float)[:, None] * signature
        return np.clip(special.expit(logit), 1e-6, 1 - 1e-6)


@pytest.fixture(scope="module")
def emulators():
    return AnalyticEmulators()


@pytest.fixture(scope="module")
def slip_curve(emulators):
    return power_curve(emulators, "slip", [1.0, 3.0], [20, 60, 200], n_rep=10, seed=0, n_boot=200)


def test_a_strong_effect_is_named_at_large_n_and_the_curve_rises_with_n_and_phi(slip_curve):
    curve = slip_curve.set_index(["phi", "n_trials"])
    assert list(slip_curve.columns) == ["effect", "phi", "n_trials", "n_rep", "p_named", "p_named_low",
                                        "p_named_high", "p_wrong", "p_detected"]
    assert curve.loc[(3.0, 200), "p_named"] >= 0.8
    assert curve.loc[(3.0, 200), "p_named"] >= curve.loc[(3.0, 20), "p_named"] + 0.5  # rises with n
    for n in (20, 60, 200):
        assert curve.loc[(3.0, n), "p_named"] >= curve.loc[(1.0, n), "p_named"]  # rises with φ
    assert (slip_curve["p_wrong"] <= 0.1).all()
    # a name is a detection; the interval holds its estimate
    assert (slip_curve["p_named"] + slip_curve["p_wrong"] <= slip_curve["p_detected"]).all()
    assert ((0 <= slip_curve["p_named_low"]) & (slip_curve["p_named_low"] <= slip_curve["p_named"])
            & (slip_curve["p_named"] <= slip_curve["p_named_high"]) & (slip_curve["p_named_high"] <= 1)).all()


def test_at_the_nominal_value_nothing_is_named_and_alarms_are_rare(emulators):
    curve = power_curve(emulators, "gain", [0.0], [100], n_rep=20, seed=1, n_boot=200)
    assert curve["p_named"].iloc[0] <= 0.05 and curve["p_wrong"].iloc[0] <= 0.05
    assert curve["p_detected"].iloc[0] <= 0.2  # α = 0.05: 5 alarms in 20 has probability 0.003


def test_the_curve_is_deterministic_in_its_seed(emulators):
    run = lambda seed: power_curve(emulators, "steep", [4.0], [60], n_rep=4, seed=seed, n_boot=100)  # noqa: E731
    pd.testing.assert_frame_equal(run(3), run(3))


@pytest.mark.parametrize("kwargs, name", [
    ({"effect": "friction"}, "effect"),
    ({"phis": [5.0]}, "phis"),        # outside the prior [-4, 4]
    ({"phis": 1.0}, "phis"),          # a scalar, not a sequence
    ({"phis": []}, "phis"),
    ({"ns": [9]}, "ns"),              # fewer than 10 trials
    ({"ns": [20.0]}, "ns"),           # a float count is not coerced
    ({"n_rep": 0}, "n_rep"),
    ({"seed": -1}, "seed"),
    ({"n_boot": 0}, "n_boot"),
])
def test_bad_inputs_raise_naming_the_argument(emulators, kwargs, name):
    args = {"effect": "steep", "phis": [1.0], "ns": [20], **kwargs}
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        power_curve(emulators, args.pop("effect"), args.pop("phis"), args.pop("ns"), **args)


def test_trials_needed_is_the_smallest_n_reaching_the_level():
    curve = pd.DataFrame({
        "effect": ["slip"] * 6 + ["steep"] * 3,
        "phi": [1.0] * 3 + [3.0] * 3 + [4.0] * 3,
        "n_trials": [50, 100, 200] * 3,
        "p_named": [0.2, 0.5, 0.85, 0.6, 0.95, 0.9, 0.1, 0.2, 0.3],
    })
    needed = trials_needed(curve, level=0.9)
    assert list(needed.columns) == ["effect", "phi", "n_trials"]
    assert needed.loc[(needed.effect == "slip") & (needed.phi == 3.0), "n_trials"].item() == 100
    assert np.isnan(needed.loc[(needed.effect == "slip") & (needed.phi == 1.0), "n_trials"].item())
    assert np.isnan(needed.loc[needed.effect == "steep", "n_trials"].item())
    assert trials_needed(curve, level=0.8).loc[0, "n_trials"] == 200
    with pytest.raises(ValueError, match="level"):
        trials_needed(curve, level=0.0)
