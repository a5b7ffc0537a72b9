"""Invariants (Hypothesis) and the physical-property checks behind the model."""

import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from opsynth.simulator import (
    FeedSectionModel,
    FeedSectionParams,
    Malfunction,
    MalfunctionKind,
    Plant,
)
from opsynth.simulator.properties import (
    COMPONENTS,
    NOMINAL_LIQUID,
    CondensableTable,
    condensable_pressure_kpa,
    wilson_gamma,
)

MODEL = FeedSectionModel()
pressures = st.floats(min_value=1.0, max_value=3000.0)
openings = st.floats(min_value=0.0, max_value=1.0)


@given(p_up=pressures, p_down=pressures, u=openings)
def test_gas_valve_flow_is_never_negative_and_zero_without_forward_drop(p_up, p_down, u):
    f = float(MODEL.gas_valve_flow(np.float64(p_up), np.float64(p_down), np.float64(u)))
    assert f >= 0.0
    if p_up <= p_down or u == 0.0:
        assert f == 0.0


@given(p_up=pressures, p_down=pressures, u=openings)
def test_liquid_valve_flow_is_never_negative(p_up, p_down, u):
    assert float(MODEL.liquid_valve_flow(np.float64(p_up), np.float64(p_down), u)) >= 0.0


@given(p_down=st.floats(min_value=100.0, max_value=300.0))
def test_gas_valve_chokes_at_low_downstream_pressure(p_down):
    # past x = Fγ·xT the flow no longer rises as the downstream pressure falls
    choked = MODEL.gas_valve_flow(np.float64(1000.0), np.float64(p_down), 0.5)
    limit = MODEL.gas_valve_flow(np.float64(1000.0), np.float64(1000.0 * (1 - MODEL.x_choke)), 0.5)
    assert float(choked) == pytest.approx(float(limit))


def test_supply_step_to_120_percent_raises_flow_by_about_half():
    base = MODEL.gas_valve_flow(MODEL.p_supply, MODEL.p_normal, 0.5)
    p_sup = 101.325 + 1.2 * (MODEL.p_supply - 101.325)
    assert MODEL.gas_valve_flow(p_sup, MODEL.p_normal, 0.5) / base == pytest.approx(1.51, abs=0.01)


setpoints = st.lists(
    st.tuples(
        st.floats(min_value=0.50, max_value=0.86),
        st.floats(min_value=20.0, max_value=80.0),
        st.floats(min_value=0.0, max_value=100.0),
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=25, deadline=None)
@given(moves=setpoints, magnitude=st.floats(min_value=0.9, max_value=1.2))
def test_openings_and_levels_stay_in_range_under_random_set_points(moves, magnitude):
    plant = Plant(1, [Malfunction(MalfunctionKind.SUPPLY_PRESSURE, magnitude)])
    for sv_p, sv_l, hv in moves:
        plant.set("PC130.SV", sv_p)
        plant.set("LC130.SV", sv_l)
        plant.set("HV130.MV", hv)
        plant.advance(2.0)
        r = plant.read()
        for tag in ("PC130.MV", "LC130.MV", "PCV101.POS", "LCV130.POS"):
            assert 0.0 <= r[tag][0] <= 100.0, tag
        assert 0.0 < r["LC130.PV"][0] < 100.0
        assert r["FI101.PV"][0] >= 0.0 and r["FI130.PV"][0] >= 0.0


def test_wilson_activity_coefficients_match_the_research_note():
    x = np.array([NOMINAL_LIQUID[c] for c in COMPONENTS])
    g = dict(zip(COMPONENTS, wilson_gamma(x, 119.1), strict=True))
    assert g["HAc"] == pytest.approx(1.00, abs=0.01)
    assert g["H2O"] == pytest.approx(1.47, abs=0.01)
    assert g["VAc"] == pytest.approx(1.98, abs=0.01)


def test_pure_component_limit_gives_the_antoine_pressure():
    pure = {c: (1.0 if c == "HAc" else 0.0) for c in COMPONENTS}
    # ln P[psia] = 14.5236 - 4457.83 / (T + 258.45) for pure HAc (gamma = 1)
    expected = math.exp(14.5236 - 4457.83 / (119.1 + 258.45)) * 6.894757
    assert condensable_pressure_kpa(119.1, pure) == pytest.approx(expected, rel=1e-9)


@given(t=st.floats(min_value=60.0, max_value=180.0))
@settings(max_examples=30, deadline=None)  # no wall-clock limit: CI load varies
def test_condensable_table_matches_the_full_model(t):
    table = CondensableTable.build()
    assert float(table(np.array([t]))[0]) == pytest.approx(condensable_pressure_kpa(t), rel=1e-4)


def test_every_parameter_has_a_unit_and_a_source():
    for f in fields(FeedSectionParams):
        assert f.metadata.get("unit"), f.name
        assert f.metadata.get("source"), f.name
    assert len(FeedSectionParams.describe()) == len(fields(FeedSectionParams))
