"""The whole plant (model.rhs) at W3's steady state, its measurements, batching, disturbances.

Steady-state tolerances, per minute, by kind of state [scale -> tolerance, why]:

- temperatures (degC): 0.05 degC/min = 5e-4 of a 100 degC scale;
- levels (fraction of working volume): 2e-4 /min;
- holdups M (kmol, absorber and column trays): 5e-3 kmol/min = 4e-4 of the 13.6 kmol absorber
  tray (2e-3 of a 2.3 kmol column tray);
- liquid and vapour mole fractions: 1e-3 /min;
- the gas-loop pressure (psia): 5e-3 psia/min = 6e-5 of its 84 psia (with the conserving
  default, dP/dt carries P dT_V/dt/(T_V + 273.15): W3's T_V residual gives -1.3e-3);
- reactor concentrations (kmol/m3): 2e-3 kmol/m3/min, 1 % of the ~0.25 kmol/m3 total per
  minute: the convective time constant of a section is 0.007 min (research note §5), so this is
  a steady offset of ~1.4e-5 kmol/m3 (6e-5 of the total) - the reactor feed is made upstream.

Worst states at W3's point (all helpers' units as committed when this was written): separator
T_V -0.018 degC/min, vaporizer T +0.008, absorber T_L[1] +0.005, decanter T -0.005, absorber
M[0] +0.0033 kmol/min, reactor C_H2O[0] -7.6e-4 kmol/m3/min. These are W3's own residuals:
W3's C code run at its steady state (``steady.W3_DERIVATIVES``) gives the same numbers, and the
last test checks the match unit by unit. Open loop (ROS2, h = 0.5 min) the plant then drifts
slowly: after 60 min the worst measurement is the decanter organic level, +0.9 % (the level
loops hold it in closed loop).
"""

from __future__ import annotations

import json
from importlib.resources import files

import numpy as np
import pytest

from opsynth.simulator.vam import layout, model, steady

REF = json.loads(
    files("opsynth.simulator")
    .joinpath("data", "vam_plant", "reference.json")
    .read_text(encoding="utf-8")
)["measurements"]
APP3 = np.array([m["value"] for m in REF])


def _kinds() -> dict[str, np.ndarray]:
    names = layout.STATE_NAMES
    kinds: dict[str, list[int]] = {"T": [], "level": [], "M": [], "x": [], "C": [], "P": []}
    for i, nm in enumerate(names):
        leaf = nm.split(".")[-1]
        if leaf == "P":
            kinds["P"].append(i)
        elif nm.startswith("lag.") or leaf.startswith("T"):
            kinds["T"].append(i)
        elif leaf == "level":
            kinds["level"].append(i)
        elif leaf.startswith("M["):
            kinds["M"].append(i)
        elif leaf.startswith("C_"):
            kinds["C"].append(i)
        else:
            kinds["x"].append(i)
    return {k: np.array(v) for k, v in kinds.items()}


KINDS = _kinds()
TOL = {"T": 0.05, "level": 2e-4, "M": 5e-3, "x": 1e-3, "C": 2e-3, "P": 5e-3}


@pytest.fixture(scope="module")
def at_steady() -> tuple[np.ndarray, np.ndarray, model.ModelResult]:
    x = steady.states(2)
    u = steady.mvs(2)
    d = model.Disturbances.none(2)
    aux = model.initial_aux(x, u)
    return x, u, model.rhs(x, u, d, aux)


def test_state_kinds_cover_the_layout():
    assert sum(len(v) for v in KINDS.values()) == layout.N_STATES
    assert len(KINDS["C"]) == 60 and len(KINDS["M"]) == 28 and len(KINDS["level"]) == 7


def test_derivatives_vanish_at_w3s_steady_state(at_steady):
    _, _, r = at_steady
    dx = r.dx[0]
    assert np.isfinite(r.dx).all()
    for kind, idx in KINDS.items():
        worst = idx[np.argmax(np.abs(dx[idx]))]
        assert abs(dx[worst]) < TOL[kind], (kind, layout.STATE_NAMES[worst], dx[worst])
    assert r.column_bubble_residual[0] < 1e-10
    assert abs(r.flash_residual[0]) < 1e-10


