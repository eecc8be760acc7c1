"""Tests of attainment_lite.trials_table: the trials schema, its validator, load and save."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from attainment_lite.trials_table import (FAILURE_REASONS, INPUT_COLUMNS, KEY_COLUMNS, OPTIONAL_COLUMNS,
    OUTCOME_COLUMNS, RADIANS_MAX, TRIALS_SCHEMA, load_trials, save_trials, validate_trials)

# Derandomised: CI sees the same 60 examples on every run (a random search once found a
# real bug here, now a regression test; explore more with --hypothesis-seed or more examples).
HYPOTHESIS = settings(max_examples=60, deadline=None, derandomize=True,
                      suppress_health_check=[HealthCheck.function_scoped_fixture,
                                             HealthCheck.too_slow])


def _finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def trials_tables(draw, min_rows=1, max_rows=8):
    """Valid trials tables: any row count, values anywhere in the schema's ranges."""
    n = draw(st.integers(min_rows, max_rows))
    ids = draw(st.lists(st.text("0123456789abcdef", min_size=1, max_size=16),
                        min_size=n, max_size=n, unique=True))
    success = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    failures = st.sampled_from(FAILURE_REASONS[1:])
    reasons = ["none" if s else draw(failures) for s in success]

    def col(strategy):
        return draw(st.lists(strategy, min_size=n, max_size=n))

    df = pd.DataFrame({
        "trial_id": pd.Series(ids, dtype="str"),
        "ice": np.array(col(st.integers(0, 1)), dtype=np.int8),
        "angle_deg": col(_finite(0, 30)),
        "kp": col(_finite(0, 2)),
        "ki": col(_finite(0, 0.05)),
        "kd": col(_finite(0, 0.01)),
        "seed": np.array(col(st.integers(0, 2**63 - 1)), dtype=np.int64),
        "success": success,
        "failure_reason": pd.Categorical(reasons, categories=list(FAILURE_REASONS)),
        "time_s": col(_finite(0, 1e4)),
        "progress_m": col(_finite(-1e3, 1e3)),
        "progress_fraction": col(_finite(0, 1)),
        "lateral_m": col(_finite(-1e3, 1e3)),
    })
    positive = df["angle_deg"][df["angle_deg"] > 0]
    if positive.nunique() >= 3 and positive.max() <= RADIANS_MAX:
        df.loc[df.index[0], "angle_deg"] = 30.0  # such a column reads as radians and is refused by design
    if draw(st.booleans()):
        df["wall_s"] = col(st.one_of(_finite(0, 1e3), st.just(math.nan)))
    if draw(st.booleans()):
        df["operator"] = col(st.sampled_from(["ann", "bob"]))
    if draw(st.booleans()):
        df = df[list(draw(st.permutations(list(df.columns))))]
    if draw(st.booleans()):
        df.index = pd.Index([f"t{i}" for i in range(n)])
    return df


# A bad value per column; each must be rejected with the column named.
BAD_VALUES = {
    "trial_id": [None, "", 5],
    "ice": [0.5, 2, -1, "1", math.nan, 3.0],
    "angle_deg": [42.0, -1.0, math.nan, "12", math.inf, True],
    "kp": [2.5, -0.1, math.nan, "one"],
    "ki": [0.06, -1e-3, math.nan],
    "kd": [0.02, -1e-4, math.inf],
    "seed": [1.5, -1, "3", math.nan, 2.0**70],
    "success": [0.5, "True", math.nan, 2, None],
    "failure_reason": ["exploded", math.nan, 3, "None"],
    "time_s": [-1.0, math.nan, math.inf, "fast"],
    "progress_m": [math.nan, -math.inf, "far"],
    "progress_fraction": [1.5, -0.1, math.nan],
    "lateral_m": [math.nan, math.inf],
    "wall_s": [-1.0, "slow", math.inf],
}


