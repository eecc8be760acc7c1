"""A diagnosis in words, and as the JSON that other tools read.

The JSON keys are a contract: ``verdict``, ``named`` (what the diagnosis names: an effect,
the two effects of a named pair, or null), ``effect``, ``phi``, ``phi_interval``,
``p_value``, ``candidates`` (each ``effect``, ``phi``, ``loglik_gain``, with the
interval, Bayes factor and held-out gain beside them), ``gain`` and ``n_trials``.
``gain`` is null unless the extended model's gain was measured
(:func:`~attainment_lite.discrepancy.held_out.gain`); then it holds ``effect``,
``phi_train``, ``n_train``, ``n_test``, ``n_design``, ``log_loss_gain`` and its
``log_loss_gain_interval`` (nats per held-out trial, extended over nominal) and
``models`` (each model's held-out log-loss and Brier score with intervals).
``reason_check`` is null unless the measured table has failure reasons; then it is
:func:`~attainment_lite.discrepancy.reasons.reason_check`'s result (its p-values those of
the predictive check, φ refitted per replicate, when a discrepancy was detected).
``check`` is null unless a discrepancy was detected; then it is the best candidate's
:func:`~attainment_lite.discrepancy.criticism.predictive_check` (``statistics``,
``p_values``, ``p_value``). ``other_log_bf`` is the log Bayes factor of the explicit
"other" explanation (:mod:`~attainment_lite.discrepancy.other`) over nominal, null when not
computed. ``detection.replay`` is null unless the measured points were replayed on the
nominal simulator (:func:`~attainment_lite.discrepancy.replay.replay_test`: ``p_value``,
``pooled_p``, ``cells_p``, ``times_p``, ``n_time_pairs``, ``time_resolution_s``, ``n_points``,
``measured_counts``, ``replayed_counts``, ``reasons``, ``times``, ``scatter_p``, ``odd_counts``);
``detection.p_value`` then bounds all three legs. ``time_check`` is null unless a name was checked against the trial times; then it
is :func:`~attainment_lite.discrepancy.times.time_check`'s result (``agrees``, ``decided``, ``p_values``,
``median_shift_s``, ``n_pairs``, ``n_points``, ``reason``). ``times_interval`` is null unless it was
asked for and a single name given; then it is
:func:`~attainment_lite.discrepancy.time_interval.times_interval`'s result (``interval``, ``phi``,
``speed_factor``, ``open_low``, ``open_high``, ``spoke``, ``grid``, ``n_points``, ``spread``,
``level``, ``reason``): φ from the successes' times up to a speed factor, beside
``phi_interval``. ``replay_check`` is null unless
a name was given where the replay had detected the discrepancy, or the failure reasons'
check refuted the best candidate (its reason model is an emulator; the replay decides); then it is
:func:`~attainment_lite.discrepancy.replay.confirm_by_replay`'s result (``agrees``,
``p_values`` per φ, ``reason``). ``pair`` is null unless
no single effect explained the trials; then it is the best pair of effects fitted at once
(:func:`~attainment_lite.discrepancy.pairs.explain_pair`, without its table of every pair).
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..validation import count, fixed
from .times import MIN_PAIRS

__all__ = ["report_text", "report_json", "gain_summary"]


def gain_summary(gain: dict | None) -> dict | None:
    """The gain as plain data: its figures and the models' scores as records (no fitted models)."""
    if gain is None:
        return None
    out = {k: v for k, v in gain.items() if k not in ("table", "fitted", "extension")}
    out["models"] = gain["table"].to_dict("records")
    return out


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def report_json(report: dict) -> str:
    """The report as JSON text (the detection's cells table as records)."""
    detection = report.get("detection") or {}
    out = {k: report.get(k) for k in ("verdict", "effect", "phi", "phi_interval", "p_value", "candidates",
                                      "ambiguous_between", "separating_points", "fit_after_p", "reason",
                                      "n_trials", "reason_check", "named", "other_log_bf", "check",
                                      "time_check", "replay_check", "times_interval")}
    pair = report.get("pair")
    out["pair"] = None if pair is None else {k: v for k, v in pair.items() if k != "pairs"}
    out["gain"] = gain_summary(report.get("gain"))
    out["detection"] = {k: v for k, v in detection.items() if k != "cells"}
    if "cells" in detection:
        out["detection"]["cells"] = detection["cells"].to_dict("records")
    return json.dumps(_plain(out), indent=2) + "\n"


