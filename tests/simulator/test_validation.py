"""Bad malfunctions, operator inputs and time steps are refused with the field named."""

import math

import numpy as np
import pytest

from opsynth.simulator import Malfunction, MalfunctionKind, Plant, ScenarioError
from opsynth.simulator.errors import InputError, SimulationError


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"kind": "valve_stuck", "magnitude": -0.2, "element": "LCV130"},
            r"magnitude = -0.2 .* 0..1",
        ),
        (
            {"kind": "valve_stuck", "magnitude": 1.5, "element": "PCV101"},
            r"magnitude = 1.5 .* 0..1",
        ),
        ({"kind": "supply_pressure", "magnitude": -1.0}, r"magnitude = -1 .* 0..2"),
        ({"kind": "supply_pressure", "magnitude": 1.2, "onset_min": math.nan}, r"onset_min"),
        ({"kind": "steam_supply", "magnitude": 0.5, "ramp_min": math.inf}, r"ramp_min"),
        ({"kind": "steam_supply", "magnitude": 0.5, "ramp_min": -1.0}, r"ramp_min must be >= 0"),
        ({"kind": "sensor_drift", "magnitude": math.nan, "element": "FI101.PV"}, r"magnitude"),
        ({"kind": "sensor_bias", "magnitude": 0.1, "element": "V130.P"}, r"element.*FI101.PV"),
        ({"kind": "valve_stuck", "magnitude": 0.1, "element": "HV130"}, r"element.*LCV130"),
        ({"kind": "supply_pressure", "magnitude": 1.1, "element": "PCV101"}, r"element"),
        ({"kind": "pressure_wave", "magnitude": 1.1}, r"kind = 'pressure_wave'.*valve_stuck"),
        ({"kind": "steam_supply", "magnitude": "big"}, r"magnitude must be a number"),
    ],
)
def test_bad_malfunction_names_the_field(kwargs, message):
    with pytest.raises(ScenarioError, match=message):
        Malfunction(**kwargs)


def test_a_kind_given_as_its_string_acts_like_the_kind():
    by_name = Plant(1, [Malfunction("supply_pressure", 1.2)])  # type: ignore[arg-type]
    by_kind = Plant(1, [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2)])
    assert by_name.malfunctions[0][0].kind is MalfunctionKind.SUPPLY_PRESSURE
    by_name.advance(5.0)
    by_kind.advance(5.0)
    assert np.array_equal(by_name.x, by_kind.x)
    assert by_name.read()["FI101.PV"][0] > 60.0  # the supply step acted (normal 50.1 kmol/h)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("hv", -0.1, r"Inputs.hv\[0\] = -0.1 is outside 0..1 .*HV130.MV"),
        ("man_l", 1.5, r"Inputs.man_l\[0\] = 1.5 is outside 0..1"),
        ("sv_l", math.nan, r"Inputs.sv_l\[0\] = nan"),
        ("sv_p", 5000.0, r"Inputs.sv_p\[0\] = 5000.0 is outside 101.325..1601.33"),
    ],
)
def test_inputs_written_directly_are_checked_before_a_step(field, value, message):
    plant = Plant()
    getattr(plant.inputs, field)[0] = value
    with pytest.raises(InputError, match=message):
        plant.advance(1.0)


def test_mode_inputs_must_be_booleans():
    plant = Plant()
    plant.inputs.auto_p = np.array([1.0])
    with pytest.raises(InputError, match=r"Inputs\.auto_p must be booleans"):
        plant.advance(1.0)


def test_advance_zero_is_a_no_op():
    plant = Plant(1, [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2)])
    x0 = plant.x.copy()
    plant.advance(0)
    plant.advance(0.0)
    assert plant.t == 0.0 and np.array_equal(plant.x, x0)


@pytest.mark.parametrize("minutes", [-1.0, -0.25, math.nan, math.inf, "1"])
def test_advance_refuses_bad_minutes(minutes):
    with pytest.raises(InputError, match="minutes") as err:
        Plant().advance(minutes)
    assert isinstance(err.value, SimulationError)


@pytest.mark.parametrize(("tag", "rate"), [("FI101.PV", 1.5), ("FI130.PV", -2.0)])
def test_flow_transmitter_drift_is_in_kmol_per_h_per_minute(tag, rate):
    """A drift of r kmol/h per minute moves the reading by 10·r kmol/h in 10 minutes.

    The true flow does not change here: FI101 and FI130 are indicators that no loop reads."""
    healthy = Plant()
    drifting = Plant(1, [Malfunction(MalfunctionKind.SENSOR_DRIFT, rate, 2.0, element=tag)])
    for plant in (healthy, drifting):
        plant.advance(12.0)
    shift = drifting.read([tag])[tag][0] - healthy.read([tag])[tag][0]
    assert shift == pytest.approx(10.0 * rate, rel=1e-9)
