"""Atomic file writes: a reader sees the old file or the whole new one, never half of it.

Every file the package writes for later reading -- a sweep store's parts and
manifest, a provenance sidecar, the image cache, a model checkpoint -- goes through
:func:`atomic_write`: the content is written to a temporary file in the same folder,
flushed and fsynced, renamed over the destination, and the folder is fsynced so the
rename itself survives a power cut. A writer killed at any moment leaves at most a
``.tmp-*`` file, which :meth:`attainment_lite.runs.sweep.SweepStore.clean_temp` removes.
"""

from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path
from typing import IO, Iterator
import uuid

__all__ = ["TEMP_PREFIX", "atomic_write", "atomic_write_text"]

#: Temporary files start with this, so that readers of a folder can skip them.
TEMP_PREFIX = ".tmp-"


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", **open_kwargs) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on success move it onto ``path``.

    Parameters
    ----------
    path : path-like
        The destination; its folder is created if missing.
    mode : {"wb", "w"}
        Binary or text.
    **open_kwargs
        Passed to :func:`open` (e.g. ``encoding="utf-8"``).

    Yields
    ------
    file object
        Write the content to it. If the block raises, the temporary file is removed
        and ``path`` is left as it was. A file replaced keeps its permission bits.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w'; got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f"{TEMP_PREFIX}{uuid.uuid4().hex}{path.suffix}"
    try:
        with open(tmp, mode.replace("w", "x"), **open_kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        try:  # a replaced file keeps its permissions
            os.chmod(tmp, stat.S_IMODE(path.stat().st_mode))
        except FileNotFoundError:
            pass
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path."""
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def _fsync_dir(directory: Path) -> None:
    # Makes the rename itself durable; not every platform lets a folder be opened.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
