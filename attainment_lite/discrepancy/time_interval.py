"""A named cause's φ read from its successes' times, robust to a robot that is uniformly faster or slower.

Success and reasons leave a torque limit's 90 % interval about 8 N·m wide (the benchmark's
median, 0.115 of the prior's range), while the time a success takes moves with it by a few
per cent over that range, and on this simulator a success's time at a point is nearly fixed
(seed to seed, mostly within half a per cent). Read raw, the times would pin φ to a fraction of that interval -- *if* the
simulator's time were right to a fraction of a per cent, which no robot's is: a set
inverted from the raw time differences (:mod:`~attainment_lite.discrepancy.times`' test at
every φ) moves to a wrong φ when the robot is 3 % slower everywhere (measured on the
committed ``effects`` run, a torque limit of 25 N·m: the raw set went to 22.1–23.3 N·m, the one
read up to a speed factor stayed at 24.66–25.05).

So the times enter through a constrained discrepancy (as Brynjarsdóttir & O'Hagan 2014
advise, a discrepancy that cannot mimic the parameter): the robot's log time at a measured
success x_i is the simulator's at (x_i, φ) plus one unknown constant b -- a speed factor
e^b, shared by every trial -- plus noise. A uniform offset cannot tell φ, so φ is read only
from *how the differences vary across points*: where φ is wrong, the difference
d_i(φ) = log t_robot,i − log t_sim,i(φ) grows with how much point i's time moves with φ
(its sensitivity s_i), and at the true φ it does not, whatever b is. The test at each φ is
a sign-flip test of the slope of d_i(φ) − median on the centred ranks of s_i; the set of φ
it does not reject at 1 − ``level`` is the interval. With the true φ each d_i − b is the
difference of two independent draws of one law at its point (the robot's and a fresh
re-run's), so it is symmetric about zero at a scale of its own, and flipping signs keeps its
law: the test is exact but for b's estimate. (Spearman's rank correlation, the first form,
assumes one scale for every point; points near a slip scatter far more than the rest, and
its set missed the truth more often than one time in ten.) The interval is a confidence
set, not a posterior.

How it is computed: the measured successes (at most :data:`MAX_POINTS`) are re-simulated
at :data:`GRID` values of φ over the range searched, with *common seeds* (each point's
seed the same at every φ, so its time is a smooth curve in φ); log time is interpolated
between the grid values by a monotone cubic (PCHIP: from the committed torque run's curvature,
a straight line between grid values 4 N·m apart errs by about 0.002 in log time, about what a
tenth of a N·m moves it, and most where a point's time moves most, which is the covariate), and the test is read on :data:`FINE` values of the range. The sensitivities are
read from a second re-run of the range's two ends with *other* seeds: taken from the same
curves, a seed's slip at one end would move both a point's sensitivity and its difference at
nearby φ, and the two would correlate with no φ wrong. A point that fails at some φ is left
out (its curve is incomplete). Where the points'
sensitivities barely differ from one another (:data:`MIN_SPREAD`), the times cannot
speak and no interval is given -- the case for a control latency, whose successes take as
long at any latency on this simulator.

What it does not do: name a cause, withdraw one, or change the reported interval. It is
read beside it, for a name already given (``attainment-lite diagnose --times-interval``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy import stats
from scipy.interpolate import PchipInterpolator

from ..runs.designs import points_design
from ..runs.sweep import run_sweep
from ..sim.effects import EFFECTS
from ..space import AXES
from ..validation import check_positive_int, check_probability, check_real, check_seed
from ..sim.trial import TrialConfig
from .replay import time_resolution
from .times import extended_runner, has_times

__all__ = ["FINE", "GRID", "MAX_POINTS", "MIN_POINTS", "MIN_SPREAD", "REFINE", "TIE_STEPS", "WIDEN", "TimeCurves", "interval_from_curves",
           "raw_interval_from_curves", "search_range", "time_curves", "times_interval"]

#: Measured successes re-simulated (at each of the GRID values of φ).
MAX_POINTS = 40
#: Values of φ re-simulated over the range searched (its ends included), then REFINE more around the set they give,
#: and the range's two ends again with other seeds: (GRID + REFINE + 2) × MAX_POINTS trials at most.
GRID = 5
#: Values of φ re-simulated around the first reading's set (the set widened by its width each side): PCHIP between
#: coarse values 10 kg apart moved a payload's set by 0.2-0.4 kg against values 5 kg apart, and on the benchmark's
#: first 23 cases the single-stage set held the truth in 18 (three payloads missed).
REFINE = 3
#: Values of φ the test is read on, between the grid values by interpolation (each end of the set is then read
#: between two of them, where the test's p crosses its level).
FINE = 1601
#: Complete curves (points that succeeded at every grid φ) below which the times say nothing.
MIN_POINTS = 10
#: Spread (10th to 90th percentile) of the points' sensitivities -- log time, end to end of the range -- below
#: which the times say nothing (a tenth of the points may carry it: an ice friction moves only the ice trials' times).
MIN_SPREAD = 0.01
#: How far beyond a name's checks' range the times search, as a share of its width on each side: a calibrated
#: interval misses the truth one time in ten by design, and the times must be able to find it there.
WIDEN = 0.5


def search_range(effect: str, low: float, high: float) -> tuple[float, float]:
    """The φ the times search for a name whose checks search [``low``, ``high``]: widened by :data:`WIDEN`, kept valid."""
    valid_low, valid_high = EFFECTS[effect].valid
    width = float(high - low)
    if width <= 0:  # a range of one value: a twentieth of the prior each side
        prior_low, prior_high = EFFECTS[effect].prior
        width = (prior_high - prior_low) / 20 / WIDEN
    return max(valid_low, float(low) - WIDEN * width), min(valid_high, float(high) + WIDEN * width)


@dataclass(frozen=True)
class TimeCurves:
    """The measured successes' log times, and the simulator's at each grid φ with common seeds (NaN: it failed)."""

    effect: str
    phis: np.ndarray       # the grid of φ re-simulated, ascending
    simulated: np.ndarray  # points × φ, log seconds
    robot: np.ndarray      # the measured log times of the same points, log seconds
    ends: np.ndarray       # points × 2: log seconds at the grid's two ends, re-run with other seeds
    points: pd.DataFrame   # the measured successes re-run, in the rows' order (the axes of the space)
    step_s: float = 1.0 / 48  # the coarser of the simulator's clock step and the log's (seconds)


def time_curves(measured: pd.DataFrame, effect: str, low: float, high: float, *, runner=None, n_jobs: int = 2,
                seed: int = 0, max_points: int = MAX_POINTS, grid: int = GRID, refine: int = REFINE,
                clock_step_s: float | None = None) -> TimeCurves:
    """Re-simulate the measured successes (at most ``max_points``) at ``grid`` φ of [``low``, ``high``], one seed per
    point, then at ``refine`` more around the set those give (none: ``refine=0``), and the ends again with other seeds.

    ``clock_step_s``: the step the re-runs write their times in (default the simulator's control period; 0 for a
    stand-in that writes them exactly); the log's own decimal step, if coarser, is used instead.
    """
    low, high = check_real(low, "low"), check_real(high, "high")
    if not low < high:
        raise ValueError(f"low and high: expected low < high, got {low!r} and {high!r}")
    check_positive_int(max_points, "max_points")
    check_positive_int(grid, "grid", minimum=3, why="two ends and one between")
    check_positive_int(refine, "refine", minimum=0)
    if not has_times(measured):
        raise ValueError("measured: expected a positive time_s for every success")
    rng = np.random.default_rng(check_seed(seed))
    wins = measured[measured["success"].astype(bool)]
    if len(wins) > max_points:
        wins = wins.iloc[np.sort(rng.choice(len(wins), max_points, replace=False))]
    phis = np.linspace(float(low), float(high), grid)
    points = wins[list(AXES)].reset_index(drop=True)
    make = runner if runner is not None else extended_runner

    def log_times(design, values) -> np.ndarray:
        out = np.full((len(points), len(values)), np.nan)
        for j, phi in enumerate(values):  # the same design, so the same trial seeds, at every φ
            rerun = run_sweep(design, runner=make(effect, float(phi)), n_jobs=n_jobs, progress=False)
            ok = rerun["success"].to_numpy(bool)
            out[ok, j] = np.log(rerun["time_s"].to_numpy(float)[ok])
        return out

    design = points_design(points, seed=int(rng.integers(2**31 - 1)))
    simulated = log_times(design, phis)
    ends = log_times(points_design(points, seed=int(rng.integers(2**31 - 1))), phis[[0, -1]])
    robot_s = pd.to_numeric(wins["time_s"]).to_numpy(float)
    clock = 1.0 / TrialConfig().control_hz if clock_step_s is None else check_real(clock_step_s, "clock_step_s", low=0.0)
    step = max(clock, time_resolution(robot_s) or 0.0)
    curves = TimeCurves(effect, phis, simulated, np.log(robot_s), ends, points, step)
    window = _refine_window(curves) if refine else None
    if window is None:
        return curves
    extra = np.linspace(*window, refine + 2)[1:-1]  # inside the window: its ends are near values already run
    extra = extra[~np.isclose(extra[:, None], phis[None, :]).any(axis=1)]
    order = np.argsort(np.concatenate([phis, extra]))
    both = np.concatenate([simulated, log_times(design, extra)], axis=1)  # the same design: the same seeds
    return replace(curves, phis=np.concatenate([phis, extra])[order], simulated=both[:, order])


def _refine_window(curves: TimeCurves) -> tuple[float, float] | None:
    """Where a second stage of φ goes: the first reading's 90 % set widened by its width each side (or by a
    twentieth of the range around the φ the test rejects least, where no φ is kept); None where the times cannot speak."""
    read = _read(curves, 0.9)
    if not read["result"]["spoke"]:
        return None
    low, high = float(curves.phis[0]), float(curves.phis[-1])
    floor = (high - low) / 20
    if read["result"]["interval"] is not None:
        a, b = read["result"]["interval"]
    else:
        a = b = float(read["fine"][int(np.argmax(read["p"]))])
    width = max(b - a, floor)
    return max(low, a - width), min(high, b + width)


def _between(phis: np.ndarray, simulated: np.ndarray, fine: np.ndarray) -> np.ndarray:
    """Each point's log time at the ``fine`` φ (points × fine), by a monotone cubic through its grid values."""
    return PchipInterpolator(phis, simulated, axis=1)(fine)


