"""The book's map: its chapters as stages of one data flow, drawn with matplotlib.

Drawn from the table of contents, so the figure in the introduction always shows
which chapters the book has now; stages whose chapter is not written yet are drawn
dashed and marked as planned.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Stage", "STAGES", "FLOWS", "draw_book_map"]


@dataclass(frozen=True)
class Stage:
    """One stage of the pipeline and the chapter that teaches it."""

    chapter: str  # file stem under book/
    title: str
    detail: str  # what goes in and what comes out
    xy: tuple[float, float]  # box centre in axes units


STAGES = (
    Stage("simulation", "Simulation", "PyBullet Husky, ramp, ice;\nPID trials → trials table", (0.15, 0.76)),
    Stage("features", "Beta-VAE features", "camera images → latents\n→ chosen z = (ice, angle)", (0.15, 0.22)),
    Stage("regions", "Attainment regions", "GP p̂(z, θ) → region\n{x : p̂(x) ≥ η}", (0.50, 0.76)),
    Stage("mapping", "Sim → physical", "labelled physical images\n→ map of z → p̂", (0.50, 0.22)),
    Stage("measured", "Measured data", "what the sim gets wrong,\nnamed cause, extended sim", (0.85, 0.76)),
    Stage("fixes", "Fixes", "adaptive (θ only),\ncounterfactual (z only)", (0.85, 0.22)),
)

#: Data flow between stages (from chapter, to chapter, what travels). The layout has
#: one diagonal per gap between columns, so no two arrows cross.
FLOWS = (
    ("simulation", "regions", "trials"),
    ("simulation", "features", "images"),
    ("features", "regions", "z"),
    ("features", "mapping", "latents"),
    ("regions", "measured", "p̂(x)"),
    ("regions", "fixes", "region"),
    ("mapping", "fixes", "physical z"),
)

# Okabe–Ito colours (colour-blind safe).
_PRESENT, _PLANNED, _EDGE = "#56B4E9", "#EEEEEE", "#0072B2"
_BOX_W, _BOX_H = 0.25, 0.30


def _arrow_ends(src, dst):
    """Arrow start and end on the boxes' edges: sideways, up/down, or corner to corner for a diagonal."""
    (x0, y0), (x1, y1) = src, dst
    w, h = _BOX_W / 2, _BOX_H / 2
    if abs(y1 - y0) < 1e-9:
        return (x0 + w, y0), (x1 - w, y1)
    if abs(x1 - x0) < 1e-9:
        sign = 1 if y1 < y0 else -1
        return (x0, y0 - sign * h), (x1, y1 + sign * h)
    up = 1 if y1 > y0 else -1
    return (x0 + w, y0 + up * h * 0.55), (x1 - w, y1 - up * h * 0.55)


def draw_book_map(present_chapters, ax=None):
    """Draw the pipeline; ``present_chapters`` is the set of chapter stems in the book.

    Returns the matplotlib Axes. Every label sits beside its arrow on a white ground,
    inside the figure and clear of the boxes (``tests/test_booktools.py`` checks it).
    """
    # deferred: pyplot costs about 0.7 s at import
    # deferred: pyplot costs about 0.7 s at import
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch
    import matplotlib.pyplot as plt

    present = set(present_chapters)
    if ax is None:
        _, ax = plt.subplots(figsize=(9.5, 4.6))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    w, h = _BOX_W, _BOX_H
    where = {s.chapter: s.xy for s in STAGES}
    for stage in STAGES:
        x, y = stage.xy
        written = stage.chapter in present
        ax.add_patch(FancyBboxPatch(
            (x - w / 2, y - h / 2), w, h,
            boxstyle="round,pad=0.01,rounding_size=0.02",
            facecolor=_PRESENT if written else _PLANNED,
            edgecolor=_EDGE if written else "#888888",
            linestyle="-" if written else "--",
            linewidth=1.4,
        ))
        ax.text(x, y + 0.08, stage.title, ha="center", va="center", fontsize=10.5, weight="bold", gid="title")
        ax.text(x, y - 0.03, stage.detail, ha="center", va="center", fontsize=8.5, gid="detail")
        if not written:
            ax.text(x, y - 0.115, "planned", ha="center", va="center", fontsize=8, style="italic",
                    color="#555555", gid="detail")
    for src, dst, label in FLOWS:
        start, end = _arrow_ends(where[src], where[dst])
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=12, color="#333333", lw=1.1))
        mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
        if abs(end[0] - start[0]) < 1e-9:  # vertical: label to the right of the line
            where_text = dict(xy=(mx + 0.012, my), ha="left", va="center")
        elif abs(end[1] - start[1]) < 1e-9:  # horizontal: on the side away from the diagonals
            above = my > 0.5
            where_text = dict(xy=(mx, my + (0.03 if above else -0.03)), ha="center", va="bottom" if above else "top")
        else:  # diagonal: beside the line, on the side away from the column's other arrow
            where_text = dict(xy=(mx + 0.025, my), ha="left", va="center")
        (tx, ty) = where_text.pop("xy")
        ax.text(tx, ty, label, fontsize=8, style="italic", color="#333333", gid="flow",
                bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none"), **where_text)
    return ax
