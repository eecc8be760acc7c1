"""Figures of the fixes chapter: a fix drawn on a region slice as the paper's figures draw it.
"""

from __future__ import annotations

from ..figure_style import OKABE_ITO
from ..space import AXES

__all__ = ["FIX_MARKS", "draw_fix"]

#: How a fix is drawn on a slice, a sentence for a caption.
FIX_MARKS = ("Arrow: the fix, from the failing point (open circle) to the fixed one (filled circle); "
             "a dashed arrow: the best point found where no fix exists.")


def draw_fix(ax, fix, x_axis: str, y_axis: str, *, colour: str | None = None, label: str | None = None):
    """Draw a fix on a slice, as the paper's figures do: an arrow from x to the fixed point.

    ``fix`` is an :class:`attainment_lite.fixes.fix.Fix` (anything with ``x``, ``x_fix`` and
    ``found``); both points are drawn in the slice's coordinates, so the slice should
    hold the axes it does not show at the fix's values.
    """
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

