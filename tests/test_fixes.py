"""Fixes: the nearest point of the region, with frozen axes frozen, binary ice, honest 'no fix' and clear errors.

A test double with a known boundary -- the region is a ball in design ranges -- gives
the known nearest point; the book's performance model gives the paper's cases.
"""

import math

import numpy as np
import pytest
from scipy import special

from attainment_lite.fixes.fix import METHODS, adaptive_fix, counterfactual_fix, find_fix, verify
from attainment_lite.metrics import wilson_interval
from attainment_lite.space import AXES, DESIGN_SPACE, GAIN_AXES

from conftest import FakeRunner

LOW = np.array([DESIGN_SPACE[a][0] for a in AXES])
SPAN = np.array([DESIGN_SPACE[a][1] - DESIGN_SPACE[a][0] for a in AXES])


class BallModel:
    """p̂ ≥ η exactly inside a ball of radius ``radius`` (design ranges) around ``centre``; P[p̂ > η] ≥ 0.95
    exactly inside the ball of radius ``radius - margin``."""

    def __init__(self, centre: dict, radius: float, eta: float = 0.8, margin: float = 0.05, slope: float = 4.0):
        self.c = (np.array([centre[a] for a in AXES]) - LOW) / SPAN
        self.radius, self.eta, self.margin, self.slope = radius, eta, margin, slope

    def _dist(self, X):
        U = (np.atleast_2d(np.asarray(X, float)) - LOW) / SPAN
        return np.linalg.norm(U - self.c, axis=1)

    def predict_success(self, X):
        return special.ndtr(special.ndtri(self.eta) + self.slope * (self.radius - self._dist(X)))

    def prob_above(self, X, eta=0.8):
        return special.ndtr(special.ndtri(0.95) + self.slope * (self.radius - self.margin - self._dist(X)))


CENTRE = dict(ice=1.0, angle_deg=10.0, kp=1.0, ki=0.025, kd=0.005)
FAILING = dict(ice=1.0, angle_deg=10.0, kp=0.2, ki=0.01, kd=0.002)


def _expected_gain_fix(radius):
    u0 = (np.array([FAILING[a] for a in AXES]) - LOW) / SPAN
    c = (np.array([CENTRE[a] for a in AXES]) - LOW) / SPAN
    return c + radius * (u0 - c) / np.linalg.norm(u0 - c), np.linalg.norm(u0 - c) - radius


@pytest.mark.parametrize("method", METHODS)
def test_adaptive_fix_finds_the_known_nearest_point_of_a_ball(method):
    model = BallModel(CENTRE, radius=0.3)
    fix = adaptive_fix(model, FAILING, method=method)
    u_expected, d_expected = _expected_gain_fix(0.3)
    assert fix.found and fix.kind == "adaptive"
    assert fix.p_after >= 0.8 > fix.p_before
    assert fix.distance == pytest.approx(d_expected, rel=0.02 if method == "oracle" else 0.01)
    u = (np.array([fix.x_fix[a] for a in AXES]) - LOW) / SPAN
    assert np.allclose(u, u_expected, atol=0.03)
    # the features are frozen exactly: the same floats, not nearly
    assert fix.x_fix["ice"] == FAILING["ice"] and fix.x_fix["angle_deg"] == FAILING["angle_deg"]
    assert set(fix.moved) <= set(GAIN_AXES)


def test_probabilistic_reading_asks_for_a_margin_and_moves_farther():
    model = BallModel(CENTRE, radius=0.3, margin=0.05)
    mean = adaptive_fix(model, FAILING, reading="mean")
    prob = adaptive_fix(model, FAILING, reading="probabilistic", confidence=0.95)
    assert prob.found and prob.reading_after >= 0.95
    assert prob.distance == pytest.approx(mean.distance + 0.05, abs=0.005)


@pytest.mark.parametrize("method", METHODS)
def test_counterfactual_moves_the_angle_only(method):
    model = BallModel(dict(CENTRE, kp=0.2, ki=0.01, kd=0.002), radius=0.2)  # ball centred on the gains of x
    x = dict(FAILING, angle_deg=25.0)
    fix = counterfactual_fix(model, x, free=("angle_deg",), method=method)
    # nearest: angle 10 + 0.2 * 30 = 16 deg
    assert fix.found and fix.x_fix["angle_deg"] == pytest.approx(16.0, abs=0.05)
    assert all(fix.x_fix[a] == x[a] for a in AXES if a != "angle_deg")
    assert fix.moved == ("angle_deg",)


