"""Tests of attainment_lite.runs.designs: grid, Sobol, LHS and point designs, trial ids."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from attainment_lite.trials_table import TRIALS_SCHEMA, make_trial_ids, validate_trials
from attainment_lite.runs.designs import DESIGN_COLUMNS, grid_design, lhs_design, points_design, sobol_design
from attainment_lite.space import AXES, DESIGN_SPACE


@pytest.mark.parametrize("make", [sobol_design, lhs_design])
def test_sampled_design_respects_ranges_and_types(make):
    d = make(64, seed=3)
    assert list(d.columns) == list(DESIGN_COLUMNS)
    assert len(d) == 64
    for axis in AXES:
        lo, hi = DESIGN_SPACE[axis]
        assert d[axis].between(lo, hi).all(), axis
    assert d["ice"].dtype == np.int8 and d["seed"].dtype == np.int64
    assert all(d[c].dtype == np.float64 for c in AXES[1:])
    assert d["trial_id"].is_unique
    validate_trials(d, require_outcome=False, strict=True)


def test_sobol_design_balances_ice_classes():
    counts = sobol_design(128, seed=0)["ice"].value_counts()
    assert counts[0] == counts[1] == 64


def test_lhs_design_balances_ice_classes():
    counts = lhs_design(101, seed=0)["ice"].value_counts()
    assert abs(int(counts[0]) - int(counts[1])) <= 1


@pytest.mark.parametrize("make", [sobol_design, lhs_design])
def test_sampled_design_is_deterministic_under_seed(make):
    pd.testing.assert_frame_equal(make(20, seed=7), make(20, seed=7))
    a, b = make(20, seed=7), make(20, seed=8)
    assert not np.allclose(a["angle_deg"], b["angle_deg"])
    assert not set(a["trial_id"]) & set(b["trial_id"])


def test_sobol_design_is_prefix_stable():
    small, large = sobol_design(16, seed=5), sobol_design(32, seed=5)
    pd.testing.assert_frame_equal(small, large.iloc[:16])


@pytest.mark.parametrize("make", [sobol_design, lhs_design])
def test_fixed_axes_are_pinned(make):
    d = make(32, seed=1, fixed={"kp": 1.0, "ice": 1})
    assert (d["kp"] == 1.0).all() and (d["ice"] == 1).all()
    assert d["angle_deg"].nunique() == 32 and d["ki"].nunique() == 32


def test_repeats_share_x_and_differ_in_seed():
    d = sobol_design(10, seed=2, n_repeats=3)
    assert len(d) == 30
    groups = d.groupby(list(AXES), sort=False)
    assert groups.ngroups == 10
    assert (groups["seed"].nunique() == 3).all()
    assert d["trial_id"].is_unique


def test_grid_design_enumerates_the_product():
    d = grid_design({"ice": 2, "angle_deg": 7, "kp": [0.5, 1.0, 1.5]}, seed=0,
                    fixed={"ki": 0.0, "kd": 0.0}, n_repeats=2)
    assert len(d) == 2 * 7 * 3 * 2
    assert set(d["ice"]) == {0, 1}
    np.testing.assert_allclose(np.sort(d["angle_deg"].unique()), np.linspace(0, 30, 7))
    assert set(d["kp"]) == {0.5, 1.0, 1.5}
    assert (d["ki"] == 0).all() and (d["kd"] == 0).all()
    assert d["trial_id"].is_unique
    assert (d["ice"].diff().fillna(0) >= 0).all()  # ice varies slowest
    pd.testing.assert_frame_equal(d, grid_design({"ice": 2, "angle_deg": 7, "kp": [0.5, 1.0, 1.5]},
                                                 seed=0, fixed={"ki": 0.0, "kd": 0.0}, n_repeats=2))


def test_points_design_keeps_points_and_order():
    pts = pd.DataFrame({"ice": [1, 0], "angle_deg": [13.53, 8.0], "kp": [0.5, 1.09],
                        "ki": [1e-5, 1e-6], "kd": [0.0, 0.0], "note": ["fix", "orig"]})
    d = points_design(pts, seed=0, n_repeats=3)
    assert len(d) == 6
    np.testing.assert_array_equal(d["angle_deg"], [13.53] * 3 + [8.0] * 3)
    with pytest.raises(ValueError, match="kp must lie in"):
        points_design(pts.assign(kp=[0.5, 3.0]), seed=0)


def test_trial_id_is_a_stable_hash_of_inputs_and_seed():
    d = sobol_design(8, seed=0)
    pd.testing.assert_series_equal(make_trial_ids(d), d["trial_id"])
    nudged = d.assign(angle_deg=np.nextafter(d["angle_deg"], 100))
    assert not (make_trial_ids(nudged) == d["trial_id"]).any()
    assert not (make_trial_ids(d.assign(seed=d["seed"] + 1)) == d["trial_id"]).any()
    assert d["trial_id"].str.fullmatch(r"[0-9a-f]{16}").all()


@pytest.mark.parametrize("call, match", [
    (lambda: sobol_design(0, seed=0), "n must be a positive integer"),
    (lambda: sobol_design(2.5, seed=0), "n must be a positive integer"),
    (lambda: sobol_design(8, seed=-1), "seed must be a non-negative integer"),
    (lambda: sobol_design(8, seed=0, fixed={"kq": 1.0}), "unknown axis 'kq'"),
    (lambda: sobol_design(8, seed=0, fixed={"kp": 5.0}), r"fixed\['kp'\] must lie in \[0.01, 2\]"),
    (lambda: lhs_design(8, seed=0, fixed={"ice": 0.5}), r"fixed\['ice'\] must be 0 or 1"),
    (lambda: lhs_design(8, seed=0, n_repeats=0), "n_repeats must be a positive integer"),
    (lambda: sobol_design(8, seed=0, fixed={"angle_deg": float("nan")}), "finite"),
    (lambda: grid_design({"ice": 2, "angle_deg": 3}, seed=0), "'kp', 'ki', 'kd' has no values"),
    (lambda: grid_design({"ice": 2, "angle_deg": [40.0]}, seed=0, fixed={"kp": 1, "ki": 0, "kd": 0}),
     r"angle_deg.* must lie in \[0, 30\]; got 40.0"),
    (lambda: grid_design({"ice": 3}, seed=0, fixed={"angle_deg": 1, "kp": 1, "ki": 0, "kd": 0}),
     "axes\\['ice'\\] as a count must be 2"),
    (lambda: grid_design({"kp": 1}, seed=0, fixed={"ice": 0, "angle_deg": 1, "ki": 0, "kd": 0}),
     "as a count must be at least 2"),
    (lambda: grid_design({"kp": 3}, seed=0, fixed={"kp": 1, "ice": 0, "angle_deg": 1, "ki": 0, "kd": 0}),
     "both in axes and fixed"),
    (lambda: sobol_design(8, seed=0, space={**DESIGN_SPACE, "angle_deg": (0, 90)}),
     "leaves the trials schema's range"),
])
def test_design_arguments_are_validated_with_named_fields(call, match):
    with pytest.raises((ValueError, TypeError), match=match):
        call()


def test_design_space_lies_inside_the_trials_schema():
    for axis, (lo, hi) in DESIGN_SPACE.items():
        assert TRIALS_SCHEMA[axis].low <= lo <= hi <= TRIALS_SCHEMA[axis].high
    with pytest.raises(TypeError):
        DESIGN_SPACE["kp"] = (0, 1)  # read-only: no global mutable state


# ----------------------------------------------------------------------- sweeps