def test_measurements_are_appendix_3_within_half_a_percent(at_steady):
    _, _, r = at_steady
    m = r.measurements[0]
    for i in range(43):
        if REF[i]["tag"] == "AI200.VAc":
            # App. 3 prints 1e-5 for W3's 1.082e-5 (one digit): half a unit of that digit,
            # and W3's own value within 0.5 %
            assert abs(m[i] - APP3[i]) <= 0.5e-5
            assert m[i] == pytest.approx(steady.MEASUREMENTS[i], rel=0.005)
            continue
        assert m[i] == pytest.approx(APP3[i], rel=0.005), (REF[i]["tag"], m[i], APP3[i])
    assert r.reactor_peak_temperature[0] == pytest.approx(161.473, abs=0.05)  # W3 profile


def test_batch_rows_are_independent_deterministic_and_inputs_untouched(at_steady):
    _, _, r2 = at_steady
    x3 = steady.states(3)
    u3 = steady.mvs(3)
    x3[1, layout.VAPORIZER_T] += 2.0
    u3[2, 6] += 3.0  # reactor shell T
    x_copy, u_copy = x3.copy(), u3.copy()
    d = model.Disturbances.none(3)
    aux = model.initial_aux(x3, u3)
    r = model.rhs(x3, u3, d, aux)
    np.testing.assert_array_equal(x3, x_copy)
    np.testing.assert_array_equal(u3, u_copy)
    # the same call twice: bit for bit
    np.testing.assert_array_equal(model.rhs(x3, u3, d, aux).dx, r.dx)
    # across batch sizes the rows agree to round-off (some units' reductions are not
    # batch-size invariant in the last bit)
    np.testing.assert_allclose(r.dx[0], r2.dx[0], rtol=1e-10, atol=1e-11)
    one = model.rhs(
        x3[1:2], u3[1:2], model.Disturbances.none(1), model.Aux(aux.T_column[1:2], aux[1][1:2])
    )
    np.testing.assert_allclose(one.dx[0], r.dx[1], rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(one.measurements[0], r.measurements[1], rtol=1e-13)
    assert r.dx[1, layout.VAPORIZER_T] < r.dx[0, layout.VAPORIZER_T]  # hotter pot, more boil-off
    assert r.dx[2, layout.STATE_INDEX["reactor.T[9]"]] > 0  # hotter shell heats the tubes


def test_catalyst_age_per_plant_slows_the_reaction(at_steady):
    x, u, r = at_steady
    one_year = 365 * 24 * 60.0
    aged = model.rhs(x, u, model.Disturbances.none(2), r.aux_next, time=np.array([0.0, one_year]))
    hot = layout.STATE_INDEX["reactor.T[6]"]
    assert aged.dx[1, hot] < aged.dx[0, hot] - 0.1  # less reaction heat (W1 Eq. 8, W3)
    np.testing.assert_allclose(aged.dx[0], r.dx[0], rtol=0, atol=1e-12)


def test_warm_start_is_a_fixed_point(at_steady):
    x, u, r = at_steady
    again = model.rhs(x, u, model.Disturbances.none(2), r.aux_next)
    np.testing.assert_allclose(again.dx, r.dx, rtol=0, atol=1e-9)


def test_w3_disturbance_hooks_act_in_the_right_direction(at_steady):
    x, u, first = at_steady
    aux = first.aux_next
    n = 2
    ones = np.ones(n)

    def run(**kw: np.ndarray) -> model.ModelResult:
        d = model.Disturbances.none(n)
        fields = {f: getattr(d, f) for f in d.__dataclass_fields__}
        fields.update(kw)
        return model.rhs(x, u, model.Disturbances(**fields), aux)

    i = layout.STATE_INDEX
    base = run()
    # ID 4: loss of fresh O2 -> reactor feed O2 falls at once below the recycle's (diluted by
    # the vaporized acid): 4.9 % against 7.5 %
    r = run(o2_feed=np.zeros(n))
    assert r.measurements[0, 36] < r.measurements[0, 29]
    assert r.measurements[0, 36] < base.measurements[0, 36] - 0.02
    # ID 1: more C2H6 in the fresh C2H4 -> the gas loop gains ethane
    r = run(c2h6_in_c2h4=np.full(n, 0.003))
    c2h6_sep = -r.dx[0, 86:92].sum() - (-base.dx[0, 86:92].sum())
    assert c2h6_sep > 0 or r.measurements[0, 32] > base.measurements[0, 32]
    # ID 3: loss of fresh HAc -> the HAc tank level falls
    r = run(hac_feed=np.zeros(n))
    assert r.dx[0, layout.HAC_TANK_LEVEL] < base.dx[0, layout.HAC_TANK_LEVEL] - 1e-3
    # ID 2 as a pump stop [ours]: separator and absorber levels rise, column base falls
    r = run(column_feed=np.zeros(n))
    assert r.dx[0, layout.SEPARATOR_LEVEL] > base.dx[0, layout.SEPARATOR_LEVEL] + 1e-3
    assert r.dx[0, layout.ABSORBER_BASE_LEVEL] > base.dx[0, layout.ABSORBER_BASE_LEVEL] + 1e-3
    assert r.dx[0, i["column.M[14]"]] < base.dx[0, i["column.M[14]"]]
    # IDs 5-7: analysers off line read 0, nothing else changes
    r = run(analyser_organic=0 * ones, analyser_bottoms=0 * ones, analyser_gas=0 * ones)
    assert (r.measurements[:, 23:36] == 0).all()
    np.testing.assert_array_equal(r.dx, base.dx)
    # the fresh C2H4 header: at 150 psia (and W3's loop pressure) PCV101 passes MV 2; as the
    # header pressure falls the same opening passes less (gas-valve shape), none without dP
    assert base.fresh_c2h4[0] == pytest.approx(u[0, 1], rel=1e-10)
    r = run(c2h4_supply_pressure=np.full(n, 140.0))
    assert 0.6 * u[0, 1] < r.fresh_c2h4[0] < 0.85 * u[0, 1]
    r2 = run(c2h4_supply_pressure=np.full(n, 130.0))
    assert r2.fresh_c2h4[0] < r.fresh_c2h4[0]
    # less gas reaches the vaporizer: less C2H4 absorbed in its liquid
    assert r2.dx[0, i["vaporizer.x_C2H4"]] < base.dx[0, i["vaporizer.x_C2H4"]]
    r = run(c2h4_supply_pressure=np.full(n, 120.0))
    assert r.fresh_c2h4[0] == 0.0


# |ours - W3's C code| per minute at W3's steady state, by unit. Where a unit uses a rounded
# constant from components.json instead of W3's exact one, the difference is that rounding:
# reactor UA 269.84 for W3's 269.839145 (dT/dt -2.3e-4 degC/min in every section); separator
# UA 9075.18 for 9075.1752 and FEHE cold reference flow 498.95 for 498.952 (~1e-5 degC/min).
# With W3's exact constants the remainder is the separator's fixed-step flash (2 gamma updates:
# 5.7e-6 degC/min in dT_V/dt; 8 x 8 steps agree with W3's converged loop to 1.3e-8).
W3_TOL = {
    "vaporizer": 1e-10,
    "reactor": 5e-4,
    "separator": 5e-5,
    "absorber": 1e-10,
    "column": 1e-7,
    "hac_tank": 1e-9,
    "lags": 5e-5,
}


def test_rhs_reproduces_w3s_own_c_model_at_its_steady_state(at_steady):
    x, u, _ = at_steady
    r = model.rhs(x, u, model.Disturbances.none(2), model.initial_aux(x, u), w3_exact=True)
    np.testing.assert_allclose(r.measurements[0], steady.W3_MEASUREMENTS, rtol=1e-9, atol=1e-14)
    for unit, sl in layout.UNITS.items():
        diff = np.abs(r.dx[0, sl] - steady.W3_DERIVATIVES[sl])
        k = int(np.argmax(diff))
        assert diff[k] < W3_TOL[unit], (unit, layout.STATE_NAMES[sl.start + k], diff[k])
