"""Vaporizer V130 and its heater at W3's steady state, and its balances.

Steady inlets: the liquid is the HAc tank's state at MV 26; the gas is W3's recycle (F =
measurement 16, y = measurements 30-36, as W3's own C model computes them at its steady state,
``steady.W3_MEASUREMENTS``) split by the bypass (MV 19), its FEHE share at the FEHE cold-outlet
lag state and its bypass share at the recycle temperature computed through helper C's absorber
and our CO2 removal (skipped if absorber.py is absent).

W3's steady state is not exactly steady. The derivatives must be W3's own residuals there
(``steady.W3_DERIVATIVES``, its C code run at that point) to 1e-10 per minute, and small on
the contract's scale: mole fractions 2e-4 /min, level 2e-4 /min, T 0.01 degC/min (W3's
largest: x_HAc 1.4e-4, level -1.0e-4 /min, T +0.0079 degC/min).
"""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import layout, steady
from opsynth.simulator.vam import thermo as t
from opsynth.simulator.vam.gas_removal import co2_removal, gas_removal, mix
from opsynth.simulator.vam.hac_tank import tank_composition
from opsynth.simulator.vam.streams import Stream
from opsynth.simulator.vam.vaporizer import TAU_HEATER, WORKING_VOLUME, vaporizer

S = steady.states(1)
U = steady.mvs(1)
M = steady.MEASUREMENTS


def _full(six: np.ndarray) -> np.ndarray:
    return np.concatenate([six[:, :3], 1 - six.sum(-1, keepdims=True), six[:, 3:]], axis=-1)


def _recycle_temperature() -> np.ndarray:
    absorber = pytest.importorskip("opsynth.simulator.vam.absorber")
    gr = gas_removal(
        mix(
            Stream(U[:, 7], _full(S[:, 78:84]), S[:, layout.SEPARATOR_TL]),
            Stream(U[:, 11], _full(S[:, 158:164]), S[:, layout.ABSORBER_BASE_T]),
            vapour=False,
        )
    )
    suction = mix(Stream(U[:, 9], _full(S[:, 86:92]), S[:, layout.SEPARATOR_TV]), gr.gas, True)
    ab = absorber.absorber(
        S[:, layout.ABSORBER],
        S[:, layout.T_CIRCULATION : layout.T_SCRUB + 1],
        Stream(suction.F, suction.x, S[:, layout.T_COMPRESSOR_COOLER_OUT]),
        steady.W3_MEASUREMENTS[11:12],
        Stream(U[:, 14], tank_composition(S[:, layout.HAC_TANK]), S[:, layout.HAC_TANK_T]),
        U[:, 11],
        U[:, 12],
        U[:, 13],
        U[:, 15],
    )
    fresh = Stream(U[:, 1], c.FRESH_C2H4_X[None].copy(), np.array([c.FEED_T]))
    return co2_removal(ab.gas_out, U[:, 16], U[:, 17], fresh, U[:, 18]).recycle.T


def _steady_inlets() -> tuple[Stream, Stream]:
    T_rec = _recycle_temperature()
    F = steady.W3_MEASUREMENTS[15:16]
    y = steady.W3_MEASUREMENTS[None, 29:36].copy()
    bypass = Stream(F * U[:, 18], y, T_rec)
    to_fehe = Stream(F - bypass.F, y, S[:, layout.T_FEHE_COLD_OUT])
    gas = mix(to_fehe, bypass, vapour=True)
    liquid = Stream(U[:, 25], tank_composition(S[:, layout.HAC_TANK]), S[:, layout.HAC_TANK_T])
    return gas, liquid


