"""Detect by replaying the measured points on the nominal simulator: an exact test with no emulator in it.

H0 says the robot *is* the nominal simulator. The simulator is cheap (about 0.14 s a
trial), so a fresh trial of it at a measured point x_i is, under H0, a second draw of the
very outcome the robot produced there: the pair (measured, replayed) is exchangeable,
and swapping the two within any pair leaves their joint law unchanged. A permutation
test that swaps within pairs (a sign-flip test, as McNemar's for one binary outcome) is
therefore exact at every n and on every design -- clustered, repeated points, a lab's
corner of X -- and carries none of the emulators' error, which the emulator-based legs of
:func:`~attainment_lite.discrepancy.detect.detect` must count and so pay for in power.

An outcome is a category: success, or the failure's reason when the trials carry
reasons (a robot that fails as often but slips off the side where the simulator slides
back differs). Two statistics, each Σ (m − r)² / (m + r) over categories (m measured, r
replayed; a sum of discordant counts, as Stuart and Maxwell's): *pooled* over X (a change
of success or of reasons anywhere), and *per cell* of ice × angle × Kp (the cells of
:func:`~attainment_lite.discrepancy.detect.discrepancy_cells`: a change in one place that
another place offsets). Where the trials log their times, a third: at the points where
both the robot and its replay succeeded, the differences d of their log times are
symmetric about zero under H0, so Wilcoxon's signed ranks, ranked within the trials on ice
and within those off it, are summed in each group and the two sums' squares (over their
variances) added (:func:`time_statistic`; pairs with d = 0, most of them on this
simulator, carry no sign and are dropped; a log that writes its times to 0.01 s is
compared with replayed times rounded to 0.01 s, :func:`time_resolution`). It sees a
robot that climbs slower or faster with the same successes -- a longer ice patch slows
only the trials on ice, which pooling them with the rest would dilute. Chosen on prototype cases of the benchmark's
off-catalogue causes, seeds of their own (9100–9400, 2026-12-25), before the benchmark
re-ran: at 300 trials of a longer ice patch the two groups gave p = 0.0002, ranks pooled
over all pairs 0.005, per cell of ice × angle × Kp 0.004; a friction varying per run, which
widens the times without shifting them, none of the three sees (a second replay per point
would be needed: one replayed time cannot say which of the pair is the more variable).
The legs' p-values come from the same sign flips and are combined by Bonferroni.

A fourth leg, the *scatter*, replays every point a second time (a second seed). Under H0
the three outcomes at a point -- the robot's and two replays' -- are exchangeable, so the
robot's is the odd one out (the two others agree, it differs) no more often than either
replay's: a permutation that draws at random which of the three is "the robot's" at each
point is exact (:func:`odd_one_out`). It sees a robot whose outcomes *scatter* more than
the simulator's without moving their rate, which no pair of (measured, replayed) can: this
simulator's outcome at a point is nearly fixed (two replays agree at 97–99 % of points), and
a friction that varies more from run to run makes the robot succeed at some points where it
fails at their neighbours. Chosen on prototype cases with seeds of their own (9600–9810,
2026-12-25), before the benchmark ran it: a friction varying per run (spread 0.40 for the
nominal 0.05) on random points gave p ≤ 0.0005 in 3 of 3 cases at 150 trials and 2 of 2 at 300
(the pooled sign flips, one replay: p = 0.02–1.0), a nominal set 0.64; the times' version of the
statistic (the robot's time outside the replays' two) was weaker (0.0002–0.13 at 150), so the
leg reads the outcomes (success, or the failure's reason) only.

When the replay is what saw the discrepancy, a name must answer it on the same terms
(:func:`confirm_by_replay`): the simulator extended by the named effect is replayed at φ̂
and at evenly spaced φ of its interval (the ends included), and the name stands only if the
measured outcomes agree with it at one of them.

Cost: two simulated trials per measured point (one without the scatter leg), at most
:data:`MAX_POINTS` points (a random subset beyond that, drawn by the seed; the test stays
exact on it).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..runs.designs import points_design
from ..runs.sweep import run_sweep
from ..space import AXES
from ..validation import check_positive_int, check_seed
from .detect import ANGLE_EDGES, KP_EDGES, DetectionResult, check_n_boot
from .evidence import ALPHA
from .reasons import REASONS, has_reasons, reason_codes
from .times import extended_runner, has_times

__all__ = ["MAX_POINTS", "replay_test", "odd_one_out", "time_resolution", "time_statistic", "with_replay",
           "confirm_by_replay"]

#: Measured points replayed at most (the test's cost, in simulated trials).
MAX_POINTS = 200


def _categories(table: pd.DataFrame, use_reasons: bool) -> np.ndarray:
    """Each trial's outcome as a code: −1 a success, else its failure reason's index in :data:`REASONS` (0 without reasons)."""
    if use_reasons:
        return reason_codes(table)  # each row's reason checked against its outcome, as for the evidence
    return np.where(table["success"].to_numpy(bool), -1, 0)


def _cells(points: pd.DataFrame) -> np.ndarray:
    angle = np.digitize(points["angle_deg"].to_numpy(float), ANGLE_EDGES[1:-1])
    kp = np.digitize(points["kp"].to_numpy(float), KP_EDGES[1:-1])
    ice = points["ice"].to_numpy(int)
    return (ice * (len(ANGLE_EDGES) - 1) + angle) * (len(KP_EDGES) - 1) + kp


def _statistic(diff: np.ndarray, total: np.ndarray) -> np.ndarray:
    keep = total > 0
    return np.sum(diff[..., keep] ** 2 / total[keep], axis=-1)


def _sign_flip_p(D: np.ndarray, signs: np.ndarray) -> float:
    """P(T* ≥ T) under within-pair swaps; D: (pairs, categories) of measured minus replayed indicators."""
    total = np.abs(D).sum(axis=0)  # discordant pairs touching each category: invariant under swaps
    observed = _statistic(D.sum(axis=0), total)
    return _permutation_p(_statistic(signs @ D, total), observed)


def _permutation_p(replicates: np.ndarray, observed: float) -> float:
    """The permutation p-value: (1 + replicates reaching the observed statistic) / (1 + replicates)."""
    return float((1 + np.sum(replicates >= observed - 1e-9)) / (1 + len(replicates)))


def odd_one_out(codes: np.ndarray) -> np.ndarray:
    """Which draw at each point is the odd one out: (points, 3) outcome codes -> (points, 3) of 0/1.

    A draw is the odd one out where the other two agree and it differs (three different
    codes, or three equal ones: none is). Column 0 is the robot's, so the scatter statistic
    is ``odd[:, 0].sum()`` and, under H0, any column's sum has the same law.
    """
    codes = np.asarray(codes)
    if codes.ndim != 2 or codes.shape[1] != 3:
        raise ValueError(f"codes: expected an array of shape (points, 3); got {codes.shape}")
    odd = np.zeros(codes.shape)
    for k in range(3):
        a, b = np.delete(codes, k, axis=1).T
        odd[:, k] = (a == b) & (codes[:, k] != a)
    return odd


def _scatter_p(odd: np.ndarray, rng: np.random.Generator, n_boot: int) -> float:
    """P(T* ≥ T) when which of the three draws is the robot's is drawn at random at each point."""
    roles = rng.integers(0, 3, size=(n_boot, len(odd)))
    return _permutation_p(odd[np.arange(len(odd)), roles].sum(axis=1), float(odd[:, 0].sum()))


