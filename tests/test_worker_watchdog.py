"""A SIGKILLed sweep leaves no local worker behind: each exits when its parent dies."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import psutil

from attainment_lite.runs.worker_watchdog import POLL_S, exit_with_parent

SCRIPT = textwrap.dedent("""
    import time
    from attainment_lite.runs.designs import sobol_design
    from attainment_lite.runs.sweep import run_sweep
    from attainment_lite.sim.trial import TrialResult

    def slow(ice, angle_deg, kp, ki, kd, seed):
        time.sleep(30)

    print("started", flush=True)
    run_sweep(sobol_design(8, seed=0), runner=slow, n_jobs=2, progress=False)
""")


def _workers(parent: psutil.Process) -> list[psutil.Process]:
    return [c for c in parent.children(recursive=True) if "python" in c.name().lower()]


def test_a_killed_sweep_leaves_no_worker_running(tmp_path):
    script = tmp_path / "sweep.py"
    script.write_text(SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "started"
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while len(_workers(parent)) < 2 and time.monotonic() < deadline:  # loky's workers (and its tracker)
            time.sleep(0.2)
        time.sleep(3)  # the workers have taken their first chunks, and started watching
        workers = [w for w in _workers(parent) if "resource_tracker" not in " ".join(w.cmdline())]
        assert workers, "no worker process started"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    gone, alive = psutil.wait_procs(workers, timeout=10 * POLL_S + 5)
    for w in alive:
        w.kill()
    assert not alive, f"{len(alive)} worker(s) outlived their killed parent"


def test_the_parent_itself_is_never_watched():
    exit_with_parent(os.getpid())  # in-process execution (n_jobs=1): returns, starts nothing
    exit_with_parent(os.getppid() + 1_000_000)  # not this process's parent: nothing to watch
    import threading

    assert not any(t.name == "exit-with-parent" for t in threading.enumerate())
