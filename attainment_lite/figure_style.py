"""The book's figure style, one home for every family of figures: colour-blind-safe colours
(Okabe–Ito), the surfaces' and the failure reasons' colours, how trials are marked, the axes'
labels with units, and new axes when a figure function is given none.
"""

from __future__ import annotations

__all__ = ["OKABE_ITO", "SURFACE_COLOURS", "SURFACE_LABELS", "REASON_COLOURS", "axes_or_new", "FAILURE_COLOUR", "SUCCESS_COLOUR", "SUCCESS_EDGE", "AXIS_LABELS"]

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


def axes_or_new(ax, n=1, **kw):
    """``ax`` when given, else ``n`` new axes in one row (so a figure function draws where it is told)."""
    # pyplot chooses a backend on import; modules that read only the colours need not pay for it.
    # deferred: pyplot costs about 0.7 s at import
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax
    _, ax = plt.subplots(1, n, **kw)
    return ax


#: How the region slices draw outcomes: failures red (Paul Tol's vibrant red, colour-blind safe),
#: successes grey with a dark edge (the paper's reading).
FAILURE_COLOUR, SUCCESS_COLOUR, SUCCESS_EDGE = "#CC3311", "#D0D0D0", "#333333"


AXIS_LABELS = {"ice": "ice", "angle_deg": "ramp angle (°)", "kp": "Kp", "ki": "Ki (1/s)", "kd": "Kd (s)"}

