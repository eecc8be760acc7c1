"""Hidden cases: an effect and its size drawn at random, and measured trials simulated from the twin.

The tests and the benchmark hide an effect in generated measured data and require the
diagnosis to find it. Sizes come from each effect's *detectable band*: from the value
closest to nominal that the diagnosis is asked to name at 150 measured trials, out to
the end of its prior. The bands are the requirement, not a measurement: the benchmark
(``make bench``, ``_build/bench/discrepancy.json``) reports how often each is named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..runs.measured import measure_twin, validate_measured
from ..sim.effects import nominal_value

__all__ = ["DETECTABLE_BANDS", "HiddenCase", "draw_case", "stronger_halves", "simulate_case"]

#: Per effect, the bands of φ a hidden case is drawn from (two bands for a signed effect).
DETECTABLE_BANDS = {
    "ice_friction": ((0.05, 0.10),),
    "torque_limit": ((20.0, 60.0),),
    "payload": ((20.0, 40.0),),
    "control_latency": ((0.06, 0.15),),
    "angle_bias": ((-4.0, -2.5), (2.5, 4.0)),
}


@dataclass(frozen=True)
class HiddenCase:
    """One hidden effect (None: the nominal simulator) at φ, to be measured ``n`` times from ``seed``."""

    effect: str | None
    phi: float | None
    n: int
    seed: int

    def effects(self) -> dict:
        return {} if self.effect is None else {self.effect: self.phi}


def stronger_halves(bands: dict = DETECTABLE_BANDS) -> dict:
    """Each band's half farther from the effect's nominal value: the sizes the diagnosis names almost always.

    Measured: with the emulators' error counted, a size near a band's weak end can go
    undetected even at 300 trials (an ice friction of 0.097, nominal 0.15); a test that
    must pass on every run draws from these halves, the benchmark from the whole bands.
    """
    out = {}
    for effect, own in bands.items():
        phi0 = nominal_value(effect)
        halves = []
        for lo, hi in own:
            mid = (lo + hi) / 2
            halves.append((lo, mid) if abs(lo - phi0) > abs(hi - phi0) else (mid, hi))
        out[effect] = tuple(halves)
    return out


def draw_case(rng: np.random.Generator, *, n: int = 150, nominal: bool = False,
              bands: dict = DETECTABLE_BANDS) -> HiddenCase:
    """An effect and a size drawn uniformly from the detectable bands (or ``bands``), or a nominal case."""
    seed = int(rng.integers(0, 2**31 - 1))
    if nominal:
        return HiddenCase(None, None, n, seed)
    effect = str(rng.choice(list(bands)))
    bands = bands[effect]
    lo, hi = bands[int(rng.integers(len(bands)))]
    return HiddenCase(effect, float(rng.uniform(lo, hi)), n, seed)


def simulate_case(case: HiddenCase, *, n_jobs: int = 2) -> pd.DataFrame:
    """The case's measured trials: its twin on a Sobol design of ``n`` points seeded by the case."""
    table = measure_twin(case.effects(), case.n, case.seed, n_jobs=n_jobs, progress=False)
    return validate_measured(table, min_trials=1)