def time_statistic(d: np.ndarray, on_ice: np.ndarray):
    """The times' statistic as a function of the pairs' signs: Σ over ice and dry of (Σ s R)² / Σ R².

    ``d``: measured minus replayed log time at the pairs that both succeeded; ``on_ice``:
    whether each pair's point is on ice. Pairs with d = 0 are dropped; R are the ranks of |d|
    within each group. Returns ``(statistic, signs, keep)``: ``statistic(S)`` for an array of
    signs ``S`` (…, pairs kept), the observed signs, and the mask of pairs kept -- so a
    sign-flip p-value is the share of random ``S`` whose statistic reaches
    ``statistic(signs)``. None when no pair is kept.
    """
    keep = d != 0
    d, on_ice = d[keep], np.asarray(on_ice, bool)[keep]
    if not len(d):
        return None
    group = np.stack([~on_ice, on_ice], axis=1).astype(float)
    ranks = np.zeros(len(d))
    for g in (False, True):
        ranks[on_ice == g] = stats.rankdata(np.abs(d[on_ice == g]))
    variance = (ranks[:, None] ** 2 * group).sum(axis=0)
    used = variance > 0

    def statistic(S: np.ndarray) -> np.ndarray:
        return np.sum(((S * ranks) @ group[:, used]) ** 2 / variance[used], axis=-1)

    return statistic, np.sign(d), keep


