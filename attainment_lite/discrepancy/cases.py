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

__all__ = ["DETECTABLE_BANDS", "HiddenCase", "draw_case", "simulate_case"]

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


def draw_case(rng: np.random.Generator, *, n: int = 150, nominal: bool = False) -> HiddenCase:
    """An effect and a size drawn uniformly from the detectable bands (or a nominal case)."""
    seed = int(rng.integers(0, 2**31 - 1))
    if nominal:
        return HiddenCase(None, None, n, seed)
    effect = str(rng.choice(list(DETECTABLE_BANDS)))
    bands = DETECTABLE_BANDS[effect]
    lo, hi = bands[int(rng.integers(len(bands)))]
    return HiddenCase(effect, float(rng.uniform(lo, hi)), n, seed)


def simulate_case(case: HiddenCase, *, n_jobs: int = 2) -> pd.DataFrame:
    """The case's measured trials: its twin on a Sobol design of ``n`` points seeded by the case."""
    table = measure_twin(case.effects(), case.n, case.seed, n_jobs=n_jobs, progress=False)
    return validate_measured(table, min_trials=1)