def _set_ends(fine: np.ndarray, p: np.ndarray, keep: np.ndarray, alpha: float) -> tuple[float, float]:
    """The outermost φ not rejected, each end moved to where p crosses ``alpha`` towards its rejected neighbour.

    Read at the fine points alone, the set would be narrower than the test's by up to a step at
    each end (a bench case's truth, 24.22 N·m, lay 0.01 beyond such an end, 24.21).
    """
    first, last = int(np.flatnonzero(keep)[0]), int(np.flatnonzero(keep)[-1])

    def crossing(inside: int, outside: int) -> float:
        share = (p[inside] - alpha) / (p[inside] - p[outside])  # p falls from p[inside] >= alpha to p[outside] < alpha
        return float(fine[inside] + share * (fine[outside] - fine[inside]))

    low = crossing(first, first - 1) if first > 0 else float(fine[0])
    high = crossing(last, last + 1) if last < len(fine) - 1 else float(fine[-1])
    return low, high


#: Sign flips of the sign-flip test (its p is read to about ±0.01 at 0.1).
FLIPS = 1999
#: Clock steps within which a robot's time and the re-run's are a tie. The simulator writes a trial's time in
#: steps of its control period (1/48 s); the robot's is rounded up to a step, the re-run's read between values
#: that each were, so up to two steps of a difference are the clocks'. Without this, on the benchmark a
#: torque limit of 24.22 N·m was left out of every set read (23.88-24.19, 0.0015-0.002 in log time at the points
#: that decided it: a step on a 10 s trial), whatever the test.
TIE_STEPS = 2.0


