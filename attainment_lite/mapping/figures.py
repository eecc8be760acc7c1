"""Figures of the sim-to-physical mapping chapter: the latent shift, the calibration lines, the learning curve."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..figure_style import OKABE_ITO, SURFACE_COLOURS, SURFACE_LABELS

__all__ = ["plot_latent_shift", "plot_calibration_lines", "plot_learning_curve"]

_DOMAIN_STYLE = {"simulated": dict(color=OKABE_ITO["black"], alpha=0.35),
                 "physical": dict(color=OKABE_ITO["vermillion"], alpha=0.5)}


def plot_latent_shift(z_by_domain: dict, factors_by_domain: dict, ice_latent: int, angle_latent: int):
    """Left: the ice latent's histogram per domain and ice state. Right: the angle latent against the angle,
    per domain, with each ice state its marker. Returns the figure."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for domain, z in z_by_domain.items():
        f = factors_by_domain[domain]
        style = _DOMAIN_STYLE[domain]
        for ice, hatch in ((0, None), (1, "//")):
            values = z[f["ice"].to_numpy() == ice, ice_latent]
            left.hist(values, bins=30, histtype="step", lw=1.5, color=style["color"], hatch=hatch,
                      label=f"{domain}, {SURFACE_LABELS[ice]}")
        for ice, marker in ((0, "o"), (1, "^")):
            m = f["ice"].to_numpy() == ice
            right.scatter(f["angle_deg"][m], z[m, angle_latent], s=9, marker=marker, label=f"{domain}, {SURFACE_LABELS[ice]}",
                          **style)
    left.set(xlabel=f"ice latent z{ice_latent}", ylabel="images")
    right.set(xlabel="ramp angle (°)", ylabel=f"angle latent z{angle_latent}")
    left.legend(fontsize=7, frameon=False)
    right.legend(fontsize=7, frameon=False, markerscale=1.5)
    fig.tight_layout()
    return fig


def plot_calibration_lines(z, factors: pd.DataFrame, feature_map, four: pd.DataFrame, z4, paper_lines: dict, *,
                           ice_latent: int, angle_latent: int):
    """The four calibration images' latents and the lines through them, over held-out physical images,
    next to the paper's lines (dashed). Returns the figure."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for ice in (0, 1):
        m = factors["ice"].to_numpy() == ice
        left.scatter(z[m, ice_latent], factors["ice"][m] + np.random.default_rng(ice).uniform(-0.04, 0.04, m.sum()),
                     s=6, alpha=0.3, color=SURFACE_COLOURS[ice])
        right.scatter(z[m, angle_latent], factors["angle_deg"][m], s=8, alpha=0.45, color=SURFACE_COLOURS[ice],
                      label=f"held-out, {SURFACE_LABELS[ice]}")
    xs = np.linspace(min(z[:, ice_latent].min(), 0.3), max(z[:, ice_latent].max(), 1.3), 50)[:, None]
    left.plot(xs, feature_map.ice_line_.transform(xs), color=OKABE_ITO["black"], label="this book's line")
    left.plot(xs, paper_lines["ice"].transform(xs), "--", color=OKABE_ITO["purple"], label="the paper's line")
    xa = np.linspace(min(z[:, angle_latent].min(), -1.7), max(z[:, angle_latent].max(), 0.2), 50)[:, None]
    right.plot(xa, feature_map.angle_line_.transform(xa), color=OKABE_ITO["black"], label="this book's line")
    right.plot(xa, paper_lines["angle_deg"].transform(xa), "--", color=OKABE_ITO["purple"], label="the paper's line")
    left.scatter(z4[2:, ice_latent], four["ice"][2:], s=70, marker="*", color=OKABE_ITO["black"], zorder=3,
                 label="calibration images")
    right.scatter(z4[:2, angle_latent], four["angle_deg"][:2], s=70, marker="*", color=OKABE_ITO["black"], zorder=3,
                  label="calibration images")
    left.set(xlabel=f"ice latent z{ice_latent}", ylabel="ice", ylim=(-0.6, 1.6))
    right.set(xlabel=f"angle latent z{angle_latent}", ylabel="angle (°)", ylim=(-8, 40))
    left.legend(fontsize=7, frameon=False)
    right.legend(fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def plot_learning_curve(curve: pd.DataFrame, references: dict | None = None):
    """Held-out angle error against k labelled images per method (5–95 % band over draws), with
    horizontal references (e.g. the four-image map). Returns the figure."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    colours = {"line": OKABE_ITO["blue"], "ridge": OKABE_ITO["green"]}
    names = {"line": "one line on the angle latent", "ridge": "ridge on all latents and the ice"}
    for method, rows in curve.groupby("method"):
        ax.plot(rows["k"], rows["angle_mae_deg"], "o-", color=colours.get(method), label=names.get(method, method))
        ax.fill_between(rows["k"], rows["angle_mae_p5"], rows["angle_mae_p95"], color=colours.get(method), alpha=0.2)
    for (name, value), style in zip((references or {}).items(), (":", "--", "-.")):
        ax.axhline(value, ls=style, color=OKABE_ITO["black"], lw=1, label=name)
    ax.set(xlabel="labelled physical images k", ylabel="held-out angle MAE (°)", xscale="log", ylim=(0, None))
    ax.set_xticks(sorted(curve["k"].unique()), [str(k) for k in sorted(curve["k"].unique())])
    ax.legend(fontsize=7, frameon=False)
    fig.tight_layout()
    return fig