def test_steady_state_derivatives_vanish_and_outputs_are_appendix_3():
    gas, liquid = _steady_inlets()
    r = vaporizer(
        S[:, layout.VAPORIZER],
        S[:, layout.T_VAP_HEATER_OUT],
        gas,
        liquid,
        U[:, 4],
        U[:, 3],
        U[:, 5],
    )
    d = r.dstates[0]
    np.testing.assert_allclose(d, steady.W3_DERIVATIVES[layout.VAPORIZER], rtol=0, atol=1e-10)
    assert np.abs(d[:6]).max() < 2e-4, d[:6]
    assert abs(d[6]) < 2e-4
    assert abs(d[7]) < 0.01
    assert abs(r.dlag[0]) < 1e-3  # heater outlet target 150.0002 against the 150 state
    assert r.P[0] == pytest.approx(128.0, rel=0.005)  # PC131
    assert r.level[0] == pytest.approx(0.7, rel=0.005)  # LC130
    assert r.T[0] == pytest.approx(119.145, rel=0.005)  # TI130
    assert r.heater_out.T[0] == pytest.approx(150.0, rel=0.005)  # TC131
    assert r.heater_out.F[0] == U[0, 4]
    # with fresh O2 the heater outlet is W2 App. 3's reactor feed (AI140)
    o2 = Stream(U[:, 0], c.FRESH_O2_X[None].copy(), np.array([c.FEED_T]))
    feed = mix(r.heater_out, o2, vapour=True)
    np.testing.assert_allclose(feed.x[0], M[36:43], rtol=0.005)


def test_balances_hold_away_from_the_steady_state():
    rng = np.random.default_rng(3)
    n = 3
    states = np.tile(S[:, layout.VAPORIZER], (n, 1))
    states[:, 7] += rng.uniform(-3, 3, n)
    gas = Stream(rng.uniform(10, 20, n), rng.dirichlet(np.ones(7), n), rng.uniform(50, 100, n))
    liquid = Stream(
        rng.uniform(1, 3, n), tank_composition(np.tile(S[:, 235:239], (n, 1))), np.full(n, 100.0)
    )
    Fv = rng.uniform(15, 22, n)
    Q = rng.uniform(1e4, 3e4, n)
    r = vaporizer(states, np.full(n, 140.0), gas, liquid, Fv, Q, np.full(n, 9000.0))
    x = r.x
    conc = t.liquid_molar_density(x)
    Mh = conc * states[:, 6] * WORKING_VOLUME
    dM = r.dstates[:, 6] * conc * WORKING_VOLUME
    np.testing.assert_allclose(dM, gas.F + liquid.F - Fv, rtol=1e-12)
    # d(M x_i)/dt = in - out for each state component (M dx + x dM, W3's molar form)
    d_all = np.zeros((n, 7))
    d_all[:, [0, 1, 2, 4, 5, 6]] = r.dstates[:, :6]
    d_all[:, 3] = -r.dstates[:, :6].sum(axis=1)
    lhs = Mh[:, None] * d_all + x * dM[:, None]
    rhs = gas.F[:, None] * gas.x + liquid.F[:, None] * liquid.x - Fv[:, None] * r.y
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-12)
    # heater lag: tau = 2 min towards H_V(T_target) = H_V(T) + Q/F
    assert TAU_HEATER == 2.0
    np.testing.assert_allclose(
        t.vapour_enthalpy(r.y, r.T_heater_target), t.vapour_enthalpy(r.y, r.T) + 9000.0 / Fv
    )
    np.testing.assert_allclose(r.dlag, (r.T_heater_target - 140.0) / 2.0)
    # more duty heats faster
    hot = vaporizer(states, np.full(n, 140.0), gas, liquid, Fv, Q + 1000.0, np.full(n, 9000.0))
    assert (hot.dstates[:, 7] > r.dstates[:, 7]).all()


def test_an_empty_pot_and_a_closed_vapour_valve_stay_finite():
    states = np.tile(S[:, layout.VAPORIZER], (2, 1))
    states[0, 6] = 0.0  # empty
    gas = Stream(np.zeros(2), np.zeros((2, 7)), np.full(2, 50.0))
    liquid = Stream(
        np.zeros(2), tank_composition(np.tile(S[:, 235:239], (2, 1))), np.full(2, 100.0)
    )
    r = vaporizer(
        states, np.full(2, 150.0), gas, liquid, np.zeros(2), np.full(2, 2e4), np.full(2, 9e3)
    )
    assert np.isfinite(r.dstates).all() and np.isfinite(r.dlag).all()
    assert (r.T_heater_target <= 400.0).all()
    assert (r.dstates[:, 7] > 0).all()  # heated, nothing leaving: it warms up