def _spearman(d: np.ndarray, sensitivity: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Spearman's ρ of each column of ``d`` (points × φ) with the sensitivities, and its p: exact for exchangeable d."""
    rho, p = np.empty(d.shape[1]), np.empty(d.shape[1])
    for j in range(d.shape[1]):
        rho[j], p[j] = stats.spearmanr(d[:, j], sensitivity)
    return np.where(np.isfinite(rho), rho, 0.0), np.where(np.isfinite(p), p, 1.0)  # all tied: nothing against φ


def _ties_zeroed(residual: np.ndarray, tolerance: np.ndarray) -> np.ndarray:
    """Residuals within a point's ``tolerance`` (log seconds) set to zero: differences the clocks cannot tell."""
    return np.where(np.abs(residual) < tolerance[:, None], 0.0, residual)


def _sign_flip(d: np.ndarray, sensitivity: np.ndarray, seed: int,
               tolerance: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The slope of each column of ``d`` (points × φ) on the sensitivities' centred ranks, and its sign-flip p.

    Under the true φ each d_i minus the shared offset is the difference of two draws of one
    law at its point -- symmetric about zero, at a scale of its own (a point near a slip
    scatters, one far from any is nearly exact) -- so flipping the signs of the residuals keeps
    their law, whatever each point's scale: the test is exact but for the offset's estimate (the
    median), where ranks (Spearman) assume one scale for all and reject the truth too often.
    """
    centred = stats.rankdata(sensitivity) - (len(sensitivity) + 1) / 2
    residual = d - np.median(d, axis=0)
    if tolerance is not None:
        residual = _ties_zeroed(residual, tolerance)
    observed = centred @ residual
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(FLIPS, len(centred)))
    flipped = (signs * centred) @ residual
    p = (1 + (np.abs(flipped) >= np.abs(observed) - 1e-12).sum(axis=0)) / (FLIPS + 1)
    scale = np.sqrt((centred ** 2) @ residual ** 2)
    return np.divide(observed, scale, out=np.zeros_like(observed), where=scale > 0), p


def _read(curves: TimeCurves, level: float, test: str = "sign_flip", seed: int = 0) -> dict:
    """The test along the curves' range: the result's fields, and the fine φ with their p (None where it could not run)."""
    effect, phis = curves.effect, curves.phis
    low, high = float(phis[0]), float(phis[-1])
    complete = np.isfinite(curves.simulated).all(axis=1) & np.isfinite(curves.ends).all(axis=1)
    simulated, robot, ends = curves.simulated[complete], curves.robot[complete], curves.ends[complete]
    result = {"interval": None, "phi": None, "speed_factor": None, "open_low": False, "open_high": False,
              "spoke": False, "grid": [float(v) for v in phis], "n_points": int(complete.sum()),
              "spread": None, "level": float(level)}
    out = {"result": result, "fine": None, "p": None}
    if len(robot) < MIN_POINTS:
        result["reason"] = (f"only {len(robot)} measured successes succeeded again at every φ re-run "
                            f"(at least {MIN_POINTS} needed): the times cannot narrow φ")
        return out
    sensitivity = ends[:, 0] - ends[:, 1]  # other seeds than the curves': independent of the differences' noise
    spread = float(np.subtract(*np.quantile(sensitivity, [0.9, 0.1])))
    result["spread"] = spread
    if spread < MIN_SPREAD:
        result["reason"] = (f"the successes' times move alike with {effect} at every point (spread of their "
                            f"sensitivities {spread:.3g} in log time): a speed factor explains any φ, so the times "
                            "cannot narrow it")
        return out
    fine = np.linspace(low, high, FINE)
    sim = _between(phis, simulated, fine)
    if test == "spearman":
        rho, p = _spearman(robot[:, None] - sim, sensitivity, seed)
    else:
        rho, p = _sign_flip(robot[:, None] - sim, sensitivity, seed, TIE_STEPS * curves.step_s / np.exp(robot))
    out.update(fine=fine, p=p)
    keep = p >= 1.0 - level
    result["spoke"] = True
    if not keep.any():
        result["reason"] = (f"no φ of {low:.3g}–{high:.3g} fits how the successes' times vary across points, "
                            "whatever the robot's speed factor: the times disagree with this name's pattern")
        return out
    lo, hi = _set_ends(fine, p, keep, 1.0 - level)
    j = int(np.argmin(np.abs(rho)))  # where the differences stop growing with the sensitivity (ρ: a standardised slope)
    result.update(interval=[lo, hi], phi=float(fine[j]), open_low=bool(keep[0]), open_high=bool(keep[-1]),
                  speed_factor=float(np.exp(np.median(robot - sim[:, j]))))
    at_end = " (it reaches the end of the range searched)" if keep[0] or keep[-1] else ""
    result["reason"] = (f"the successes' times put {effect} at {lo:.3g}–{hi:.3g}{at_end}, {level:.0%} confidence "
                        f"up to a speed factor (the robot's times {result['speed_factor']:.3f} × the re-run's at "
                        f"{fine[j]:.3g}; {len(robot)} successes at {len(phis)} φ)")
    return out


def interval_from_curves(curves: TimeCurves, level: float = 0.9, *, test: str = "sign_flip", seed: int = 0) -> dict:
    """The φ of the curves' range that the test does not reject at 1 − ``level`` (see the module's text).

    ``test``: ``"sign_flip"`` (the default: exact whatever each point's scale) or ``"spearman"``
    (ranks: exact only where every point's times scatter alike; kept for the comparison).
    ``seed`` draws the sign flips.
    """
    if test not in ("sign_flip", "spearman"):
        raise ValueError(f"test: expected 'sign_flip' or 'spearman', got {test!r}")
    return _read(curves, check_probability(level, "level"), test, check_seed(seed))["result"]


def raw_interval_from_curves(curves: TimeCurves, level: float = 0.9) -> list[float] | None:
    """The φ where the raw time differences are centred on zero (Wilcoxon's signed-rank test): no speed factor allowed.

    The reading this module does *not* give, kept to show why: exact for a twin, it moves to a
    wrong φ when the robot is a few per cent slower everywhere. None where every φ rejects.
    """
    level = check_probability(level, "level")
    complete = np.isfinite(curves.simulated).all(axis=1)
    simulated, robot = curves.simulated[complete], curves.robot[complete]
    if len(robot) < MIN_POINTS:
        return None
    fine = np.linspace(float(curves.phis[0]), float(curves.phis[-1]), FINE)
    sim = _between(curves.phis, simulated, fine)
    p = np.array([stats.wilcoxon(robot - sim[:, j], zero_method="zsplit").pvalue for j in range(FINE)])
    keep = p >= 1.0 - level
    return list(_set_ends(fine, p, keep, 1.0 - level)) if keep.any() else None


def times_interval(measured: pd.DataFrame, effect: str, low: float, high: float, *, level: float = 0.9,
                   runner=None, n_jobs: int = 2, seed: int = 0, max_points: int = MAX_POINTS,
                   grid: int = GRID, refine: int = REFINE, clock_step_s: float | None = None) -> dict:
    """The φ of ``effect`` in [``low``, ``high``] that the measured successes' times do not reject, up to a speed factor.

    Parameters
    ----------
    measured : the measured trials (``success`` and ``time_s``; the axes of the space)
    effect : the named catalogue effect
    low, high : the range of φ searched (e.g. the name's interval, widened)
    level : the confidence of the set (the test's level is 1 − ``level``)
    runner : callable(effect, φ) -> a trial runner, optional
        Default the simulator extended by ``effect`` at φ; a test's stand-in otherwise.
    seed, n_jobs, max_points, grid, refine : the successes drawn and the re-runs' seeds; workers;
        the successes re-run; the φ re-simulated over the range, and then around the first set
    clock_step_s : the re-runs' clock step (:func:`time_curves`): differences within
        :data:`TIE_STEPS` of it are ties

    Returns
    -------
    dict
        ``interval`` ([low, high] of the φ not rejected, or None), ``phi`` (where the rank
        correlation is nearest zero, or None), ``speed_factor`` (the robot's median time over the
        re-run's at ``phi``), ``open_low``/``open_high`` (the set reaches an end of the range
        searched: it may go on beyond), ``spoke`` (whether the times could narrow φ at all),
        ``grid`` (the φ re-simulated), ``n_points`` (complete curves), ``spread`` (the
        sensitivities' 10th to 90th percentile range), ``level`` and ``reason`` in words.
    """
    level = check_probability(level, "level")
    curves = time_curves(measured, effect, low, high, runner=runner, n_jobs=n_jobs, seed=seed,
                         max_points=max_points, grid=grid, refine=refine, clock_step_s=clock_step_s)
    return interval_from_curves(curves, level)
