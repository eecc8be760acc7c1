"""The reproduction scorecard: every claim of the paper beside this book's number, with a verdict.

Each :class:`Row` names a claim of the paper, the paper's value and where it says so,
and the chapter result it is compared with: a name the chapter glued (a claim, with
its own expectation, or a plain glued number). The row's *tolerance* is stated here,
as an expectation on that number (:mod:`attainment_lite.expectations`): the number
meets it, the row *agrees*; it does not, the row *disagrees*. A row whose ``basis`` is
``"not comparable"`` has no tolerance. ``basis`` also says whether an agreement is
independent, built in by construction (a constant chosen so that the paper's case
holds), or a *recipe check* (the book set the value itself: the row shows the recipe,
it cannot test the paper), and those are counted apart.

How each tolerance came to be is on its row (``tolerance_set``): the first scorecard
was written after the chapters whose numbers it reads, so its rows say "after the
fact"; a row added since names the commit that wrote its tolerance, and
``tests/test_scorecard.py`` checks that this commit holds the tolerance and that the
chapter glued no such number before it.

Each row also states the verdict the book's prose gives (``expected``):
:func:`failures` lists the rows whose measured verdict differs from it, and the
rows whose chapter claim fails its own expectation, so a chapter's number that
leaves its tolerance fails the scorecard chapter's test.

The numbers come from the chapters' executed notebooks (:func:`read_executed`),
written by ``make test`` (CI sizes) or ``make book`` (full sizes) before the
scorecard chapter runs: they are never typed here.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..expectations import parse_expectation
from .claims import EXPECT_SUFFIX, _glued_outputs

__all__ = ["Row", "ROWS", "BASES", "AFTER_THE_FACT", "VERDICTS", "read_executed", "scorecard", "totals", "failures"]

BASES = ("independent", "by construction", "recipe check", "not comparable")
#: ``tolerance_set`` of the rows written after the chapters had computed their numbers.
AFTER_THE_FACT = "after the fact"
VERDICTS = ("agrees", "disagrees", "not comparable")


@dataclass(frozen=True)
class Row:
    """One claim of the paper and the number of this book it is compared with.

    Parameters
    ----------
    claim : str
        The paper's claim in a few words.
    paper : str
        The paper's value, as the paper gives it.
    source : str
        Where the paper says it (section or figure).
    chapter, name : str
        The chapter (file stem) and the glued name of the book's number.
    tolerance : str or None
        The expectation on the book's number that counts as agreement (None: not comparable).
    basis : {"independent", "by construction", "recipe check", "not comparable"}
    expected : {"agrees", "disagrees", "not comparable"}
        The verdict the book states.
    reason : str
        Why it disagrees, how it is built in, or why it is not comparable.
    fmt : str
        How to print the book's number.
    unit : str
        Appended to the printed number.
    tolerance_set : str
        How the tolerance was set: :data:`AFTER_THE_FACT`, or ``"before: <commit>"``, the
        commit that wrote it (in the chapter's claim or here) before the number existed.
    """

    claim: str
    paper: str
    source: str
    chapter: str
    name: str
    tolerance: str | None
    basis: str
    expected: str
    reason: str = ""
    fmt: str = "{:.3g}"
    unit: str = ""
    tolerance_set: str = AFTER_THE_FACT

    def __post_init__(self):
        if self.tolerance_set != AFTER_THE_FACT and not self.tolerance_set.startswith("before: "):
            raise ValueError(f"row {self.name!r}: tolerance_set must be {AFTER_THE_FACT!r} or 'before: <commit>'; "
                             f"got {self.tolerance_set!r}")
        if self.basis not in BASES:
            raise ValueError(f"row {self.name!r}: basis must be one of {BASES}; got {self.basis!r}")
        if self.expected not in VERDICTS:
            raise ValueError(f"row {self.name!r}: expected must be one of {VERDICTS}; got {self.expected!r}")
        if (self.basis == "not comparable") != (self.tolerance is None):
            raise ValueError(f"row {self.name!r}: a tolerance exactly when the row is comparable")
        if (self.basis == "not comparable") != (self.expected == "not comparable"):
            raise ValueError(f"row {self.name!r}: 'not comparable' is a basis and a verdict together")
        if self.tolerance is not None:
            parse_expectation(self.tolerance)
        if self.expected != "agrees" and not self.reason:
            raise ValueError(f"row {self.name!r}: a row that does not agree says why (reason)")


_BUILT = "constants chosen so that the paper's cases hold (simulation chapter)"

#: The scorecard, in the paper's order.
ROWS: tuple[Row, ...] = (
    Row("Trials the performance model is fitted on", "more than 400", "its method", "regions", "n_train", "> 400",
        "recipe check", "disagrees", "this book fits exactly 400 on purpose, which is not the paper's 'more than "
        "400' (the committed 2048-trial sweep is there for larger fits)", fmt="{:.0f}"),
    Row("Ice shrinks the region (lower success on ice; tested from 10° on, the book's choice)", "shown in its region figures", "claim 1", "simulation",
        "ice_bins_violating", "== 0", "independent", "agrees", fmt="{:.0f}",
        unit=" angle bins where ice does not lower success (one-sided Fisher test)"),
    Row("A Kp band without ice: too little Kp fails", "shown in its region figures", "claim 2", "simulation",
        "kp_band_p_low", "< 0.01", "by construction", "agrees", "the low end rests on the torque limit: " + _BUILT,
        fmt="{:.2g}", unit=" (p, lowest Kp bin)"),
    Row("A Kp band without ice: too much Kp fails", "shown in its region figures", "claim 2", "simulation",
        "kp_band_p_high", "< 0.01", "by construction", "agrees",
        "the gain normalisation and the rotor inertia set where high gains fail: " + _BUILT,
        fmt="{:.2g}", unit=" (p, highest Kp bin)"),
    Row("On ice, large Kp is detrimental", "shown in its region figures", "claim 2", "simulation", "ice_high_kp_slope", "< 0",
        "by construction", "agrees", "the rotor inertia sets where a slipping side rings: " + _BUILT,
        fmt="{:.2f}", unit=" (logistic slope)"),
    Row("On ice the robot fails by slipping off a side", "slips off a side", "its task", "simulation",
        "ice_failure_share_slipped_off_side", "> 0.5", "independent", "disagrees",
        "here most ice failures slide back or stall (the simulation chapter gives the shares); slipping off "
        "happens at moderate gains only", fmt="{:.0%}", unit=" of ice failures slip off a side",
        tolerance_set="before: 256200b"),
    Row("Without ice, a steepness limit towards 30°", "shown in its region figures", "claim 1", "simulation", "steep_no_ice_rate",
        "<= 0.15", "independent", "agrees", fmt="{:.2f}", unit=" (success, 27–30°)"),
    Row("Ki and Kd have no significant effect", "no visible effect at Kp = 1", "claim 2", "simulation", "kikd_p_value", "> 0.01",
        "independent", "agrees", fmt="{:.2f}", unit=" (p)"),
    Row("The region is smaller on ice than off", "its Kp–angle panels", "claim 1", "regions", "region_share_gap", "> 0.1",
        "independent", "agrees", fmt="{:.2f}", unit=" (share off ice − on ice)"),
    Row("Beta-VAE recipe: the latent's size", "32", "claim 3", "features", "recipe_latent_dim", "== 32",
        "recipe check", "agrees", "the book trains the paper's recipe: a setting, not a result", fmt="{:.0f}"),
    Row("Beta-VAE recipe: β", "20", "claim 3", "features", "recipe_beta", "== 20", "recipe check", "agrees",
        "the book trains the paper's recipe: a setting, not a result", fmt="{:.0f}"),
    Row("One latent for ice and one for steepness can be chosen", "one latent each, by hand", "claim 3", "features",
        "ice_accuracy", ">= 0.95", "independent", "agrees", fmt="{:.3f}", unit=" (held-out ice accuracy)"),
    Row("The linear maps from the paper's four latents", "ice = 1.10·z − 0.38", "claim 4", "intro", "ice_slope",
        "in [1.095, 1.105]", "independent", "agrees", fmt="{:.2f}", unit=" (ice slope)"),
    Row("", "angle = −17.39·z + 1.65", "claim 4", "intro", "angle_slope", "in [-17.395, -17.385]", "independent",
        "agrees", fmt="{:.2f}", unit=" (angle slope)"),
    Row("The four-image map reads physical images", "used for the physical robot", "claim 4", "mapping",
        "angle_mae_four", None, "not comparable", "not comparable",
        "the paper reports no error for its map, and this book's physical domain is its own invention; the "
        "book's 3° target is its own (mapping chapter)", fmt="{:.1f}", unit="° MAE on the book's physical images"),
    Row("", "the same construction on simulated images", "claim 4", "mapping",
        "angle_mae_four_simulated", None, "not comparable", "not comparable",
        "two images fix a line the angle latent does not follow even on simulated images", fmt="{:.1f}",
        unit="° MAE on simulated images"),
    Row("The worked image read through the map", "ice = 1.09", "claim 5", "mapping", "worked_ice_value", None,
        "not comparable", "not comparable", "the image is this book's rendering of the case through its own "
        "physical camera, not the paper's photograph", fmt="{:.2f}", unit=" (the ice line)"),
    Row("", "angle = 13.53°", "claim 5", "mapping", "worked_angle", None, "not comparable", "not comparable",
        "the same image: the book's rendering, read by the book's default map (ridge on all latents)",
        fmt="{:.1f}", unit="°"),
    Row("The failing case: ice, 13.5°, Kp = 0.05", "p̂ = 0.52", "claim 5", "fixes", "adaptive_p_before",
        "in [0.37, 0.67]", "independent", "disagrees",
        "this simulated Husky fails the case on every seed; the paper's own model on these trials is as sure "
        "(the next row), so the likelihood is not the reason", fmt="{:.2f}"),
    Row("The failing case read by the paper's own model (GP regression on 0/1)", "p̂ = 0.52", "claim 5", "regions",
        "p_paper_point_regression", "in [0.37, 0.67]", "independent", "disagrees",
        "on this book's trials the regression is as sure of the failure as the classifier: the difference from "
        "the paper lies in the trials, not in the model", fmt="{:.2f}", tolerance_set="before: ef46f14"),
    Row("Its adaptive fix", "θ* = (0.5, 1e-5, 0)", "claim 5", "fixes", "adaptive_kp", "in [0.3, 0.7]",
        "by construction", "agrees", "Kp = 0.5 climbing 13.5° on ice: " + _BUILT, fmt="{:.2f}", unit=" (Kp)"),
    Row("θ* is inside the region", "p̂ = 0.802", "claim 5", "fixes", "p_paper_theta", ">= 0.8", "by construction",
        "agrees", _BUILT, fmt="{:.2f}"),
    Row("The fix works on the robot", "3 of 3 trials", "claim 5", "fixes", "adaptive_resim_rate", ">= 0.8",
        "by construction", "agrees", "re-simulated, not on a robot; Kp ≈ 0.5 climbing 13.5° on ice: " + _BUILT,
        fmt="{:.0%}", unit=" re-simulated"),
    Row("Too much gain: Kp 1.3 fails, 0.8 works", "1.3 → 0.8", "its no-ice case", "fixes", "p_kp_08_no_ice", ">= 0.8",
        "by construction", "agrees", "the case's angle is chosen so that it exists (the fixes chapter)",
        fmt="{:.2f}", unit=" (p̂ at 0.8)"),
    Row("", "the fix: Kp 1.3 → 0.8", "its no-ice case", "fixes", "high_gain_kp_after", "in [0.6, 1.0]",
        "independent", "disagrees", "the book's nearest fix stops just inside the boundary, at the angle chosen so "
        "that a failure exists; the paper's 0.8 lies well inside", fmt="{:.2f}", unit=" (Kp after the fix)"),
    Row("The fixes are found by sequential importance sampling", "its method", "its method", "fixes",
        "sis_adaptive_distance_ratio", "<= 1.2", "independent", "agrees",
        fmt="{:.2f}", unit=" (SIS distance / the oracle's, adaptive fixes)"),
    Row("Counterfactual: the steep iced ramp", "22° → ≈ 8°", "claim 5", "fixes", "cf_angle_after", "in [5, 11]",
        "independent", "disagrees", "this simulated Husky climbs steeper iced ramps than the paper's", fmt="{:.1f}",
        unit="°"),
    Row("Counterfactual: remove the ice", "z1* = 0.53", "claim 5", "fixes", "cf_ice_removed", "== 1", "independent",
        "agrees", fmt="{:.0f}", unit=" (removing the ice fixes it)"),
    Row("Ice friction is estimated from a few physical trials", "a few trials", "§III", "measured",
        "ice_calibration_trials", "<= 40", "independent", "agrees", fmt="{:.0f}",
        unit=" trials on ice (4 labs in 5 tell it from the simulator's)", tolerance_set="before: a375d99"),
    Row("Beyond the paper: measured trials name the simulator's missing effect", "— (not in the paper)", "—",
        "measured", "answer_named_right", None, "not comparable", "not comparable",
        "the book's main addition; `make bench` measures naming, false alarms and intervals on hidden cases "
        "(_build/bench/discrepancy.json)", fmt="{:.0f}", unit=" (the chapter's hidden effect named right)"),
    Row("", "— (not in the paper)", "—", "measured", "hidden_named_share", None, "not comparable", "not comparable",
        "hidden effects drawn as the tests draw them, 150 trials each, at the chapter's size; the bench's "
        "name_accuracy and wrong_name_rate count 30 cases", fmt="{:.0%}", unit=" of the chapter's hidden cases named right"),
    Row("", "— (not in the paper)", "—", "measured", "cover_share", None, "not comparable", "not comparable",
        "the 90 % interval of φ on the same cases; the bench's phi_coverage_90 counts 60", fmt="{:.0%}",
        unit=" of their 90 % intervals hold the truth"),
    Row("", "— (not in the paper)", "—", "measured", "trust_alarm_share", None, "not comparable", "not comparable",
        "sets of the committed nominal trials, which also set the emulator's error scale; the bench's "
        "false_alarm_rate_n150/_n300/_n600 count fresh nominal runs", fmt="{:.0%}",
        unit=" of nominal sets called wrong (α = 5 %)"),
    Row("The GP's fit time", "about a minute", "its method", "regions", "fit_s", None, "not comparable",
        "not comparable", "another machine, another implementation and likelihood", fmt="{:.1f}", unit=" s"),
)


def _glued_numbers(nb) -> tuple[dict, dict]:
    """(numbers, expectations): every glued plain number of a notebook, and each claim's expectation."""
    numbers, expects = {}, {}
    for name, text in _glued_outputs(nb):
        if text is None:
            continue
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            continue
        if name.endswith(EXPECT_SUFFIX):
            expects[name[: -len(EXPECT_SUFFIX)]] = value
        elif isinstance(value, (int, float)):  # a bool is an int: 0 or 1
            numbers[name] = float(value)
    return numbers, expects


def read_executed(executed_dir, chapters, *, sources_dir=None) -> dict:
    """``{chapter: (numbers, expectations)}`` from the executed notebooks ``<executed_dir>/<chapter>.ipynb``.

    A missing notebook, or one older than its chapter's source (in ``sources_dir``),
    is refused naming the chapter and what to run: the scorecard never shows stale
    numbers.
    """
    # deferred: the notebook tools cost seconds at import
    import nbformat

    executed_dir = Path(executed_dir)
    out = {}
    for chapter in chapters:
        path = executed_dir / f"{chapter}.ipynb"
        if not path.is_file():
            raise FileNotFoundError(f"no executed notebook for chapter {chapter!r} at {path}; run the chapters first "
                                    "(make test at CI sizes, make book at full sizes)")
        if sources_dir is not None:
            source = Path(sources_dir) / f"{chapter}.md"
            if source.is_file() and source.stat().st_mtime > path.stat().st_mtime:
                raise RuntimeError(f"the executed notebook of {chapter!r} ({path}) is older than {source}; "
                                   "run the chapters again")
        out[chapter] = _glued_numbers(nbformat.read(str(path), as_version=4))
    return out


def scorecard(executed: dict, rows: tuple[Row, ...] = ROWS) -> pd.DataFrame:
    """The table: a row per claim with the paper's and the book's values, the tolerance and the verdict.

    ``executed`` is :func:`read_executed`'s result. Also returned per row: the
    number itself (``value``), whether the chapter's own claim holds
    (``chapter_claim_holds``; True for a plain glued number) and the stated verdict.
    """
    records = []
    for row in rows:
        numbers, expects = executed[row.chapter]
        if row.name not in numbers:
            raise KeyError(f"chapter {row.chapter!r} glues no number {row.name!r} (scorecard row {row.claim!r})")
        value = numbers[row.name]
        if row.tolerance is None:
            verdict = "not comparable"
        else:
            verdict = "agrees" if parse_expectation(row.tolerance)(value) else "disagrees"
        own = expects.get(row.name)
        records.append({
            "claim": row.claim, "paper": row.paper, "source": row.source,
            "this book": row.fmt.format(value) + row.unit, "tolerance": row.tolerance or "—",
            "verdict": verdict, "basis": row.basis, "reason": row.reason,
            "chapter": row.chapter, "value": value, "stated": row.expected, "tolerance_set": row.tolerance_set,
            "chapter_claim_holds": True if own is None else bool(parse_expectation(own)(value)),
        })
    return pd.DataFrame(records)


def totals(table: pd.DataFrame) -> dict:
    """Counts: independent agreements, agreements by construction, recipe checks, disagreements, not comparable.

    A recipe check is counted as one whatever its verdict: it shows a setting, not a finding.
    """
    agrees = table["verdict"] == "agrees"
    recipe = table["basis"] == "recipe check"
    return {"agrees": int((agrees & (table["basis"] == "independent")).sum()),
            "by_construction": int((agrees & (table["basis"] == "by construction")).sum()),
            "recipe_checks": int(recipe.sum()),
            "disagrees": int(((table["verdict"] == "disagrees") & ~recipe).sum()),
            "not_comparable": int((table["verdict"] == "not comparable").sum()),
            "rows": int(len(table))}


def failures(table: pd.DataFrame) -> list[str]:
    """A message for each row whose verdict is not the one the book states, or whose chapter claim fails."""
    out = []
    for _, r in table.iterrows():
        if r["verdict"] != r["stated"]:
            out.append(f"{r['chapter']}: {r['claim'] or r['paper']!r} now {r['verdict']} ({r['this book']}, "
                       f"tolerance {r['tolerance']}); the book says it {r['stated']}")
        if not r["chapter_claim_holds"]:
            out.append(f"{r['chapter']}: the number behind {r['claim'] or r['paper']!r} fails its chapter's claim")
    return out