def test_ice_is_tried_as_zero_and_one_never_a_fraction():
    model = BallModel(dict(FAILING, ice=0.0), radius=0.1)  # only the ice-free ramp at x's angle attains
    fix = counterfactual_fix(model, FAILING, free=("ice", "angle_deg"))
    assert fix.found and fix.x_fix["ice"] == 0.0
    assert fix.distance == pytest.approx(1.0, abs=1e-9)  # removing the ice costs one design range
    only_ice = counterfactual_fix(model, FAILING, free=("ice",))
    assert only_ice.x_fix["ice"] == 0.0 and only_ice.moved == ("ice",)


def test_a_continuous_ice_reading_is_thresholded_at_the_midpoint():
    model = BallModel(CENTRE, radius=0.3)
    fix = adaptive_fix(model, dict(FAILING, ice=0.53), ice_midpoint=0.5)
    assert fix.x["ice"] == 1.0 and fix.ice_reading == 0.53
    assert adaptive_fix(model, dict(FAILING, ice=1.09), ice_midpoint=0.5).x["ice"] == 1.0  # the paper's reading
    assert adaptive_fix(model, dict(FAILING, ice=0.47), ice_midpoint=0.5).x["ice"] == 0.0
    with pytest.raises(ValueError, match="ice_midpoint"):
        adaptive_fix(model, dict(FAILING, ice=0.53))


@pytest.mark.parametrize("method", METHODS)
def test_an_unreachable_target_is_reported_as_no_fix(method):
    model = BallModel(dict(CENTRE, ice=0.0), radius=0.2)  # attains only without ice: gains cannot help
    fix = adaptive_fix(model, FAILING, method=method)
    assert not fix.found
    assert fix.summary().startswith("no adaptive fix within the design space")
    assert all(DESIGN_SPACE[a][0] <= fix.x_fix[a] <= DESIGN_SPACE[a][1] for a in GAIN_AXES)


def test_a_point_already_in_the_region_needs_no_fix():
    fix = adaptive_fix(BallModel(CENTRE, radius=0.3), CENTRE)
    assert fix.found and fix.moved == () and fix.distance == 0.0
    assert "nothing to fix" in fix.summary()


@pytest.mark.parametrize("x, kwargs, message", [
    (dict(FAILING, angle_deg=40.0), {}, r"x\['angle_deg'\] must be a finite number in \[0, 30\]"),
    ({k: v for k, v in FAILING.items() if k != "kd"}, {}, "missing axis 'kd'"),
    (dict(FAILING, kp="0.5"), {}, r"x\['kp'\]"),
    (FAILING, {"eta": 1.2}, "eta must be"),
    (FAILING, {"reading": "median"}, "reading must be one of"),
    (FAILING, {"method": "annealing"}, "method must be one of"),
])
def test_bad_inputs_are_refused_by_name(x, kwargs, message):
    with pytest.raises(ValueError, match=message):
        adaptive_fix(BallModel(CENTRE, radius=0.3), x, **kwargs)


def test_unknown_or_wrong_free_axes_are_refused():
    model = BallModel(CENTRE, radius=0.3)
    with pytest.raises(ValueError, match="free must name distinct axes"):
        find_fix(model, FAILING, free=("friction",))
    with pytest.raises(ValueError, match="a counterfactual moves features only"):
        counterfactual_fix(model, FAILING, free=("kp",))


def test_verify_resimulates_the_fix_and_gives_a_wilson_interval():
    fix = adaptive_fix(BallModel(CENTRE, radius=0.3), dict(FAILING, ice=0.0, angle_deg=5.0))
    check = verify(fix, runner=FakeRunner(), n=12, seed=3, n_jobs=1)
    assert check.n == 12 and len(check.trials) == 12
    assert (check.trials["angle_deg"] == fix.x_fix["angle_deg"]).all()
    assert check.successes == int(check.trials["success"].sum())
    low, high = wilson_interval(check.successes, 12)
    assert (check.low, check.high) == pytest.approx((low, high))
    assert sum(check.reasons.values()) == 12 - check.successes


