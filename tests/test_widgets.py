import base64

import matplotlib

matplotlib.use("Agg")

import pytest

from attainment_lite.regions.widgets import RegionSlicer

from conftest import LogisticModel


def test_slicer_hides_the_shown_axes_and_redraws_on_change():
    slicer = RegionSlicer(LogisticModel(), x_axis="angle_deg", y_axis="kp", resolution=10)
    assert set(slicer.state()["fixed"]) == {"ice", "ki", "kd"}
    slicer._y.value = "ice"
    assert set(slicer.state()["fixed"]) == {"kp", "ki", "kd"}
    assert [s.description for s in slicer._hidden_box.children] == ["kp", "ki", "kd"]


def test_slicer_output_carries_a_static_png_for_the_html_book():
    bundle = RegionSlicer(LogisticModel(), resolution=10)._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert base64.b64decode(bundle["image/png"])[:8] == b"\x89PNG\r\n\x1a\n"


def test_slicer_refuses_unknown_or_equal_axes():
    with pytest.raises(ValueError, match="two different names"):
        RegionSlicer(LogisticModel(), x_axis="kp", y_axis="kp")
    with pytest.raises(ValueError, match="two different names"):
        RegionSlicer(LogisticModel(), x_axis="speed", y_axis="kp")


class _Recording(LogisticModel):
    """The stand-in model, recording the ice values it is asked about."""

    def __init__(self):
        self.ice = set()

    def predict_success(self, X):
        self.ice |= set(X["ice"])
        return super().predict_success(X)

    def prob_above(self, X, eta=0.8):
        self.ice |= set(X["ice"])
        return super().prob_above(X, eta)


def test_the_ice_control_is_a_no_ice_or_ice_toggle_by_default():
    import ipywidgets as w

    model = _Recording()
    slicer = RegionSlicer(model, resolution=10)
    toggle = slicer._sliders["ice"]
    assert isinstance(toggle, w.ToggleButtons) and toggle.description == "ice"
    assert list(toggle.options) == [("no ice", 0), ("ice", 1)] and toggle.value == 1
    png = slicer._png
    toggle.value = 0
    assert slicer.state()["fixed"]["ice"] == 0 and slicer._png != png
    assert model.ice == {0.0, 1.0}
    with pytest.raises(ValueError, match=r"values\['ice'\] must be 0 or 1 .*got 0.8.*ice='probability'"):
        RegionSlicer(model, values={"ice": 0.8})


def test_with_the_probability_option_the_ice_control_is_a_p_ice_slider_and_the_slice_a_mixture():
    import ipywidgets as w

    model = _Recording()
    slicer = RegionSlicer(model, resolution=10, values={"ice": 0.3}, ice="probability")
    slider = slicer._sliders["ice"]
    assert isinstance(slider, w.FloatSlider) and slider.description == "P[ice]"
    assert (slider.min, slider.max, slider.value) == (0.0, 1.0, 0.3)
    assert slicer.state()["fixed"]["ice"] == 0.3
    assert model.ice == {0.0, 1.0}  # the model is asked at 0 and 1 only; the slice mixes them
    slicer._y.value = "ice"
    assert model.ice == {0.0, 1.0}
    with pytest.raises(ValueError, match="ice must be 'binary' or 'probability'; got 'soft'"):
        RegionSlicer(model, ice="soft")


def test_choosing_the_same_axis_twice_says_why_nothing_redraws():
    slicer = RegionSlicer(LogisticModel(), x_axis="angle_deg", y_axis="kp", resolution=10)
    png = slicer._png
    slicer._y.value = "angle_deg"
    assert "two different axes" in slicer._message.value and slicer._png == png
    assert slicer._hidden_box.children == ()  # no stray sliders of the last slice, which would move nothing
    slicer._y.value = "ice"
    assert slicer._message.value == "" and slicer._png != png
    assert [s.description for s in slicer._hidden_box.children] == ["kp", "ki", "kd"]


def test_small_gains_read_out_as_numbers_and_the_png_is_drawn_denser_than_shown():
    import struct

    from attainment_lite.regions import widgets

    slicer = RegionSlicer(LogisticModel(), resolution=10)
    assert slicer._sliders["ki"].readout_format == ".2e" and slicer._sliders["kp"].readout_format == ".2f"
    width = struct.unpack(">I", slicer._png[16:20])[0]  # the PNG header's width
    assert width >= 1.4 * widgets.SHOWN_WIDTH_PX and slicer._image.width == str(widgets.SHOWN_WIDTH_PX)
