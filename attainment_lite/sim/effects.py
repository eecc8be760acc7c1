"""Catalogue of physical effects the nominal simulator lacks, and the twin that has them.

Each effect is a *nested* extension of the nominal world: one parameter φ whose
nominal value gives back the nominal simulator exactly (same seed, same result).
The measured-data chapter fits φ for each candidate on measured trials and names
the effect that explains them; the stand-in for the physical robot is a
:class:`Twin`, the same world with some effects switched on.

The effects are chosen so that their *signatures* — where in feature-parameter
space x = (ice, angle, Kp, Ki, Kd) they change outcomes — differ:

====================  =================  ==============================================
effect                parameter          signature (region where outcomes change)
====================  =================  ==============================================
``ice_friction``      friction of ice    ice trials only; no-ice trials are unchanged
``torque_limit``      N m per wheel      all gains rescaled: losses below Kp ≈ 1,
                                         gains above Kp ≈ 1.4
``payload``           kg, rear and high  no ice from 5° up (on ice: both ways, no net)
``control_latency``   s                  Kp above ≈ 0.3, both surfaces
``angle_bias``        degrees            angle edges shift: no ice from 5°, ice < 15°
====================  =================  ==============================================

The regions were reasoned from the physics and confirmed on the committed
``effects`` data set (one Sobol design, each effect at a strong value, same seeds);
``tests/test_phenomena.py`` checks them with McNemar's exact test.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

import numpy as np

from .trial import TrialConfig, TrialResult, run_trial
from .world import WorldConfig, check_angle_deg

__all__ = ["Effect", "EFFECTS", "Twin", "effect_names", "nominal_value", "in_box"]

#: Where a rear, raised payload sits in the chassis frame (x forward, y left, z up), m:
#: a box of batteries or a manipulator bolted on the Husky's rear top plate.
PAYLOAD_OFFSET_M = (-0.20, 0.0, 0.25)


def in_box(trials, box: dict):
    """Boolean mask of the rows inside one box: axis → value or ``(low, high)``."""
    mask = np.ones(len(trials), bool)
    for axis, bound in box.items():
        values = trials[axis].to_numpy(float)
        if isinstance(bound, tuple):
            mask &= (values >= bound[0]) & (values <= bound[1])
        else:
            mask &= values == bound
    return mask


@dataclass(frozen=True)
class Effect:
    """One physical effect: a named parameter with its nominal value and prior.

    Attributes
    ----------
    name : str
        Catalogue key.
    parameter : str
        What φ is, with its unit.
    prior : (float, float)
        Range of plausible values for fitting (the prior's support).
    valid : (float, float)
        Physically admissible range; values outside are refused.
    signature : str
        Where in x the effect changes outcomes, in words.
    region : tuple of dict
        The same as a union of boxes in x, each box mapping an axis to a value or
        ``(low, high)``. Away from its nominal value the effect changes outcomes
        inside the region and, within noise, nowhere outside it (checked by a
        paired test on the committed ``effects`` data).
    """

    name: str
    parameter: str
    prior: tuple[float, float]
    valid: tuple[float, float]
    signature: str
    region: tuple = ()

    def in_region(self, trials):
        """Boolean mask of the rows of a trials table inside the signature's region."""
        return np.logical_or.reduce([in_box(trials, box) for box in self.region] or [np.zeros(len(trials), bool)])

    def nominal(self, world: WorldConfig, config: TrialConfig) -> float:
        """φ of the nominal simulator for this world and trial configuration."""
        return {
            "ice_friction": world.ice_friction,
            "torque_limit": world.torque_limit_nm,
            "payload": world.payload_kg,
            "control_latency": config.control_latency_s,
            "angle_bias": 0.0,
        }[self.name]

    def check(self, value: float) -> float:
        """Validate φ against the physically admissible range."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"effect {self.name!r} needs a number for {self.parameter}; got {value!r}") from None
        lo, hi = self.valid
        if not math.isfinite(v) or not lo <= v <= hi:
            raise ValueError(f"effect {self.name!r}: {self.parameter} must lie in [{lo}, {hi}]; got {value!r}")
        return v


EFFECTS: dict[str, Effect] = {
    e.name: e
    for e in (
        Effect("ice_friction", "ice friction coefficient", (0.05, 0.40), (0.01, 1.0),
               "ice trials only: slipperier ice loses trials on the patch; no-ice trials are untouched",
               ({"ice": 1},)),
        Effect("torque_limit", "motor torque limit per wheel, N m", (20.0, 90.0), (1.0, 500.0),
               "acts like rescaling every gain (the command is a fraction of the limit): a lower limit "
               "loses trials below Kp ≈ 1 and rescues high-gain trials above Kp ≈ 1.4; Kp 1–1.4 is unchanged",
               ({"kp": (0.0, 1.0)}, {"kp": (1.4, 2.0)})),
        Effect("payload", "payload mass, kg (rear, raised)", (0.0, 40.0), (0.0, 150.0),
               "more weight to lift: without ice, losses from 5° up at every gain; on ice the extra load "
               "also adds grip on the patch, so changes there go both ways and no net change shows",
               ({"ice": 0, "angle_deg": (5.0, 30.0)},)),
        Effect("control_latency", "control latency, s", (0.0, 0.15), (0.0, 0.5),
               "gains above Kp ≈ 0.3: the delayed speed loop rings and loses grip, on both surfaces; "
               "low gains are too slow to notice the delay",
               ({"kp": (0.3, 2.0)},)),
        Effect("angle_bias", "true minus reported ramp angle, degrees", (-4.0, 4.0), (-10.0, 10.0),
               "every angle edge shifts by the bias: without ice the steepness limit (from 5° up), on ice "
               "the patch's limit (below 15°); where all trials already fail or succeed nothing changes",
               ({"ice": 0, "angle_deg": (5.0, 30.0)}, {"ice": 1, "angle_deg": (0.0, 15.0)})),
    )
}


def effect_names() -> list[str]:
    """Names of the catalogue's effects, in catalogue order."""
    return list(EFFECTS)


@dataclass(frozen=True)
class Twin:
    """The nominal world with some catalogue effects switched on.

    Calling a twin runs a trial with the same signature as
    :func:`attainment_lite.sim.trial.run_trial`, so it can be a sweep's runner. A twin
    with no effects, or with every effect at its nominal value, gives exactly the
    nominal simulator's results.

    Parameters
    ----------
    effects : dict of str to float
        Effect name → φ, e.g. ``{"payload": 25.0}``.
    world, config : WorldConfig, TrialConfig, optional
        The nominal world and trial configuration the effects extend.
    """

    effects: dict = field(default_factory=dict)
    world: WorldConfig | None = None
    config: TrialConfig | None = None

    def __post_init__(self):
        if not isinstance(self.effects, dict):
            raise ValueError(f"effects must be a dict of effect name to value; got {type(self.effects).__name__}")
        checked = {}
        for name, value in self.effects.items():
            if name not in EFFECTS:
                raise ValueError(f"unknown effect {name!r}; the catalogue has {', '.join(EFFECTS)}")
            checked[name] = EFFECTS[name].check(value)
        object.__setattr__(self, "effects", checked)

    def resolved(self, angle_deg: float) -> tuple[WorldConfig, TrialConfig, float]:
        """World, trial configuration and true ramp angle with the effects applied."""
        world = WorldConfig() if self.world is None else self.world
        config = TrialConfig() if self.config is None else self.config
        fx = self.effects
        if "ice_friction" in fx:
            world = replace(world, ice_friction=fx["ice_friction"])
        if "torque_limit" in fx:
            world = replace(world, torque_limit_nm=fx["torque_limit"])
        if "payload" in fx and fx["payload"] != world.payload_kg:
            world = replace(world, payload_kg=fx["payload"], payload_offset_m=PAYLOAD_OFFSET_M)
        if "control_latency" in fx:
            config = replace(config, control_latency_s=fx["control_latency"])
        true_angle = float(angle_deg) + fx.get("angle_bias", 0.0)
        return world, config, true_angle

    def __call__(self, ice, angle_deg, kp, ki, kd, seed, *, record: bool = False) -> TrialResult:
        """Run one trial in the twin's world at the reported features."""
        check_angle_deg(angle_deg)  # the reported feature lies in the design space
        world, config, true_angle = self.resolved(angle_deg)
        # A biased sensor can hide a ramp slightly outside [0, 30]; the physical world allows it.
        true_angle = min(max(true_angle, 0.0), 40.0)
        return run_trial(ice, true_angle, kp, ki, kd, seed, world=world, config=config, record=record,
                         max_angle_deg=40.0)

    def describe(self) -> str:
        """The effects switched on, as text."""
        if not self.effects:
            return "nominal (no effects)"
        return ", ".join(f"{name} = {value:g}" for name, value in self.effects.items())


def nominal_value(effect: str) -> float:
    """φ of the nominal simulator for ``effect`` (the default world and trial configuration)."""
    if effect not in EFFECTS:
        raise ValueError(f"effect must be one of the catalogue's {effect_names()}; got {effect!r}")
    world, config, _ = Twin().resolved(0.0)
    return float(EFFECTS[effect].nominal(world, config))