def time_resolution(times) -> float | None:
    """The decimal step a log's times are written to (1, 0.1, …, 1e-6 s), or None when finer.

    A lab that writes 7.96 s for the simulator's 7.958 s would otherwise differ from every
    replay by its rounding, one sign per value: the replayed times are rounded to the same
    step before they are compared (the measured ones are never changed).
    """
    times = np.asarray(times, float)
    for k in range(7):
        step = 10.0 ** -k
        if np.all(np.abs(times / step - np.round(times / step)) < 1e-6):
            return step
    return None


def _time_p(table: pd.DataFrame, replayed: pd.DataFrame, signs: np.ndarray) -> tuple[float, int, float | None]:
    """The times' sign-flip p-value (``signs``: the replicates' signs over all pairs), the pairs it read, the log's step."""
    both = table["success"].to_numpy(bool) & replayed["success"].to_numpy(bool)
    mine, theirs = table["time_s"].to_numpy(float)[both], replayed["time_s"].to_numpy(float)[both]
    step = time_resolution(table.loc[table["success"].to_numpy(bool), "time_s"])
    if step is not None:
        theirs = np.maximum(np.round(theirs / step) * step, step)
    built = time_statistic(np.log(mine) - np.log(theirs), table["ice"].to_numpy(int)[both] == 1)
    if built is None:
        return 1.0, 0, step
    statistic, observed, keep = built
    S = signs[:, np.flatnonzero(both)[keep]]
    return _permutation_p(statistic(S), statistic(observed)), int(keep.sum()), step


def replay_test(measured: pd.DataFrame, *, runner=None, n_boot: int = 2000, seed: int = 0, n_jobs: int = 2,
                max_points: int = MAX_POINTS, use_reasons: bool | None = None, use_times: bool | None = None,
                scatter: bool = True) -> dict:
    """Exact test of "the robot is the nominal simulator" by replaying its points (see the module docstring).

    Parameters
    ----------
    measured : the measured trials (checked; ``failure_reason`` optional)
    runner : trial runner, optional
        The nominal simulator (``run_sweep``'s default) unless a test passes its stand-in.
    n_boot : sign-flip replicates (at least :func:`~attainment_lite.discrepancy.detect.min_n_boot`)
    seed, n_jobs : the replay's seeds and the subset drawn, and the sweep's workers
    max_points : measured points replayed at most
    use_reasons : compare failure reasons too (default: when the table has a ``failure_reason`` column)
    use_times : compare the successes' trial times too (default: when the table logs them,
        :func:`~attainment_lite.discrepancy.times.has_times`)
    scatter : replay each point a second time and test whether the robot's outcome is the
        odd one out more often than a replay's (:func:`odd_one_out`; twice the simulated trials)

    Returns
    -------
    dict
        ``p_value`` (Bonferroni of the legs), ``pooled_p`` and ``cells_p``, ``times_p`` (None
        when times were not compared), ``n_time_pairs`` (pairs of successes whose times
        differ) and ``time_resolution_s`` (the step the log writes its times to, the replayed
        ones rounded to it, :func:`time_resolution`; None when finer), ``n_points`` replayed,
        ``measured_counts`` and ``replayed_counts`` per category, ``reasons`` and ``times``
        (whether they were compared), ``scatter_p`` (None without the scatter leg) and
        ``odd_counts`` (points where the robot's, the first and the second replay's outcome is the
        odd one out; equal in law under H0).
    """
    n_boot = check_n_boot(n_boot)
    check_positive_int(max_points, "max_points")
    rng = np.random.default_rng(check_seed(seed))
    if use_reasons is None:
        use_reasons = has_reasons(measured)
    if use_times is None:
        use_times = has_times(measured)
    elif use_times and not has_times(measured):
        raise ValueError("use_times: the measured trials need a 'time_s' column with a positive time for every success")
    table = measured
    if len(table) > max_points:
        table = table.iloc[np.sort(rng.choice(len(table), max_points, replace=False))]
    table = table.reset_index(drop=True)
    def replay_once() -> pd.DataFrame:
        """One fresh trial at each measured point, its seeds drawn from ``rng`` now."""
        design = points_design(table[list(AXES)], seed=int(rng.integers(2**31 - 1)))
        return run_sweep(design, runner=runner, n_jobs=n_jobs, progress=False)

    replayed = replay_once()
    mine, theirs = _categories(table, use_reasons), _categories(replayed, use_reasons)
    labels = np.unique(np.concatenate([mine, theirs]))
    D = (mine[:, None] == labels).astype(float) - (theirs[:, None] == labels).astype(float)
    cells = _cells(table)
    cell_ids = np.unique(cells)
    D_cells = (D[:, None, :] * (cells[:, None] == cell_ids)[..., None]).reshape(len(D), -1)
    signs = rng.choice([-1.0, 1.0], size=(n_boot, len(D)))
    pooled_p, cells_p = _sign_flip_p(D, signs), _sign_flip_p(D_cells, signs)
    legs = [pooled_p, cells_p]
    times_p, n_time_pairs, resolution = None, 0, None
    if use_times:
        times_p, n_time_pairs, resolution = _time_p(table, replayed, signs)
        legs.append(times_p)
    scatter_p, odd_counts = None, None
    if scatter:  # its seeds drawn after the other legs', which it leaves as they were without it
        odd = odd_one_out(np.stack([mine, theirs, _categories(replay_once(), use_reasons)], axis=1))
        scatter_p = _scatter_p(odd, rng, n_boot)
        odd_counts = dict(zip(("measured", "replay", "second_replay"), odd.sum(axis=0).astype(int).tolist()))
        legs.append(scatter_p)
    name = lambda k: "success" if k < 0 else (REASONS[k] if use_reasons else "failure")  # noqa: E731
    count = lambda c: {name(int(k)): int(np.sum(c == k)) for k in labels}  # noqa: E731
    return {"p_value": min(1.0, len(legs) * min(legs)), "pooled_p": pooled_p, "cells_p": cells_p,
            "times_p": times_p, "n_time_pairs": n_time_pairs, "time_resolution_s": resolution,
            "n_points": int(len(table)), "measured_counts": count(mine), "replayed_counts": count(theirs),
            "reasons": bool(use_reasons), "times": bool(use_times), "scatter_p": scatter_p, "odd_counts": odd_counts}


