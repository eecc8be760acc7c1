"""How far to trust a verdict: false alarms on nominal trials at growing n, with and without the emulator's error.

A diagnosis is only as good as its behaviour on a robot that *is* the simulator. Here
nominal trials are cut into disjoint random sets of each size and diagnosed, once
with the evidence that counts the emulators' own error and once with p̂ taken as
exact (:class:`ExactView`, the diagnosis as it was before; the same emulators' point
predictions), so a chapter or a user can see the false-alarm rate at their own n. These
are the emulator-based legs' false alarms: the replay on the simulator
(:mod:`~attainment_lite.discrepancy.replay`), the diagnosis's third leg, is exact by its
construction and is not re-run here (a simulated trial a point).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..metrics import wilson_interval
from ..validation import check_positive_int, check_seed
from .explain import explain

__all__ = ["ExactView", "false_alarms", "interval_coverage"]


class ExactView:
    """The emulators with their error model hidden: p̂ taken as exact (per-trial likelihoods, a point null)."""

    def __init__(self, emulators):
        self._emulators = emulators

    def __getattr__(self, name):
        if name in ("bases", "effect_bases"):
            raise AttributeError(f"ExactView hides the emulators' error model ({name})")
        return getattr(self._emulators, name)


def false_alarms(trials: pd.DataFrame, emulators, sizes=(150, 300, 600), *, max_sets: int | None = None,
                 seed: int = 0, n_boot: int = 2000, exact_too: bool = True) -> pd.DataFrame:
    """Diagnose disjoint random sets of nominal ``trials`` at each size: the share called wrong.

    Returns a row per size and evidence (``"emulator error counted"``, and with
    ``exact_too`` ``"p̂ taken as exact"``): ``n``, ``sets``, ``alarms`` (verdicts other than
    ``no_discrepancy``), ``rate`` and its Wilson 95 % interval.
    """
    seed = check_seed(seed)
    order = np.random.default_rng(seed).permutation(len(trials))
    views = {"emulator error counted": emulators}
    if exact_too:
        views["p̂ taken as exact"] = ExactView(emulators)
    rows = []
    for n in sizes:
        n = check_positive_int(n, "each size")
        k = len(trials) // n if max_sets is None else min(max_sets, len(trials) // n)
        if k == 0:
            raise ValueError(f"{len(trials)} trials make no set of {n}")
        sets = [trials.iloc[order[i * n:(i + 1) * n]] for i in range(k)]
        for label, view in views.items():
            # the time check can only turn a name into "unexplained", an alarm either way: not run; the
            # replay is exact on its own (level α/3 by construction) and costs a trial a point: not run
            alarms = sum(explain(s, view, n_boot=n_boot, seed=seed, check_times=False, replay=False)["verdict"]
                         != "no_discrepancy" for s in sets)
            lo, hi = wilson_interval(np.array([alarms]), np.array([k]))
            rows.append({"n": n, "evidence": label, "sets": k, "alarms": int(alarms), "rate": alarms / k,
                         "rate_low": float(lo[0]), "rate_high": float(hi[0])})
    return pd.DataFrame(rows)


def interval_coverage(reports: list[dict], truths: list[tuple[str, float]]) -> dict:
    """How often the true φ lies in its effect's 90 % interval (every candidate's interval is in the report)."""
    covered = []
    for report, (effect, phi) in zip(reports, truths):
        own = next(c for c in report["candidates"] if c["effect"] == effect)
        covered.append(own["phi_low"] <= phi <= own["phi_high"])
    lo, hi = wilson_interval(np.array([sum(covered)]), np.array([len(covered)]))
    return {"covered": int(sum(covered)), "cases": len(covered), "rate": float(np.mean(covered)),
            "rate_low": float(lo[0]), "rate_high": float(hi[0])}
