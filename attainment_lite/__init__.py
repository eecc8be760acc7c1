"""attainment_lite: attainment regions in feature-parameter space for a Husky on a ramp.

The package behind the book, in rooms that follow the book's chapters;
``docs/ARCHITECTURE.md`` maps what each module owns and what it may import.

- Foundations: ``space`` (the space X, defined once), ``validation`` (argument and
  output-path checks, and how counts and numbers read in messages),
  ``atomic`` (atomic writes), ``lazy`` (deferred imports), ``paths`` (the data folder and
  the one cache), ``expectations`` (stated expectations such as ``">= 0.8"``),
  ``metrics`` (scores of probabilities), ``trials_table`` (the trials table) and
  ``figure_style`` (the figures' colours and labels).
- ``sim``: the simulator -- world, controller, trial, physical effects and the twin,
  the paper's phenomena.
- ``runs``: designs, the runner, sweeps and their resumable store, provenance, the
  committed data sets, measured trials (a user's file; a twin as a stand-in robot).
- ``features``: camera images, the Beta-VAE, the committed model, the latent read-out.
- ``regions``: the GP performance model, the book's reference model, region slices,
  their figures and the slicer.
- ``fixes``: adaptive and counterfactual fixes, their searches and evaluation.
- ``mapping``: the physical camera and domain, the maps to features, the predictor from
  an image to p̂, their evaluation.
- ``discrepancy``: measured data -- emulators over (x, φ), detection, the named cause,
  the extended simulator and its gain.
- Entry points: ``cli`` (the command line) and ``booktools`` (what runs the book:
  chapters, claims, the scorecard, diagrams, the Sphinx extension).

Heavy libraries (torch, gpytorch, the notebook tools) are imported only when used.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
