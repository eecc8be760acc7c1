"""The book's performance model: the GP fitted to the committed 400-trial sweep, once per process.

The regions chapter fits it (``PerformanceModel(seed=0)`` on ``sweep400``, the paper's
size); the fixes chapter, ``attainment-lite fix`` and the fixes benchmark ask the same
model, so a fix printed by the command line is the fix the book shows.
"""

from __future__ import annotations

__all__ = ["reference_model", "REFERENCE_DATASET"]

#: The committed trials the reference model is fitted to.
REFERENCE_DATASET = "sweep400"
_FITTED: dict = {}


def reference_model(seed: int = 0):
    """``PerformanceModel(seed=seed)`` fitted to :data:`REFERENCE_DATASET` (cached per seed and file)."""
    from .datasets import dataset_path, load_dataset
    from .provenance import read_sidecar
    from .regions import PerformanceModel
    from .space import AXES
    from .validation import check_seed

    seed = check_seed(seed)
    trials = load_dataset(REFERENCE_DATASET)  # checked against its sidecar
    key = (read_sidecar(dataset_path(REFERENCE_DATASET))["sha256"], seed)
    if key not in _FITTED:
        _FITTED[key] = PerformanceModel(seed=seed).fit(trials[list(AXES)], trials["success"])
    return _FITTED[key]
