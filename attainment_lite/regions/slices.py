"""Region slices: p̂ over two axes of X, the other axes held at values or spread over their
design range (the share that attains, or the largest p̂), with ice read as 0/1 or as P[ice].

The computations behind the region figures and the slicer, apart from any drawing.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pandas as pd
from scipy.stats import qmc

from ..space import AXES, DESIGN_SPACE, X_AXES
from ..validation import check_positive_int, check_real, check_seed

__all__ = ["HIDDEN_TREATMENTS", "ICE_READINGS", "check_hidden", "check_ice_reading", "check_fixed_ice", "ask_model", "free_axes", "slice_grid", "grid_points", "hidden_points", "region_map"]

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


#: How a slice reads ice, shown or held: ``"binary"`` 0 or 1, ``"probability"`` P[ice] with the mixture.
ICE_READINGS = ("binary", "probability")


_BLOCK_ROWS = 1 << 17  # rows a call to predict_success: ~5 MB of inputs


def check_hidden(hidden) -> str:
    if hidden not in HIDDEN_TREATMENTS:
        raise ValueError(f"hidden must be one of {', '.join(map(repr, HIDDEN_TREATMENTS))}; got {hidden!r}")
    return hidden


def check_ice_reading(ice) -> str:
    if not isinstance(ice, str) or ice not in ICE_READINGS:
        raise ValueError(f"ice must be 'binary' or 'probability'; got {ice!r}")
    return ice


def check_fixed_ice(x_axis: str, y_axis: str, fixed: dict, ice: str) -> None:
    """A held ice value: 0 or 1, or under ``ice="probability"`` a P[ice] in [0, 1]."""
    if "ice" in (x_axis, y_axis) or "ice" not in fixed:
        return
    if ice == "probability":
        check_real(fixed["ice"], "fixed['ice']", low=0.0, high=1.0)
    elif fixed["ice"] not in (0, 1):
        raise ValueError(f"fixed['ice'] must be 0 or 1 (ice patch absent or present); got {fixed['ice']!r} — "
                         "for a probability of ice pass ice='probability'")


def ask_model(model, points, ice: str, method: str = "predict_success", **kw) -> np.ndarray:
    """``model.<method>(points, **kw)``; under ``ice="probability"`` the mixture over the ice state.

    There the ice column holds q = P[ice], and the answer is (1 − q)·answer(ice = 0) +
    q·answer(ice = 1) -- what :class:`~attainment_lite.regions.performance_model.PerformanceModel` returns
    for ``ice="probability"`` -- so that the model itself is only ever asked at 0 and 1.
    """
    ask = getattr(model, method)
    if ice == "binary":
        return np.asarray(ask(points, **kw))
    q = points["ice"].to_numpy(dtype=float)
    no_ice, iced = (np.asarray(ask(points.assign(ice=level), **kw)) for level in (0.0, 1.0))
    return (1 - q) * no_ice + q * iced


def free_axes(x_axis: str, y_axis: str, fixed: dict) -> list[str]:
    """The hidden axes that ``fixed`` leaves free, in :data:`AXES` order."""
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
    ice = check_ice_reading(ice)
    check_fixed_ice(x_axis, y_axis, fixed, ice)
    return grid_points(x_axis, y_axis, fixed, resolution, space, ice)


def grid_points(x_axis: str, y_axis: str, fixed: dict, resolution: int, space, ice: str):
    """:func:`slice_grid` without the check of the held ice value (placeholders allowed)."""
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
    n_hidden = check_positive_int(n_hidden, "n_hidden")
    seed = check_seed(seed)
    free = free_axes(x_axis, y_axis, fixed)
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
        :class:`~attainment_lite.regions.performance_model.PerformanceModel`); it is only ever asked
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
    hidden = check_hidden(hidden)
    ice = check_ice_reading(ice)
    n_hidden = check_positive_int(n_hidden, "n_hidden")
    seed = check_seed(seed)
    check_fixed_ice(x_axis, y_axis, fixed, ice)
    if hidden == "fixed":
        xs, ys, points = grid_points(x_axis, y_axis, fixed, resolution, None, ice)
        return xs, ys, ask_model(model, points, ice).reshape(len(ys), len(xs))
    spread = hidden_points(x_axis, y_axis, fixed, n_hidden, seed)
    xs, ys, cells = grid_points(x_axis, y_axis, {**fixed, **dict.fromkeys(spread, np.nan)}, resolution, None, ice)
    cells, settings = cells.to_numpy(), spread.to_numpy()
    columns = [AXES.index(a) for a in spread]
    per_block = max(1, _BLOCK_ROWS // len(settings))
    values = np.empty(len(cells))
    for lo in range(0, len(cells), per_block):
        block = np.repeat(cells[lo:lo + per_block], len(settings), axis=0)
        block[:, columns] = np.tile(settings, (len(block) // len(settings), 1))
        p = ask_model(model, pd.DataFrame(block, columns=list(AXES)), ice).reshape(-1, len(settings))
        values[lo:lo + per_block] = (p >= eta).mean(axis=1) if hidden == "share" else p.max(axis=1)
    return xs, ys, values.reshape(len(ys), len(xs))

