"""Tests of attainment_lite.runs.sweep: parallel sweeps and the resumable store.

Sweeps here run a fake runner (``conftest.FakeRunner``) (a logistic success curve in the ramp
angle, steeper failure on ice), never the PyBullet trial, through the same code
path as a real sweep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from attainment_lite.trials_table import FAILURE_REASONS, TRIALS_SCHEMA, validate_trials
from attainment_lite.runs.designs import lhs_design, sobol_design
from attainment_lite.runs.sweep import SweepStore, TrialError, run_sweep
from conftest import FakeRunner, count_lines, dict_runner

TESTS_DIR = Path(__file__).resolve().parent
REPO = TESTS_DIR.parent


def _logged_seeds(path) -> list[int]:
    try:
        return [int(x) for x in Path(path).read_text().split()]
    except FileNotFoundError:
        return []


def _expected(design: pd.DataFrame) -> pd.DataFrame:
    runner = FakeRunner()
    rows = [runner(r.ice, r.angle_deg, r.kp, r.ki, r.kd, r.seed).to_dict()
            for r in design.itertuples()]
    return pd.DataFrame(rows, index=design.index)


def _check_outcomes(result: pd.DataFrame, design: pd.DataFrame) -> None:
    """The sweep's result is the design, in order, with the fake runner's outcomes."""
    pd.testing.assert_frame_equal(result[list(design.columns)], design)
    expected = _expected(design)
    for col in expected.columns:
        np.testing.assert_array_equal(result[col].astype(object).to_numpy(),
                                      expected[col].astype(object).to_numpy(), err_msg=col)
    assert result["success"].dtype == bool
    assert isinstance(result["failure_reason"].dtype, pd.CategoricalDtype)
    assert list(result["failure_reason"].cat.categories) == list(FAILURE_REASONS)
    assert (result["wall_s"] >= 0).all()


# ---------------------------------------------------------------------- designs


def test_serial_sweep_returns_design_joined_with_outcomes(tmp_path):
    design = sobol_design(12, seed=0, n_repeats=2)
    result = run_sweep(design, runner=FakeRunner(), n_jobs=1, progress=False)
    _check_outcomes(result, design)
    validate_trials(result, strict=True)


def test_sweep_accepts_mapping_results_and_keeps_design_index_and_extras():
    design = lhs_design(6, seed=1)
    design.index = [f"r{i}" for i in range(6)]
    design["block"] = "a"
    result = run_sweep(design, runner=dict_runner, n_jobs=1, chunk_size=4, progress=False)
    assert list(result.index) == list(design.index)
    assert (result["block"] == "a").all()
    _check_outcomes(result, design)


def test_parallel_sweep_matches_serial_and_counts_each_trial_once(tmp_path):
    design = sobol_design(24, seed=4)
    log = tmp_path / "calls.log"
    result = run_sweep(design, tmp_path / "store", runner=FakeRunner(str(log)),
                       n_jobs=2, chunk_size=3, progress=False)
    _check_outcomes(result, design)
    assert sorted(_logged_seeds(log)) == sorted(design["seed"])
    assert len(SweepStore(tmp_path / "store").part_paths()) == 8


def test_dask_sweep_runs_on_a_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    design = sobol_design(16, seed=6)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        result = run_sweep(design, tmp_path / "store", runner=FakeRunner(), client=client,
                           progress=False)
    _check_outcomes(result, design)
    assert len(SweepStore(tmp_path / "store").part_paths()) >= 2


def test_runner_error_names_the_trial_and_keeps_finished_chunks(tmp_path):
    design = sobol_design(10, seed=0)
    log = tmp_path / "calls.log"
    store = SweepStore(tmp_path / "store")
    with pytest.raises(TrialError, match=r"trial [0-9a-f]{16} \(ice=.*fake runner told to fail"):
        run_sweep(design, store, runner=FakeRunner(str(log), fail_after=4), n_jobs=1,
                  chunk_size=2, progress=False)
    assert len(store.done_ids()) == 4
    first = set(_logged_seeds(log))
    log.unlink()
    result = run_sweep(design, store, runner=FakeRunner(str(log)), n_jobs=1, chunk_size=2,
                       progress=False)
    second = _logged_seeds(log)
    assert len(second) == 6 and not first & set(second)
    _check_outcomes(result, design)


_KILLED_SWEEP = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from conftest import FakeRunner
    from attainment_lite.runs.designs import sobol_design
    from attainment_lite.runs.sweep import run_sweep
    design = sobol_design(40, seed=11)
    run_sweep(design, {store!r}, runner=FakeRunner({log!r}, sleep_s=0.05), n_jobs=2,
              chunk_size=2, progress=False)
""")


