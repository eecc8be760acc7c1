"""Power: how many measured trials does the diagnosis need to name an effect of a given size?

:func:`power_curve` repeats the whole diagnosis (:func:`~attainment_lite.discrepancy.explain.explain`)
on data sets generated with one effect at φ, for several φ and several numbers of
trials n, and reports how often the effect is named; :func:`trials_needed` reads
off the smallest n that reaches a level.

The outcomes are drawn from the *emulator* -- the GP model of the simulator with the
effect at φ, p̂(x | effect, φ) -- not from the physics twin. That is cheap (no
simulation: one replicate costs one diagnosis) and it is the power *if the emulator is
right*; where the emulator is wrong about the twin, the twin's naming rate differs.
The benchmark (``make bench``, ``benchmarks/bench_discrepancy.py``) measures naming
on twin-simulated data at n = 150, which is the check of this curve.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ..metrics import wilson_interval
from ..runs.designs import sobol_design
from ..space import AXES
from ..validation import check_positive_int, check_real, check_seed
from .emulator import profile_matrices
from .explain import explain, has_error_model

__all__ = ["MIN_TRIALS", "power_curve", "trials_needed"]

#: The fewest measured trials a replicate may have: below it the diagnosis has nothing to go on.
MIN_TRIALS = 10


def _check_phis(phis, effect: str, prior: tuple[float, float]) -> list[float]:
    if isinstance(phis, (str, bytes)) or np.ndim(phis) != 1 or len(phis) == 0:
        raise ValueError(f"phis must be a non-empty 1-D sequence of values of {effect}'s φ; got {phis!r}")
    lo, hi = prior
    out = [check_real(phi, "phis", low=lo, high=hi, hint=f"(the prior of {effect})") for phi in phis]
    if len(set(out)) != len(out):
        raise ValueError(f"phis must be distinct; got {list(phis)!r}")
    return out


def _check_ns(ns) -> list[int]:
    if isinstance(ns, (str, bytes)) or np.ndim(ns) != 1 or len(ns) == 0:
        raise ValueError(f"ns must be a non-empty 1-D sequence of trial counts; got {ns!r}")
    out = [check_positive_int(n, "ns", minimum=MIN_TRIALS, why="trials per measured data set") for n in ns]
    if len(set(out)) != len(out):
        raise ValueError(f"ns must be distinct; got {list(ns)!r}")
    return out


def power_curve(emulators, effect: str, phis, ns, *, n_rep: int = 20, seed: int = 0, n_boot: int = 500,
                progress: bool = False) -> pd.DataFrame:
    """How often the diagnosis names ``effect`` at each size φ and number of trials n.

    For each replicate r, a Sobol design of n points (:func:`~attainment_lite.runs.designs.sobol_design`)
    and outcomes y_i ~ Bernoulli(p̂(x_i | effect, φ)) drawn from the emulator (not the twin:
    see the module docstring), then :func:`~attainment_lite.discrepancy.explain.explain`.
    Replicate r's seed comes from ``numpy.random.SeedSequence(seed)`` and is the same for
    every φ and n (common random numbers: the same design, nested in n, and the same
    uniforms), so differences along the curve come from φ and n, not from the draw.

    Parameters
    ----------
    emulators : EffectEmulators
        Fitted emulators (:func:`~attainment_lite.discrepancy.emulator.load_emulators`).
    effect : str
        The catalogued effect hidden in the data; one of ``emulators.grids_``.
    phis : sequence of float
        Sizes of the effect, in the effect's own units, inside ``emulators.prior(effect)``.
    ns : sequence of int
        Numbers of measured trials per data set, each at least :data:`MIN_TRIALS`.
    n_rep : int
        Replicate data sets per (φ, n).
    seed : int
        Seed of everything: designs, outcomes and each diagnosis's bootstrap.
    n_boot : int
        Bootstrap replicates of each diagnosis's tests.
    progress : bool
        Show a tqdm bar over replicates (one diagnosis each).

    Returns
    -------
    pandas.DataFrame
        A row per (φ, n), in the order given: ``effect``, ``phi`` (effect's units),
        ``n_trials``, ``n_rep``, ``p_named`` (fraction of replicates ``explained`` as
        ``effect``) with ``p_named_low``/``p_named_high`` (Wilson 95 % interval),
        ``p_wrong`` (fraction ``explained`` as another effect) and ``p_detected``
        (fraction whose verdict is not ``no_discrepancy``). Fractions are in [0, 1].
    """
    if not isinstance(effect, str) or effect not in emulators.grids_:
        raise ValueError(f"effect must be one of {sorted(emulators.grids_)}; got {effect!r}")
    phis = _check_phis(phis, effect, emulators.prior(effect))
    ns = _check_ns(ns)
    n_rep = check_positive_int(n_rep, "n_rep")
    seed = check_seed(seed)
    n_boot = check_positive_int(n_boot, "n_boot")
    if not isinstance(progress, (bool, np.bool_)):
        raise ValueError(f"progress must be True or False; got {progress!r}")

    named = np.zeros((len(phis), len(ns)), dtype=int)
    wrong = np.zeros_like(named)
    detected = np.zeros_like(named)
    bar = None
    if progress:
        bar = tqdm(total=n_rep * len(ns) * len(phis), desc=f"power {effect}", unit="rep")
    try:
        for child in np.random.SeedSequence(seed).spawn(n_rep):
            design_ss, outcome_ss = child.spawn(2)
            rep_seed = int(design_ss.generate_state(1, dtype=np.uint32)[0])
            uniforms = np.random.default_rng(outcome_ss).random(max(ns))
            for j, n in enumerate(ns):
                X = sobol_design(n, seed=rep_seed)[list(AXES)]
                profiles = profile_matrices(X, emulators)  # independent of φ: once per design
                bases = emulators.bases(X) if has_error_model(emulators) else None
                P = emulators.p_matrix(X, effect, phis)
                for i in range(len(phis)):
                    measured = X.assign(success=uniforms[:n] < P[i])
                    # outcomes drawn from the emulators, not the simulator: no replay on the simulator
                    report = explain(measured, emulators, n_boot=n_boot, seed=rep_seed, profiles=profiles,
                                     bases=bases, replay=False)
                    is_explained = report["verdict"] == "explained"
                    named[i, j] += is_explained and report["effect"] == effect
                    wrong[i, j] += is_explained and report["effect"] != effect
                    detected[i, j] += report["verdict"] != "no_discrepancy"
                    if bar is not None:
                        bar.update()
    finally:
        if bar is not None:
            bar.close()

    low, high = wilson_interval(named.astype(float), np.full(named.shape, float(n_rep)))
    low, high = np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)  # rounding puts 0 at -3e-17
    rows = [{"effect": effect, "phi": phi, "n_trials": n, "n_rep": n_rep,
             "p_named": named[i, j] / n_rep, "p_named_low": float(low[i, j]), "p_named_high": float(high[i, j]),
             "p_wrong": wrong[i, j] / n_rep, "p_detected": detected[i, j] / n_rep}
            for i, phi in enumerate(phis) for j, n in enumerate(ns)]
    return pd.DataFrame(rows)


def trials_needed(curve: pd.DataFrame, level: float = 0.9) -> pd.DataFrame:
    """Per (effect, φ) of a :func:`power_curve` table, the fewest trials whose ``p_named`` ≥ ``level``.

    The smallest n of the curve's own grid, read off the point estimate: with few
    replicates it is noisy (see ``p_named_low``), and it is NaN when no n reaches the level.

    Returns
    -------
    pandas.DataFrame
        Columns ``effect``, ``phi`` and ``n_trials`` (float, NaN when none reaches ``level``),
        a row per (effect, φ) in the curve's order.
    """
    level = check_real(level, "level", low=0.0, high=1.0, low_open=True)
    if not isinstance(curve, pd.DataFrame):
        raise ValueError(f"curve must be a pandas DataFrame from power_curve; got {type(curve).__name__}")
    missing = [c for c in ("effect", "phi", "n_trials", "p_named") if c not in curve.columns]
    if missing:
        raise ValueError(f"curve lacks column(s) {missing}; expected a power_curve table")
    rows = []
    for (effect, phi), group in curve.groupby(["effect", "phi"], sort=False):
        reached = group.loc[group["p_named"] >= level, "n_trials"]
        rows.append({"effect": effect, "phi": phi, "n_trials": float(reached.min()) if len(reached) else np.nan})
    return pd.DataFrame(rows, columns=["effect", "phi", "n_trials"])
