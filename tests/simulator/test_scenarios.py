"""The scenario registry, and every malfunction moving the signals an operator would expect."""

import pytest

from opsynth.simulator import SCENARIOS, ScenarioError, get_scenario, simulate
from opsynth.simulator.signals import SIGNALS_BY_TAG


def test_unknown_scenario_lists_the_valid_names():
    with pytest.raises(ScenarioError) as err:
        get_scenario("mal99")
    for name in SCENARIOS:
        assert name in str(err.value)


def test_out_of_range_parameter_names_the_parameter_and_range():
    with pytest.raises(ScenarioError, match=r"'magnitude' = 1.5 is outside its range 0.9..1.2"):
        get_scenario("mal03").resolve({"magnitude": 1.5})


def test_unknown_parameter_lists_the_valid_ones():
    with pytest.raises(ScenarioError, match="valid: magnitude, ramp_min, start_min"):
        get_scenario("mal03").resolve({"size": 1.1})


def test_non_numeric_parameter_is_rejected():
    with pytest.raises(ScenarioError, match="must be a number"):
        get_scenario("mal03").resolve({"magnitude": "big"})


def test_registry_has_mal03_and_seven_more_all_described():
    assert "mal03" in SCENARIOS and len(SCENARIOS) >= 8
    for s in SCENARIOS.values():
        assert s.description and s.title
        assert "start_min" in [p.name for p in s.params]
        for p in s.params:
            assert p.lo <= p.default <= p.hi
    mal03 = {p.name: (p.lo, p.hi) for p in get_scenario("mal03").params}
    assert mal03 == {"magnitude": (0.9, 1.2), "ramp_min": (0.0, 30.0), "start_min": (0.0, 60.0)}


UP, DOWN, SAME = "up", "down", "same"
# What an operator would see 10 minutes after the procedure start, PID alone, default
# parameters. Each entry: tag -> expected direction against the normal value.
EXPECTED = {
    "mal03": {"FI101.PV": UP, "PC130.PV": UP, "PC130.MV": DOWN, "LC130.MV": UP},
    "pcv101_stuck": {"PCV101.POS": UP, "FI101.PV": UP, "PC130.PV": UP, "PC130.MV": DOWN},
    "lcv130_stuck": {
        "LCV130.POS": DOWN,
        "FI130.PV": DOWN,
        "LC130.PV": DOWN,
        "LC130.MV": UP,
        "PC130.PV": SAME,
    },
    "fi101_bias": {"FI101.PV": UP, "PC130.PV": SAME, "PC130.MV": SAME, "V130.P": SAME},
    "pc130_drift": {"PC130.PV": DOWN, "V130.P": UP, "PC130.MV": UP, "FI101.PV": UP},
    "hac_pump_loss": {"LC130.PV": DOWN, "LC130.MV": UP, "PC130.PV": SAME},
    "steam_loss": {
        "V130.STEAM": DOWN,
        "TI130.PV": DOWN,
        "LC130.PV": UP,
        "LC130.MV": DOWN,
        "FI130.PV": DOWN,
    },
    "recycle_gas_change": {"TI130.PV": DOWN, "PC130.PV": SAME},
    "c2h4_uptake_change": {"PC130.PV": UP, "PC130.MV": DOWN, "FI101.PV": DOWN},
}
# smallest deviation that counts as a move, in each tag's display unit
THRESHOLD = {"MPaG": 0.002, "%": 0.5, "kmol/h": 0.5, "degC": 0.3, "Mcal/min": 0.5}


def test_every_scenario_has_an_expectation():
    assert set(EXPECTED) == set(SCENARIOS)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_scenario_moves_signals_in_the_expected_direction(name):
    result = simulate(name, minutes=10)
    for tag, direction in EXPECTED[name].items():
        sig = SIGNALS_BY_TAG[tag]
        delta = result.signals[tag][10] - sig.normal
        eps = THRESHOLD[sig.unit]
        if direction == UP:
            assert delta > eps, (tag, delta)
        elif direction == DOWN:
            assert delta < -eps, (tag, delta)
        else:
            assert abs(delta) < eps, (tag, delta)
