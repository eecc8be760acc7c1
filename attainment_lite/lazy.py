"""Modules imported on first use, for modules that worker processes import.

A sweep worker imports :mod:`attainment_lite.runs.sweep` (and through it the trials
schema) to run chunks of trials; deferring pandas until a table is actually built
spares each worker process about half a second of start-up, which matters for
short sweeps.
"""

from __future__ import annotations

import importlib

__all__ = ["LazyModule"]


class LazyModule:
    """A module imported on its first attribute access: ``pd = LazyModule("pandas")``."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self._name), attr)

    def __repr__(self) -> str:
        return f"<lazy module {self._name!r}>"