def test_sweep_killed_midway_resumes_without_recomputing_or_duplicating(tmp_path):
    store_dir, log = tmp_path / "store", tmp_path / "calls.log"
    script = _KILLED_SWEEP.format(tests=str(TESTS_DIR), store=str(store_dir), log=str(log))
    # Its own process group, so the kill takes its worker processes too.
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    store = SweepStore(store_dir)
    deadline = time.monotonic() + 60
    try:
        while len(store.part_paths()) < 3:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the sweep wrote no parts in 60 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    # What a writer killed between creating and renaming a part leaves behind.
    (store_dir / ".tmp-killed.parquet").write_bytes(b"PAR1 torn")
    done = store.done_ids()
    assert 0 < len(done) < 40
    done_seeds = set(store.read()["seed"])

    log2 = tmp_path / "calls2.log"
    design = sobol_design(40, seed=11)
    result = run_sweep(design, store, runner=FakeRunner(str(log2)), n_jobs=2, chunk_size=2,
                       progress=False)
    rerun = _logged_seeds(log2)
    assert not done_seeds & set(rerun)  # no finished trial recomputed
    assert sorted(rerun) == sorted(set(design["seed"]) - done_seeds)
    assert not list(store_dir.glob(".tmp-*"))
    stored = store.read()
    assert stored["trial_id"].is_unique and len(stored) == 40
    _check_outcomes(result, design)


def test_store_refuses_another_design(tmp_path):
    store = SweepStore(tmp_path / "store")
    run_sweep(sobol_design(4, seed=0), store, runner=FakeRunner(), n_jobs=1, progress=False)
    with pytest.raises(ValueError, match="made for another design"):
        run_sweep(sobol_design(4, seed=1), store, runner=FakeRunner(), n_jobs=1, progress=False)
    with pytest.raises(ValueError, match="made with runner"):
        run_sweep(sobol_design(4, seed=0), store, runner=dict_runner, n_jobs=1, progress=False)
    manifest = json.loads((store.path / "manifest.json").read_text())
    assert manifest["n_trials"] == 4 and len(manifest["design_sha256"]) == 64


def test_completed_sweep_reruns_nothing(tmp_path):
    design, log = sobol_design(6, seed=0), tmp_path / "calls.log"
    first = run_sweep(design, tmp_path / "s", runner=FakeRunner(), n_jobs=1, progress=False)
    second = run_sweep(design, tmp_path / "s", runner=FakeRunner(str(log)), n_jobs=1,
                       progress=False)
    assert count_lines(log) == 0
    pd.testing.assert_frame_equal(first, second)


def test_store_read_raises_on_conflicting_duplicates(tmp_path):
    design = sobol_design(4, seed=0)
    store = SweepStore(tmp_path / "store")
    result = run_sweep(design, store, runner=FakeRunner(), n_jobs=1, chunk_size=4, progress=False)
    twin = result.iloc[:1].copy()
    store.write_part(twin)
    with pytest.raises(AssertionError, match="twice"):
        store.read()
    store.part_paths()[-1].unlink()
    flipped = twin.assign(time_s=twin["time_s"] + 1.0)
    store.write_part(flipped)
    with pytest.raises(ValueError, match="twice with different outcomes"):
        store.read()


def test_sweep_rejects_edited_design_and_outcome_columns():
    design = sobol_design(4, seed=0)
    edited = design.copy()
    edited.loc[2, "angle_deg"] = 1.0
    with pytest.raises(ValueError, match="row 2 .*inputs edited"):
        run_sweep(edited, runner=FakeRunner(), n_jobs=1, progress=False)
    ran = run_sweep(design, runner=FakeRunner(), n_jobs=1, progress=False)
    with pytest.raises(ValueError, match="already has outcome column"):
        run_sweep(ran, runner=FakeRunner(), n_jobs=1, progress=False)


def test_store_is_locked_against_a_second_sweep(tmp_path):
    store = SweepStore(tmp_path / "store")
    with store._lock():
        with pytest.raises(RuntimeError, match="in use by another sweep"):
            run_sweep(sobol_design(2, seed=0), store, runner=FakeRunner(), n_jobs=1,
                      progress=False)


