"""A local worker process exits when the process that started it dies.

loky's workers outlive a parent killed by SIGKILL (they wait for work until their idle
timeout, minutes later); a killed ``measure`` or ``sweep`` would leave them running.
Each task sent to a worker starts, once per worker process, a daemon thread that
polls the worker's parent: when the worker has been re-parented (its parent died),
it exits at once. The task names the parent's pid, so in-process execution
(``n_jobs=1``) never watches anything: a command run under ``nohup`` whose shell
exits keeps running.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["POLL_S", "exit_with_parent"]

#: Seconds between two looks at the parent.
POLL_S = 0.5

_watching: set[int] = set()
_lock = threading.Lock()


def exit_with_parent(parent_pid: int) -> None:
    """In a worker started by ``parent_pid``: exit this process when that parent is gone (idempotent)."""
    if os.getpid() == parent_pid or os.getppid() != parent_pid:
        return  # in the parent itself, or not its child: nothing to watch
    with _lock:
        if parent_pid in _watching:
            return
        _watching.add(parent_pid)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(POLL_S)
        os._exit(1)  # the parent is gone: nobody will read this worker's results

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()
