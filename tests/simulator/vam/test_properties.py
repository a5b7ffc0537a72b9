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
from hypothesis import given, settings
from hypothesis import strategies as st

from opsynth.simulator import get_plant
from opsynth.simulator.signals import SignalKind
from opsynth.simulator.vam import layout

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
        x = plant.state
        assert np.all(np.isfinite(x)), "a non-finite state"
        levels = x[:, LEVELS]
        assert np.all((levels >= 0.0) & (levels <= 1.0)), levels
        readings = plant.read()
        for tag, v in readings.items():
            assert np.all(np.isfinite(v)), tag
        for s in OUTPUTS:
            v = readings[s.tag]
            assert np.all((v >= s.set_lo - 1e-9) & (v <= s.set_hi + 1e-9)), (s.tag, v)
        for tag in FLOWS:
            assert np.all(readings[tag] >= -1e-9), (tag, readings[tag])
        for tag in COMPOSITIONS:
            assert np.all((readings[tag] >= -1e-6) & (readings[tag] <= 100 + 1e-6)), tag
        holdups = x[:, layout.COLUMN][:, 40:60]  # the 20 tray holdups (kmol)
        assert np.all(holdups >= 0.0), holdups.min()
