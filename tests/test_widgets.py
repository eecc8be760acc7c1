import base64

import matplotlib

matplotlib.use("Agg")

import pytest

from attainment_lite.widgets import RegionSlicer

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
