"""Every command of the README runs as written, from a clean folder beside a fresh clone's files.

The README's indented command lines that start with ``.venv/bin/`` are run in order (a
later one reads what an earlier one wrote, as a reader following along would), in a
temporary folder that links the checkout's ``.venv``, ``data`` and ``book``. Only the
commands that cannot run here are skipped, each for a stated reason.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess

from conftest import ROOT

#: The kernel's own shutdown race, logged after every cell has run (papermill has already
#: succeeded): ipykernel flushes stderr onto a socket pyzmq has just closed
#: (``ZMQError: Socket operation on non-socket``; upstream, e.g. spyder-ide/spyder#17615).
#: Only this block is set aside; any other traceback still fails the test.
KERNEL_SHUTDOWN_NOISE = re.compile(
    r"ERROR:tornado\.general:Uncaught exception in ZMQStream callback\nTraceback \(most recent call last\):\n"
    r"(?:[ \t].*\n)+zmq\.error\.ZMQError: Socket operation on non-socket\n?")


def without_kernel_shutdown_noise(stderr: str) -> str:
    """``stderr`` with the kernel's shutdown-race traceback removed (see :data:`KERNEL_SHUTDOWN_NOISE`)."""
    return KERNEL_SHUTDOWN_NOISE.sub("", stderr)


#: Commands that need what a test machine has not, and why.
NOT_HERE = {"tcp://scheduler": "needs a dask scheduler at a made-up address",
            "jupyter lab": "opens an interactive server"}


def readme_commands() -> list[str]:
    """The README's ``.venv/bin/...`` lines in code blocks, continuations joined, comments dropped."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    commands, i = [], 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("    .venv/bin/"):
            command = line.strip()
            while command.endswith("\\"):
                i += 1
                command = command[:-1].rstrip() + " " + lines[i].strip()
            commands.append(re.sub(r"\s+#.*$", "", command))
        i += 1
    return commands


def test_the_readme_has_the_commands_a_reader_is_told_to_run():
    names = {shlex.split(c)[0].rsplit("/", 1)[-1] + (" " + shlex.split(c)[1] if "attainment-lite" in c else "")
             for c in readme_commands()}
    assert {"attainment-lite predict", "attainment-lite render", "attainment-lite measure", "attainment-lite diagnose",
            "attainment-lite fix", "attainment-lite sweep", "attainment-lite next-trials", "jupytext",
            "papermill"} <= names, names
    assert not [c for c in readme_commands() if "[" in c or "photo.png" in c]  # runnable as written


def test_only_the_kernels_shutdown_race_is_set_aside():
    noise = ("Executing:  75%\nERROR:tornado.general:Uncaught exception in ZMQStream callback\n"
             "Traceback (most recent call last):\n"
             '  File "/x/zmq/eventloop/zmqstream.py", line 585, in _log_error\n    f.result()\n'
             '  File "zmq/backend/cython/_zmq.py", line 190, in zmq.backend.cython._zmq._check_rc\n'
             "zmq.error.ZMQError: Socket operation on non-socket\n\nExecuting: 100%\n")
    assert "Traceback" not in without_kernel_shutdown_noise(noise)
    real = 'Traceback (most recent call last):\n  File "cli.py", line 3, in main\nValueError: bad\n'
    assert "Traceback" in without_kernel_shutdown_noise(noise + real)
    other_zmq = noise.replace("Socket operation on non-socket", "Address already in use")
    assert "Traceback" in without_kernel_shutdown_noise(other_zmq)


def test_every_readme_command_runs_as_written(tmp_path):
    for name in (".venv", "data", "book"):
        os.symlink(ROOT / name, tmp_path / name)
    ran = []
    for command in readme_commands():
        if any(marker in command for marker in NOT_HERE):
            continue
        proc = subprocess.run(command, shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{command}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        assert "Traceback" not in without_kernel_shutdown_noise(proc.stderr), f"{command}\n{proc.stderr[-2000:]}"
        ran.append(command)
    assert len(ran) >= 10
    for written in ("out.json", "ramp.png", "measured.csv", "report.json", "active.parquet", "first.csv", "next.csv"):
        assert (tmp_path / written).is_file(), written