def report_text(report: dict) -> str:
    """The verdict, where the simulator is wrong, and the candidates, in plain words."""
    lines = [f"verdict: {report['verdict']} — {report['reason']}",
             f"{report['n_trials']} measured trials; detection p = {report['p_value']:.3g}"]
    cells = report["detection"]["cells"]
    wrong = cells[cells["p_value"] < 0.05].sort_values("p_value")
    replayed = report["detection"].get("replay")
    if replayed is not None:
        shown = lambda c: ", ".join(f"{k} {v}" for k, v in c.items())  # noqa: E731
        lines.append(f"  replayed on the nominal simulator at {replayed['n_points']} measured points: p = "
                     f"{replayed['p_value']:.3g} (measured: {shown(replayed['measured_counts'])}; replayed: "
                     f"{shown(replayed['replayed_counts'])}"
                     + ("" if replayed.get("times_p") is None else
                        f"; the successes' times: p = {replayed['times_p']:.3g} over {replayed['n_time_pairs']} "
                        "pairs that differ")
                     + ("" if replayed.get("scatter_p") is None else
                        f"; the scatter, replayed twice: p = {replayed['scatter_p']:.3g}, the odd one out at "
                        f"{replayed['odd_counts']['measured']} points for the measured, "
                        f"{replayed['odd_counts']['replay']} and {replayed['odd_counts']['second_replay']} "
                        "for the replays") + ")")
    for row in wrong.head(5).itertuples():
        lines.append(f"  where: {'ice' if row.ice else 'no ice'}, angle {row.angle_deg}°, Kp {row.kp}: "
                     f"measured {row.measured_rate:.2f} ({row.measured_low:.2f}–{row.measured_high:.2f}) "
                     f"vs simulated {row.simulated_rate:.2f} over {row.n} trials")
    lines.append("candidates (best evidence first):")
    for c in report["candidates"]:
        lines.append(f"  {c['effect']:<16} φ̂ = {c['phi']:.3g} ({c['phi_low']:.3g}–{c['phi_high']:.3g}; nominal "
                     f"{c['nominal_phi']:.3g}); log-likelihood gain {fixed(c['loglik_gain'])} nats, "
                     f"log Bayes factor {fixed(c['log_bf'])}, held-out gain {fixed(c['cv_gain'])} nats")
    if report.get("other_log_bf") is not None:
        lines.append(f"  {'other':<16} a free-form discrepancy δ(x) on the nominal simulator; "
                     f"log Bayes factor {fixed(report['other_log_bf'])}")
    check = report.get("check")
    if check is not None:
        pv = ", ".join(f"{k.replace('_', ' ')} {v:.3g}" for k, v in check["p_values"].items())
        lines.append(f"check of {report['candidates'][0]['effect']} with φ refitted in every replicate: "
                     f"p = {check['p_value']:.3g} ({pv})")
    timing = report.get("time_check")
    if timing is not None:
        where = count(timing["n_points"], "measured success", "measured successes")
        verdict = "the name stands" if timing["agrees"] else "the name is withdrawn"
        lines.append(f"trial times, re-simulated at {where}: {timing['reason']} -> {verdict}")
        if not timing["decided"] and report.get("effect") is not None:
            lines.append(f"  the times could not decide (fewer than {MIN_PAIRS} successes both measured and re-run): "
                         f"trials where {report['effect']} predicts success would let them "
                         f"(next-trials --confirm {report['effect']}={report['phi']:.3g})")
    by_times = report.get("times_interval")
    if by_times is not None:
        lines.append(f"φ from the trial times, up to a speed factor: {by_times['reason']}")
    confirm = report.get("replay_check")
    if confirm is not None:
        lines.append(f"the name replayed at the measured points: {confirm['reason']} -> "
                     f"{'the name stands' if confirm['agrees'] else 'the name is withdrawn'}")
    rc = report.get("reason_check")
    if rc is not None and rc["n_failures"] == 0:
        lines.append("failure reasons: none to read (every measured trial succeeded)")
    elif rc is not None:
        lines.append(f"failure reasons ({rc['n_failures']} failures) "
                     f"{'agree' if rc['agrees'] else 'disagree'} with {rc['best_effect']} = {rc['best_phi']:.3g} "
                     f"(reason deviance test p = {rc['p_value']:.3g}; reason counts p = {rc['counts_p_value']:.3g}; "
                     f"combined {rc['combined_p_value']:.3g})"
                     + ("" if rc["agrees"] else ": a cause outside the catalogue, or more than one"))
        if rc["favoured"] is not None:
            fav = next(c for c in rc["candidates"] if c["effect"] == rc["favoured"])
            lines.append(f"  the reasons favour {fav['effect']} (reason log-likelihood gain over nominal "
                         f"{fixed(fav['loglik_gain'], sign=True)} nats; {rc['best_effect']} {fixed(rc['candidates'][0]['loglik_gain'], sign=True)})")
    pair = report.get("pair")
    if pair is not None:
        (a, b), (pa, pb), ((al, ah), (bl, bh)) = pair["effects"], pair["phi"], pair["phi_interval"]
        lines.append(f"two effects at once: {a} = {pa:.3g} ({al:.3g}–{ah:.3g}) with {b} = {pb:.3g} ({bl:.3g}–{bh:.3g}); "
                     f"log Bayes factor {fixed(pair['log_bf_over_single'], sign=True)} over the best single effect, "
                     f"{fixed(pair['log_bf_over_next_pair'], sign=True)} over {' with '.join(pair['next_pair'])}; fit after p = "
                     f"{pair['fit_after_p']:.3g} -> {'named' if pair['named'] else 'not named'}")
    g = report.get("gain")
    if g is not None:
        lo, hi = g["log_loss_gain_interval"]
        phi = g["phi_train"]
        phi = " and ".join(f"{v:.3g}" for v in phi) if isinstance(phi, (tuple, list)) else f"{phi:.3g}"
        lines.append(f"gain on {g['n_test']} held-out measured trials ({g['effect']} = {phi} fitted on "
                     f"the other {g['n_train']}, {g['n_design']} trials re-simulated): log-loss per trial")
        for row in g["table"].itertuples():
            lines.append(f"  {row.model:<14} {row.log_loss:.3f} ({row.log_loss_low:.3f}–{row.log_loss_high:.3f}); "
                         f"gain over nominal {row.log_loss_gain:+.3f} ({row.gain_low:+.3f} to {row.gain_high:+.3f})")
        lines.append(f"  the extended simulator {'predicts better' if lo > 0 else 'is not shown to predict better'} "
                     f"than the nominal one (gain {g['log_loss_gain']:+.3f}, 95 % interval {lo:+.3f} to {hi:+.3f})")
    return "\n".join(lines)
