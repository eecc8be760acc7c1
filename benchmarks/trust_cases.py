"""The measured sets on which ``bench_discrepancy`` judges how far to trust a diagnosis.

Written, with every target and off-catalogue cause and size, before the first run
(issue #24); simulated once and cached under ``_build/bench/cases/`` (a resumable store
each), so that a change of the diagnosis is re-judged on the same trials.

- **Fresh nominal runs**: a pool of :data:`POOL_N` trials of the nominal simulator at
  points drawn independently and uniformly over the design space (no Sobol design: a
  lab's log is not one), seeds shared with nothing else; cut into disjoint sets of 150
  (40 sets), 300 (40) and 600 (20 from one random split of the pool, 20 from a second
  split, so that sets of 600 from different splits share trials -- stated with the rate).
- **Catalogue cases**: hidden effects drawn from the detectable bands
  (:func:`attainment_lite.discrepancy.cases.draw_case`), 30 at n = 150 and 30 at n = 300.
- **Off the catalogue**: :data:`OFF_CATALOGUE`, seven causes the catalogue lacks, three
  cases each at n = 150 (the last two causes are this bench's own, fixed here before
  the first run).
- **A lab's design**: :data:`LAB_AXES` -- five ramp settings, three gain settings, with
  and without ice, two trials each (60 trials) -- for 10 hidden catalogue cases and 10
  nominal ones.
- **Any amount of data** (added 2026-12-24, with its targets, before its first run): fresh
  nominal sets of :data:`SIZE_FALSE_ALARM_SETS` (few trials, and many: cut from new random
  splits of the same pool), and hidden catalogue and off-catalogue cases at the sizes of
  :data:`SIZE_CASES`, on *random* points (a log, not a design), seeds of their own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from attainment_lite.discrepancy.cases import HiddenCase, draw_case
from attainment_lite.runs.designs import grid_design, random_design, sobol_design
from attainment_lite.runs.measured import validate_measured
from attainment_lite.runs.sweep import run_sweep
from attainment_lite.sim.effects import Twin
from attainment_lite.sim.trial import TrialConfig
from attainment_lite.sim.world import WorldConfig
from attainment_lite.space import AXES

CASES_DIR = Path(__file__).resolve().parents[1] / "_build" / "bench" / "cases"
TRUST_SEED = 20261218  # shared with nothing else
POOL_N = 12_000
FALSE_ALARM_SETS = {150: 40, 300: 40, 600: 40}
N_CATALOGUE = {150: 30, 300: 30}  # the n = 150 ones add to the first part's 30 for coverage
N_LAB = 10

#: Causes outside the catalogue, with their sizes (nominal in brackets).
OFF_CATALOGUE = {
    "less grippy ramp": {"world": {"ramp_friction": 0.45}},                          # 0.52
    "heavier wheel rotor": {"world": {"wheel_inertia_kgm2": 0.40}},                   # 0.16
    "friction varying per run": {"world": {"friction_spread": 0.40}},                 # 0.05
    "sloppier placement": {"world": {"start_lateral_sd_m": 0.15, "heading_sd_deg": 6.0}},  # 0.03 m, 1.5°
    "slower motor": {"world": {"max_wheel_speed_rad_s": 4.5}},                        # 6.0
    "longer ice patch": {"world": {"ice_length_m": 2.2}},                             # 1.4 (this bench's own)
    "gentler acceleration limit": {"world": {"max_acceleration_m_s2": 1.5}},         # 3.0 (this bench's own)
}
N_OFF_CATALOGUE_EACH = 3
#: The lab's design: ramp settings (°), gain settings (Kp; Ki = 1e-5, Kd = 0), ice off and on.
LAB_AXES = {"ice": 2, "angle_deg": [5.0, 10.0, 15.0, 20.0, 25.0], "kp": [0.3, 0.8, 1.5]}
LAB_FIXED = {"ki": 1e-5, "kd": 0.0}
LAB_REPEATS = 2
#: Fresh nominal sets per n for the "any amount of data" part (the pool holds 12 000 trials).
SIZE_FALSE_ALARM_SETS = {30: 40, 60: 40, 1000: 12, 2000: 6}
#: Hidden cases per n on random points: catalogue effects (detectable bands) and off-catalogue causes.
SIZE_CASES = {"catalogue": {40: 20, 1000: 10}, "off_catalogue": {600: 1}}


def as_measured(trials: pd.DataFrame) -> pd.DataFrame:
    table = trials[[*AXES, "success", "failure_reason", "time_s"]].copy()
    table["failure_reason"] = table["failure_reason"].astype(str)
    table.insert(0, "trial_id", [f"m{i:05d}" for i in range(len(table))])
    return validate_measured(table.reset_index(drop=True), min_trials=1)


def _run(name: str, design: pd.DataFrame, runner=None) -> pd.DataFrame:
    return run_sweep(design, CASES_DIR / name, runner=runner, progress=False)


def nominal_pool() -> pd.DataFrame:
    """:data:`POOL_N` fresh nominal trials at independent uniform points (cached)."""
    return as_measured(_run("nominal_pool", random_design(POOL_N, seed=TRUST_SEED)))


def false_alarm_sets(pool: pd.DataFrame) -> dict[int, list[pd.DataFrame]]:
    """Disjoint random sets of the pool per n (for 600: two random splits of 20 sets each)."""
    out = {}
    for n, k in FALSE_ALARM_SETS.items():
        sets = []
        splits = 1 if n * k <= len(pool) else -(-n * k // len(pool))
        per_split = k // splits
        for s in range(splits):
            order = np.random.default_rng([TRUST_SEED, n, s]).permutation(len(pool))
            sets += [pool.iloc[order[i * n:(i + 1) * n]].reset_index(drop=True) for i in range(per_split)]
        out[n] = sets
    return out


def size_false_alarm_sets(pool: pd.DataFrame) -> dict[int, list[pd.DataFrame]]:
    """Disjoint random sets of the pool for each n of :data:`SIZE_FALSE_ALARM_SETS` (one new split per n)."""
    out = {}
    for n, k in SIZE_FALSE_ALARM_SETS.items():
        if n * k > len(pool):
            raise ValueError(f"SIZE_FALSE_ALARM_SETS[{n}]: {k} disjoint sets need {n * k} trials, the pool has {len(pool)}")
        order = np.random.default_rng([TRUST_SEED, 99, n]).permutation(len(pool))
        out[n] = [pool.iloc[order[i * n:(i + 1) * n]].reset_index(drop=True) for i in range(k)]
    return out


def size_catalogue_cases() -> list[tuple[HiddenCase, pd.DataFrame]]:
    """Hidden catalogue effects at each n of :data:`SIZE_CASES` ``["catalogue"]``, each on its own random points."""
    out = []
    for n, k in SIZE_CASES["catalogue"].items():
        rng = np.random.default_rng([TRUST_SEED, 98, n])
        for i in range(k):
            case = draw_case(rng, n=n)
            design = random_design(n, seed=case.seed)
            out.append((case, as_measured(_run(f"size_catalogue_n{n}_{i:02d}", design, Twin(case.effects())))))
    return out


def size_off_catalogue_cases() -> list[tuple[str, int, pd.DataFrame]]:
    """Each cause of :data:`OFF_CATALOGUE` at each n of :data:`SIZE_CASES` ``["off_catalogue"]``, on random points."""
    out = []
    for n, k in SIZE_CASES["off_catalogue"].items():
        for c, (cause, change) in enumerate(OFF_CATALOGUE.items()):
            twin = _off_catalogue_twin(change)
            for i in range(k):
                seed = int(np.random.default_rng([TRUST_SEED, 97, n, c, i]).integers(2**31 - 1))
                out.append((cause, n, as_measured(_run(f"size_off_n{n}_{c}_{i}", random_design(n, seed=seed), twin))))
    return out


def catalogue_designs(n: int) -> list[tuple[HiddenCase, pd.DataFrame]]:
    """The hidden catalogue effects at ``n`` trials and each one's Sobol design, not yet simulated."""
    rng = np.random.default_rng([TRUST_SEED, n])
    out = []
    for _ in range(N_CATALOGUE[n]):
        case = draw_case(rng, n=n)
        out.append((case, _sobol(case)))
    return out