def test_consolidate_writes_one_valid_file_in_design_order(tmp_path):
    design = sobol_design(10, seed=9)
    store = SweepStore(tmp_path / "store")
    result = run_sweep(design, store, runner=FakeRunner(), n_jobs=2, chunk_size=3, progress=False)
    out = store.consolidate(tmp_path / "trials.parquet", design=design)
    table = pd.read_parquet(out)
    pd.testing.assert_frame_equal(validate_trials(table), result.reset_index(drop=True))
    assert store.consolidate(tmp_path / "any_order.parquet") == tmp_path / "any_order.parquet"
    assert set(pd.read_parquet(tmp_path / "any_order.parquet")["trial_id"]) == set(design["trial_id"])


def test_empty_store_reads_as_an_empty_typed_table(tmp_path):
    empty = SweepStore(tmp_path / "nothing").read()
    assert len(empty) == 0 and list(empty.columns) == list(TRIALS_SCHEMA)


# ------------------------------------------------------- runner identity and store safety


def test_store_refuses_to_resume_under_a_twin_with_other_effects(tmp_path):
    from attainment_lite.sim.effects import Twin

    design = sobol_design(1, seed=3)
    store = tmp_path / "store"
    run_sweep(design, store, runner=Twin({"payload": 40.0}), n_jobs=1, progress=False)
    for other in (Twin({"torque_limit": 25.0}), Twin({})):
        with pytest.raises(ValueError, match=r"made with runner .*payload.* this sweep's runner is .*mix two worlds"):
            run_sweep(design, store, runner=other, n_jobs=1, progress=False)


def test_a_runner_without_a_stable_identity_is_refused_for_a_store_only(tmp_path):
    design = sobol_design(2, seed=0)
    runner = lambda *args: FakeRunner()(*args)  # noqa: E731
    with pytest.raises(ValueError, match="cannot be described stably"):
        run_sweep(design, tmp_path / "store", runner=runner, n_jobs=1, progress=False)
    assert not (tmp_path / "store").exists()
    assert len(run_sweep(design, runner=runner, n_jobs=1, progress=False)) == 2


def test_a_store_from_the_class_only_manifest_format_is_refused(tmp_path):
    design = sobol_design(2, seed=0)
    store = SweepStore(tmp_path / "store")
    run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)
    manifest = json.loads((store.path / "manifest.json").read_text())
    manifest.update(format=1, runner="conftest.FakeRunner")
    (store.path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="format 1 .*class only"):
        run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)


def test_a_truncated_manifest_or_a_foreign_part_is_named(tmp_path):
    design = sobol_design(4, seed=0)
    store = SweepStore(tmp_path / "store")
    run_sweep(design, store, runner=FakeRunner(), n_jobs=1, chunk_size=2, progress=False)
    manifest = store.path / "manifest.json"
    text = manifest.read_text()
    manifest.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"manifest.json is not valid JSON"):
        run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)
    manifest.write_text("[1, 2]")
    with pytest.raises(ValueError, match="must be a JSON object"):
        run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)
    manifest.write_text(text)
    store.part_paths()[0].write_bytes(b"PAR1 not really")
    with pytest.raises(ValueError, match=r"cannot read store part .*part-"):
        run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)


def test_a_store_path_that_is_a_file_is_refused_before_any_trial(tmp_path):
    path = tmp_path / "store"
    path.write_text("not a folder")
    log = tmp_path / "calls.log"
    with pytest.raises(ValueError, match="is a file; a store is a folder"):
        run_sweep(sobol_design(2, seed=0), path, runner=FakeRunner(str(log)), n_jobs=1, progress=False)
    assert count_lines(log) == 0


def test_a_read_only_store_reads_back_when_complete_and_refuses_work_before_any_trial(tmp_path, monkeypatch):
    design = sobol_design(4, seed=0)
    store = SweepStore(tmp_path / "store")
    full = run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)
    # Tests run as root, for whom chmod does not stop writes: the store is told it cannot write.
    monkeypatch.setattr(SweepStore, "writable", lambda self: False)
    again = run_sweep(design, store, runner=FakeRunner(), n_jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns="wall_s"), full.drop(columns="wall_s"))
    bigger = sobol_design(6, seed=0)
    log = tmp_path / "calls.log"
    with pytest.raises(ValueError, match="read-only"):
        run_sweep(bigger, SweepStore(tmp_path / "other"), runner=FakeRunner(str(log)), n_jobs=1, progress=False)
    assert count_lines(log) == 0
