"""Specs as data: validation errors name the problem, dicts round-trip, rewards are the seed's."""

import json

import numpy as np
import pytest

from opsynth.agent import Element, EnvSpec, Objective, ScenarioSpace, SpecError, all_elements
from opsynth.agent.config import dump, load
from opsynth.agent.registration import mal03_ramp_spec, mal03_step_spec


def test_default_element_is_the_seeds_set_value():
    e = EnvSpec().elements
    assert [dump(x) for x in e] == [{"tag": "PC130.SV", "lo": 0.5, "hi": 0.86, "max_step": 0.1}]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("PC130.PV", 0.5, 0.8, 0.1), "not a settable tag"),
        (("PC130.SV", 0.4, 0.8, 0.1), "outside the settable range 0.5..0.86"),
        (("PC130.SV", 0.8, 0.6, 0.1), "need lo < hi"),
        (("PC130.SV", 0.5, 0.86, 0.0), "max_step must be > 0"),
    ],
)
def test_bad_elements_are_refused_with_the_reason(args, message):
    with pytest.raises(SpecError, match=message):
        Element(*args)


def test_sv_and_mv_of_one_loop_cannot_both_be_manipulated():
    with pytest.raises(SpecError, match="cannot both be manipulated"):
        EnvSpec(elements=(Element.for_tag("PC130.SV"), Element.for_tag("PC130.MV")))


def test_scenario_space_checks_names_and_ranges():
    with pytest.raises(SpecError, match="no parameter 'size'"):
        ScenarioSpace("mal03", {"size": 1.0})
    with pytest.raises(SpecError, match="outside its range"):
        ScenarioSpace("mal03", ranges={"magnitude": (0.5, 1.2)})
    with pytest.raises(SpecError, match="unknown scenario"):
        ScenarioSpace("mal99")


def test_sampling_is_uniform_within_the_ranges_and_seeded():
    space = mal03_ramp_spec().scenario
    a = space.sample(np.random.default_rng(3), 200)
    b = space.sample(np.random.default_rng(3), 200)
    assert a == b
    mags = np.array([p["magnitude"] for p in a])
    starts = np.array([p["start_min"] for p in a])
    assert mags.min() >= 0.9 and mags.max() <= 1.2
    assert starts.min() >= 0.0 and starts.max() <= 60.0 and starts.std() > 10


@pytest.mark.parametrize(
    "spec",
    [
        mal03_step_spec(),
        mal03_ramp_spec(),
        EnvSpec(elements=all_elements(manual_outputs=True), objective=Objective(alarm_weight=0.5)),
    ],
)
def test_env_spec_round_trips_through_json(spec):
    d = json.loads(json.dumps(dump(spec), allow_nan=False))
    assert load(EnvSpec, d) == spec


def test_objective_is_the_seed_reward_by_default():
    obj = Objective()
    r = obj.step_reward({"PC130.PV": np.array([0.784, 0.794, 0.804, 0.9])}, np.zeros(4))
    assert r == pytest.approx([1.0, 0.5, 0.0, 0.0])


def test_alarm_approach_starts_at_the_onset_fraction_and_saturates_at_the_alarm():
    obj = Objective(alarm_weight=1.0, alarm_tags=("PC130.PV",), alarm_onset=0.5)
    # alarm_hi 0.834: normal + 0.05; onset at +0.025; alarm_lo 0.744: normal - 0.04
    pv = np.array([0.784, 0.809, 0.8215, 0.834, 0.9, 0.744])
    deg = obj.alarm_approach({"PC130.PV": pv})
    assert deg == pytest.approx([0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
    r = obj.step_reward({"PC130.PV": pv}, np.zeros(6))
    assert r[2] == pytest.approx(max(0.0, 1 - 50 * 0.0375) - 0.5)


def test_unknown_objective_fields_are_named():
    with pytest.raises(SpecError, match="field 'weight'"):
        load(Objective, {"scale": 50, "weight": 1})
    with pytest.raises(SpecError, match=r"field 'elements\.0\.lo'.*valid number"):
        load(EnvSpec, {"elements": [{"tag": "PC130.SV", "lo": "low", "hi": 0.8, "max_step": 0.1}]})
    with pytest.raises(SpecError, match="scale must be > 0"):
        load(Objective, {"scale": -1})


def test_element_defaults_are_the_signal_tables():
    from opsynth.agent import default_elements
    from opsynth.simulator.signals import SIGNALS_BY_TAG

    both = all_elements() + all_elements(manual_outputs=True) + default_elements()
    for e in both:
        sig = SIGNALS_BY_TAG[e.tag]
        assert (e.lo, e.hi, e.max_step) == (sig.set_lo, sig.set_hi, sig.max_step), e.tag
    assert [e.tag for e in all_elements()] == ["PC130.SV", "LC130.SV", "HV130.MV"]
    assert [e.tag for e in all_elements(manual_outputs=True)] == [
        "PC130.MV",
        "LC130.MV",
        "HV130.MV",
    ]
    assert [e.tag for e in default_elements()] == ["PC130.SV"]
