"""Figures of the simulation chapter: trajectories of trials, success-rate curves and the
signatures of the catalogue's effects.
"""

from __future__ import annotations

import numpy as np

from ..figure_style import OKABE_ITO, SURFACE_COLOURS, SURFACE_LABELS, axes_or_new

__all__ = ["plot_trajectories", "plot_success_curve", "plot_effect_signatures"]

def plot_trajectories(trajectories: dict, results: dict, travel_m: float, half_width_m: float, ax=None):
    """Progress up the ramp and lateral offset against time, one line per trial.

    ``trajectories`` maps a label to a trial's trajectory table and ``results`` the
    same label to its :class:`~attainment_lite.sim.trial.TrialResult`.
    """
    axes = axes_or_new(ax, 2, figsize=(7.4, 3.2), constrained_layout=True)
    # strong, distinct colours (no yellow on white); a trial that leaves the ramp is drawn up to its
    # edge, where a cross marks it: past the edge the robot is off the plank, and its path means nothing
    colours = [OKABE_ITO[c] for c in ("blue", "orange", "green", "vermillion", "purple", "black")]
    for (label, traj), colour in zip(trajectories.items(), colours):
        res = results[label]
        text = f"{label}: {'success' if res.success else res.failure_reason}"
        off = np.flatnonzero(np.abs(traj["lateral_m"].to_numpy()) > half_width_m)
        shown = traj.iloc[: off[0] + 1] if len(off) else traj
        axes[0].plot(shown["time_s"], shown["progress_m"], color=colour, label=text)
        axes[1].plot(shown["time_s"], shown["lateral_m"], color=colour)
        if len(off):
            end = shown.iloc[-1]
            for a, y in ((axes[0], end["progress_m"]), (axes[1], end["lateral_m"])):
                a.plot(end["time_s"], y, "x", color=colour, ms=8, mew=2)
    axes[0].axhline(travel_m, color="grey", ls=":", lw=1)
    axes[0].set(xlabel="time (s)", ylabel="progress up the ramp (m)", title="progress")
    for y in (-half_width_m, half_width_m):
        axes[1].axhline(y, color="grey", ls=":", lw=1)
    axes[1].set(xlabel="time (s)", ylabel="lateral offset (m)", title="lateral offset (ramp edges dotted)")
    axes[0].legend(fontsize=8, loc="best")
    return axes


def plot_success_curve(table, x: str = "bin_mid", group: str | None = "ice", xlabel: str = "", ax=None,
                       labels=None, colours=None):
    """Success rate with 95 % intervals against binned ``x``, one line per group.

    ``table`` is the output of :func:`attainment_lite.sim.phenomena.success_by_bin`.
    """
    ax = axes_or_new(ax, figsize=(5, 3.4))
    groups = [(None, table)] if group is None else list(table.groupby(group))
    for key, part in groups:
        part = part[part["n"] > 0]
        colour = (colours or SURFACE_COLOURS).get(key, OKABE_ITO["black"]) if key is not None else OKABE_ITO["black"]
        label = (labels or SURFACE_LABELS).get(key, str(key)) if key is not None else None
        ax.plot(part[x], part["rate"], marker="o", color=colour, label=label)
        ax.fill_between(part[x], part["lo"], part["hi"], color=colour, alpha=0.2, lw=0)
    ax.set(xlabel=xlabel, ylabel="success rate", ylim=(-0.03, 1.03))
    if group is not None:
        ax.legend(fontsize=8)
    return ax


def plot_effect_signatures(deltas, ax=None):
    """Heat map of the change in success an effect causes, per effect and region.

    ``deltas`` is a DataFrame indexed by effect with one column per region of x
    and the change in success rate (effect − nominal) as values; an effect with fewer
    regions than the widest has missing cells, drawn blank and unlabelled.
    """
    ax = axes_or_new(ax, figsize=(7, 3.2))
    values = deltas.to_numpy(float)
    lim = max(0.05, np.nanmax(np.abs(values)))
    im = ax.imshow(np.ma.masked_invalid(values), cmap="PuOr", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_xticks(range(deltas.shape[1]), deltas.columns, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(deltas.shape[0]), deltas.index, fontsize=9)
    for (i, j), v in np.ndenumerate(values):
        if np.isfinite(v):
            ax.text(j, i, f"{v:+.2f}", ha="center", va="center", fontsize=8)
    ax.figure.colorbar(im, ax=ax, label="Δ success rate")
    return ax

