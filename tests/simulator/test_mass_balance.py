"""Integrated inflow minus outflow equals the inventory change, for gas and liquid."""

import itertools

import pytest

from opsynth.simulator import Malfunction, MalfunctionKind, Plant
from opsynth.simulator.feed_section import S


@pytest.mark.parametrize(
    "malfunction",
    [
        Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2),
        Malfunction(MalfunctionKind.STEAM_SUPPLY, 0.6, ramp_min=5.0),
        Malfunction(MalfunctionKind.VALVE_STUCK, 0.3, element="LCV130"),
        Malfunction(MalfunctionKind.VALVE_STUCK, 1.0, element="LCV130"),  # V130 overfills
        Malfunction(MalfunctionKind.VALVE_STUCK, 0.0, element="LCV130"),  # V130 boils dry
    ],
    ids=lambda m: f"{m.kind.value}-{m.element}-{m.magnitude:g}",
)
def test_balances_close(malfunction):
    plant = Plant(1, [malfunction])
    x0 = plant.x.copy()
    reported = [plant.read(["FI101.PV"])["FI101.PV"][0] / 60.0]
    for k in range(90):
        if k == 10:
            plant.set("PC130.SV", 0.76)
        if k == 20:
            plant.set("HV130.MV", 55.0)
        plant.advance(1.0)
        reported.append(plant.read(["FI101.PV"])["FI101.PV"][0] / 60.0)
    x = plant.x
    cap = plant.model.cap_gas
    # gas loop: fresh C2H4 and V130's vapour (evaporation and carry-over) in; the reactor's
    # uptake and the separator's condensation of that vapour out
    vapour = x[0, S.N_EVAP] + x[0, S.N_CARRY]
    gas_in = x[0, S.N_F101] + vapour
    gas_out = x[0, S.N_UPTAKE] + x[0, S.N_COND]
    gas_change = cap * (x[0, S.P] - x0[0, S.P])
    assert gas_change == pytest.approx(gas_in - gas_out, abs=1e-3 * gas_in)
    vapour_change = x[0, S.NC] - x0[0, S.NC]
    assert vapour_change == pytest.approx(vapour - x[0, S.N_COND], abs=1e-3 * vapour)
    liq_in, liq_out = x[0, S.N_LIQ], vapour
    liq_change = x[0, S.ML] - x0[0, S.ML]
    assert liq_change == pytest.approx(liq_in - liq_out, abs=1e-3 * liq_in)
    # the accumulated inflow is the flow FI101 reports, integrated (trapezoid per minute)
    trapezoid = sum(0.5 * (a + b) for a, b in itertools.pairwise(reported))
    assert x[0, S.N_F101] == pytest.approx(trapezoid, rel=0.02)
