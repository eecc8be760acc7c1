"""How good are the fixes? Failing points from trials, the methods against the oracle, fixes re-simulated.

One definition for the fixes chapter and ``make bench`` (``bench_fixes``):

- :func:`failing_points`: points of a trials table where the model predicts failure,
  drawn (seeded) half from each surface, ice and no ice;
- :func:`compare_methods`: each method's fix at each point, with its validity *on the
  model* (re-checked here, not taken from the search), its distance against the
  oracle's and its time;
- :func:`method_table`: the comparison summarised per kind and method;
- :func:`resimulated_validity`: adaptive fixes re-simulated, for both readings.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ..space import AXES
from ..validation import check_positive_int, check_probability, check_seed
from .fix import METHODS, adaptive_fix, counterfactual_fix, verify

__all__ = ["failing_points", "compare_methods", "method_table", "resimulated_validity"]

#: Kinds of fix compared, and the features a counterfactual moves.
KINDS = {"adaptive": None, "counterfactual": ("angle_deg",)}


def failing_points(model, trials: pd.DataFrame, n: int, *, eta: float = 0.8, seed: int = 0) -> pd.DataFrame:
    """``n`` distinct points of ``trials`` where the model's p̂ < η, half with ice and half without.

    When one surface has fewer failing points than its half, all of them are taken and
    the other surface fills the rest. Columns :data:`AXES` plus ``p_hat`` and ``surface``.
    """
    n = check_positive_int(n, "n")
    eta = check_probability(eta, "eta")
    rng = np.random.default_rng(check_seed(seed))
    X = trials[list(AXES)].drop_duplicates().reset_index(drop=True)
    X["p_hat"] = model.predict_success(X[list(AXES)])
    failing = X[X["p_hat"] < eta]
    by_surface = {ice: failing[failing["ice"] == ice] for ice in (0.0, 1.0)}
    want = {0.0: n // 2, 1.0: n - n // 2}
    short = {ice: max(0, want[ice] - len(part)) for ice, part in by_surface.items()}
    want = {0.0: want[0.0] - short[0.0] + short[1.0], 1.0: want[1.0] - short[1.0] + short[0.0]}
    chosen = [part.iloc[rng.permutation(len(part))[: want[ice]]] for ice, part in by_surface.items()]
    out = pd.concat(chosen).reset_index(drop=True)
    out["surface"] = np.where(out["ice"] == 1.0, "ice", "no ice")
    if len(out) < n:
        raise ValueError(f"trials hold only {len(out)} points where the model predicts failure; {n} asked for")
    return out


def _fix(model, x: dict, kind: str, method: str, **options):
    free = KINDS[kind]
    if free is None:
        return adaptive_fix(model, x, method=method, **options)
    return counterfactual_fix(model, x, free=free, method=method, **options)


def compare_methods(model, points: pd.DataFrame, *, kinds=tuple(KINDS), methods=METHODS, eta: float = 0.8,
                    seed: int = 0, progress: bool = False) -> pd.DataFrame:
    """A row per point, kind and method: found, valid on the model, distance, the oracle's distance, ms.

    ``valid`` re-evaluates p̂ at the fixed point (p̂ ≥ η); ``has_fix`` is the oracle's
    verdict on the point, which decides which points count for validity; ``frozen_moved``
    counts the axes the kind must keep that the fix changed (0, always). One untimed
    query per kind and method first, so that no method's time includes a first call's
    set-up.
    """
    first = points[list(AXES)].iloc[0].to_dict()
    for kind in kinds:
        for m in methods:
            _fix(model, first, kind, m, eta=eta, seed=seed)
    rows = []
    for i, x in tqdm(list(points[list(AXES)].iterrows()), desc="fixes", disable=not progress):
        x = x.to_dict()
        for kind in kinds:
            found = {m: _fix(model, x, kind, m, eta=eta, seed=seed) for m in methods}
            oracle = found.get("oracle")
            for method, fix in found.items():
                p_after = float(model.predict_success(pd.DataFrame([fix.x_fix])[list(AXES)])[0])
                free = fix.free
                frozen_moved = sum(fix.x_fix[a] != x[a] for a in AXES if a not in free)
                rows.append({
                    "point": i, "surface": "ice" if x["ice"] == 1.0 else "no ice", "kind": kind, "method": method,
                    "found": fix.found, "valid": bool(fix.found and p_after >= eta), "distance": fix.distance,
                    "oracle_distance": oracle.distance if oracle is not None and oracle.found else np.nan,
                    "has_fix": bool(oracle.found) if oracle is not None else np.nan,
                    "ms": 1000 * fix.seconds, "p_before": fix.p_before, "p_after": p_after,
                    "frozen_moved": int(frozen_moved),
                })
    return pd.DataFrame(rows)


def method_table(comparison: pd.DataFrame) -> pd.DataFrame:
    """Per kind and method: points with a fix (the oracle's), validity, distance / oracle's, ms per query."""
    rows = []
    for (kind, method), part in comparison.groupby(["kind", "method"], sort=False):
        has = part[part["has_fix"] == True]  # noqa: E712 - NaN (no oracle) counts as unknown, not as True
        ratio = (has["distance"] / has["oracle_distance"])[has["valid"]]
        rows.append({
            "kind": kind, "method": method, "n_points": len(part), "n_with_fix": len(has),
            "validity": float(has["valid"].mean()) if len(has) else np.nan,
            "distance_ratio": float(ratio.median()) if len(ratio) else np.nan,
            "distance_ratio_max": float(ratio.max()) if len(ratio) else np.nan,
            "within_2pct": float((ratio <= 1.02).mean()) if len(ratio) else np.nan,
            "beyond_oracle": int((part["valid"] & (part["has_fix"] == False)).sum()),  # noqa: E712
            "frozen_moved": int(part["frozen_moved"].sum()),
            "ms_per_query": float(part["ms"].median()), "ms_p90": float(part["ms"].quantile(0.9)),
        })
    return pd.DataFrame(rows)


def resimulated_validity(model, points: pd.DataFrame, *, n_trials: int = 20, eta: float = 0.8,
                         confidence: float = 0.95, method: str = "optimise", runner=None, seed: int = 0,
                         n_jobs: int = 2, progress: bool = False) -> pd.DataFrame:
    """Each point's adaptive fix under both readings, re-simulated ``n_trials`` times.

    A row per point and reading: the fix's distance, p̂ after, and the re-simulated
    successes and rate (trial seeds differ per point, the same for both readings).
    Points without an adaptive fix under a reading get no row for it.
    """
    n_trials = check_positive_int(n_trials, "n_trials")
    seed = check_seed(seed)
    rows = []
    for i, x in tqdm(list(points[list(AXES)].iterrows()), desc="re-simulating fixes", disable=not progress):
        for reading in ("mean", "probabilistic"):
            fix = adaptive_fix(model, x.to_dict(), eta, reading=reading, confidence=confidence,
                                     method=method, seed=seed)
            if not fix.found:
                continue
            check = verify(fix, runner=runner, n=n_trials, seed=seed + 1000 * (i + 1), n_jobs=n_jobs)
            rows.append({"point": i, "reading": reading, "distance": fix.distance, "p_after": fix.p_after,
                         "successes": check.successes, "n": check.n, "rate": check.rate})
    return pd.DataFrame(rows)
