"""Where the project's files live: the repository, its committed data and the one cache.

One definition, imported everywhere else, so that no path depends on the folder a
command was started from. ``data/`` holds the committed inputs (each with its
provenance sidecar); ``data/cache/`` holds what is regenerable (rendered image sets,
fitted emulators), ignored by git.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["REPO_ROOT", "DATA_DIR", "CACHE_DIR"]

#: The repository (the package is installed editable, from its checkout).
REPO_ROOT = Path(__file__).resolve().parents[1]
#: The committed data sets, the committed Beta-VAE and their sidecars.
DATA_DIR = REPO_ROOT / "data"
#: Regenerable caches: image sets, physical image sets, fitted emulators.
CACHE_DIR = DATA_DIR / "cache"
