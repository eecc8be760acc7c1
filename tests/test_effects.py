import pickle

import pytest

from attainment_lite.runs import designs, sweep
from attainment_lite.sim.effects import EFFECTS, Twin
from attainment_lite.sim.trial import TrialConfig, run_trial
from attainment_lite.sim.world import WorldConfig

POINTS = [(1, 14.0, 0.5, 1e-5, 0.0, 3), (0, 24.0, 1.0, 0.0, 0.0, 4), (1, 8.0, 1.6, 0.02, 0.005, 5)]


def _nominal_values():
    world, config = WorldConfig(), TrialConfig()
    return {name: effect.nominal(world, config) for name, effect in EFFECTS.items()}


@pytest.mark.parametrize("effects", [{}, "all_nominal"], ids=["no_effects", "every_effect_at_nominal"])
def test_twin_at_nominal_gives_back_the_nominal_simulator_exactly(effects):
    twin = Twin(_nominal_values() if effects == "all_nominal" else effects)
    for point in POINTS:
        assert twin(*point).to_dict() == run_trial(*point).to_dict()


def test_every_effect_has_a_prior_inside_its_valid_range_and_a_signature_box():
    world, config = WorldConfig(), TrialConfig()
    for name, effect in EFFECTS.items():
        lo, hi = effect.prior
        assert effect.valid[0] <= lo < hi <= effect.valid[1], name
        assert lo <= effect.nominal(world, config) <= hi, f"{name}: nominal outside its prior"
        assert effect.region, f"{name} documents no signature region"


def test_unknown_effect_and_out_of_range_value_are_refused_by_name():
    with pytest.raises(ValueError, match="unknown effect 'gravity'.*ice_friction"):
        Twin({"gravity": 1.0})
    with pytest.raises(ValueError, match="effect 'payload'.*must lie in"):
        Twin({"payload": -3.0})
    with pytest.raises(ValueError, match="effect 'control_latency' needs a number"):
        Twin({"control_latency": "fast"})


def test_angle_bias_runs_the_trial_at_the_true_angle():
    twin = Twin({"angle_bias": 3.0})
    *_, true_angle = twin.resolved(10.0)
    assert true_angle == 13.0
    assert twin(0, 10.0, 0.8, 0.0, 0.0, 1).to_dict() == run_trial(0, 13.0, 0.8, 0.0, 0.0, 1).to_dict()


def test_ice_friction_changes_nothing_without_ice():
    twin = Twin({"ice_friction": 0.05})
    assert twin(0, 12.0, 0.7, 0.0, 0.0, 2).to_dict() == run_trial(0, 12.0, 0.7, 0.0, 0.0, 2).to_dict()


def test_twin_pickles_and_runs_as_a_sweep_runner():
    twin = Twin({"payload": 30.0})
    assert pickle.loads(pickle.dumps(twin)) == twin
    design = designs.sobol_design(4, seed=1)
    trials = sweep.run_sweep(design, runner=twin, n_jobs=1, progress=False)
    expected = [twin(r.ice, r.angle_deg, r.kp, r.ki, r.kd, r.seed).success for r in design.itertuples()]
    assert trials["success"].tolist() == expected
