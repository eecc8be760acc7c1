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
    Stage("simulation", "Simulation", "PyBullet Husky, ramp, ice\nPID trials → trials table", (0.15, 0.78)),
    Stage("features", "Beta-VAE features", "camera images → latents\n→ chosen z = (ice, angle)", (0.15, 0.30)),
    Stage("regions", "Attainment regions", "GP p̂(z, θ) → region\n{x : p̂(x) ≥ η}", (0.50, 0.78)),
    Stage("mapping", "Sim → physical", "4 physical images\n→ linear map of z", (0.50, 0.30)),
    Stage("fixes", "Fixes", "adaptive (θ only)\ncounterfactual (z only)", (0.85, 0.78)),
    Stage("measured", "Measured data", "what the sim gets wrong,\nnamed cause, extended sim", (0.85, 0.30)),
)

#: Data flow between stages (from chapter, to chapter, what travels).
FLOWS = (
    ("simulation", "regions", "trials"),
    ("simulation", "features", "images"),
    ("features", "regions", "z"),
    ("features", "mapping", "latents"),
    ("regions", "fixes", "region"),
    ("mapping", "fixes", "physical z"),
    ("regions", "measured", "p̂(x)"),
)

# Okabe–Ito colours (colour-blind safe).
_PRESENT, _PLANNED, _EDGE = "#56B4E9", "#DDDDDD", "#0072B2"


def draw_book_map(present_chapters, ax=None):
    """Draw the pipeline; ``present_chapters`` is the set of chapter stems in the book.

    Returns the matplotlib Axes.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    present = set(present_chapters)
    if ax is None:
        _, ax = plt.subplots(figsize=(9.5, 4.6))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    w, h = 0.26, 0.30
    where = {s.chapter: s.xy for s in STAGES}
    for stage in STAGES:
        x, y = stage.xy
        written = stage.chapter in present
        box = FancyBboxPatch(
            (x - w / 2, y - h / 2), w, h,
            boxstyle="round,pad=0.01,rounding_size=0.02",
            facecolor=_PRESENT if written else _PLANNED,
            edgecolor=_EDGE if written else "#888888",
            linestyle="-" if written else "--",
            linewidth=1.4,
        )
        ax.add_patch(box)
        title = stage.title if written else f"{stage.title} (planned)"
        ax.text(x, y + 0.07, title, ha="center", va="center", fontsize=10.5, weight="bold")
        ax.text(x, y - 0.05, stage.detail, ha="center", va="center", fontsize=8.5)
    for src, dst, label in FLOWS:
        (x0, y0), (x1, y1) = where[src], where[dst]
        # Leave the arrow at the box edges, horizontally or vertically.
        if abs(y1 - y0) < 1e-9:
            start, end = (x0 + w / 2, y0), (x1 - w / 2, y1)
        elif abs(x1 - x0) < 1e-9:
            start, end = (x0, y0 - h / 2 * (1 if y1 < y0 else -1)), (x1, y1 + h / 2 * (1 if y1 < y0 else -1))
        else:
            start = (x0 + w / 2, y0 + (h / 4 if y1 > y0 else -h / 4))
            end = (x1 - w / 2, y1 - (h / 4 if y1 > y0 else -h / 4))
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=12, color="#333333", lw=1.1))
        mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
        ax.text(mx, my + 0.025, label, ha="center", va="bottom", fontsize=8, style="italic", color="#333333")
    return ax
