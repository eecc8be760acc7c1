"""A named cause's trial times, checked by re-simulating it at the measured points.

The emulators model success, and the reason model the failures; the trial time is
logged and not emulated. Yet it separates causes that success and reasons cannot: on this
simulator a heavier wheel rotor succeeds where a lower torque limit does, but a lower
torque limit climbs slower (measured on 96 points: every success of a twin with a torque
limit of 50 N·m took 0.02–4.7 s longer than the nominal twin's at the same point, median
0.5 s; a wheel rotor of 0.40 kg·m² took as long as nominal, median difference 0.02 s).

So before a name is given, the simulator extended by it re-runs the measured points
where the robot succeeded (at most :data:`MAX_POINTS` of them, with fresh seeds) at
φ̂ and then evenly spaced φ of its interval, nearest φ̂ first, until one agrees (the rest could not
withdraw the name then, so they are not run), or until two disagree in opposite directions
(then some φ between agrees, by the rule below). Where the re-run succeeded too, the differences
of the two times are exchangeable about zero if the named simulator is the robot's -- two
independent draws of the same time at the same point -- so Wilcoxon's signed-rank test
is exact for them, with no model of the time and no scale (a robot that is slow
everywhere by one factor differs by ranks too). The name stands unless the times
disagree at every φ of the interval, *and* in one direction at all of them: where the
re-run is slower at one end and faster at the other, some φ between agrees (a right
name whose φ̂ is a little off is not withdrawn). Level :data:`ALPHA` at each φ.

What this check cannot do: give a name (it only withdraws one), or see a cause that
changes neither success nor time.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..runs.designs import points_design
from ..runs.sweep import run_sweep
from ..sim.effects import Twin
from ..space import AXES
from ..validation import check_positive_int, check_seed
from .evidence import ALPHA

__all__ = ["MAX_POINTS", "MIN_PAIRS", "extended_runner", "has_times", "time_check"]

#: Measured successes re-simulated at each φ, at most (the check's cost: up to one re-run of this many per φ tried).
MAX_POINTS = 40
#: Pairs of successes below which the check says nothing (the signed-rank test's reach).
MIN_PAIRS = 10


def extended_runner(effect: str, phi) -> Twin:
    """The simulator extended by ``effect`` at ``phi``: the default re-simulation of a named cause."""
    return Twin({effect: float(phi)})


def has_times(measured: pd.DataFrame) -> bool:
    """Whether the measured trials carry a usable ``time_s`` for their successes."""
    if "time_s" not in measured.columns:
        return False
    times = pd.to_numeric(measured.loc[measured["success"].astype(bool), "time_s"], errors="coerce")
    return bool(len(times) and times.notna().all() and (times > 0).all())


def time_check(measured: pd.DataFrame, effect: str, phis, *, runner=None, n_jobs: int = 2, seed: int = 0,
               max_points: int = MAX_POINTS) -> dict:
    """Whether the measured successes' times agree with the simulator extended by ``effect`` at some φ of ``phis``.

    Parameters
    ----------
    measured : the measured trials (with ``time_s``)
    effect : the catalogue effect named
    phis : the φ values to re-simulate at, in order (φ̂ first, then φ of its interval)
    runner : callable(effect, φ) -> a trial runner, optional
        Default :class:`~attainment_lite.sim.effects.Twin` ({effect: φ}); a test's stand-in otherwise.
    max_points, seed, n_jobs : successes re-run (drawn by ``seed``), and the sweep's workers

    Returns
    -------
    dict
        ``agrees`` (bool; True when the check cannot decide), ``decided`` (whether some φ
        had :data:`MIN_PAIRS` pairs: a check that could speak), ``p_values`` and
        ``median_shift_s`` per φ re-run (re-run minus measured, seconds; the φ after the
        first that agrees on :data:`MIN_PAIRS` pairs or more are not re-run; one with fewer
        pairs cannot decide, so the next is tried), ``n_pairs`` per φ,
        ``n_points`` re-run, and ``reason`` in words.
    """
    check_positive_int(max_points, "max_points")
    rng = np.random.default_rng(check_seed(seed))
    wins = measured[measured["success"].astype(bool)]
    if len(wins) > max_points:
        wins = wins.iloc[np.sort(rng.choice(len(wins), max_points, replace=False))]
    points = wins[list(AXES)].reset_index(drop=True)
    measured_t = pd.to_numeric(wins["time_s"]).to_numpy(float)
    make = runner if runner is not None else extended_runner
    p_values, shifts, n_pairs = {}, {}, {}
    for k, phi in enumerate(phis):
        design = points_design(points, seed=int(rng.integers(2**31 - 1)))
        rerun = run_sweep(design, runner=make(effect, phi), n_jobs=n_jobs, progress=False)
        both = rerun["success"].to_numpy(bool)
        d = rerun["time_s"].to_numpy(float)[both] - measured_t[both]
        key = f"{float(phi):.6g}"
        n_pairs[key] = int(both.sum())
        shifts[key] = float(np.median(d)) if len(d) else float("nan")
        if len(d) < MIN_PAIRS or not np.any(d != 0):
            p_values[key] = 1.0
        else:
            p_values[key] = float(stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)
        if p_values[key] >= ALPHA and len(d) >= MIN_PAIRS:
            break  # one φ that agrees, on enough pairs, decides: the rest cannot withdraw the name
        against = {np.sign(shifts[k]) for k, p in p_values.items() if p < ALPHA}
        if len(against) > 1 or 0 in against:
            break  # rejections both ways (or with no shift): some φ between agrees; the rest cannot withdraw the name
    rejected = all(p < ALPHA for p in p_values.values())
    signs = {np.sign(s) for s in shifts.values() if np.isfinite(s)}
    agrees = not (rejected and len(signs) == 1 and 0 not in signs)
    words = ", ".join(f"φ = {k}: {shifts[k]:+.2f} s (p = {p_values[k]:.2g}, {n_pairs[k]} pairs)" for k in p_values)
    if agrees:
        reason = f"the measured successes' times agree with {effect} at some φ of its interval ({words})"
    else:
        slower = next(iter(signs)) > 0
        reason = (f"the measured successes are {'faster' if slower else 'slower'} than {effect} makes them at every "
                  f"φ of its interval ({words}): the re-run {effect} is {'slower' if slower else 'faster'}")
    decided = any(v >= MIN_PAIRS for v in n_pairs.values())
    return {"agrees": bool(agrees), "decided": decided, "p_values": p_values, "median_shift_s": shifts,
            "n_pairs": n_pairs, "n_points": int(len(points)), "reason": reason}
