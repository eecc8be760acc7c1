"""Figures of a diagnosis: where measured and simulated success differ, likelihood profiles, power, the gain.

Colours as in :mod:`attainment_lite.figure_style` (Okabe–Ito, colour-blind safe; PuOr for
signed differences). Each function draws on the axes it is given (or makes them) and
returns them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..figure_style import OKABE_ITO
from ..sim.effects import EFFECTS
from .detect import ANGLE_EDGES, KP_EDGES

__all__ = ["plot_discrepancy_cells", "plot_likelihood_profiles", "plot_power_curve", "plot_model_scores",
           "plot_information_map", "plot_cause_posterior"]

_SIGNIFICANT = 0.05
_PAGE_WIDTH_IN = 7.4  # the book's text width: figures drawn at it are read at their font sizes
_MODEL_COLOURS = {"nominal": OKABE_ITO["black"], "extended": OKABE_ITO["blue"], "correction": OKABE_ITO["orange"],
                  "extended_correction": OKABE_ITO["sky"], "measured_only": OKABE_ITO["purple"]}


def _panel_grid(n: int, **kw):
    """n panels, at most three a row, at the page's width; the unused cells of the last row removed."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(_PAGE_WIDTH_IN, 2.5 * nrows + 0.4), squeeze=False,
                             constrained_layout=True, **kw)
    for ax in grid.ravel()[n:]:
        fig.delaxes(ax)
    return list(grid.ravel()[:n])


def plot_discrepancy_cells(cells: pd.DataFrame, axes=None):
    """Measured minus simulated success per cell of angle × Kp, one panel per ice state.

    Each cell is coloured by the difference and reads "measured / simulated (n)"; a
    heavy frame marks a cell whose own test rejects at 0.05 (not corrected for the
    number of cells: the overall test is the detection's p-value).
    """
    # deferred: pyplot costs about 0.7 s at import
    # deferred: pyplot costs about 0.7 s at import
    from matplotlib.patches import Rectangle
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(_PAGE_WIDTH_IN, 3.4), sharey=True, constrained_layout=True)
    angle_labels = [f"{a:g}–{b:g}" for a, b in zip(ANGLE_EDGES[:-1], ANGLE_EDGES[1:])]
    kp_labels = [f"{a:g}–{b:g}" for a, b in zip(KP_EDGES[:-1], KP_EDGES[1:])]
    image = None
    for ax, ice in zip(axes, (0, 1)):
        grid = np.full((len(kp_labels), len(angle_labels)), np.nan)
        own = cells[cells["ice"] == ice]
        for row in own.itertuples():
            i, j = kp_labels.index(row.kp), angle_labels.index(row.angle_deg)
            grid[i, j] = row.measured_rate - row.simulated_rate
            ax.text(j, i, f"{row.measured_rate:.2f} / {row.simulated_rate:.2f}\nn = {row.n}", ha="center",
                    va="center", fontsize=8.5)
            if row.p_value < _SIGNIFICANT:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=3, ec=OKABE_ITO["black"]))
        image = ax.imshow(grid, cmap="PuOr", vmin=-1, vmax=1, origin="lower", aspect="auto")
        ax.set_xticks(range(len(angle_labels)), angle_labels)
        ax.set_yticks(range(len(kp_labels)), kp_labels)
        ax.set_xlabel("reported ramp angle (°)")
        ax.set_title("ice" if ice else "no ice")
    axes[0].set_ylabel("Kp")
    axes[0].figure.colorbar(image, ax=list(axes), label="measured − simulated success rate")
    return axes


#: How far below each panel's best a likelihood profile's axis reaches (nats).
PROFILE_DEPTH_NATS = 25.0


def plot_likelihood_profiles(profiles: pd.DataFrame, candidates: pd.DataFrame, axes=None):
    """Each effect's log-likelihood gain over the nominal simulator against φ, with φ̂ and its interval.

    ``profiles`` as from :func:`~attainment_lite.discrepancy.likelihood.likelihood_profiles`;
    ``candidates`` the :func:`~attainment_lite.discrepancy.explain.fit_effects` table.
    """
    effects = list(candidates["effect"])
    if axes is None:
        axes = _panel_grid(len(effects), sharey=False)
    best = candidates["log_bf"].idxmax()
    for ax, row in zip(axes, candidates.itertuples()):
        own = profiles[profiles["effect"] == row.effect]
        ax.plot(own["phi"], own["loglik_gain"], color=OKABE_ITO["blue"], lw=2)
        # each panel's axis from PROFILE_DEPTH_NATS below its best: a profile that plunges far from φ̂
        # would otherwise squash the few nats in which the candidates differ
        top = max(float(own["loglik_gain"].max()), 0.0)
        ax.set_ylim(top - PROFILE_DEPTH_NATS, top + 0.1 * PROFILE_DEPTH_NATS)
        ax.axvspan(row.phi_low, row.phi_high, color=OKABE_ITO["sky"], alpha=0.3, lw=0)
        ax.axvline(row.nominal_phi, color=OKABE_ITO["black"], ls="--", lw=1)
        ax.axhline(0, color="0.6", lw=0.8)
        ax.plot([row.phi], [row.loglik_gain], "o", color=OKABE_ITO["vermillion"])
        ax.set_title(row.effect + (" (best)" if row.Index == best else ""), fontsize=10)
        ax.set_xlabel(f"φ ({EFFECTS[row.effect].parameter})" if row.effect in EFFECTS else "φ", fontsize=8.5)
    for ax in axes[::3]:
        ax.set_ylabel("ℓ(φ) − ℓ(nominal), nats")
    return axes


