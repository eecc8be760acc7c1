import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from conftest import LogisticModel

from attainment_lite.regions.figures import PAPER_PANELS, plot_paper_panels, plot_region_slice
from attainment_lite.regions.slices import HIDDEN_TREATMENTS, hidden_points, region_map, slice_grid


def test_slice_grid_varies_two_axes_and_fixes_the_rest():
    xs, ys, points = slice_grid("angle_deg", "kp", {"ice": 1, "ki": 0.0, "kd": 0.0}, resolution=7)
    assert len(points) == 49 and list(points.columns) == ["ice", "angle_deg", "kp", "ki", "kd"]
    assert points["angle_deg"].min() == 0 and points["angle_deg"].max() == 30
    assert (points["ice"] == 1).all() and points["kp"].nunique() == 7


def test_slice_grid_refuses_missing_hidden_axis_and_equal_axes():
    with pytest.raises(ValueError, match="missing \\['kd'\\]"):
        slice_grid("angle_deg", "kp", {"ice": 1, "ki": 0.0})
    with pytest.raises(ValueError, match="must differ"):
        slice_grid("kp", "kp", {})


def test_paper_panels_draw_six_slices_with_trials():
    trials = pd.DataFrame({"ice": [0, 1, 1], "angle_deg": [5.0, 10.0, 25.0], "kp": [0.5, 1.0, 1.5],
                           "ki": [0.0] * 3, "kd": [0.0] * 3, "success": [True, True, False]})
    fig = plot_paper_panels(LogisticModel(), trials, kikd_trials=trials, resolution=12)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [p[0] for p in PAPER_PANELS]


# --- hidden axes: fixed, share, max ---------------------------------------------------------

class RecordingModel(LogisticModel):
    """The stand-in model, recording every point it is asked about."""

    def __init__(self):
        self.seen = []

    def predict_success(self, X):
        self.seen.append(X.copy())
        return super().predict_success(X)

    def prob_above(self, X, eta=0.8):
        self.seen.append(X.copy())
        return super().prob_above(X, eta)


class GainModel:
    """p̂ that depends on every axis, so a maximum over the hidden axes is not a fixed slice."""

    def predict_success(self, X):
        z = 3 - 0.2 * X["angle_deg"] - 2 * X["ice"] + X["kp"] + 40 * X["ki"] - 150 * X["kd"]
        return 1 / (1 + np.exp(-z.to_numpy()))


CUT = 20 - np.log(0.8 / 0.2)  # the stand-in's p̂ ≥ 0.8 exactly where angle + 10 ice ≤ CUT


def test_hidden_points_are_a_seeded_sobol_set_in_the_design_range_with_ice_enumerated():
    pts = hidden_points("angle_deg", "kp", {}, n_hidden=16, seed=3)
    assert list(pts.columns) == ["ice", "ki", "kd"] and len(pts) == 32
    assert set(pts["ice"]) == {0.0, 1.0}
    gains = pts.groupby("ice")[["ki", "kd"]]
    assert (gains.get_group(0.0).to_numpy() == gains.get_group(1.0).to_numpy()).all()  # each point at both values
    assert pts["ki"].between(0, 0.05).all() and pts["kd"].between(0, 0.01).all()
    assert pts.equals(hidden_points("angle_deg", "kp", {}, n_hidden=16, seed=3))
    assert not pts.equals(hidden_points("angle_deg", "kp", {}, n_hidden=16, seed=4))
    pinned = hidden_points("angle_deg", "kp", {"ice": 0, "ki": 0.0}, n_hidden=16)
    assert list(pinned.columns) == ["kd"] and len(pinned) == 16


def test_share_is_the_exact_share_of_the_hidden_range():
    model = LogisticModel()  # p̂ ignores the gains: the share over them is 0 or 1, over ice also 0.5
    xs, ys, dry = region_map(model, "angle_deg", "kp", {"ice": 0}, hidden="share", resolution=31, n_hidden=8)
    np.testing.assert_array_equal(dry, np.broadcast_to(xs <= CUT, dry.shape).astype(float))
    xs, ys, both = region_map(model, "angle_deg", "kp", {}, hidden="share", resolution=31, n_hidden=8)
    expected = ((xs <= CUT).astype(float) + (xs + 10 <= CUT)) / 2
    np.testing.assert_array_equal(both, np.broadcast_to(expected, both.shape))
    assert set(np.unique(both)) == {0.0, 0.5, 1.0}