def test_schema_documents_every_column():
    assert set(BAD_VALUES) == set(TRIALS_SCHEMA)
    assert KEY_COLUMNS + INPUT_COLUMNS + OUTCOME_COLUMNS + OPTIONAL_COLUMNS == tuple(TRIALS_SCHEMA)
    for name, spec in TRIALS_SCHEMA.items():
        assert spec.description, name
        assert spec.dtype in {"str", "int8", "int64", "float64", "bool", "category"}, name
    assert TRIALS_SCHEMA["angle_deg"].unit == "deg" and TRIALS_SCHEMA["time_s"].unit == "s"
    assert TRIALS_SCHEMA["failure_reason"].categories == FAILURE_REASONS
    assert all(TRIALS_SCHEMA[g].low == 0 for g in ("kp", "ki", "kd"))
    with pytest.raises(TypeError):
        TRIALS_SCHEMA["extra"] = None


@HYPOTHESIS
@given(df=trials_tables())
def test_valid_tables_round_trip_unchanged_through_save_and_load(df, tmp_path):
    valid = validate_trials(df)
    pd.testing.assert_frame_equal(valid, df, check_dtype=True)
    path = save_trials(df, tmp_path / "trials.parquet")
    pd.testing.assert_frame_equal(load_trials(path, trial_ids="keep"), df)  # random ids, not hashes


@HYPOTHESIS
@given(df=trials_tables(), data=st.data())
def test_any_single_corrupted_cell_is_rejected_naming_its_column(df, data):
    column = data.draw(st.sampled_from([c for c in BAD_VALUES if c in df.columns]))
    value = data.draw(st.sampled_from(BAD_VALUES[column]))
    pos = data.draw(st.integers(0, len(df) - 1))
    bad = df.copy()
    bad[column] = bad[column].astype(object)
    bad.iloc[pos, bad.columns.get_loc(column)] = value
    with pytest.raises(ValueError) as info:
        validate_trials(bad)
    message = str(info.value)
    assert message.startswith(f"{column} must"), message
    label = df.index[pos]
    assert f"row {label!r}" in message if isinstance(label, str) else f"row {label} " in message


@HYPOTHESIS
@given(df=trials_tables(min_rows=2), data=st.data())
def test_duplicate_trial_id_is_rejected_naming_both_rows(df, data):
    i, j = data.draw(st.lists(st.integers(0, len(df) - 1), min_size=2, max_size=2, unique=True))
    bad = df.copy()
    bad.iloc[j, bad.columns.get_loc("trial_id")] = df["trial_id"].iloc[i]
    with pytest.raises(ValueError, match="trial_id must be unique; rows"):
        validate_trials(bad)


@HYPOTHESIS
@given(df=trials_tables(), data=st.data())
def test_flipped_success_is_rejected_as_inconsistent_with_failure_reason(df, data):
    pos = data.draw(st.integers(0, len(df) - 1))
    bad = df.copy()
    bad.iloc[pos, bad.columns.get_loc("success")] = not df["success"].iloc[pos]
    with pytest.raises(ValueError, match="failure_reason must be 'none' exactly when success is True"):
        validate_trials(bad)


# ------------------------------------------------------------- specific cases


