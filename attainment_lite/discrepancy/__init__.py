"""What the simulation gets wrong, given measured trials: detect, explain, extend, measure the gain.

Small single-purpose modules, in the order a diagnosis runs (after sbi's diagnostics):

- :mod:`~attainment_lite.discrepancy.uncertainty`: the emulators' own error at the measured
  points (a low-rank basis of their joint posterior), the marginal likelihood that
  integrates it, and function draws for the nulls;
- :mod:`~attainment_lite.discrepancy.emulator`: p̂(x | effect, φ) from the committed
  emulator runs (one shared kernel, an error scale calibrated on held-out nominal
  trials), fitted once and cached as plain arrays;
- :mod:`~attainment_lite.discrepancy.likelihood`: Bernoulli log-likelihoods, per trial and marginal;
- :mod:`~attainment_lite.discrepancy.evidence`: the margins a name needs, the posterior over φ
  and its intervals, the goodness of fit after extension;
- :mod:`~attainment_lite.discrepancy.reasons`: P(failure reason | x, effect, φ) from the emulator runs,
  and the check of the measured failures' reasons under each candidate (success alone cannot separate some causes);
- :mod:`~attainment_lite.discrepancy.detect`: the test of "measured = nominal simulator",
  and where they differ;
- :mod:`~attainment_lite.discrepancy.replay`: the same test's exact leg, the measured points
  replayed on the nominal simulator (no emulator, so none of its error);
- :mod:`~attainment_lite.discrepancy.times`: a named cause's trial times, checked by re-simulating it;
- :mod:`~attainment_lite.discrepancy.explain`: each effect's φ fitted, compared by Bayes
  factors and held-out likelihood, and a verdict that names a cause only with a margin;
- :mod:`~attainment_lite.discrepancy.pairs`: two effects fitted at once (probit shifts added),
  named only with the same margins over the best single effect;
- :mod:`~attainment_lite.discrepancy.extension`: the simulator extended by the named effect (or pair),
  re-simulated on the emulators' design and refitted;
- :mod:`~attainment_lite.discrepancy.held_out`: the gain, measured on held-out measured trials
  against the nominal, correction (Kennedy–O'Hagan) and measured-only models;
- :mod:`~attainment_lite.discrepancy.report`: the verdict in words and as JSON;
- :mod:`~attainment_lite.discrepancy.figures`: the diagnosis's figures (where, profiles, power, gain);
- :mod:`~attainment_lite.discrepancy.power`: how many measured trials name an effect of a given size;
- :mod:`~attainment_lite.discrepancy.trust`: false alarms on nominal trials at growing n, with and
  without the emulators' error counted, and interval coverage;
- :mod:`~attainment_lite.discrepancy.information`: how much measured points can say about φ (Fisher
  information, the Cramér–Rao width of a calibrated interval);
- :mod:`~attainment_lite.discrepancy.cases`: hidden effects drawn for the tests and the bench.
"""

from .detect import detect
from .emulator import EffectEmulators, load_emulators
from .explain import VERDICTS, explain, fit_effects
from .extension import Extension, extend
from .held_out import gain
from .information import cramer_rao_width, fisher_information
from .pairs import explain_pair, fit_pairs
from .power import power_curve, trials_needed
from .reasons import REASON_TRUST, ReasonModel, load_reason_model, reason_check, reason_log_likelihood
from .replay import replay_test
from .trust import ExactView, false_alarms, interval_coverage

__all__ = ["EffectEmulators", "load_emulators", "detect", "fit_effects", "explain", "VERDICTS",
           "power_curve", "trials_needed",
           "fit_pairs", "explain_pair", "Extension", "extend", "gain",
           "REASON_TRUST", "ReasonModel", "load_reason_model", "reason_log_likelihood", "reason_check", "replay_test",
           "ExactView", "false_alarms", "interval_coverage", "fisher_information", "cramer_rao_width"]
