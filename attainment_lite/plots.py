"""Figures of the book: simulator views, trajectories and success-rate curves.

Colours are Okabe–Ito (colour-blind safe). Each function draws on the axes it is
given (or makes them) and returns them, so chapters compose figures.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OKABE_ITO", "SURFACE_COLOURS", "show_images", "plot_image_grid", "plot_traversal", "plot_mi_matrix",
           "plot_trajectories", "plot_success_curve", "plot_effect_signatures"]

OKABE_ITO = {
    "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73", "yellow": "#F0E442",
    "blue": "#0072B2", "vermillion": "#D55E00", "purple": "#CC79A7", "black": "#000000",
}
SURFACE_COLOURS = {0: OKABE_ITO["blue"], 1: OKABE_ITO["orange"]}
SURFACE_LABELS = {0: "no ice", 1: "ice"}
REASON_COLOURS = {
    "none": OKABE_ITO["green"], "slipped_off_side": OKABE_ITO["vermillion"], "slid_back": OKABE_ITO["purple"],
    "stalled": OKABE_ITO["sky"], "flipped": OKABE_ITO["black"], "timeout": OKABE_ITO["yellow"],
}


def _axes(ax, n=1, **kw):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax
    _, ax = plt.subplots(1, n, **kw)
    return ax


def show_images(images, titles, ax=None):
    """Images side by side without ticks."""
    axes = np.atleast_1d(_axes(ax, len(images), figsize=(3.4 * len(images), 3.2)))
    for a, img, title in zip(axes, images, titles):
        a.imshow(img)
        a.set_title(title, fontsize=10)
        a.set_xticks([])
        a.set_yticks([])
    return axes


def plot_image_grid(images, titles=None, ncols: int = 8, size: float = 1.3, row_labels=None):
    """Small images in a grid, ``ncols`` a row, without ticks; returns the figure."""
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
    from matplotlib.patches import Rectangle

    ax = _axes(ax, figsize=(0.9 * mi.shape[1] + 1.8, 0.28 * mi.shape[0] + 1.0))
    im = ax.imshow(mi.to_numpy(), cmap="cividis", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(mi.shape[1]), list(mi.columns), rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(mi.shape[0]), [f"z{i}" for i in mi.index], fontsize=7)
    for (i, j), v in np.ndenumerate(mi.to_numpy()):
        if v >= 0.05:
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6, color="black" if v > 0.5 else "white")
    for factor, latent in (chosen or {}).items():
        if latent is not None and factor in mi.columns and latent in mi.index:
            ax.add_patch(Rectangle((list(mi.columns).index(factor) - 0.5, list(mi.index).index(latent) - 0.5), 1, 1,
                                   fill=False, edgecolor=OKABE_ITO["vermillion"], lw=2))
    ax.figure.colorbar(im, ax=ax, label="normalised MI")
    return ax


def plot_trajectories(trajectories: dict, results: dict, travel_m: float, half_width_m: float, ax=None):
    """Progress up the ramp and lateral offset against time, one line per trial.

    ``trajectories`` maps a label to a trial's trajectory table and ``results`` the
    same label to its :class:`~attainment_lite.trial.TrialResult`.
    """
    axes = _axes(ax, 2, figsize=(10, 3.6))
    colours = list(OKABE_ITO.values())
    for (label, traj), colour in zip(trajectories.items(), colours):
        res = results[label]
        text = f"{label}: {'success' if res.success else res.failure_reason}"
        axes[0].plot(traj["time_s"], traj["progress_m"], color=colour, label=text)
        axes[1].plot(traj["time_s"], traj["lateral_m"], color=colour)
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

    ``table`` is the output of :func:`attainment_lite.phenomena.success_by_bin`.
    """
    ax = _axes(ax, figsize=(5, 3.4))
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
    and the change in success rate (effect − nominal) as values.
    """
    ax = _axes(ax, figsize=(7, 3.2))
    values = deltas.to_numpy(float)
    lim = max(0.05, np.nanmax(np.abs(values)))
    im = ax.imshow(values, cmap="PuOr", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_xticks(range(deltas.shape[1]), deltas.columns, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(deltas.shape[0]), deltas.index, fontsize=9)
    for (i, j), v in np.ndenumerate(values):
        ax.text(j, i, f"{v:+.2f}", ha="center", va="center", fontsize=8)
    ax.figure.colorbar(im, ax=ax, label="Δ success rate")
    return ax


# --- Attainment regions -------------------------------------------------------------

#: How the region slices draw outcomes: failures red, successes grey (the paper's colours).
FAILURE_COLOUR, SUCCESS_COLOUR = OKABE_ITO["vermillion"], "#9A9A9A"
AXIS_LABELS = {"ice": "ice", "angle_deg": "ramp angle (°)", "kp": "Kp", "ki": "Ki (1/s)", "kd": "Kd (s)"}

#: The paper's six panels: (title, x axis, y axis, fixed values of the other axes).
#: Hidden gains are fixed at the paper's worked values (Ki = 1e-5, Kd = 0).
PAPER_PANELS = (
    ("Kp vs angle, ice", "angle_deg", "kp", {"ice": 1.0, "ki": 1e-5, "kd": 0.0}),
    ("Kp vs angle, no ice", "angle_deg", "kp", {"ice": 0.0, "ki": 1e-5, "kd": 0.0}),
    ("Kp vs ice, 13.5°", "ice", "kp", {"angle_deg": 13.5, "ki": 1e-5, "kd": 0.0}),
    ("ice vs angle, Kp = 0.5", "angle_deg", "ice", {"kp": 0.5, "ki": 1e-5, "kd": 0.0}),
    ("Ki vs angle, Kp = 1, no ice", "angle_deg", "ki", {"ice": 0.0, "kp": 1.0, "kd": 0.0}),
    ("Kd vs angle, Kp = 1, no ice", "angle_deg", "kd", {"ice": 0.0, "kp": 1.0, "ki": 1e-5}),
)


def slice_grid(x_axis: str, y_axis: str, fixed: dict, resolution: int = 60, space=None):
    """A grid over two axes of X with the other axes fixed: (xs, ys, table of points)."""
    import pandas as pd

    from .space import AXES, DESIGN_SPACE

    space = DESIGN_SPACE if space is None else space
    if x_axis == y_axis:
        raise ValueError(f"the two axes must differ; both are {x_axis!r}")
    missing = [a for a in AXES if a not in (x_axis, y_axis) and a not in fixed]
    if missing:
        raise ValueError(f"fixed must give a value for every hidden axis; missing {missing}")
    xs = np.linspace(*space[x_axis], resolution)
    ys = np.linspace(*space[y_axis], resolution)
    gx, gy = np.meshgrid(xs, ys)
    points = pd.DataFrame({a: np.full(gx.size, float(fixed[a])) for a in AXES if a not in (x_axis, y_axis)})
    points[x_axis], points[y_axis] = gx.ravel(), gy.ravel()
    return xs, ys, points[list(AXES)]


def plot_region_slice(model, x_axis: str, y_axis: str, fixed: dict, *, eta: float = 0.8, confidence: float = 0.95,
                      trials=None, resolution: int = 60, ax=None, title: str | None = None, colorbar: bool = False):
    """One 2-D slice of p̂(x) with the attainment region and the trials on it.

    The region's mean reading (p̂ ≥ η) is shaded and outlined in black; the
    probabilistic reading (P[p̂ > η] ≥ confidence) is outlined dashed. Trials are
    drawn as failures (red crosses) and successes (grey dots).
    """
    ax = _axes(ax, figsize=(4.2, 3.6))
    xs, ys, points = slice_grid(x_axis, y_axis, fixed, resolution)
    p = model.predict_success(points).reshape(len(ys), len(xs))
    confident = model.prob_above(points, eta=eta).reshape(len(ys), len(xs))
    mesh = ax.pcolormesh(xs, ys, p, cmap="cividis", vmin=0, vmax=1, shading="auto")
    ax.contourf(xs, ys, p, levels=[eta, 1.01], colors="none", hatches=["//"])
    if p.min() < eta < p.max():
        ax.contour(xs, ys, p, levels=[eta], colors="black", linewidths=1.6)
    if confident.min() < confidence < confident.max():
        ax.contour(xs, ys, confident, levels=[confidence], colors="white", linewidths=1.2, linestyles="--")
    if trials is not None and len(trials):
        ok = trials["success"].to_numpy(bool)
        ax.scatter(trials.loc[ok, x_axis], trials.loc[ok, y_axis], s=9, c=SUCCESS_COLOUR, edgecolors="none")
        ax.scatter(trials.loc[~ok, x_axis], trials.loc[~ok, y_axis], s=14, c=FAILURE_COLOUR, marker="x", lw=0.8)
    ax.set(xlabel=AXIS_LABELS[x_axis], ylabel=AXIS_LABELS[y_axis], xlim=(xs[0], xs[-1]), ylim=(ys[0], ys[-1]))
    ax.set_title(title or f"{AXIS_LABELS[y_axis]} vs {AXIS_LABELS[x_axis]}", fontsize=10)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label="p̂(x)")
    return ax


def _trials_on_panel(trials, x_axis, y_axis, fixed, kikd_trials=None):
    """Trials to draw on a panel: those matching its discrete values (ice; Kp = 1 for the gain panels)."""
    if trials is None:
        return None
    if "kp" in fixed and fixed["kp"] == 1.0 and kikd_trials is not None:
        chosen = kikd_trials
    else:
        chosen = trials
    if "ice" in fixed and x_axis != "ice" and y_axis != "ice":
        chosen = chosen[chosen["ice"] == fixed["ice"]]
    return chosen


def plot_paper_panels(model, trials=None, *, kikd_trials=None, eta: float = 0.8, confidence: float = 0.95,
                      resolution: int = 50):
    """The paper's six region panels (:data:`PAPER_PANELS`) in a 2×3 figure."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.4), constrained_layout=True)
    for ax, (title, x_axis, y_axis, fixed) in zip(axes.ravel(), PAPER_PANELS):
        shown = _trials_on_panel(trials, x_axis, y_axis, fixed, kikd_trials)
        plot_region_slice(model, x_axis, y_axis, fixed, eta=eta, confidence=confidence, trials=shown,
                          resolution=resolution, ax=ax, title=title)
    fig.colorbar(axes[0, 0].collections[0], ax=axes, shrink=0.8, label="p̂(x)")
    return fig
