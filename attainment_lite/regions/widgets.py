"""An interactive slicer of the attainment region (ipywidgets).

Pick the two axes to show; sliders set the three hidden axes and η (ice, an
indicator, by a "no ice" / "ice" toggle); the figure redraws. Where no kernel
runs — the HTML book — the same output carries a static PNG of the slice at the
default values, which the book shows instead of the widget
(``nb_mime_priority_overrides`` in ``_config.yml``).
"""

from __future__ import annotations

import base64
import io

import ipywidgets as w

from ..space import AXES, DESIGN_SPACE
from .figures import plot_region_slice
from .slices import ICE_READINGS

__all__ = ["RegionSlicer", "DEFAULT_VALUES"]

#: Values of the hidden axes when the slicer opens: the paper's worked case.
DEFAULT_VALUES = {"ice": 1, "angle_deg": 13.5, "kp": 0.5, "ki": 1e-5, "kd": 0.0}


def _ice_control(value, ice):
    """A "no ice" / "ice" toggle; under ``ice="probability"`` a slider of P[ice]."""
    if ice == "probability":
        return w.FloatSlider(value=value, min=0.0, max=1.0, step=0.05, description="P[ice]",
                             continuous_update=False)
    if value not in (0, 1):
        raise ValueError(f"values['ice'] must be 0 or 1 (ice patch absent or present); got {value!r} — "
                         "for a probability of ice pass ice='probability'")
    return w.ToggleButtons(options=[("no ice", 0), ("ice", 1)], value=int(value), description="ice")


#: The slice's PNG: drawn at this size (in) and density, shown at the size in CSS pixels, so it stays sharp.
FIGSIZE_IN, DPI, SHOWN_WIDTH_PX = (5.4, 4.2), 150, 540


def _slider(axis, value, space):
    lo, hi = space[axis]
    step = (hi - lo) / 200
    # scientific, like the title's 1e-05 ("0.0000" hid the paper's Ki = 1e-5)
    fmt = ".2e" if hi <= 0.05 else ".2f"
    return w.FloatSlider(value=value, min=lo, max=hi, step=step, description=axis, readout_format=fmt,
                         continuous_update=False)


class RegionSlicer(w.VBox):
    """Slicer of a fitted :class:`~attainment_lite.regions.performance_model.PerformanceModel`.

    Parameters
    ----------
    model : PerformanceModel
        A fitted performance model.
    trials : pandas.DataFrame, optional
        Trials to draw on the slice (those with the hidden ice value, or under
        ``ice="probability"`` with the likelier one).
    x_axis, y_axis : str
        Axes shown when the slicer opens.
    values : dict, optional
        Opening values of the hidden axes (default :data:`DEFAULT_VALUES`).
    eta : float
        Opening threshold η.
    resolution : int
        Grid points per shown axis.
    ice : {"binary", "probability"}, default "binary"
        ``"binary"``: ice is a "no ice" / "ice" toggle, and a shown ice axis two
        bands. ``"probability"``: a "P[ice]" slider over [0, 1], and the slice the
        mixture (1 − q)·p̂(ice = 0) + q·p̂(ice = 1) -- the success probability
        when the ramp is iced with probability q (see
        :func:`attainment_lite.regions.slices.region_map`).
    """

    def __init__(self, model, trials=None, x_axis="angle_deg", y_axis="kp", values=None, eta=0.8,
                 resolution=50, *, ice="binary"):
        if x_axis not in AXES or y_axis not in AXES or x_axis == y_axis:
            raise ValueError(f"x_axis and y_axis must be two different names of {AXES}; got {x_axis!r}, {y_axis!r}")
        if not isinstance(ice, str) or ice not in ICE_READINGS:
            raise ValueError(f"ice must be 'binary' or 'probability'; got {ice!r}")
        self._model, self._trials, self._resolution, self._ice = model, trials, resolution, ice
        values = {**DEFAULT_VALUES, **(values or {})}
        self._x = w.Dropdown(options=list(AXES), value=x_axis, description="x axis")
        self._y = w.Dropdown(options=list(AXES), value=y_axis, description="y axis")
        self._sliders = {a: _ice_control(values[a], ice) if a == "ice" else _slider(a, values[a], DESIGN_SPACE)
                         for a in AXES}
        self._eta = w.FloatSlider(value=eta, min=0.5, max=0.95, step=0.05, description="η",
                                  continuous_update=False)
        self._image = w.Image(format="png", width=str(SHOWN_WIDTH_PX))
        self._message = w.HTML()
        self._hidden_box = w.VBox()
        for control in (self._x, self._y, self._eta, *self._sliders.values()):
            control.observe(self._redraw, names="value")
        super().__init__([w.HBox([self._x, self._y, self._eta]), self._message, self._hidden_box, self._image])
        self._redraw()

    def state(self) -> dict:
        """The current axes, hidden values and η."""
        hidden = {a: s.value for a, s in self._sliders.items() if a not in (self._x.value, self._y.value)}
        return {"x_axis": self._x.value, "y_axis": self._y.value, "fixed": hidden, "eta": self._eta.value}

    def figure(self):
        """The current slice as a matplotlib figure."""
        # deferred: pyplot costs about 0.7 s at import
        import matplotlib.pyplot as plt

        s = self.state()
        fig, ax = plt.subplots(figsize=FIGSIZE_IN)
        trials = self._trials
        if trials is not None and "ice" in s["fixed"]:  # the trials of the likelier ice state
            trials = trials[trials["ice"] == int(s["fixed"]["ice"] >= 0.5)]
        names = {"ice": "P[ice]" if self._ice == "probability" else "ice"}
        plot_region_slice(self._model, s["x_axis"], s["y_axis"], s["fixed"], eta=s["eta"], trials=trials,
                          resolution=self._resolution, ax=ax, colorbar=True, ice=self._ice,
                          title=", ".join(f"{names.get(k, k)} = {v:g}" for k, v in s["fixed"].items()))
        fig.tight_layout()
        return fig

    def _redraw(self, *_):
        # deferred: pyplot costs about 0.7 s at import
        import matplotlib.pyplot as plt

        if self._x.value == self._y.value:  # keep the last slice, and say why it does not change
            self._message.value = (f"<b>x and y are both {self._x.value}</b>: a slice needs two different axes; "
                                   "pick another one for x or y (the figure below is the last valid slice).")
            self._hidden_box.children = []  # the last slice's hidden sliders would move nothing now
            return
        self._message.value = ""
        self._hidden_box.children = [s for a, s in self._sliders.items()
                                     if a not in (self._x.value, self._y.value)]
        fig = self.figure()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=DPI)
        plt.close(fig)
        # An Image widget (not an Output capturing display calls) keeps redraws to one state
        # update; the same PNG is the static view in _repr_mimebundle_.
        self._png = buffer.getvalue()
        self._image.value = self._png

    def _repr_mimebundle_(self, **kwargs):
        """The widget for a live kernel, and a static PNG of the current slice for the HTML book."""
        bundle = super()._repr_mimebundle_(**kwargs)
        bundle["image/png"] = base64.b64encode(self._png).decode("ascii")
        return bundle