def with_replay(detection: dict, replay: dict | None) -> DetectionResult:
    """The detection with the replay as its third leg: p three times the smallest leg's (Bonferroni).

    ``replay`` None: not run (the emulators' legs alone reached the level, where the
    replay could only lower p); the bound then stands on those two legs.
    """
    legs = [detection["deviance_p"], detection["catalogue_lr_p"]] + ([] if replay is None else [replay["p_value"]])
    return DetectionResult({**detection, "p_value": float(min(1.0, 3 * min(legs))), "replay": replay,
                            "replay_p": None if replay is None else replay["p_value"]})


def confirm_by_replay(measured: pd.DataFrame, effect: str, phis, *, runner=None, n_boot: int = 2000, seed: int = 0,
                      n_jobs: int = 2, max_points: int = MAX_POINTS) -> dict:
    """Whether the simulator extended by ``effect`` replays the measured outcomes at some φ of ``phis``.

    The replay test of the module, with the extended simulator in the nominal one's place,
    at each φ in turn until one agrees (p ≥ α; the rest could not withdraw the name then);
    on success and reasons, and their scatter (the name must answer what the detection's
    replay can see), not the times: the name's times are
    :func:`~attainment_lite.discrepancy.times.time_check`'s to read, whose rule allows for a φ̂
    a little off (times shift with φ).
    The test is exact at the true φ, and φ̂ is an estimate, so a name is withdrawn only when
    every φ of its interval disagrees. ``runner``: callable(effect, φ) -> trial runner
    (default :func:`~attainment_lite.discrepancy.times.extended_runner`).

    Returns ``agrees``, ``p_values`` per φ replayed, and ``reason`` in words.
    """
    make = runner if runner is not None else extended_runner
    p_values = {}
    for k, phi in enumerate(phis):
        result = replay_test(measured, runner=make(effect, phi), n_boot=n_boot, seed=seed + k, n_jobs=n_jobs,
                             max_points=max_points, use_times=False)
        p_values[f"{float(phi):.6g}"] = result["p_value"]
        if result["p_value"] >= ALPHA:
            break
    agrees = any(p >= ALPHA for p in p_values.values())
    words = ", ".join(f"φ = {k}: p = {v:.2g}" for k, v in p_values.items())
    reason = (f"the simulator extended by {effect} replays the measured outcomes ({words})" if agrees else
              f"the simulator extended by {effect} replays the measured outcomes differently at every φ of its "
              f"interval ({words})")
    return {"agrees": bool(agrees), "p_values": p_values, "reason": reason}
