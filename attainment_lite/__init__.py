"""attainment_lite: attainment regions in feature-parameter space for a Husky on a ramp.

The package behind the book, one module a concept; ``docs/ARCHITECTURE.md`` maps what
each owns and what it may import.

- Foundations: ``space`` (the space X, defined once), ``validation`` (argument checks),
  ``atomic`` (atomic writes), ``lazy`` (deferred imports), ``expectations`` (stated
  expectations such as ``">= 0.8"``).
- Data: ``data`` (the trials table), ``metrics`` (scores of probabilities).
- The simulator: ``world``, ``controller``, ``trial``, ``effects`` (physical effects
  and the twin).
- Runs: ``designs``, ``provenance``, ``runners``, ``sweep``, ``datasets``, ``measured``
  (measured trials and a twin as a stand-in robot).
- Perception: ``images``, ``physical_camera`` (the physical camera's optics and sensor),
  ``physical_domain`` (the twin's world as the physical camera sees it),
  ``vae``, ``features``, ``pretrained``, ``mapping``.
- The performance model: ``regions``, ``phenomena``, ``plots``, ``widgets``,
  ``reference_model`` (the book's GP on the committed 400-trial sweep).
- Sim to physical: ``feature_maps`` (the paper's lines and ridge, calibrated on labelled
  physical images), ``physical_predictor`` (image and gains to p̂), ``mapping_evaluation``
  (how good the maps are), ``mapping_plots``.
- Fixes: ``fixes`` (adaptive and counterfactual fixes, verified by re-simulation) on
  ``fix_search`` (the searches); ``fix_evaluation`` (the methods compared, fixes re-simulated).
- Measured data: ``discrepancy`` (emulators over (x, φ), detection, explanation).
- Entry points: ``cli`` (the command line) and ``booktools`` (what runs the book:
  chapters, claims, diagrams, the Sphinx extension).

Heavy modules (PyBullet, torch) are imported only when used.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
