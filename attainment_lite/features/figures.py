"""Figures of the features chapter: camera images, image grids, latent traversals and the
mutual-information matrix of latents against the factors.
"""

from __future__ import annotations

import numpy as np

from ..figure_style import OKABE_ITO, axes_or_new

__all__ = ["show_images", "plot_image_grid", "plot_traversal", "plot_mi_matrix"]

def show_images(images, titles, ax=None):
    """Images side by side without ticks."""
    axes = np.atleast_1d(axes_or_new(ax, len(images), figsize=(3.4 * len(images), 3.2)))
    for a, img, title in zip(axes, images, titles):
        a.imshow(img)
        a.set_title(title, fontsize=10)
        a.set_xticks([])
        a.set_yticks([])
    return axes


def plot_image_grid(images, titles=None, ncols: int = 8, size: float = 1.3, row_labels=None):
    """Small images in a grid, ``ncols`` a row, without ticks; returns the figure."""
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    images = np.asarray(images)
    nrows = int(np.ceil(len(images) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * nrows + 0.2), squeeze=False)
    for k, a in enumerate(axes.ravel()):
        a.set_xticks([])
        a.set_yticks([])
        if k >= len(images):
            a.axis("off")
            continue
        a.imshow(images[k])
        if titles is not None:
            a.set_title(titles[k], fontsize=7)
    if row_labels is not None:
        for a, label in zip(axes[:, 0], row_labels):
            a.set_ylabel(label, fontsize=8)
    return fig


def plot_traversal(traversal, latent_indices, values, marked: dict | None = None, size: float = 0.9):
    """The latent-space figure: row i decodes latent ``latent_indices[i]`` set to each of ``values``.

    ``marked`` maps a latent index to a label (e.g. ``{12: "ice"}``); those rows are
    framed and labelled, as the paper marks its chosen latents.
    """
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    marked = marked or {}
    traversal = np.asarray(traversal)
    n_rows, n_cols = traversal.shape[:2]
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(size * n_cols + 1.2, size * n_rows + 0.4), squeeze=False,
                             gridspec_kw={"wspace": 0.04, "hspace": 0.06})
    for r, latent in enumerate(latent_indices):
        colour = OKABE_ITO["vermillion"] if latent in marked else None
        for c in range(n_cols):
            a = axes[r, c]
            a.imshow(traversal[r, c])
            a.set_xticks([])
            a.set_yticks([])
            if colour:
                for spine in a.spines.values():
                    spine.set_edgecolor(colour)
                    spine.set_linewidth(2.2)
        label = f"z{latent}" + (f"  ({marked[latent]})" if latent in marked else "")
        axes[r, 0].set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8,
                              color=colour or "black", fontweight="bold" if colour else "normal")
    for c, v in enumerate(values):
        axes[-1, c].set_xlabel(f"{v:+.1f}", fontsize=7)
    return fig


def plot_mi_matrix(mi, ax=None, chosen: dict | None = None):
    """Heat map of a latent × factor mutual-information table (values in [0, 1]).

    ``chosen`` maps factor → latent index; those cells are outlined.
    """
    # deferred: pyplot costs about 0.7 s at import
    from matplotlib.patches import Rectangle

    # cells large enough for 9-point numbers: a reader reads them at the page's size
    ax = axes_or_new(ax, figsize=(1.2 * mi.shape[1] + 2.0, 0.42 * mi.shape[0] + 1.2))
    im = ax.imshow(mi.to_numpy(), cmap="cividis", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(mi.shape[1]), list(mi.columns), rotation=30, ha="right", fontsize=10)
    ax.set_yticks(range(mi.shape[0]), [f"z{i}" for i in mi.index], fontsize=9)
    for (i, j), v in np.ndenumerate(mi.to_numpy()):
        if v >= 0.05:
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=9, color="black" if v > 0.5 else "white")
    for factor, latent in (chosen or {}).items():
        if latent is not None and factor in mi.columns and latent in mi.index:
            ax.add_patch(Rectangle((list(mi.columns).index(factor) - 0.5, list(mi.index).index(latent) - 0.5), 1, 1,
                                   fill=False, edgecolor=OKABE_ITO["vermillion"], lw=2))
    ax.figure.colorbar(im, ax=ax, label="normalised MI")
    return ax

