"""Tests of attainment_lite.runs.measured: a measured file is taken as it is or refused by name."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from attainment_lite.runs.measured import MEASURED_COLUMNS, load_measured, validate_measured


def _measured(n=30, seed=0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({
        "ice": rng.integers(0, 2, n), "angle_deg": rng.uniform(0, 30, n), "kp": rng.uniform(0.01, 2, n),
        "ki": rng.uniform(0, 0.05, n), "kd": rng.uniform(0, 0.01, n),
    })
    df["success"] = df["angle_deg"] < 15
    df["operator"] = "ann"
    return df


def _write(df, tmp_path, name="measured.csv"):
    path = tmp_path / name
    df.to_csv(path, index=False) if name.endswith(".csv") else df.to_parquet(path)
    return path


@pytest.mark.parametrize("name", ["measured.csv", "measured.parquet"])
def test_a_valid_file_loads_with_its_extra_columns_and_generated_ids(tmp_path, name):
    table = load_measured(_write(_measured(), tmp_path, name))
    assert list(table.columns[:1]) == ["trial_id"] and table["trial_id"].tolist()[:2] == ["m0", "m1"]
    assert set(MEASURED_COLUMNS) <= set(table.columns) and (table["operator"] == "ann").all()
    assert table["success"].dtype == bool and table["ice"].dtype == np.int8


def test_repeated_rows_are_legal_and_the_robots_ids_are_kept(tmp_path):
    df = pd.concat([_measured(15), _measured(15)], ignore_index=True)
    df.insert(0, "trial_id", [f"run-{i:03d}" for i in range(len(df))])
    df["failure_reason"] = np.where(df["success"], "none", "slid_back")
    table = load_measured(_write(df, tmp_path))
    assert table["trial_id"].iloc[3] == "run-003" and table["failure_reason"].iloc[0] in ("none", "slid_back")


def _bad(column, row, value):
    df = _measured()
    df[column] = df[column].astype(object)
    df.loc[row, column] = value
    return df


@pytest.mark.parametrize("df, message", [
    (_measured().drop(columns="kd"), r"missing required column\(s\) 'kd'"),
    (_bad("angle_deg", 4, np.nan), "angle_deg must not be missing; row 4"),
    (_bad("kp", 7, "fast"), "kp must be a number; row 7 has 'fast'"),
    (_bad("success", 2, 0.7), r"success must be boolean .*row 2 has '0.7'"),
    (_bad("success", 5, "yes"), "success must be boolean .*row 5 has 'yes'"),
    (_bad("angle_deg", 9, 42.0), r"angle_deg must lie in \[0, 30\]; row 9 has 42.0"),
    (_measured().assign(angle_deg=lambda d: np.radians(d["angle_deg"])), "looks like radians"),
    (_bad("kp", 3, 0.001), r"kp must lie in the design space \[0.01, 2\].*row 3 has 0.001"),
    (_bad("ice", 6, 0.5), "ice must be 0 or 1 .*row 6 has 0.5"),
    (_measured(8), "has 8 trials; at least 20 are needed"),
    (_measured().assign(success=True), "successes only"),
    (_measured().assign(trial_id=["a"] * 30), "trial_id must be unique; rows 0 and 1"),
])
def test_bad_measured_tables_are_refused_naming_column_row_and_expectation(tmp_path, df, message):
    path = _write(df, tmp_path)
    with pytest.raises(ValueError, match=message) as info:
        load_measured(path)
    assert str(info.value).startswith("measured.csv")


def test_a_reason_column_under_another_name_is_refused_naming_the_one_name():
    df = _measured().assign(reason="none")
    with pytest.raises(ValueError, match="column 'reason'; the failure reason's column is named 'failure_reason'"):
        validate_measured(df)


def test_a_reason_that_contradicts_the_outcome_is_refused():
    df = _measured().assign(failure_reason="none")
    with pytest.raises(ValueError, match="failure_reason must be 'none' exactly when success is True"):
        validate_measured(df)


def test_files_of_other_kinds_or_empty_files_are_named(tmp_path):
    with pytest.raises(ValueError, match="must end in .parquet, .pq or .csv"):
        load_measured(tmp_path / "m.xlsx")
    empty = tmp_path / "m.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="m.csv is empty"):
        load_measured(empty)


def test_the_stand_in_robot_writes_a_measured_file_that_names_no_effect(tmp_path, capsys):
    from attainment_lite import cli

    out = tmp_path / "measured.csv"
    assert cli.main(["measure", "--twin", "payload=25,control_latency=0.05", "--n", "6", "--seed", "7",
                     "--out", str(out), "--n-jobs", "1"]) == 0
    text = out.read_text()
    assert "payload" not in text and "latency" not in text
    table = load_measured(out, min_trials=1)
    assert len(table) == 6 and {"failure_reason", "time_s"} <= set(table.columns)
    assert "6 measured trials" in capsys.readouterr().out


def test_save_measured_checks_the_table_before_it_replaces_a_file(tmp_path):
    from attainment_lite.runs.measured import save_measured

    out = tmp_path / "m.csv"
    out.write_text("kept\n")
    bad = _measured().assign(angle_deg=99.0)
    with pytest.raises(ValueError, match="angle_deg"):
        save_measured(bad, out)
    assert out.read_text() == "kept\n"
    good = _measured()
    save_measured(good, tmp_path / "m.parquet")
    assert len(load_measured(tmp_path / "m.parquet")) == len(good)


def test_effects_are_parsed_from_name_value_pairs():
    from attainment_lite.runs.measured import parse_effects

    assert parse_effects("payload=25, control_latency=0.05") == {"payload": 25.0, "control_latency": 0.05}
    assert parse_effects("nominal") == {} == parse_effects("")
    with pytest.raises(ValueError, match="given twice"):
        parse_effects("payload=1,payload=2")
    with pytest.raises(ValueError, match="needs a number"):
        parse_effects("payload=heavy")


def test_rows_copied_down_to_their_time_are_warned_about_and_kept():
    from attainment_lite.runs.measured import CopiedRowsWarning

    df = _measured(20).assign(time_s=np.linspace(3.0, 9.0, 20))
    doubled = pd.concat([df, df], ignore_index=True)
    with pytest.warns(CopiedRowsWarning, match="20 row\\(s\\) repeat an earlier row exactly, time_s included"):
        table = validate_measured(doubled)
    assert len(table) == 40  # warned, not dropped: the user decides
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", CopiedRowsWarning)
        validate_measured(pd.concat([df, df.assign(time_s=df["time_s"] + 0.01)], ignore_index=True))  # repeats: legal
