"""Tests of attainment_lite.runs.runner: a runner's identity says what it computes, exactly."""

from __future__ import annotations

import functools
import math

from attainment_lite.sim.effects import Twin
from attainment_lite.runs.runner import default_runner, runner_identity
from attainment_lite.sim.trial import TrialConfig, run_trial
from attainment_lite.sim.world import WorldConfig

from conftest import FakeRunner, dict_runner


def test_a_module_level_function_is_named_by_its_dotted_path():
    assert runner_identity(dict_runner) == "conftest.dict_runner"
    assert runner_identity(default_runner()) == "partial(attainment_lite.sim.trial.run_trial)"


def test_twins_with_other_effects_have_other_identities():
    ids = {runner_identity(t) for t in (Twin({"payload": 40.0}), Twin({"torque_limit": 25.0}), Twin({}),
                                        Twin({"payload": 40.0 + 1e-9}))}
    assert None not in ids and len(ids) == 4
    assert runner_identity(Twin({"payload": 40.0})) == runner_identity(Twin({"payload": 40}))


def test_a_partial_records_its_bound_world_exactly():
    a = functools.partial(run_trial, world=WorldConfig(), config=TrialConfig())
    b = functools.partial(run_trial, world=WorldConfig(ice_friction=math.nextafter(0.15, 1)), config=TrialConfig())
    assert runner_identity(a) is not None and runner_identity(a) != runner_identity(b)
    assert runner_identity(a) == runner_identity(functools.partial(run_trial, world=WorldConfig(),
                                                                   config=TrialConfig()))


def test_dataclass_runners_differ_by_their_compared_fields_only():
    assert runner_identity(Twin({"payload": 1.0})) != runner_identity(Twin({"payload": 2.0}))
    # FakeRunner's log path and delay are instrumentation (compare=False): the same runner
    assert runner_identity(FakeRunner(sleep_s=0.0)) == runner_identity(FakeRunner("log", sleep_s=0.5))


class _Opaque:
    def __call__(self, *args):
        return None


def test_runners_without_a_stable_description_have_no_identity():
    def local(*args):
        return None

    assert runner_identity(lambda *a: None) is None
    assert runner_identity(local) is None
    assert runner_identity(_Opaque()) is None
    assert runner_identity(functools.partial(run_trial, world=_Opaque())) is None
