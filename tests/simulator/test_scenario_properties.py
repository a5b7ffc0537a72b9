"""Property: every scenario at random in-range parameters keeps the plant physical for 60
simulated minutes (flows non-negative, levels and openings in range, nothing NaN)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from opsynth.simulator import SCENARIOS, Plant

NON_NEGATIVE = ("FI101.PV", "FI130.PV", "V130.CARRYOVER", "V130.STEAM")
PERCENT = ("LC130.PV", "V130.L", "PCV101.POS", "LCV130.POS", "PC130.MV", "LC130.MV", "HV130.MV")


@st.composite
def scenario_values(draw: st.DrawFn) -> tuple[str, dict[str, float]]:
    name = draw(st.sampled_from(sorted(SCENARIOS)))
    values = {
        p.name: draw(st.floats(p.lo, p.hi, allow_nan=False, allow_infinity=False))
        for p in SCENARIOS[name].params
    }
    return name, values


@settings(max_examples=12, deadline=None, derandomize=True)
@given(st.lists(scenario_values(), min_size=4, max_size=4))
def test_every_scenario_stays_physical(cases):
    """Four scenarios per example, stepped as one batch (each row its own malfunction)."""
    malfunctions = [SCENARIOS[name].malfunctions(values) for name, values in cases]
    plant = Plant(len(cases), malfunctions)
    for _ in range(60):
        plant.advance(1.0)
        assert np.isfinite(plant.x).all()
        readings = plant.read()
        for tag, values in readings.items():
            assert np.isfinite(values).all(), tag
        for tag in NON_NEGATIVE:
            assert (readings[tag] >= 0.0).all(), (tag, readings[tag], cases)
        for tag in PERCENT:
            assert ((readings[tag] >= 0.0) & (readings[tag] <= 100.0)).all(), (tag, cases)
