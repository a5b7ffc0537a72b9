"""Property tests of the running whole plant: whatever in-range scenario parameters and
set-point moves Hypothesis draws, the plant stays physical.

One example is one batch: every scenario of the plant on its own row, each at parameters
drawn inside its ranges, plus a clean row whose set values move at random within their
settable ranges (at most the signal table's step per minute). After 12 minutes, every
reading is finite, every level is inside its vessel, every controller output is inside its
MV range, every measured flow is non-negative and every composition within 0-100 mol %, and
the column's tray holdups stay non-negative. A trip is an allowed
outcome (the interlock acts; it is reported), a non-physical value is not.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from opsynth.simulator import get_plant
from opsynth.simulator.signals import Origin, SignalKind
from opsynth.simulator.vam import layout, model, steady
from opsynth.simulator.vam.streams import Stream

PLANT = get_plant("vam-plant")
SCENARIOS = [s for s in PLANT.scenarios.values() if s.params]
LEVELS = [
    layout.VAPORIZER_LEVEL,
    layout.SEPARATOR_LEVEL,
    layout.ABSORBER_BASE_LEVEL,
    layout.COLUMN_BOTTOM_LEVEL,
    layout.DECANTER_ORGANIC_LEVEL,
    layout.DECANTER_AQUEOUS_LEVEL,
    layout.HAC_TANK_LEVEL,
]
# set values a random walk moves: a pressure, a temperature, a composition and a level loop
WALKED = ("PC130.SV", "TC140.SV", "AC140.SV", "LC160.SV")
OUTPUTS = [s for s in PLANT.signals if s.kind is SignalKind.OUTPUT]
FLOWS = [s.tag for s in PLANT.signals if s.kind is SignalKind.MEASUREMENT and s.unit == "kmol/h"]
COMPOSITIONS = [s.tag for s in PLANT.signals if s.unit == "mol%"]
SIGNAL = {s.tag: s for s in PLANT.signals}
TRANSMITTED = [s for s in PLANT.signals if s.read.origin is Origin.TRANSMITTER]


@st.composite
def scenario_values(draw: st.DrawFn) -> list[dict[str, float]]:
    out = []
    for sc in SCENARIOS:
        out.append({p.name: draw(st.floats(p.lo, p.hi, allow_nan=False)) for p in sc.params})
    return out


moves = st.lists(
    st.tuples(st.sampled_from(WALKED), st.floats(-1.0, 1.0, allow_nan=False)),
    min_size=1,
    max_size=6,
)


def assert_physical(plant) -> None:
    """Every check of the module docstring, on the states, the readings and the process
    values behind them."""
    x = plant.state
    assert np.all(np.isfinite(x)), "a non-finite state"
    levels = x[:, LEVELS]
    assert np.all((levels >= 0.0) & (levels <= 1.0)), levels
    m = x[:, : layout.N_STATES]
    bad = np.argwhere(model.physical_states(m) != m)
    assert bad.size == 0, [layout.STATE_NAMES[j] for j in bad[:, 1]]
    true = plant.readings.true_measurements[:, 23:43]  # the analysed compositions (fractions)
    assert np.all((true >= -1e-9) & (true <= 1.0 + 1e-9)), true.min()
    readings = plant.read()
    for tag, v in readings.items():
        assert np.all(np.isfinite(v)), tag
    for s in TRANSMITTED:
        v = readings[s.tag]
        assert np.all((v >= s.lo - 1e-9) & (v <= s.hi + 1e-9)), (s.tag, v)
    for s in OUTPUTS:
        v = readings[s.tag]
        assert np.all((v >= s.set_lo - 1e-9) & (v <= s.set_hi + 1e-9)), (s.tag, v)
    for tag in FLOWS:
        assert np.all(readings[tag] >= -1e-9), (tag, readings[tag])
    for tag in COMPOSITIONS:
        assert np.all((readings[tag] >= -1e-6) & (readings[tag] <= 100 + 1e-6)), tag
    holdups = x[:, layout.COLUMN][:, 40:60]  # the 20 tray holdups (kmol)
    assert np.all(holdups >= 0.0), holdups.min()


@settings(max_examples=3)
@given(values=scenario_values(), walk=moves)
def test_the_plant_stays_physical_under_any_in_range_scenario_and_set_point_moves(values, walk):
    rows = [sc.malfunctions(v) for sc, v in zip(SCENARIOS, values, strict=True)]
    clean = len(rows)
    plant = PLANT.plant(clean + 1, [*rows, ()])
    for minute in range(12):
        if minute % 2 == 0 and walk:
            tag, frac = walk[(minute // 2) % len(walk)]
            s = SIGNAL[tag]
            now = float(plant.read([tag])[tag][clean])
            step = frac * (s.max_step or 0.0)
            target = min(max(now + step, s.set_lo), s.set_hi)
            plant.set(tag, target, plants=[clean])
        plant.advance(1)
        assert_physical(plant)


# The extremes that once broke the plant (issue #10 item 3), each at once from t = 0:
EXTREMES = (
    ("pcv101_stuck", {"position": 100.0}),  # a step left the physical states: sub-steps
    ("compressor_degradation", {"head": 0.5}),  # the reactor's drop beyond its inlet pressure
    ("steam_drum_cooling_loss", {"capacity": 0.3}),  # a runaway within one step: sub-steps
    ("pc130_bias", {"bias": -10.0}),  # loop 5 tracks the low reading: as the compressor
    ("separator_cw_loss", {"capacity": 0.0}),  # vanishing CO2 and O2 overshoot below 0
    ("decanter_level_failure", {"reading": 1.0}),  # the organic phase pumped dry
)


def _extreme(name: str, values: dict[str, float]):
    sc = PLANT.scenarios[name]
    v = {p.name: p.default for p in sc.params}
    v.update(values)
    v.update({k: 0.0 for k in ("start_min", "ramp_min") if k in v})
    return sc.malfunctions(v)


def test_the_extremes_that_broke_the_plant_stay_physical_and_a_batch_row_equals_it_alone():
    rows = [_extreme(name, values) for name, values in EXTREMES]
    plant = PLANT.plant(len(rows), rows)
    alone = PLANT.plant(1, [rows[2]])  # the runaway reactor, sub-stepped from minute 2
    for _ in range(12):
        plant.advance(1)
        alone.advance(1)
        assert_physical(plant)
    np.testing.assert_array_equal(alone.state[0], plant.state[2])
    tripped = {t.tag for t in plant.trips() if t.plant == 2}
    assert "TI140.PEAK" in tripped  # the interlock acted on the runaway


def test_physical_states_keeps_a_physical_state_and_projects_an_unphysical_one():
    x = steady.states(2)
    np.testing.assert_array_equal(model.physical_states(x), x)
    sep = layout.SEPARATOR.start
    x[1, sep + 8] = -0.01  # gas-loop y_O2 below 0
    x[1, sep + 0 : sep + 6] *= 2.0  # liquid fractions summing above 1
    x[1, layout.COLUMN.start + 45] = -1.0  # a tray holdup below 0
    out = model.physical_states(x)
    np.testing.assert_array_equal(out[0], x[0])
    assert out[1, sep + 8] == 0.0
    assert out[1, sep : sep + 6].sum() == pytest.approx(1.0)
    assert out[1, layout.COLUMN.start + 45] == 0.0


def test_the_vaporizer_exit_limit_is_idle_at_the_base_case_and_shuts_without_a_pressure_drop():
    x = steady.states(1)
    u = steady.mvs(1)
    res = model.rhs(x, u, model.Disturbances.none(1), model.initial_aux(x, u))
    assert res.delivered_mv[0, 4] == u[0, 4]  # inactive at W3's steady state
    feed = Stream(np.array([20.0]), np.tile(np.eye(7)[2], (1, 1)), np.array([150.0]))
    p = np.array([100.0])
    assert model.vapour_exit_limit(np.array([18.0]), np.array([0.5]), feed, p, p)[0] == 0.0
