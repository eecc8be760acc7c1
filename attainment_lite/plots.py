"""Figures of the book: simulator views, trajectories, success-rate curves and region slices.

Colours are Okabe–Ito (colour-blind safe). Each function draws on the axes it is
given (or makes them) and returns them, so chapters compose figures.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OKABE_ITO", "SURFACE_COLOURS", "show_images", "plot_image_grid", "plot_traversal", "plot_mi_matrix",
           "plot_trajectories", "plot_success_curve", "plot_effect_signatures", "PAPER_PANELS",
           "PAPER_WORKED_GAINS", "HIDDEN_TREATMENTS", "TRIAL_MARKS", "ICE_READINGS", "slice_grid", "hidden_points", "region_map",
           "plot_region_slice", "plot_paper_panels"]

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
    axes = _axes(ax, 2, figsize=(7.4, 3.2), constrained_layout=True)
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

#: How the region slices draw outcomes: failures red (Paul Tol's vibrant red, colour-blind safe),
#: successes grey with a dark edge (the paper's reading).
FAILURE_COLOUR, SUCCESS_COLOUR, SUCCESS_EDGE = "#CC3311", "#D0D0D0", "#333333"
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
#: The paper's worked values of the hidden gains: the panels fix them under ``hidden="fixed"``
#: and range over them otherwise, keeping only the values their titles name.
PAPER_WORKED_GAINS = {"ki": 1e-5, "kd": 0.0}

#: How a slice treats the axes it does not show, each in a sentence for a figure caption.
HIDDEN_TREATMENTS = {
    "fixed": ("Shading (white to grey): p̂(x) with each axis not shown held at one value; light blue with a "
              "black edge: the attainment region p̂ ≥ η; dark dashes: the probabilistic reading "
              "P[p̂ > η] ≥ the confidence level."),
    "share": ("Shading (white to purple): the share of the design range of the axes named after “share over” "
              "in each title (a scrambled Sobol set, ice taken as 0 and 1) at which p̂ ≥ η; light blue with a "
              "black edge: share 1, every such setting attains; dark dots: share 0.5."),
    "max": ("Shading (white to grey): the largest p̂ over the design range of the axes named after “max p̂ "
            "over” in each title (a scrambled Sobol set, ice taken as 0 and 1); light blue with a black edge: "
            "max p̂ ≥ η, some such setting attains (the region's projection)."),
}
#: What the marks on a slice are, a sentence for a caption.
TRIAL_MARKS = "Red crosses: failed trials; grey dots with a dark edge: successful trials."
#: How a slice reads ice, shown or held: ``"binary"`` 0 or 1, ``"probability"`` P[ice] with the mixture.
ICE_READINGS = ("binary", "probability")
_TITLE_PREFIX = {"share": "share over", "max": "max p̂ over"}
#: Light maps, so that the trials and the region's fill stay visible over them.
_COLOUR_MAPS = {"fixed": ("#FFFFFF", "#A8A8A8"), "share": ("#FFFFFF", "#B9A3CF"), "max": ("#FFFFFF", "#A8A8A8")}
#: The region's fill (Paul Tol's light cyan, colour-blind safe) and the panels' font sizes (pt).
REGION_FILL = "#88CCEE"
_FONT = {"title": 10.5, "label": 10.5, "tick": 9.5}
_BLOCK_ROWS = 1 << 17  # rows a call to predict_success: ~5 MB of inputs
_BAND_GAP = 1e-3  # contours cross between two ice bands within this distance of their common edge


def _colour_label(hidden: str, eta: float) -> str:
    return {"fixed": "p̂(x)", "share": f"share of hidden range with p̂ ≥ {eta:g}",
            "max": "max p̂ over hidden range"}[hidden]


def _check_hidden(hidden) -> str:
    if hidden not in HIDDEN_TREATMENTS:
        raise ValueError(f"hidden must be one of {', '.join(map(repr, HIDDEN_TREATMENTS))}; got {hidden!r}")
    return hidden


def _check_ice(ice) -> str:
    if not isinstance(ice, str) or ice not in ICE_READINGS:
        raise ValueError(f"ice must be 'binary' or 'probability'; got {ice!r}")
    return ice


def _check_fixed_ice(x_axis: str, y_axis: str, fixed: dict, ice: str) -> None:
    """A held ice value: 0 or 1, or under ``ice="probability"`` a P[ice] in [0, 1]."""
    from .validation import check_real

    if "ice" in (x_axis, y_axis) or "ice" not in fixed:
        return
    if ice == "probability":
        check_real(fixed["ice"], "fixed['ice']", low=0.0, high=1.0)
    elif fixed["ice"] not in (0, 1):
        raise ValueError(f"fixed['ice'] must be 0 or 1 (ice patch absent or present); got {fixed['ice']!r} — "
                         "for a probability of ice pass ice='probability'")


def _ask(model, points, ice: str, method: str = "predict_success", **kw) -> np.ndarray:
    """``model.<method>(points, **kw)``; under ``ice="probability"`` the mixture over the ice state.

    There the ice column holds q = P[ice], and the answer is (1 − q)·answer(ice = 0) +
    q·answer(ice = 1) -- what :class:`~attainment_lite.regions.PerformanceModel` returns
    for ``ice="probability"`` -- so that the model itself is only ever asked at 0 and 1.
    """
    ask = getattr(model, method)
    if ice == "binary":
        return np.asarray(ask(points, **kw))
    q = points["ice"].to_numpy(dtype=float)
    no_ice, iced = (np.asarray(ask(points.assign(ice=level), **kw)) for level in (0.0, 1.0))
    return (1 - q) * no_ice + q * iced


def _free_axes(x_axis: str, y_axis: str, fixed: dict) -> list[str]:
    """The hidden axes that ``fixed`` leaves free, in :data:`AXES` order."""
    from .space import AXES

    return [a for a in AXES if a not in (x_axis, y_axis) and a not in fixed]


def slice_grid(x_axis: str, y_axis: str, fixed: dict, resolution: int = 60, space=None, *, ice: str = "binary"):
    """A grid over two axes of X with the other axes fixed: (xs, ys, table of points).

    Parameters
    ----------
    x_axis, y_axis : str
        The shown axes: ``resolution`` points each over their ranges in ``space``
        (default :data:`~attainment_lite.space.DESIGN_SPACE`) -- but a shown ice axis
        holds just its two values, 0 and 1, unless ``ice="probability"``.
    fixed : dict
        A value for every hidden axis; hidden ice must be 0 or 1 unless
        ``ice="probability"``.
    ice : {"binary", "probability"}, default "binary"
        ``"probability"`` reads ice as P[ice] in [0, 1]: a shown ice axis gets
        ``resolution`` points and a held one any value in [0, 1]. Such points are
        for a mixture over the ice state (:func:`region_map`), not for a model
        defined at ice 0 and 1 only.
    """
    ice = _check_ice(ice)
    _check_fixed_ice(x_axis, y_axis, fixed, ice)
    return _grid(x_axis, y_axis, fixed, resolution, space, ice)


def _grid(x_axis: str, y_axis: str, fixed: dict, resolution: int, space, ice: str):
    """:func:`slice_grid` without the check of the held ice value (placeholders allowed)."""
    import pandas as pd

    from .space import AXES, DESIGN_SPACE

    space = DESIGN_SPACE if space is None else space
    if x_axis == y_axis:
        raise ValueError(f"the two axes must differ; both are {x_axis!r}")
    missing = [a for a in AXES if a not in (x_axis, y_axis) and a not in fixed]
    if missing:
        raise ValueError(f"fixed must give a value for every hidden axis; missing {missing}")

    def values(axis):
        lo, hi = space[axis]
        if axis == "ice" and ice == "binary":
            return np.arange(lo, hi + 1, dtype=float)
        return np.linspace(lo, hi, resolution)

    xs, ys = values(x_axis), values(y_axis)
    gx, gy = np.meshgrid(xs, ys)
    points = pd.DataFrame({a: np.full(gx.size, float(fixed[a])) for a in AXES if a not in (x_axis, y_axis)})
    points[x_axis], points[y_axis] = gx.ravel(), gy.ravel()
    return xs, ys, points[list(AXES)]


def hidden_points(x_axis: str, y_axis: str, fixed: dict, n_hidden: int = 64, seed: int = 0):
    """The settings of the free hidden axes that ``"share"`` and ``"max"`` range over.

    Parameters
    ----------
    x_axis, y_axis : str
        The shown axes.
    fixed : dict
        Hidden axes held at a value; the other hidden axes are free.
    n_hidden : int
        Points of a scrambled Sobol set over the free continuous axes' design
        ranges (a power of two keeps the set balanced).
    seed : int
        Seed of the scrambling.

    Returns
    -------
    pandas.DataFrame
        One column per free axis. A free discrete axis (ice) is enumerated, 0 and
        1 exactly, each Sobol point paired with each value, so the share weighs
        them equally and the model never sees a fractional indicator:
        ``n_hidden`` rows, twice that with ice free (just ice's two values when
        no continuous axis is free).
    """
    import itertools
    import warnings

    import pandas as pd
    from scipy.stats import qmc

    from .space import AXES, DESIGN_SPACE, X_AXES
    from .validation import check_positive_int, check_seed

    n_hidden = check_positive_int(n_hidden, "n_hidden")
    seed = check_seed(seed)
    free = _free_axes(x_axis, y_axis, fixed)
    if not free:
        held = [a for a in AXES if a not in (x_axis, y_axis)]
        raise ValueError(f"fixed holds every hidden axis ({', '.join(held)}), so there is nothing to range over; "
                         "use hidden='fixed'")
    continuous = [a for a in free if not X_AXES[a].discrete]
    discrete = [a for a in free if X_AXES[a].discrete]
    if continuous:
        sampler = qmc.Sobol(d=len(continuous), scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():
            # Any n is a valid set; a power of two is only better balanced.
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            u = sampler.random(n_hidden)
        lows, highs = np.array([DESIGN_SPACE[a] for a in continuous], dtype=float).T
        sobol = lows + u * (highs - lows)
    else:
        sobol = np.empty((1, 0))
    levels = np.array(list(itertools.product(
        *(np.arange(DESIGN_SPACE[a][0], DESIGN_SPACE[a][1] + 1) for a in discrete))), dtype=float)
    table = np.hstack([np.repeat(sobol, len(levels), axis=0), np.tile(levels, (len(sobol), 1))])
    return pd.DataFrame(table, columns=continuous + discrete)[free]


def region_map(model, x_axis: str, y_axis: str, fixed: dict, *, hidden: str = "fixed", eta: float = 0.8,
               resolution: int = 60, n_hidden: int = 64, seed: int = 0, ice: str = "binary"):
    """The value a region slice shades, on its grid: (xs, ys, values of shape (len(ys), len(xs))).

    Parameters
    ----------
    model
        Anything with ``predict_success(X)`` (e.g. a fitted
        :class:`~attainment_lite.regions.PerformanceModel`); it is only ever asked
        at ice 0 or 1.
    x_axis, y_axis : str
        The shown axes, on ``resolution`` points each over their design ranges; a
        shown ice axis is its two values 0 and 1 (see ``ice``).
    fixed : dict
        Values of hidden axes. ``"fixed"`` needs every hidden axis; ``"share"``
        and ``"max"`` hold the ones given and range over the others.
    hidden : {"fixed", "share", "max"}
        ``"fixed"``: p̂ on the slice. ``"share"``: the share of
        :func:`hidden_points` at which p̂ ≥ η, in [0, 1] -- how much of the hidden
        range attains. ``"max"``: the largest p̂ over them -- the region's
        projection, ≥ η where some hidden setting attains. See
        :data:`HIDDEN_TREATMENTS`.
    eta : float
        The region's threshold (used by ``"share"``).
    n_hidden, seed : int
        Size and seed of the hidden set (see :func:`hidden_points`).
    ice : {"binary", "probability"}, default "binary"
        ``"binary"``: ice is 0 or 1, shown or held. ``"probability"``: ice (a
        shown axis of ``resolution`` points, or a held value) is q = P[ice], and p̂
        is the mixture (1 − q)·p̂(ice = 0) + q·p̂(ice = 1), the success probability
        when the ramp is iced with probability q; ``"share"`` and ``"max"`` take
        each hidden setting's mixture.
    """
    import pandas as pd

    from .space import AXES
    from .validation import check_positive_int, check_seed

    hidden = _check_hidden(hidden)
    ice = _check_ice(ice)
    n_hidden = check_positive_int(n_hidden, "n_hidden")
    seed = check_seed(seed)
    _check_fixed_ice(x_axis, y_axis, fixed, ice)
    if hidden == "fixed":
        xs, ys, points = _grid(x_axis, y_axis, fixed, resolution, None, ice)
        return xs, ys, _ask(model, points, ice).reshape(len(ys), len(xs))
    spread = hidden_points(x_axis, y_axis, fixed, n_hidden, seed)
    xs, ys, cells = _grid(x_axis, y_axis, {**fixed, **dict.fromkeys(spread, np.nan)}, resolution, None, ice)
    cells, settings = cells.to_numpy(), spread.to_numpy()
    columns = [AXES.index(a) for a in spread]
    per_block = max(1, _BLOCK_ROWS // len(settings))
    values = np.empty(len(cells))
    for lo in range(0, len(cells), per_block):
        block = np.repeat(cells[lo:lo + per_block], len(settings), axis=0)
        block[:, columns] = np.tile(settings, (len(block) // len(settings), 1))
        p = _ask(model, pd.DataFrame(block, columns=list(AXES)), ice).reshape(-1, len(settings))
        values[lo:lo + per_block] = (p >= eta).mean(axis=1) if hidden == "share" else p.max(axis=1)
    return xs, ys, values.reshape(len(ys), len(xs))


def _band_edges(levels: np.ndarray) -> np.ndarray:
    """Two coordinates a hair inside each ice band [level − ½, level + ½], for contours."""
    return np.repeat(levels, 2) + np.tile([-0.5 + _BAND_GAP, 0.5 - _BAND_GAP], len(levels))


def _dress_axis(ax, which: str, axis: str, coords: np.ndarray, ice: str) -> None:
    """Label and limit one axis of a slice: a binary ice axis is its bands, ticked "no ice" and "ice"."""
    set_lim, set_label, set_ticks = ((ax.set_xlim, ax.set_xlabel, ax.set_xticks) if which == "x"
                                     else (ax.set_ylim, ax.set_ylabel, ax.set_yticks))
    if axis == "ice" and ice == "binary":
        set_lim(coords[0] - 0.5, coords[-1] + 0.5)
        set_ticks(coords, [SURFACE_LABELS[int(c)] for c in coords])
        set_label(AXIS_LABELS[axis])
    else:
        from matplotlib.ticker import MaxNLocator

        pad = 0.04 * (coords[-1] - coords[0]) if axis == "ice" else 0.0  # trials at P[ice] 0 and 1 off the frame
        set_lim(coords[0] - pad, coords[-1] + pad)
        set_label("P[ice]" if axis == "ice" else AXIS_LABELS[axis])
        (ax.xaxis if which == "x" else ax.yaxis).set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))


def plot_region_slice(model, x_axis: str, y_axis: str, fixed: dict, *, eta: float = 0.8, confidence: float = 0.95,
                      trials=None, resolution: int = 60, ax=None, title: str | None = None, colorbar: bool = False,
                      hidden: str = "fixed", n_hidden: int = 64, seed: int = 0, ice: str = "binary"):
    """One 2-D slice of the attainment region with the trials on it.

    The paper's panels leave the axes not shown unrestricted; a slice can fix
    them or range over their design ranges (:func:`region_map`), as ``hidden``
    says. In every treatment the light blue area with a black edge is what
    attains (the paper's reading: the region as a fill with its boundary):

    * ``"fixed"``: shading p̂(x) (white to grey); light blue with a black edge,
      p̂ ≥ η; dark dashes, the probabilistic reading P[p̂ > η] ≥ confidence.
    * ``"share"``: shading the share of the hidden range with p̂ ≥ η (white to
      purple, a different map because it is not a probability of success); light
      blue, share 1, every hidden setting attains; dark dots, share 0.5.
    * ``"max"``: shading the largest p̂ over the hidden range (as p̂); light blue,
      max p̂ ≥ η, some hidden setting attains.

    ``"share"`` and ``"max"`` add a second title line naming the axes they
    range over, and draw no probabilistic reading (``confidence`` is unused).
    Trials are drawn as failures (red crosses) and successes (grey dots with a dark
    edge), over a light shading so that both stay visible (:data:`TRIAL_MARKS`).

    A shown ice axis is drawn as what it is, two bands, "no ice" (cells over
    [−0.5, 0.5]) and "ice" ([0.5, 1.5]), whose boundaries step between them.
    ``ice="probability"`` draws it instead as a continuous axis of P[ice] with
    the mixture of the two states (see :func:`region_map`); the probabilistic
    reading is then the same mixture of P[p̂ > η].
    """
    ax = _axes(ax, figsize=(4.2, 3.6))
    xs, ys, values = region_map(model, x_axis, y_axis, fixed, hidden=hidden, eta=eta, resolution=resolution,
                                n_hidden=n_hidden, seed=seed, ice=ice)
    # With equal-size coordinates "auto" shading centres a cell on each grid point: an ice band spans level ± ½.
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list(f"light_{hidden}", _COLOUR_MAPS[hidden])
    mesh = ax.pcolormesh(xs, ys, values, cmap=cmap, vmin=0, vmax=1, shading="auto")
    # Contours interpolate between grid points; each ice band gets its own rows, so none crosses a band.
    cx, cy, spread = xs, ys, (lambda v: v)
    if ice == "binary" and x_axis == "ice":
        cx, spread = _band_edges(xs), (lambda v: np.repeat(v, 2, axis=1))
    elif ice == "binary" and y_axis == "ice":
        cy, spread = _band_edges(ys), (lambda v: np.repeat(v, 2, axis=0))
    # A share is a mean of booleans: exactly 1.0 where every hidden setting attains, so outline just below 1.
    level = 1 - 1e-9 if hidden == "share" else eta
    ax.contourf(cx, cy, spread(values), levels=[level, 1.01], colors=[REGION_FILL], alpha=0.55)
    if values.min() < level < values.max():
        ax.contour(cx, cy, spread(values), levels=[level], colors="black", linewidths=1.6)
    if hidden == "fixed":
        _, _, points = _grid(x_axis, y_axis, fixed, resolution, None, ice)
        confident = _ask(model, points, ice, "prob_above", eta=eta).reshape(len(ys), len(xs))
        if confident.min() < confidence < confident.max():
            ax.contour(cx, cy, spread(confident), levels=[confidence], colors="#444444", linewidths=1.2,
                       linestyles="--")
    elif hidden == "share" and values.min() < 0.5 < values.max():
        ax.contour(cx, cy, spread(values), levels=[0.5], colors="#444444", linewidths=1.4, linestyles=":")
    if trials is not None and len(trials):
        ok = trials["success"].to_numpy(bool)
        ax.scatter(trials.loc[ok, x_axis], trials.loc[ok, y_axis], s=16, c=SUCCESS_COLOUR, edgecolors=SUCCESS_EDGE,
                   linewidths=0.6, zorder=3)
        ax.scatter(trials.loc[~ok, x_axis], trials.loc[~ok, y_axis], s=22, c=FAILURE_COLOUR, marker="x", lw=1.1,
                   zorder=3)
    _dress_axis(ax, "x", x_axis, xs, ice)
    _dress_axis(ax, "y", y_axis, ys, ice)
    title = title or f"{AXIS_LABELS[y_axis]} vs {AXIS_LABELS[x_axis]}"
    if hidden != "fixed":
        names = ", ".join(AXIS_LABELS[a].split(" (")[0] for a in _free_axes(x_axis, y_axis, fixed))
        title = f"{title}\n{_TITLE_PREFIX[hidden]} {names}"
    ax.set_title(title, fontsize=_FONT["title"])
    ax.xaxis.label.set_size(_FONT["label"])
    ax.yaxis.label.set_size(_FONT["label"])
    ax.tick_params(labelsize=_FONT["tick"])
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=_colour_label(hidden, eta))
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
                      resolution: int = 50, hidden: str = "fixed", n_hidden: int = 64, seed: int = 0,
                      ice: str = "binary"):
    """The paper's six region panels (:data:`PAPER_PANELS`), two a row (3×2) at the page's width.

    ``hidden="fixed"`` holds the axes not shown at the panels' values;
    ``"share"`` and ``"max"`` keep the values each title names and range over
    the hidden gains that the paper fixes at its worked values
    (:data:`PAPER_WORKED_GAINS`); see :func:`plot_region_slice`.

    The paper's Kp-vs-ice and ice-vs-angle panels have a continuous ice axis
    because its ice feature was a mapped latent (1.09 at its worked point), not
    an indicator. Here ice is 0 or 1, so by default (``ice="binary"``) those
    panels draw two bands, no ice and ice, and the model is asked nowhere else.
    ``ice="probability"`` draws a continuous axis of P[ice] with the mixture
    (1 − q)·p̂(ice = 0) + q·p̂(ice = 1): the success probability when the ramp is
    iced with probability q -- a statement about uncertain ice, not the paper's
    latent scale.
    """
    import matplotlib.pyplot as plt

    hidden = _check_hidden(hidden)
    ice = _check_ice(ice)
    # Two panels a row at the page's width (about 7 in): the fonts are read at their size.
    fig, axes = plt.subplots(3, 2, figsize=(7.4, 10.6), constrained_layout=True)
    for ax, (title, x_axis, y_axis, fixed) in zip(axes.ravel(), PAPER_PANELS):
        if hidden != "fixed":
            fixed = {a: v for a, v in fixed.items() if a not in PAPER_WORKED_GAINS}
        shown = _trials_on_panel(trials, x_axis, y_axis, fixed, kikd_trials)
        plot_region_slice(model, x_axis, y_axis, fixed, eta=eta, confidence=confidence, trials=shown,
                          resolution=resolution, ax=ax, title=title, hidden=hidden, n_hidden=n_hidden, seed=seed,
                          ice=ice)
    bar = fig.colorbar(axes[0, 0].collections[0], ax=axes, shrink=0.6, label=_colour_label(hidden, eta))
    bar.ax.yaxis.label.set_size(_FONT["label"])
    return fig


#: How a fix is drawn on a slice, a sentence for a caption.
FIX_MARKS = ("Arrow: the fix, from the failing point (open circle) to the fixed one (filled circle); "
             "a dashed arrow: the best point found where no fix exists.")


def draw_fix(ax, fix, x_axis: str, y_axis: str, *, colour: str | None = None, label: str | None = None):
    """Draw a fix on a slice, as the paper's figures do: an arrow from x to the fixed point.

    ``fix`` is an :class:`attainment_lite.fixes.Fix` (anything with ``x``, ``x_fix`` and
    ``found``); both points are drawn in the slice's coordinates, so the slice should
    hold the axes it does not show at the fix's values.
    """
    from .space import AXES

    for axis in (x_axis, y_axis):
        if axis not in AXES:
            raise ValueError(f"{axis!r} is not an axis of X {list(AXES)}")
    colour = colour or OKABE_ITO["vermillion"]
    x0, y0 = fix.x[x_axis], fix.x[y_axis]
    x1, y1 = fix.x_fix[x_axis], fix.x_fix[y_axis]
    style = "-" if fix.found else "--"
    ax.annotate("", xy=(x1, y1), xytext=(x0, y0), zorder=6,
                arrowprops=dict(arrowstyle="-|>", color=colour, lw=2.0, linestyle=style, shrinkA=4, shrinkB=4))
    ax.plot([x0], [y0], "o", mfc="white", mec=colour, mew=2, ms=8, zorder=7)
    ax.plot([x1], [y1], "o", color=colour, ms=7, zorder=7, label=label)
    return ax