def test_max_is_at_least_the_fixed_slice_when_the_fixed_values_are_hidden_points():
    model = GainModel()
    pts = hidden_points("angle_deg", "kp", {}, n_hidden=16, seed=1)
    _, _, top = region_map(model, "angle_deg", "kp", {}, hidden="max", resolution=15, n_hidden=16, seed=1)
    assert ((top >= 0) & (top <= 1)).all()
    for row in (0, 7, 30):
        _, _, p = region_map(model, "angle_deg", "kp", pts.iloc[row].to_dict(), resolution=15)
        assert (top >= p).all()
    best = pts.iloc[[int(np.argmax(model.predict_success(pts.assign(angle_deg=0.0, kp=1.0))))]]
    _, _, p = region_map(model, "angle_deg", "kp", best.iloc[0].to_dict(), resolution=15)
    np.testing.assert_allclose(top, p)  # p̂ is monotone in each hidden axis: one hidden point is best everywhere


def test_hidden_ice_is_only_ever_0_or_1_and_pinned_axes_stay_pinned():
    for hidden in ("share", "max"):
        model = RecordingModel()
        region_map(model, "angle_deg", "ki", {"kp": 1.0}, hidden=hidden, resolution=9, n_hidden=8)
        seen = pd.concat(model.seen)
        assert set(seen["ice"]) == {0.0, 1.0}
        assert (seen["kp"] == 1.0).all() and seen["kd"].nunique() == 8
        assert len(seen) == 9 * 9 * 8 * 2


def test_the_drawn_map_is_the_treatment_and_the_title_says_which():
    model = LogisticModel()
    for hidden, words in (("fixed", None), ("share", "share over ice, Ki, Kd"), ("max", "max p̂ over Ki, Kd")):
        fixed = {"ice": 0.0, "ki": 0.0, "kd": 0.0} if hidden == "fixed" else {"ice": 0.0} if hidden == "max" else {}
        ax = plot_region_slice(model, "angle_deg", "kp", fixed, hidden=hidden, resolution=11, n_hidden=8,
                                     colorbar=True)
        _, _, values = region_map(model, "angle_deg", "kp", fixed, hidden=hidden, resolution=11, n_hidden=8)
        np.testing.assert_array_equal(np.asarray(ax.collections[0].get_array()).reshape(values.shape), values)
        title = ax.get_title()
        assert (title == "Kp vs ramp angle (°)") if words is None else title.endswith("\n" + words)
        plt.close(ax.figure)


def test_bad_hidden_arguments_are_refused_by_name():
    model = LogisticModel()
    with pytest.raises(ValueError, match="hidden must be one of 'fixed', 'share', 'max'; got 'mean'"):
        plot_region_slice(model, "angle_deg", "kp", {}, hidden="mean")
    with pytest.raises(ValueError, match="hidden must be one of"):
        plot_paper_panels(model, hidden="Share")
    with pytest.raises(ValueError, match="n_hidden must be a positive integer"):
        region_map(model, "angle_deg", "kp", {}, hidden="share", n_hidden=0)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        region_map(model, "angle_deg", "kp", {}, hidden="max", seed=-1)
    with pytest.raises(ValueError, match="nothing to range over"):
        region_map(model, "angle_deg", "kp", {"ice": 0, "ki": 0.0, "kd": 0.0}, hidden="share")


@pytest.mark.parametrize("hidden", list(HIDDEN_TREATMENTS))
def test_paper_panels_draw_each_treatment(hidden):
    fig = plot_paper_panels(LogisticModel(), resolution=12, hidden=hidden, n_hidden=8)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert [t.split("\n")[0] for t in titles] == [p[0] for p in PAPER_PANELS]
    assert all(("\n" in t) == (hidden != "fixed") for t in titles)
    if hidden != "fixed":  # the title's values stay pinned; the paper's worked gains are ranged over
        assert titles[4].endswith("over Kd") and titles[5].endswith("over Ki") and titles[0].endswith("over Ki, Kd")
    assert {"fixed": "p̂(x)", "share": "share", "max": "max p̂"}[hidden] in fig.axes[-1].get_ylabel()
    assert HIDDEN_TREATMENTS[hidden].endswith(".")  # a sentence for the caption
    plt.close(fig)


# --- the ice axis: two bands, or a stated probability of ice ----------------------------------

def _ice_seen(model):
    return set(pd.concat(model.seen)["ice"])


@pytest.mark.parametrize("hidden", list(HIDDEN_TREATMENTS))
@pytest.mark.parametrize("ice", ["binary", "probability"])
def test_the_paper_panels_ask_the_model_only_at_ice_0_or_1(hidden, ice):
    model = RecordingModel()
    fig = plot_paper_panels(model, resolution=9, hidden=hidden, n_hidden=4, ice=ice)
    assert _ice_seen(model) == {0.0, 1.0}
    plt.close(fig)