def plot_power_curve(curve: pd.DataFrame, level: float = 0.9, bands: dict | None = None, axes=None):
    """P(the right effect is named) against φ, one line per number of measured trials, a panel per effect.

    ``bands``: per effect, the detectable bands (e.g. :data:`~attainment_lite.discrepancy.cases.DETECTABLE_BANDS`),
    shaded.
    """
    effects = list(dict.fromkeys(curve["effect"]))
    if axes is None:
        axes = _panel_grid(len(effects), sharey=True)
    ns = sorted(curve["n_trials"].unique())
    colours = [OKABE_ITO[c] for c in ("sky", "blue", "purple", "vermillion", "black")]
    for ax, effect in zip(axes, effects):
        own = curve[curve["effect"] == effect]
        for band in (bands or {}).get(effect, ()):
            ax.axvspan(*band, color=OKABE_ITO["yellow"], alpha=0.25, lw=0)
        for n, colour in zip(ns, colours):
            line = own[own["n_trials"] == n].sort_values("phi")
            ax.fill_between(line["phi"], line["p_named_low"], line["p_named_high"], color=colour, alpha=0.15, lw=0)
            ax.plot(line["phi"], line["p_named"], "o-", color=colour, label=f"n = {n}")
        ax.axhline(level, color="0.5", ls=":", lw=1)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(effect, fontsize=10)
        ax.set_xlabel("φ")
    for ax in axes[::3]:
        ax.set_ylabel("P(named correctly)")
    axes[-1].legend(fontsize=8, loc="lower right")
    return axes


def plot_model_scores(table: pd.DataFrame, ax=None):
    """Held-out log-loss per model with its 95 % bootstrap interval (lower is better)."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 2.6), constrained_layout=True)
    y = np.arange(len(table))[::-1]
    for yi, row in zip(y, table.itertuples()):
        colour = _MODEL_COLOURS.get(row.model, OKABE_ITO["black"])
        ax.errorbar(row.log_loss, yi, xerr=[[row.log_loss - row.log_loss_low], [row.log_loss_high - row.log_loss]],
                    fmt="o", color=colour, capsize=4)
    ax.set_yticks(y, [str(m).replace("_", " ") for m in table["model"]])
    ax.set_xlabel("held-out log-loss per trial (nats; lower is better)")
    ax.set_xlim(left=0)
    return ax


def plot_information_map(table: pd.DataFrame, chosen: pd.DataFrame | None = None, axes=None):
    """What one more trial would tell about the cause, over angle × Kp, one panel per ice state.

    ``table`` as from :func:`~attainment_lite.discrepancy.design.information_map`; ``chosen``
    (optional) marks a batch's points (crosses) on their ice state's panel.
    """
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(_PAGE_WIDTH_IN, 3.2), sharey=True, constrained_layout=True)
    top = float(table["information"].max())
    image = None
    for ax, ice in zip(axes, (0, 1)):
        own = table[table["ice"] == ice].pivot(index="kp", columns="angle_deg", values="information")
        image = ax.pcolormesh(own.columns, own.index, own.to_numpy(), cmap="viridis", vmin=0, vmax=top,
                              shading="nearest")
        if chosen is not None:
            mine = chosen[chosen["ice"] == ice]
            ax.plot(mine["angle_deg"], mine["kp"], "x", color=OKABE_ITO["vermillion"], ms=9, mew=2.5)
        ax.set_xlabel("ramp angle (°)")
        ax.set_title("ice" if ice else "no ice")
    axes[0].set_ylabel("Kp")
    axes[0].figure.colorbar(image, ax=list(axes), label="information about the cause (nats)")
    return axes


def plot_cause_posterior(history: pd.DataFrame, ax=None):
    """P(cause) after each batch of a closed loop, against the number of trials measured."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(_PAGE_WIDTH_IN, 3.0), constrained_layout=True)
    colours = list(OKABE_ITO.values())
    for i, col in enumerate(c for c in history.columns if c.startswith("p_")):
        ax.plot(history["n_trials"], history[col], "o-", color=colours[i % len(colours)], label=col[2:], lw=1.8, ms=4)
    ax.set_xlabel("trials measured")
    ax.set_ylabel("P(cause | trials)")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8, ncols=2, frameon=False)
    return ax