def test_three_of_three_tells_little():
    low, high = wilson_interval(3, 3)
    assert math.isclose(high, 1.0) and 0.43 < low < 0.45


# ------------------------------------------------------------------ on the book's model, and the command line


def test_the_papers_adaptive_case_on_the_books_model_agrees_across_methods():
    from attainment_lite.regions.reference_model import reference_model

    model = reference_model()
    x = dict(ice=1, angle_deg=13.53, kp=0.05, ki=1e-6, kd=0.0)
    found = {m: adaptive_fix(model, x, method=m) for m in METHODS}
    assert all(f.found and f.p_before < 0.8 <= f.p_after for f in found.values())
    oracle = found["oracle"].distance
    assert found["optimise"].distance <= 1.02 * oracle
    assert found["sis"].distance <= 1.10 * oracle


def test_cli_fix_prints_the_fix_and_exits_1_when_there_is_none(capsys):
    from attainment_lite.cli import main

    assert main(["fix", "--ice", "1", "--angle", "13.5", "--kp", "0.05", "--ki", "1e-6", "--kd", "0"]) == 0
    out = capsys.readouterr().out
    assert "adaptive fix (optimise): kp 0.05 →" in out and "angle_deg [deg]" in out
    assert main(["fix", "--ice", "1", "--angle", "25", "--kp", "0.5", "--ki", "1e-5", "--kd", "0"]) == 1
    assert "no adaptive fix within the design space" in capsys.readouterr().out
    assert main(["fix", "--ice", "1", "--angle", "22", "--kp", "0.5", "--ki", "1e-5", "--kd", "0",
                 "--counterfactual", "ice,angle_deg"]) == 0
    assert "counterfactual fix" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--angle", "42"], "--angle must be a finite number in [0, 30]"),
    (["--eta", "1.5"], "eta must be"),
    (["--verify", "0"], "--verify must be"),
    (["--ice", "0.6"], "ice_midpoint"),
])
def test_cli_fix_refuses_bad_input_in_one_line(capsys, argv, message):
    from attainment_lite.cli import main

    base = {"--ice": "1", "--angle": "13.5", "--kp": "0.05", "--ki": "1e-6", "--kd": "0"}
    args = dict(base)
    for flag, value in zip(argv[::2], argv[1::2]):
        args[flag] = value
    assert main(["fix", *[t for kv in args.items() for t in kv]]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------ evaluation of the methods


def test_methods_are_compared_against_the_oracle_on_failing_points_of_both_surfaces():
    import pandas as pd

    from attainment_lite.fixes import evaluation

    rng = np.random.default_rng(0)
    trials = pd.DataFrame({"ice": rng.integers(0, 2, 60).astype(float), "angle_deg": rng.uniform(0, 30, 60),
                           "kp": rng.uniform(0.01, 2, 60), "ki": rng.uniform(0, 0.05, 60),
                           "kd": rng.uniform(0, 0.01, 60)})
    # on ice nothing attains (ice is 1 design range from the ball); without ice the right gains always do,
    # since no angle lies farther than 2/3 of a range from the centre's 10 degrees
    model = BallModel(dict(CENTRE, ice=0.0), radius=0.7)
    points = evaluation.failing_points(model, trials, 6, seed=1)
    assert (points["p_hat"] < 0.8).all() and sorted(points["surface"].value_counts().tolist()) == [3, 3]
    comparison = evaluation.compare_methods(model, points, kinds=("adaptive",))
    table = evaluation.method_table(comparison).set_index("method")
    assert (table["n_with_fix"] == 3).all()  # the three dry points
    assert (table["validity"] == 1.0).all() and (table["frozen_moved"] == 0).all()
    assert table.loc["optimise", "distance_ratio"] <= 1.02 and table.loc["oracle", "distance_ratio"] == 1.0
    assert (table["beyond_oracle"] == 0).all()
    with pytest.raises(ValueError, match="only"):
        evaluation.failing_points(model, trials.iloc[:3], 50)
