"""Tests of attainment_lite.runs.provenance: sidecars record how a file was made and catch changes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from attainment_lite.runs.designs import sobol_design
from attainment_lite.runs.provenance import verify_provenance, write_provenance
from attainment_lite.runs.sweep import run_sweep
from conftest import FakeRunner


def test_provenance_records_and_verifies_the_file(tmp_path):
    path = tmp_path / "trials.parquet"
    run_sweep(sobol_design(4, seed=0), runner=FakeRunner(), n_jobs=1,
              progress=False).to_parquet(path)
    side = write_provenance(path, generator="attainment_lite.runs.sweep.run_sweep",
                            arguments={"n": np.int64(4), "design": "sobol"}, seed=0)
    assert side.name == "trials.parquet.provenance.json"
    record = verify_provenance(path)
    assert record["n_rows"] == 4 and record["seed"] == 0 and record["arguments"]["n"] == 4
    assert record["package_version"] and record["python_version"] and record["created_utc"]
    assert "pybullet_version" in record and len(record["sha256"]) == 64
    with open(path, "ab") as fh:
        fh.write(b"\0")
    with pytest.raises(ValueError, match="changed after it was made"):
        verify_provenance(path)


def test_provenance_needs_the_sidecar(tmp_path):
    path = tmp_path / "x.parquet"
    pd.DataFrame({"a": [1]}).to_parquet(path)
    with pytest.raises(FileNotFoundError, match="provenance"):
        verify_provenance(path)


@pytest.mark.parametrize("text, match", [
    ('{"sha256": "ab', "is unreadable"),
    ("[1, 2, 3]", "holds a JSON list, not an object"),
    ('{"generator": "x"}', "has no SHA-256 digest"),
])
def test_a_corrupt_sidecar_is_named(tmp_path, text, match):
    path = tmp_path / "x.parquet"
    pd.DataFrame({"a": [1]}).to_parquet(path)
    (tmp_path / "x.parquet.provenance.json").write_text(text)
    with pytest.raises(ValueError, match=f"x.parquet.provenance.json .*{match}"):
        verify_provenance(path)
