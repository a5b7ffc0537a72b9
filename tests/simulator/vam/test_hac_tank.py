"""HAc tank at W3's steady state (inlets: fresh HAc, MV 3, and the column bottoms, MV 25, at the
bubble point of the bottoms state at the 30 psia reboiler, W3 Column.c) and its balances.

Tolerances (per minute): x 1e-8, level 1e-8, T 5e-3 degC (= 5e-5 x the 110 degC state). The
T residual, 1.52e-3 degC/min, is W3's own: its C code gives the same number at that point
(``steady.W3_DERIVATIVES``, matched here to 1e-9).
"""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import layout, steady
from opsynth.simulator.vam import thermo as t
from opsynth.simulator.vam.hac_tank import WORKING_VOLUME, hac_tank, tank_composition
from opsynth.simulator.vam.streams import Stream

S = steady.states(1)
U = steady.mvs(1)


def _bottoms() -> Stream:
    xb = np.zeros((1, 7))
    xb[:, c.VAC] = S[:, layout.STATE_INDEX["column.bottom.x_VAc"]]
    xb[:, c.HAC] = S[:, layout.STATE_INDEX["column.bottom.x_HAc"]]
    xb[:, c.H2O] = 1 - xb.sum(-1)
    TB = t.bubble_point_temperature(xb[:, 4:], np.array([30.0]), np.array([130.0])).T
    return Stream(U[:, 24], xb, TB)


def test_steady_state_derivatives_vanish():
    fresh = Stream(U[:, 2], c.FRESH_HAC_X[None].copy(), np.array([c.FEED_T]))
    r = hac_tank(S[:, layout.HAC_TANK], fresh, _bottoms(), U[:, 14], U[:, 25])
    d = r.dstates[0]
    assert abs(d[0]) < 1e-8 and abs(d[1]) < 1e-8 and abs(d[2]) < 1e-8, d
    assert abs(d[3]) < 5e-3, d
    np.testing.assert_allclose(d, steady.W3_DERIVATIVES[layout.HAC_TANK], rtol=0, atol=1e-9)
    assert r.level[0] == pytest.approx(0.5, rel=0.005)  # LC220, W2 App. 3
    assert r.scrub.F[0] == U[0, 14] and r.to_vaporizer.F[0] == U[0, 25]
    np.testing.assert_array_equal(r.scrub.x, tank_composition(S[:, layout.HAC_TANK]))


def test_balances_and_direction():
    n = 2
    states = np.tile(S[:, layout.HAC_TANK], (n, 1))
    fresh = Stream(np.array([0.79, 0.0]), np.tile(c.FRESH_HAC_X, (n, 1)), np.full(n, 30.0))
    b = _bottoms()
    bottoms = Stream(np.full(n, 2.16), np.tile(b.x, (n, 1)), np.tile(b.T, n))
    r = hac_tank(states, fresh, bottoms, np.full(n, 0.756), np.full(n, 2.1924))
    conc = t.liquid_molar_density(r.x)
    dM = r.dstates[:, 2] * conc * WORKING_VOLUME
    np.testing.assert_allclose(dM, fresh.F + bottoms.F - 0.756 - 2.1924, rtol=1e-12)
    # losing the fresh acid (disturbance hac_feed_loss) drains the tank and makes it wetter
    assert r.dstates[1, 2] < r.dstates[0, 2]
    assert r.dstates[1, 1] < r.dstates[0, 1]  # less HAc
    # and, with less cold feed, the tank heats up
    assert r.dstates[1, 3] > r.dstates[0, 3]


def test_an_empty_tank_stays_finite():
    states = S[:, layout.HAC_TANK].copy()
    states[0, 2] = 0.0
    fresh = Stream(U[:, 2], c.FRESH_HAC_X[None].copy(), np.array([c.FEED_T]))
    r = hac_tank(states, fresh, _bottoms(), U[:, 14], U[:, 25])
    assert np.isfinite(r.dstates).all()
