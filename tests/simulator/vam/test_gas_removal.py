"""Mixers, ideal gas removal, CO2 removal and purge (W3 mixer.c, Gas_Remove.c, CO2_Remove.c).

Steady-state check: at W3's steady state the gas removal's liquid is the column's whole outflow
(MV 23 + 24 + 25) and the recycle leaving the CO2 removal / C2H4 mixer is App. 3's measurements
16 and 30-36 within 0.5 %, and W3's own C code's to 1e-12 (the absorber in front of it is
helper C's absorber.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import gas_removal as g
from opsynth.simulator.vam import layout, steady
from opsynth.simulator.vam import thermo as t
from opsynth.simulator.vam.streams import Stream

S = steady.states(1)
U = steady.mvs(1)
M = steady.MEASUREMENTS


def _full(six: np.ndarray) -> np.ndarray:
    return np.concatenate([six[:, :3], 1 - six.sum(-1, keepdims=True), six[:, 3:]], axis=-1)


def _random_streams(seed: int, n: int = 4) -> tuple[Stream, Stream]:
    rng = np.random.default_rng(seed)
    a = Stream(rng.uniform(0.1, 5, n), rng.dirichlet(np.ones(7), n), rng.uniform(20, 150, n))
    b = Stream(rng.uniform(0.1, 5, n), rng.dirichlet(np.ones(7), n), rng.uniform(20, 150, n))
    return a, b


@pytest.mark.parametrize("vapour", [True, False])
def test_mixer_conserves_components_and_enthalpy(vapour):
    a, b = _random_streams(0)
    out = g.mix(a, b, vapour=vapour)
    np.testing.assert_allclose(
        out.F[:, None] * out.x, a.F[:, None] * a.x + b.F[:, None] * b.x, rtol=1e-13
    )
    H = t.vapour_enthalpy if vapour else t.liquid_enthalpy
    np.testing.assert_allclose(
        out.F * H(out.x, out.T), a.F * H(a.x, a.T) + b.F * H(b.x, b.T), rtol=1e-10
    )
    lo, hi = np.minimum(a.T, b.T), np.maximum(a.T, b.T)
    assert ((out.T - lo > 0) & (hi - out.T > 0)).all()


def test_mixer_with_an_empty_inlet_passes_the_other_through_and_two_empty_stay_finite():
    a, _ = _random_streams(1, n=2)
    empty = Stream(np.zeros(2), np.zeros((2, 7)), np.zeros(2))
    out = g.mix(a, empty, vapour=True)
    np.testing.assert_allclose(out.x, a.x, rtol=1e-12)
    np.testing.assert_allclose(out.T, a.T, rtol=1e-12)
    both = g.mix(empty, empty, vapour=False)
    assert np.isfinite(both.T).all() and np.isfinite(both.x).all() and (both.F == 0).all()


def test_gas_removal_is_an_ideal_split_and_feeds_the_column_its_whole_outflow():
    liquid = g.mix(
        Stream(U[:, 7], _full(S[:, 78:84]), S[:, layout.SEPARATOR_TL]),
        Stream(U[:, 11], _full(S[:, 158:164]), S[:, layout.ABSORBER_BASE_T]),
        vapour=False,
    )
    out = g.gas_removal(liquid)
    np.testing.assert_allclose(
        out.gas.F[:, None] * out.gas.x + out.liquid.F[:, None] * out.liquid.x,
        liquid.F[:, None] * liquid.x,
        rtol=0,
        atol=1e-15,
    )
    assert (out.gas.x[:, 4:] == 0).all() and (out.liquid.x[:, :4] == 0).all()
    assert out.liquid.T == liquid.T
    # the steady column passes on what it gets: feed = organic + aqueous + bottoms (MV 23-25)
    assert out.liquid.F[0] == pytest.approx(U[0, 22] + U[0, 23] + U[0, 24], rel=1e-4)


def test_co2_removal_efficiency_is_w1_eq_11_as_w3_codes_it():
    F = np.array([g.EFF_F_REF, g.EFF_F_REF + 1.0, 0.0, 6.5])
    y = np.array([g.EFF_X_REF, g.EFF_X_REF, g.EFF_X_REF, 0.1])
    eff = g.co2_removal_efficiency(F, y)
    assert eff[0] == pytest.approx(0.995)
    assert eff[1] == pytest.approx(0.995 - 3.14e-3)
    assert eff[2] == 1.0  # W3's cap
    assert eff[3] == 0.0  # our floor


def test_co2_removal_balances_and_the_steady_recycle_is_appendix_3():
    a, _ = _random_streams(2, n=3)
    fresh = Stream(np.full(3, 0.8), np.tile(c.FRESH_C2H4_X, (3, 1)), np.full(3, 30.0))
    r = g.co2_removal(a, 0.5 * a.F, np.full(3, 0.01), fresh, np.full(3, 0.3))
    into = a.F[:, None] * a.x + fresh.F[:, None] * fresh.x
    out = sum(s.F[:, None] * s.x for s in (r.co2, r.purge, r.to_vaporizer, r.to_fehe))
    np.testing.assert_allclose(out, into, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(r.co2.F, 0.5 * a.F * a.x[:, 1] * r.efficiency)
    np.testing.assert_allclose(r.to_vaporizer.F, 0.3 * r.recycle.F)

    absorber = pytest.importorskip("opsynth.simulator.vam.absorber")
    gr = g.gas_removal(
        g.mix(
            Stream(U[:, 7], _full(S[:, 78:84]), S[:, layout.SEPARATOR_TL]),
            Stream(U[:, 11], _full(S[:, 158:164]), S[:, layout.ABSORBER_BASE_T]),
            vapour=False,
        )
    )
    suction = g.mix(
        Stream(U[:, 9], _full(S[:, 86:92]), S[:, layout.SEPARATOR_TV]), gr.gas, vapour=True
    )
    tank = np.zeros((1, 7))
    tank[:, c.VAC] = S[:, 235]
    tank[:, c.HAC] = S[:, 236]
    tank[:, c.H2O] = 1 - S[:, 235] - S[:, 236]
    ab = absorber.absorber(
        S[:, layout.ABSORBER],
        S[:, layout.T_CIRCULATION : layout.T_SCRUB + 1],
        Stream(suction.F, suction.x, S[:, layout.T_COMPRESSOR_COOLER_OUT]),
        steady.W3_MEASUREMENTS[11:12],
        Stream(U[:, 14], tank, S[:, layout.HAC_TANK_T]),
        U[:, 11],
        U[:, 12],
        U[:, 13],
        U[:, 15],
    )
    fresh1 = Stream(U[:, 1], c.FRESH_C2H4_X[None].copy(), np.array([c.FEED_T]))
    r = g.co2_removal(ab.gas_out, U[:, 16], U[:, 17], fresh1, U[:, 18])
    assert r.recycle.F[0] == pytest.approx(M[15], rel=0.005)  # FI190, 16.5359
    np.testing.assert_allclose(r.recycle.x[0], M[29:36], rtol=0.005)  # AI190
    # and exactly what W3's own C code computes at that point
    assert r.recycle.F[0] == pytest.approx(steady.W3_MEASUREMENTS[15], rel=1e-12)
    np.testing.assert_allclose(r.recycle.x[0], steady.W3_MEASUREMENTS[29:36], rtol=1e-12)
    # at W3's steady state the recycle CO2 (0.73 %) is far below the correlation's 1.34 %
    # reference, so W1 Eq. 11 gives 1.19 and W3's cap holds it at 1: all CO2 fed is removed
    assert r.efficiency[0] == 1.0
