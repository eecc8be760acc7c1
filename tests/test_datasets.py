"""The committed data sets: present, untampered, valid, and reproducible row by row."""

import numpy as np
import pytest

from attainment_lite.runs import designs, provenance
from attainment_lite.runs.datasets import DATASETS, dataset_path, load_dataset
from attainment_lite.sim.effects import Twin
from attainment_lite.sim.trial import run_trial

OUTCOMES = ["success", "failure_reason", "time_s", "progress_m", "progress_fraction", "lateral_m"]


@pytest.mark.parametrize("name", list(DATASETS))
def test_committed_data_set_matches_its_provenance_and_schema(name):
    trials = load_dataset(name)  # verifies sha256 and validates the schema
    record = provenance.verify_provenance(dataset_path(name))
    assert record["seed"] == DATASETS[name].seed
    assert record["arguments"] == DATASETS[name].arguments
    assert trials["trial_id"].is_unique


def test_sweeps_have_the_promised_sizes():
    assert len(load_dataset("sweep400")) == 400
    assert len(load_dataset("sweep2000")) >= 2000


@pytest.mark.parametrize("name", [n for n, spec in DATASETS.items() if spec.kind == "trials"])
def test_a_few_committed_rows_regenerate_exactly(name):
    trials = load_dataset(name)
    paired = "effect" in trials.columns  # one design run by the nominal simulator and by twins
    rows = trials.groupby("effect", sort=False).sample(1, random_state=0) if paired else \
        trials.sample(3, random_state=0)
    for row in rows.itertuples():
        runner = run_trial
        if paired and row.effect != "nominal":
            runner = Twin({row.effect: row.effect_value})
        got = runner(row.ice, row.angle_deg, row.kp, row.ki, row.kd, row.seed).to_dict()
        for column in OUTCOMES:
            want = getattr(row, column)
            want = want.item() if isinstance(want, np.generic) else want
            if isinstance(want, float):
                # the same physics to the last few bits: a contact solver's sum can differ by an ulp
                # between processes (seen: 1.2e-16 m in progress_m), never by a physical amount
                assert got[column] == pytest.approx(want, rel=1e-12, abs=1e-12), (name, row.trial_id, column)
            else:
                assert got[column] == want, (name, row.trial_id, column)


@pytest.mark.parametrize("name", [n for n, spec in DATASETS.items() if spec.kind == "measured"])
def test_a_committed_measured_file_regenerates_from_its_recipe(name):
    """A measured file has no seeds (a robot's log has none): its design is rebuilt from the recipe."""
    spec = DATASETS[name]
    measured = load_dataset(name)
    design = designs.sobol_design(spec.arguments["n"], seed=spec.seed)
    np.testing.assert_allclose(measured[["angle_deg", "kp", "ki", "kd"]].to_numpy(float),
                               design[["angle_deg", "kp", "ki", "kd"]].to_numpy(float))
    twin = Twin(spec.arguments["twin"])
    for i in (0, 7, 41):
        row = design.iloc[i]
        got = twin(row.ice, row.angle_deg, row.kp, row.ki, row.kd, int(row.seed)).to_dict()
        assert (got["success"], got["failure_reason"]) == (measured["success"][i], measured["failure_reason"][i])


def test_committed_sweep_design_is_the_documented_sobol_design():
    trials = load_dataset("sweep400")
    design = designs.sobol_design(400, seed=DATASETS["sweep400"].seed)
    assert trials["trial_id"].tolist() == design["trial_id"].tolist()
