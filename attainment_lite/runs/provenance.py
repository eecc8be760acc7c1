"""Provenance sidecars: how a committed file was made, and the check that it still is that file.

Every committed data file and model checkpoint has a ``<file>.provenance.json``
beside it recording its generator, arguments, seed, the package, PyBullet and
Python versions, its row count (Parquet files) and its SHA-256.
:func:`write_provenance` writes one; :func:`verify_provenance` refuses a file that
changed after it was made.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from pathlib import Path
import platform
import re
from typing import Any, Mapping

import numpy as np
import pyarrow.parquet as pq

from .. import __version__
from ..atomic import atomic_write_text
from ..validation import check_seed

__all__ = ["write_provenance", "verify_provenance", "read_sidecar", "check_digest", "provenance_path", "sha256_file",
           "utc_timestamp"]


def utc_timestamp() -> str:
    """The current UTC time, ISO 8601 to the second: when a record was made."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance_path(path: Path) -> Path:
    """The sidecar's path: ``<file>.provenance.json`` beside the file."""
    path = Path(path)
    return path.with_name(path.name + ".provenance.json")


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"provenance arguments must be JSON-serialisable; got {type(obj).__name__}")


def _pybullet_version() -> str | None:
    # Read from the installed metadata rather than importing PyBullet (slow,
    # and it prints a banner).
    from importlib import metadata

    try:
        return metadata.version("pybullet")
    except metadata.PackageNotFoundError:
        return None


def _n_rows(path: Path) -> int | None:
    """Rows of a Parquet file; ``None`` for other files (a model checkpoint has no rows)."""
    if path.suffix != ".parquet":
        return None

    return int(pq.read_metadata(path).num_rows)


def write_provenance(
    path: str | os.PathLike,
    *,
    generator: str,
    arguments: Mapping[str, Any],
    seed: int | None,
) -> Path:
    """Write the sidecar ``<file>.provenance.json`` saying how a file was made.

    Parameters
    ----------
    path : path-like
        The data file, already written.
    generator : str
        What made it: a dotted function name or a make target
        (``"attainment_lite.runs.sweep.run_sweep"``, ``"make data/trials.parquet"``).
    arguments : mapping
        The generator's arguments, JSON-serialisable.
    seed : int or None
        The seed the data was made with.

    Returns
    -------
    pathlib.Path
        The sidecar's path. It holds the generator, arguments, seed, the
        package, PyBullet and Python versions, the row count (Parquet files), the UTC time
        and the file's SHA-256.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no data file at {path}")
    if not isinstance(generator, str) or not generator:
        raise ValueError(f"generator must be a non-empty string; got {generator!r}")
    if not isinstance(arguments, Mapping):
        raise TypeError(f"arguments must be a mapping; got {type(arguments).__name__}")
    if seed is not None:
        seed = check_seed(seed)
    record = {
        "file": path.name,
        "generator": generator,
        "arguments": dict(arguments),
        "seed": seed,
        "package": "attainment_lite",
        "package_version": __version__,
        "pybullet_version": _pybullet_version(),
        "python_version": platform.python_version(),
        "n_rows": _n_rows(path),
        "created_utc": utc_timestamp(),
        "sha256": sha256_file(path),
    }
    text = json.dumps(record, indent=2, default=_json_default) + "\n"
    out = provenance_path(path)
    atomic_write_text(out, text)
    return out


_SHA256 = re.compile(r"[0-9a-f]{64}")


def read_sidecar(path: str | os.PathLike) -> dict:
    """The record of a data file's provenance sidecar, checked to be one.

    Raises
    ------
    FileNotFoundError
        If the sidecar is missing.
    ValueError
        Naming the sidecar, if it is unreadable, truncated, not a JSON object, or has
        no SHA-256 digest.
    """
    side = provenance_path(Path(path))
    if not side.is_file():
        raise FileNotFoundError(f"no provenance sidecar {side.name} beside {path}")
    what = "the JSON object with a 'sha256' digest that write_provenance writes"
    try:
        record = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"provenance sidecar {side} is unreadable ({type(exc).__name__}: {exc}); "
                         f"expected {what}") from None
    if not isinstance(record, dict):
        raise ValueError(f"provenance sidecar {side} holds a JSON {type(record).__name__}, not an object; "
                         f"expected {what}")
    digest = record.get("sha256")
    if not isinstance(digest, str) or not _SHA256.fullmatch(digest.lower()):
        raise ValueError(f"provenance sidecar {side} has no SHA-256 digest (64 hex digits) under 'sha256'; "
                         f"got {digest!r}; expected {what}")
    return record


def check_digest(path: str | os.PathLike, actual: str, record: dict) -> None:
    """Refuse a file whose SHA-256 ``actual`` differs from its sidecar ``record``'s."""
    recorded = record["sha256"].lower()
    if actual != recorded:
        raise ValueError(
            f"{path} has sha256 {actual[:12]}..., its provenance records "
            f"{recorded[:12]}...; the file changed after it was made "
            f"(regenerate with {record.get('generator')!r})"
        )


def verify_provenance(path: str | os.PathLike) -> dict:
    """Check a data file against its provenance sidecar.

    Returns
    -------
    dict
        The sidecar's record.

    Raises
    ------
    FileNotFoundError
        If the file or its sidecar is missing.
    ValueError
        If the file's SHA-256 (or row count) differs from the record: the file
        changed after it was made; regenerate it with the recorded generator.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no data file at {path}")
    record = read_sidecar(path)
    check_digest(path, sha256_file(path), record)
    n = _n_rows(path)
    if record.get("n_rows") != n:
        raise ValueError(f"{path.name} has {n} rows, its provenance records {record.get('n_rows')}")
    return record