def test_a_shown_ice_axis_is_two_bands_no_ice_and_ice():
    model = RecordingModel()
    for x_axis, y_axis in (("ice", "kp"), ("angle_deg", "ice")):
        fixed = {"angle_deg": 13.5, "kp": 0.5, "ki": 1e-5, "kd": 0.0}
        xs, ys, values = region_map(model, x_axis, y_axis, fixed, resolution=11)
        ice_levels, other = (xs, ys) if x_axis == "ice" else (ys, xs)
        np.testing.assert_array_equal(ice_levels, [0.0, 1.0])
        assert len(other) == 11 and values.shape == (len(ys), len(xs))
        ax = plot_region_slice(model, x_axis, y_axis, fixed, resolution=11)
        axis = ax.xaxis if x_axis == "ice" else ax.yaxis
        assert [t.get_text() for t in axis.get_ticklabels()] == ["no ice", "ice"]
        assert (ax.get_xlim() if x_axis == "ice" else ax.get_ylim()) == (-0.5, 1.5)
        np.testing.assert_array_equal(np.asarray(ax.collections[0].get_array()).reshape(values.shape), values)
        plt.close(ax.figure)
    assert _ice_seen(model) == {0.0, 1.0}


def test_a_probability_axis_of_ice_draws_the_mixture_of_the_two_bands():
    model = RecordingModel()
    fixed = {"kp": 0.5, "ki": 1e-5, "kd": 0.0}
    xs, ys, bands = region_map(model, "angle_deg", "ice", fixed, resolution=11)
    xs, q, mixed = region_map(model, "angle_deg", "ice", fixed, resolution=11, ice="probability")
    np.testing.assert_array_equal(q, np.linspace(0, 1, 11))
    np.testing.assert_allclose(mixed, (1 - q[:, None]) * bands[0] + q[:, None] * bands[1], rtol=1e-12)
    ax = plot_region_slice(model, "angle_deg", "ice", fixed, resolution=11, ice="probability")
    assert ax.get_ylabel() == "P[ice]" and ax.get_ylim() == pytest.approx((-0.04, 1.04))
    plt.close(ax.figure)
    for hidden in ("share", "max"):  # ranging over the hidden gains, each setting's p̂ is mixed
        _, _, b = region_map(model, "angle_deg", "ice", {"kp": 0.5}, hidden=hidden, resolution=5, n_hidden=4)
        _, _, m = region_map(model, "angle_deg", "ice", {"kp": 0.5}, hidden=hidden, resolution=5, n_hidden=4,
                                   ice="probability")
        np.testing.assert_array_equal(m[[0, -1]], b)
    assert _ice_seen(model) == {0.0, 1.0}


def test_fixed_ice_must_be_0_or_1_unless_it_is_a_probability():
    fixed = {"ice": 0.5, "ki": 0.0, "kd": 0.0}
    hint = r"fixed\['ice'\] must be 0 or 1 \(ice patch absent or present\); got 0.5 .*ice='probability'"
    for call in (lambda **kw: slice_grid("angle_deg", "kp", fixed, resolution=5, **kw),
                 lambda **kw: region_map(LogisticModel(), "angle_deg", "kp", fixed, resolution=5, **kw),
                 lambda **kw: region_map(LogisticModel(), "angle_deg", "kp", {"ice": 0.5}, hidden="max",
                                               resolution=5, n_hidden=4, **kw),
                 lambda **kw: plot_region_slice(LogisticModel(), "angle_deg", "kp", fixed, resolution=5, **kw)):
        with pytest.raises(ValueError, match=hint):
            call()
        call(ice="probability")
    plt.close("all")
    model = RecordingModel()
    _, _, half = region_map(model, "angle_deg", "kp", fixed, resolution=5, ice="probability")
    _, _, dry = region_map(model, "angle_deg", "kp", {**fixed, "ice": 0}, resolution=5)
    _, _, icy = region_map(model, "angle_deg", "kp", {**fixed, "ice": 1}, resolution=5)
    np.testing.assert_allclose(half, (dry + icy) / 2, rtol=1e-12)
    assert _ice_seen(model) == {0.0, 1.0}
    with pytest.raises(ValueError, match=r"fixed\['ice'\] must be a finite number in \[0, 1\]; got 1.5"):
        slice_grid("angle_deg", "kp", {**fixed, "ice": 1.5}, ice="probability")


def test_the_ice_option_is_checked_by_name():
    for call in (lambda: slice_grid("angle_deg", "kp", {"ice": 0, "ki": 0.0, "kd": 0.0}, ice="soft"),
                 lambda: region_map(LogisticModel(), "angle_deg", "ice", {"kp": 1.0, "ki": 0.0, "kd": 0.0},
                                          ice=True),
                 lambda: plot_paper_panels(LogisticModel(), ice="mixture")):
        with pytest.raises(ValueError, match="ice must be 'binary' or 'probability'; got"):
            call()
