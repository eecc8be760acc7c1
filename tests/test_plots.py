import matplotlib

matplotlib.use("Agg")

import pandas as pd
import pytest

from conftest import LogisticModel

from attainment_lite import plots


def test_slice_grid_varies_two_axes_and_fixes_the_rest():
    xs, ys, points = plots.slice_grid("angle_deg", "kp", {"ice": 1, "ki": 0.0, "kd": 0.0}, resolution=7)
    assert len(points) == 49 and list(points.columns) == ["ice", "angle_deg", "kp", "ki", "kd"]
    assert points["angle_deg"].min() == 0 and points["angle_deg"].max() == 30
    assert (points["ice"] == 1).all() and points["kp"].nunique() == 7


def test_slice_grid_refuses_missing_hidden_axis_and_equal_axes():
    with pytest.raises(ValueError, match="missing \\['kd'\\]"):
        plots.slice_grid("angle_deg", "kp", {"ice": 1, "ki": 0.0})
    with pytest.raises(ValueError, match="must differ"):
        plots.slice_grid("kp", "kp", {})


def test_paper_panels_draw_six_slices_with_trials():
    trials = pd.DataFrame({"ice": [0, 1, 1], "angle_deg": [5.0, 10.0, 25.0], "kp": [0.5, 1.0, 1.5],
                           "ki": [0.0] * 3, "kd": [0.0] * 3, "success": [True, True, False]})
    fig = plots.plot_paper_panels(LogisticModel(), trials, kikd_trials=trials, resolution=12)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [p[0] for p in plots.PAPER_PANELS]
