"""What the simulation gets wrong, given measured trials: detect, explain, extend, measure the gain.

Small single-purpose modules, in the order a diagnosis runs (after sbi's diagnostics):

- :mod:`~attainment_lite.discrepancy.emulator`: p̂(x | effect, φ) from the committed
  emulator runs, fitted once and cached;
- :mod:`~attainment_lite.discrepancy.likelihood`: Bernoulli log-likelihoods;
- :mod:`~attainment_lite.discrepancy.detect`: the test of "measured = nominal simulator",
  and where they differ;
- :mod:`~attainment_lite.discrepancy.explain`: each effect's φ fitted, compared by Bayes
  factors and held-out likelihood, and a verdict that names a cause only with a margin;
- :mod:`~attainment_lite.discrepancy.report`: the verdict in words and as JSON;
- :mod:`~attainment_lite.discrepancy.cases`: hidden effects drawn for the tests and the bench.
"""

from .detect import detect
from .emulator import EffectEmulators, load_emulators
from .explain import VERDICTS, explain, fit_effects

__all__ = ["EffectEmulators", "load_emulators", "detect", "fit_effects", "explain", "VERDICTS"]