def catalogue_cases(n: int) -> list[tuple[HiddenCase, pd.DataFrame]]:
    """Hidden catalogue effects at ``n`` trials on a Sobol design each (as the bench always drew them)."""
    return [(case, as_measured(_run(f"catalogue_n{n}_{i:02d}", design, Twin(case.effects()))))
            for i, (case, design) in enumerate(catalogue_designs(n))]


def _sobol(case: HiddenCase) -> pd.DataFrame:
    return sobol_design(case.n, seed=case.seed)


def _off_catalogue_twin(change: dict) -> Twin:
    """The twin of one cause of :data:`OFF_CATALOGUE`: its world and trial settings changed."""
    return Twin(world=WorldConfig(**change.get("world", {})), config=TrialConfig(**change.get("trial", {})))


def off_catalogue_cases(n: int = 150) -> list[tuple[str, pd.DataFrame]]:
    """:data:`N_OFF_CATALOGUE_EACH` cases of each cause in :data:`OFF_CATALOGUE`, each on its own Sobol design."""
    out = []
    for c, (cause, change) in enumerate(OFF_CATALOGUE.items()):
        twin = _off_catalogue_twin(change)
        for i in range(N_OFF_CATALOGUE_EACH):
            case = HiddenCase(None, None, n, int(np.random.default_rng([TRUST_SEED, 7, c, i]).integers(2**31 - 1)))
            out.append((cause, as_measured(_run(f"off_{c}_{i}", _sobol(case), twin))))
    return out


def lab_cases() -> list[tuple[HiddenCase, pd.DataFrame]]:
    """:data:`N_LAB` hidden catalogue cases and :data:`N_LAB` nominal ones on the lab's clustered design."""
    rng = np.random.default_rng([TRUST_SEED, 60])
    out = []
    for i in range(2 * N_LAB):
        case = draw_case(rng, n=60, nominal=i >= N_LAB)
        design = grid_design(LAB_AXES, seed=case.seed, fixed=LAB_FIXED, n_repeats=LAB_REPEATS)
        out.append((case, as_measured(_run(f"lab_{i:02d}", design, Twin(case.effects())))))
    return out


def simulate_all() -> None:
    """Fill every cache (``python -m benchmarks.trust_cases``): about 30 000 trials."""
    nominal_pool()
    for n in N_CATALOGUE:
        catalogue_cases(n)
    off_catalogue_cases()
    lab_cases()
    size_catalogue_cases()
    size_off_catalogue_cases()


if __name__ == "__main__":
    simulate_all()
