"""Runs: designs over X, the sweep's runner and its identity, parallel sweeps with a
resumable store, provenance sidecars, the committed data sets, and measured trials
(a user's file; a twin as a stand-in robot).

Modules: ``designs``, ``runner``, ``sweep``, ``provenance``, ``datasets``, ``measured``.
"""
