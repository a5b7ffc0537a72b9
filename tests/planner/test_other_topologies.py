"""The planner is not VAM-specific: two small test-only bases of other topologies."""

from __future__ import annotations

import pytest

from opsynth.knowledge import Direction
from opsynth.planner import Unsatisfiable, make_request, plan

UP, DOWN = Direction.UP, Direction.DOWN


def test_tank_outlet_blockage_moves_the_level_setpoint(tank) -> None:
    obs = {"FI1.PV": "normal", "FC1.MV": "normal", "FI2.PV": "down", "LC1.PV": "up", "LC1.MV": "up"}
    result = plan(make_request(tank, obs, ["LC1.PV"]))
    assert result.diagnosis[0].malfunctions == ("outlet_blockage",)
    chains = {e.tag: [s.rule for s in e.rules] for e in result.diagnosis[0].causes[0].explains}
    assert chains["LC1.MV"] == ["T12", "T07", "T08"]  # blocked outlet -> level up -> LC1 opens
    assert [(m.element, m.direction) for m in result.manipulations] == [("LC1.SV", DOWN)]
    assert [s.rule for s in result.manipulations[0].because] == ["T09", "T10", "T11", "T07"]
    reasons = {a.element: {r.code for r in a.rejected_because} for a in result.alternatives}
    assert "adverse" in reasons["FC1.SV"]  # cutting the inlet disturbs the protected throughput


def test_tank_supply_change_uses_the_flow_setpoint(tank) -> None:
    result = plan(make_request(tank, {"FI1.PV": "up", "FC1.MV": "down"}, ["FI1.PV"]))
    cause = result.diagnosis[0].causes[0]
    assert (cause.malfunction, cause.direction) == ("supply_change", UP)
    assert result.elements == ("FC1.SV",)
    assert result.manipulations[0].direction is DOWN


def test_tank_stuck_outlet_valve_is_found_by_the_tie(tank) -> None:
    obs = {"FI2.PV": "down", "LC1.PV": "up", "LC1.MV": "up"}
    result = plan(make_request(tank, obs, ["LC1.PV"]))
    assert [d.malfunctions for d in result.diagnosis] == [("outlet_blockage",), ("lv1_stuck",)]


def test_exchanger_steam_pressure_drop(exchanger) -> None:
    obs = {
        "TC1.PV": "down",
        "TC1.MV": "up",
        "FI2.PV": "down",
        "FI1.PV": "normal",
        "TI2.PV": "normal",
    }
    result = plan(make_request(exchanger, obs, ["TC1.PV"]))
    assert result.diagnosis[0].malfunctions == ("steam_pressure_drop",)
    assert result.elements == ("TC1.SV",)
    assert result.manipulations[0].direction is UP
    reasons = {a.element: {r.code for r in a.rejected_because} for a in result.alternatives}
    assert "adverse" in reasons["FV1.MV"]  # throttling the process flow disturbs FI1.PV


def test_exchanger_fouling_against_inlet_temperature(exchanger) -> None:
    obs = {"TC1.PV": "down", "TC1.MV": "up", "FI2.PV": "up", "TI2.PV": "normal", "FI1.PV": "normal"}
    result = plan(make_request(exchanger, obs, ["TC1.PV"]))
    assert result.diagnosis[0].malfunctions == ("fouling",)
    ranked = [d.malfunctions for d in result.diagnosis]
    assert ("inlet_temp_change",) not in ranked[:1]


def test_exchanger_no_plan_with_stuck_valve_and_no_process_valve(exchanger) -> None:
    obs = {
        "TC1.PV": "down",
        "TC1.MV": "up",
        "FI2.PV": "down",
        "FI1.PV": "normal",
        "TI2.PV": "normal",
        "TV1.POS": "down",
    }
    request = make_request(exchanger, obs, ["TC1.PV"], exclude=("FV1.MV",))
    with pytest.raises(Unsatisfiable) as info:
        plan(request)
    exc = info.value
    assert exc.diagnosis[0].malfunctions == ("tv1_stuck",)
    assert "H03" in exc.reason and "FV1.MV is excluded" in exc.reason
    assert len(exc.core) == 3
    # without the exclusion the process valve is the way out (accepting the throughput change)
    result = plan(make_request(exchanger, obs, ["TC1.PV"]))
    assert result.elements == ("FV1.MV",) and result.manipulations[0].direction is DOWN
