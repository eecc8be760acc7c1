"""Simulator speed: trial-loop overhead, 2-worker sweep speed-up, the 400-trial sweep."""

from __future__ import annotations

import os
import time

# Benchmarks time processes, not threads: one BLAS thread per process.
os.environ.setdefault("OMP_NUM_THREADS", "1")

from attainment_lite.runs import designs, sweep
from attainment_lite.sim import trial  # noqa: E402


def _timed_sweep(design, n_jobs: int) -> float:
    t0 = time.perf_counter()
    sweep.run_sweep(design, n_jobs=n_jobs, progress=False)
    return time.perf_counter() - t0


def run() -> dict:
    rates = trial.trial_step_rates(seed=0, n_steps=4800)
    # Speed-up: the same 128 trials (about 20 s of work) on 1 worker (this process) and on
    # 2 local worker processes. The first 2-worker run starts the processes (cold); joblib
    # keeps them, so the second run measures the parallel work alone (warm).
    small = designs.sobol_design(128, seed=11)
    t1 = _timed_sweep(small, 1)
    t2_cold = _timed_sweep(small, 2)
    t2 = _timed_sweep(small, 2)
    # The paper-size sweep, on this machine's 2 cores.
    t400 = _timed_sweep(designs.sobol_design(400, seed=0), 2)
    return {
        "raw_steps_per_s": round(rates["raw_steps_per_s"], 1),
        "loop_steps_per_s": round(rates["loop_steps_per_s"], 1),
        "loop_ratio": round(rates["ratio"], 3),
        "sweep128_1_worker_s": round(t1, 2),
        "sweep128_2_workers_cold_s": round(t2_cold, 2),
        "sweep128_2_workers_s": round(t2, 2),
        "speedup_2_workers_cold": round(t1 / t2_cold, 3),
        "speedup_2_workers": round(t1 / t2, 3),
        "sweep400_s": round(t400, 1),
    }
