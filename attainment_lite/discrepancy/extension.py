"""Extend the simulator with a named effect (or a named pair): re-simulate a design in the twin's world and refit.

The extended simulator is the nominal one with the effect at φ̂
(:class:`attainment_lite.sim.effects.Twin`). Its performance model is fitted, like the
nominal one, to trials of the simulator on a design -- the first ``n_design`` points
of the emulators' Sobol design, with the same trial seeds. The nominal model beside it
is fitted to the nominal outcomes of the same points (read from the committed
``emulators`` data set, no simulation), so the two differ only by the effect, not by
the design's size or draw.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from ..regions.performance_model import PerformanceModel
from ..runs.datasets import DATASETS, load_dataset
from ..runs.designs import sobol_design
from ..runs.sweep import run_sweep
from ..sim.effects import Twin
from ..space import AXES
from ..validation import check_positive_int
from .emulator import NOMINAL

__all__ = ["Extension", "extension_design", "extend"]


@dataclass
class Extension:
    """A simulator extended by one effect (or two at once), and the nominal one on the same design.

    Attributes
    ----------
    effects : {effect: φ}, the effects switched on
    trials : the extended simulator's trials on the design (the trials schema)
    model : PerformanceModel fitted to ``trials``
    nominal_trials, nominal_model : the nominal simulator's trials on the same points, and its model
    """

    effects: dict
    trials: pd.DataFrame
    model: object
    nominal_trials: pd.DataFrame
    nominal_model: object

    @property
    def effect(self) -> str:
        """The effect's name; two effects joined by "+"."""
        return "+".join(self.effects)

    @property
    def phi(self):
        """φ of the one effect, or a tuple of the effects' φ in the order of :attr:`effect`."""
        values = tuple(self.effects.values())
        return values[0] if len(values) == 1 else values


def extension_design(n_design: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The first ``n_design`` points of the emulators' design (with their trial seeds) and their nominal trials."""
    spec = DATASETS["emulators"]
    n_max = spec.arguments["n"]
    check_positive_int(n_design, "n_design")
    if not 10 <= n_design <= n_max:
        raise ValueError(f"n_design must lie in [10, {n_max}] (the emulators' design has {n_max} points); "
                         f"got {n_design}")
    design = sobol_design(n_design, seed=spec.seed)
    runs = load_dataset("emulators")
    nominal = runs[runs["effect"] == NOMINAL].set_index("point_id")
    missing = ~design["trial_id"].isin(nominal.index)
    if missing.any():  # pragma: no cover - the data set is built from this design
        raise ValueError(f"the emulators data set lacks design point {design['trial_id'][missing].iloc[0]!r}; "
                         "regenerate it with `make data-emulators`")
    nominal_trials = nominal.loc[design["trial_id"]].reset_index()
    return design, nominal_trials


def extend(effect, phi: float | None = None, *, n_design: int = 256, seed: int = 0, n_jobs: int = 2,
           progress: bool = True, runner=None) -> Extension:
    """Re-simulate the design with ``effect`` at ``phi`` and fit the extended performance model.

    Parameters
    ----------
    effect, phi : the catalogue effect and its value (checked by :class:`~attainment_lite.sim.effects.Twin`),
        or ``effect`` a dict {effect: φ} of several at once and ``phi`` None
    n_design : int, default 256
        Points of the emulators' design re-simulated (≤ 512); about 0.3 s a trial on two cores.
    seed : int
        Seed of both performance models' fits.
    n_jobs, progress : the sweep's workers and progress bar
    runner : callable, optional
        The extended simulator; default ``Twin(effects)``. Given, it replaces the
        twin (a test's stand-in, or a world outside the catalogue).
    """
    if isinstance(effect, dict):
        if phi is not None:
            raise ValueError(f"phi must be None when effect is a dict {{effect: φ}}; got phi = {phi!r}")
        effects = {str(k): float(v) for k, v in effect.items()}
    else:
        if phi is None:
            raise ValueError(f"phi is needed for effect {effect!r}")
        effects = {str(effect): float(phi)}
    runner = Twin(effects) if runner is None else runner
    design, nominal_trials = extension_design(n_design)
    trials = run_sweep(design, runner=runner, n_jobs=n_jobs, progress=progress)
    fit = lambda t: PerformanceModel(seed=seed).fit(t[list(AXES)], t["success"])  # noqa: E731
    return Extension(effects=effects, trials=trials, model=fit(trials),
                     nominal_trials=nominal_trials, nominal_model=fit(nominal_trials))