def _table(n=20, **changes) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    df = pd.DataFrame({
        "trial_id": [f"t{i:02d}" for i in range(n)],
        "ice": rng.integers(0, 2, n),
        "angle_deg": rng.uniform(0, 30, n),
        "kp": rng.uniform(0.01, 2, n),
        "ki": rng.uniform(0, 0.05, n),
        "kd": rng.uniform(0, 0.01, n),
        "seed": np.arange(n),
        "success": [True, False] * (n // 2),
        "failure_reason": ["none", "slid_back"] * (n // 2),
        "time_s": rng.uniform(0, 20, n),
        "progress_m": rng.uniform(-0.2, 2.8, n),
        "progress_fraction": rng.uniform(0, 1, n),
        "lateral_m": rng.normal(0, 0.1, n),
    })
    for column, (row, value) in changes.items():
        df[column] = df[column].astype(object)
        df.loc[row, column] = value
    return df


def test_out_of_range_angle_message_names_column_row_value_and_range():
    with pytest.raises(ValueError) as info:
        validate_trials(_table(angle_deg=(17, 42.0)))
    assert str(info.value).startswith("angle_deg must lie in [0, 30]; row 17 has 42.0 (degrees")


def test_a_huge_float_among_large_integer_seeds_is_named_not_the_integers():
    # found by hypothesis: the integers beside the float must not be blamed, nor rounded
    df = _table(seed=(5, 2.0**70))
    df.loc[2, "seed"] = 2**60 + 1  # an exact integer above 2**53
    with pytest.raises(ValueError) as info:
        validate_trials(df)
    assert "row 5 has 1.1805916207174113e+21" in str(info.value), str(info.value)
    df.loc[5, "seed"] = 7.0  # a whole float: accepted, and the big integer kept exactly
    assert validate_trials(df)["seed"].tolist()[2] == 2**60 + 1


@pytest.mark.parametrize("changes, message", [
    ({"ice": (3, 0.5)}, "ice must be 0 or 1 (ice patch absent or present); row 3 has 0.5"),
    ({"kp": (4, "1.0")}, "kp must be a number; row 4 has '1.0'"),
    ({"seed": (5, 2.5)}, "seed must be a whole number; row 5 has 2.5"),
    ({"time_s": (6, math.nan)}, "time_s must not be missing; row 6 has nan"),
    ({"progress_fraction": (7, 1.2)}, "progress_fraction must lie in [0, 1]; row 7 has 1.2"),
    ({"time_s": (8, -0.5)}, "time_s must lie in [0, inf); row 8 has -0.5"),
    ({"failure_reason": (1, "exploded")}, "failure_reason must be one of 'none', 'slipped_off_side'"),
    ({"success": (2, "yes")}, "success must be boolean (True/False, or 0/1); row 2 has 'yes'"),
    ({"trial_id": (9, 17)}, "trial_id must be a non-empty string; row 9 has 17 (int)"),
    ({"kd": (10, 0.5)}, "kd must lie in [0, 0.01]; row 10 has 0.5 (kd is in seconds"),
    ({"lateral_m": (11, math.inf)}, "lateral_m must be finite and lie in (-inf, inf); row 11 has inf"),
])
def test_error_messages_name_column_row_value_and_expectation(changes, message):
    with pytest.raises(ValueError) as info:
        validate_trials(_table(**changes))
    assert str(info.value).startswith(message), str(info.value)


def test_missing_required_column_is_named():
    with pytest.raises(ValueError, match=r"missing required column\(s\) 'kd'"):
        validate_trials(_table().drop(columns="kd"))
    with pytest.raises(ValueError, match=r"missing required column\(s\) 'success', 'time_s'"):
        validate_trials(_table().drop(columns=["success", "time_s"]))


def test_outcomes_are_optional_for_designs_but_checked_when_present():
    design = _table()[list(KEY_COLUMNS + INPUT_COLUMNS)]
    assert validate_trials(design, require_outcome=False).shape == design.shape
    with pytest.raises(ValueError, match="success must be boolean"):
        validate_trials(design.assign(success=0.5), require_outcome=False)


def test_seed_is_required_for_designs():
    with pytest.raises(ValueError, match="'seed'"):
        validate_trials(_table().drop(columns="seed"), require_outcome=False)


def test_inconsistent_failure_reason_is_rejected_both_ways():
    with pytest.raises(ValueError, match="row 0 has success=True, failure_reason='stalled'"):
        validate_trials(_table(failure_reason=(0, "stalled")))
    with pytest.raises(ValueError, match="row 1 has success=False, failure_reason='none'"):
        validate_trials(_table(failure_reason=(1, "none")))


def test_exact_casts_are_made_and_lossy_ones_refused():
    df = _table()
    df["success"] = df["success"].astype(int)           # 0/1 -> bool is exact
    df["ice"] = df["ice"].astype(float)                 # 1.0 -> 1 is exact
    df["seed"] = df["seed"].astype(float)               # 3.0 -> 3 is exact
    df["failure_reason"] = df["failure_reason"].astype(object)
    out = validate_trials(df)
    assert out["success"].dtype == bool and out["ice"].dtype == np.int8
    assert out["seed"].dtype == np.int64 and out["angle_deg"].dtype == np.float64
    assert isinstance(out["failure_reason"].dtype, pd.CategoricalDtype)
    assert list(out["failure_reason"].cat.categories) == list(FAILURE_REASONS)
    with pytest.raises(ValueError, match="angle_deg must be a number, not a boolean"):
        validate_trials(df.assign(angle_deg=True))


def test_extra_columns_are_kept_or_named_when_strict():
    df = _table().assign(operator="ann", weather="dry")
    assert list(validate_trials(df).columns) == list(df.columns)
    with pytest.raises(ValueError, match="unexpected column.*'operator', 'weather'"):
        validate_trials(df, strict=True)


def test_input_is_not_modified():
    df = _table()
    df["success"] = df["success"].astype(int)
    before = df.copy()
    validate_trials(df)
    pd.testing.assert_frame_equal(df, before)


def test_csv_round_trip_keeps_digit_only_ids_and_exact_floats(tmp_path):
    df = validate_trials(_table().assign(trial_id=[f"{i:016d}" for i in range(20)]))
    path = tmp_path / "trials.csv"
    df.to_csv(path, index=False)
    pd.testing.assert_frame_equal(load_trials(path, trial_ids="keep"), df)


def test_load_and_save_check_the_suffix(tmp_path):
    with pytest.raises(ValueError, match=r"\.parquet, \.pq or \.csv"):
        load_trials(tmp_path / "trials.xlsx")
    with pytest.raises(ValueError, match=r"\.parquet or \.pq"):
        save_trials(_table(), tmp_path / "trials.csv")


def test_save_refuses_an_invalid_table_and_writes_nothing(tmp_path):
    path = tmp_path / "trials.parquet"
    with pytest.raises(ValueError, match="angle_deg"):
        save_trials(_table(angle_deg=(0, 90.0)), path)
    assert not list(tmp_path.iterdir())


def test_non_dataframe_and_duplicate_columns_are_refused():
    with pytest.raises(TypeError, match="DataFrame"):
        validate_trials({"trial_id": ["a"]})
    df = _table()
    dup = pd.concat([df, df[["kp"]]], axis=1)
    with pytest.raises(ValueError, match="column names must be unique; repeated: kp"):
        validate_trials(dup)


# ----------------------------------------------------- reliability: units, ids, culprit rows


def _real_trials(n=12) -> pd.DataFrame:
    from attainment_lite.runs.datasets import load_dataset

    return load_dataset("sweep400").head(n).copy()


def test_an_angle_column_that_looks_like_radians_is_refused_with_a_hint():
    df = _real_trials()
    df["angle_deg"] = np.radians(df["angle_deg"])
    with pytest.raises(ValueError, match=r"angle_deg looks like radians.*numpy.degrees"):
        validate_trials(df)
    assert validate_trials(df, check_radians=False)["angle_deg"].max() < 0.53


def test_small_angles_that_cannot_be_radians_are_kept():
    df = _real_trials(4)
    df["angle_deg"] = [0.0, 0.0, 0.4, 0.4]  # one small angle: a design, not a unit slip
    validate_trials(df)
    df["angle_deg"] = [0.1, 0.2, 0.3, 12.0]
    validate_trials(df)


def test_load_checks_trial_ids_against_the_inputs_naming_the_row(tmp_path):
    df = _real_trials()
    df.loc[df.index[5], "kp"] = round(df["kp"].iloc[5], 3)  # a rounded export
    path = tmp_path / "edited.csv"
    df.to_csv(path, index=False)
    with pytest.raises(ValueError, match=r"edited.csv row 5 .*inputs edited or rounded"):
        load_trials(path)
    assert len(load_trials(path, trial_ids="keep")) == len(df)
    with pytest.raises(ValueError, match="trial_ids must be 'verify' or 'keep'"):
        load_trials(path, trial_ids="recompute")


@pytest.mark.parametrize("column, value, expected", [
    ("kp", "abc", "kp must be a number; row 3 has 'abc'"),
    ("success", "yes", r"success must be boolean \(True/False, or 0/1\); row 3 has 'yes'"),
    ("seed", "seven", "seed must be a number; row 3 has 'seven'"),
])
def test_a_bad_text_cell_in_a_csv_is_named_not_the_first_row(tmp_path, column, value, expected):
    df = _real_trials().astype({column: object})
    df.loc[df.index[3], column] = value
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    with pytest.raises(ValueError, match=expected):
        load_trials(path)


def test_numbers_stored_as_text_are_refused_as_text():
    df = _real_trials()
    df["kp"] = df["kp"].astype(str)
    with pytest.raises(ValueError, match=r"kp must be a number; row 0 has '.*' \(text, not a value"):
        validate_trials(df)


def test_an_empty_csv_or_a_header_only_table_is_refused_naming_the_file(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty.csv is empty"):
        load_trials(empty)
    header = tmp_path / "header.csv"
    _real_trials().head(0).to_csv(header, index=False)
    with pytest.raises(ValueError, match="header.csv holds no trials"):
        load_trials(header)
    corrupt = tmp_path / "corrupt.parquet"
    corrupt.write_bytes(b"PAR1 not a parquet file")
    with pytest.raises(ValueError, match="corrupt.parquet is not a readable Parquet"):
        load_trials(corrupt)


def test_a_stray_csv_index_column_loads_with_a_warning(tmp_path):
    path = tmp_path / "indexed.csv"
    _real_trials().to_csv(path)  # index written as "Unnamed: 0"
    with pytest.warns(UserWarning, match="'Unnamed: 0'.*index=False"):
        table = load_trials(path)
    assert "Unnamed: 0" in table.columns


_CORRUPTIONS = st.one_of(st.text(max_size=6), st.sampled_from(["", "nan", "-1", "1e400", "True", "0.5", "31"]),
                         st.floats(-1e3, 1e3).map(repr))
_UNDETECTABLE_IF_VALID = ("time_s", "progress_m", "progress_fraction", "lateral_m", "wall_s")


@HYPOTHESIS
@given(data=st.data())
def test_one_corrupted_csv_cell_gives_an_error_naming_its_row_or_the_same_table(data, tmp_path):
    """Any one cell of a real trials CSV replaced by arbitrary text: an error that names that
    row, or a table identical to the original. The trial id hashes the inputs, so no edit of an
    input passes; the outcome floats have no such check, so a different valid number there
    passes by design (and must change nothing else)."""
    original = _real_trials(8)
    path = tmp_path / "trials.csv"
    original.to_csv(path, index=False)
    reference = load_trials(path)
    row = data.draw(st.integers(0, len(original) - 1))
    column = data.draw(st.sampled_from(list(original.columns)))
    text = data.draw(_CORRUPTIONS)
    lines = path.read_text().splitlines()
    cells = lines[row + 1].split(",")
    cells[list(original.columns).index(column)] = text.replace(",", ";").replace("\n", " ").replace("\r", " ")
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines[:row + 1] + [",".join(cells)] + lines[row + 2:]) + "\n")
    try:
        table = load_trials(bad)
    except ValueError as exc:
        assert f"row {row} " in str(exc) or f"row {row}," in str(exc) or str(exc).endswith(f"row {row}"), str(exc)
        return
    if column in _UNDETECTABLE_IF_VALID:
        pd.testing.assert_frame_equal(table.drop(columns=column), reference.drop(columns=column))
    else:
        pd.testing.assert_frame_equal(table, reference)
