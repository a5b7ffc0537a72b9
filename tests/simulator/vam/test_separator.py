"""The separator at W3's steady state (W2 §e p.7, W3 ``ccode/Separator.c``)."""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.reactor import SPECIES, reactor
from opsynth.simulator.vam.separator import GAS_VOLUME, separator
from opsynth.simulator.vam.streams import Stream

M = steady.MEASUREMENTS
MV = layout.MV_INDEX


def _feed(n: int = 1) -> Stream:
    """The separator feed as W3 VAModel.c forms it: our reactor's effluent at W3's steady
    state (inlet built as in test_reactor.py) at the FEHE hot-outlet lag state T_SEPIN."""
    s, u = steady.states(n), steady.mvs(n)
    x = np.zeros((n, 7))
    x[:, list(SPECIES)] = s[:, 0:6]
    x[:, cst.C2H6] = 1.0 - s[:, 0:6].sum(axis=1)
    P, yv = thermo.bubble_pressure(x, s[:, layout.VAPORIZER_T])
    Fv, Fo = u[:, MV["F_vaporizer"]], u[:, MV["F_O2"]]
    F = Fv + Fo
    y = (Fv[:, None] * yv + Fo[:, None] * cst.FRESH_O2_X) / F[:, None]
    H = Fv * thermo.vapour_enthalpy(yv, s[:, layout.T_VAP_HEATER_OUT])
    H = (H + Fo * thermo.vapour_enthalpy(cst.FRESH_O2_X, cst.FEED_T)) / F
    T = thermo.vapour_temperature_from_enthalpy(y, H)
    rin = Stream(F, np.tile(M[36:43], (n, 1)), T)
    out = reactor(s[:, layout.REACTOR], rin, P, u[:, MV["T_shell_reactor"]]).outlet
    return Stream(out.F, out.x, s[:, layout.T_FEHE_HOT_OUT])


def _mvs(n: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u = steady.mvs(n)
    return (
        u[:, MV["F_separator_liquid"]],
        u[:, MV["T_jacket_separator"]],
        u[:, MV["F_separator_vapour"]],
    )


def test_steady_state_derivatives_and_measurements() -> None:
    """|d/dt| < 1e-3 x |state| per minute for all 16 states (observed: compositions <= 4.3e-4
    relative (y_H2O), level 2.7e-6/min, T_L 1.2e-3 degC/min, P -5.0e-4 psia/min (flash vapour
    16.1024 against MV 10 = 16.1026 kmol/min), T_V -0.018 degC/min (the W3 gas-T lag is 0.34
    min, so 0.006 degC of T_V)); App. 3 measurements 9 (level 0.5) and 10 (T_L 40 degC)."""
    s = steady.states(1)[:, layout.SEPARATOR]
    L, Tj, V = _mvs()
    r = separator(s, _feed(), L, Tj, V)
    assert np.all(np.abs(r.dstates) < 1e-3 * np.abs(s))
    assert r.level[0] == pytest.approx(M[8], rel=5e-3)
    assert r.temperature[0] == pytest.approx(M[9], rel=5e-3)
    assert r.pressure[0] == pytest.approx(84.25, rel=5e-3)  # W2 §e p.7
    assert abs(r.flash_residual[0]) < 1e-12
    assert r.flash_vapour.F[0] == pytest.approx(V[0], rel=1e-4)
    assert r.flash_liquid.F[0] == pytest.approx(L[0], rel=1e-3)
    assert r.vapour.x[0].sum() == pytest.approx(1.0, abs=1e-12)


def test_fixed_step_flash_is_converged_at_two_by_four() -> None:
    """The default 2 gamma updates x 4 Newton steps (research note §4) give the same flash as
    6 x 10 to 1e-6 relative, and the returned beta reproduces itself as a warm start."""
    s = steady.states(1)[:, layout.SEPARATOR]
    L, Tj, V = _mvs()
    a = separator(s, _feed(), L, Tj, V)
    b = separator(s, _feed(), L, Tj, V, outer=6, inner=10)
    assert a.beta[0] == pytest.approx(b.beta[0], rel=1e-6)
    assert np.allclose(a.flash_liquid.x, b.flash_liquid.x, rtol=1e-3, atol=1e-9)
    c = separator(s, _feed(), L, Tj, V, beta0=a.beta)
    assert c.beta[0] == pytest.approx(a.beta[0], rel=1e-9)


def test_flash_conserves_mass_and_responds_to_the_jacket() -> None:
    """Feed mass = flash liquid + flash vapour mass exactly; a warmer jacket (+5 degC) flashes
    more vapour, so the loop pressure rises and the level falls."""
    n = 2
    s = steady.states(n)[:, layout.SEPARATOR]
    L, Tj, V = _mvs(n)
    Tj = Tj + np.array([0.0, 5.0])
    feed = _feed(n)
    r = separator(s, feed, L, Tj, V)
    m_in = feed.F * (feed.x @ cst.MW)
    m_out = r.flash_liquid.F * (r.flash_liquid.x @ cst.MW) + r.flash_vapour.F * (
        r.flash_vapour.x @ cst.MW
    )
    assert np.allclose(m_in, m_out, rtol=1e-12)
    assert r.beta[1] > r.beta[0]
    assert r.dstates[1, 14] > r.dstates[0, 14] + 1e-3
    assert r.dstates[1, 6] < r.dstates[0, 6]


def test_consistent_gas_balances_close_component_moles() -> None:
    """With w3_exact=False, d(N y_i)/dt = F_V y_f,i - V y_i for every component, C2H6
    included, when the loop is filling (MV 10 cut by 10 %); W3's own form does not close
    (its holdup term mixes psia and kPa, 0.145 N) but agrees at steady state."""
    s = steady.states(1)[:, layout.SEPARATOR]
    L, Tj, V = _mvs()
    V = 0.9 * V
    feed = _feed()
    ours = separator(s, feed, L, Tj, V, w3_exact=False)
    w3 = separator(s, feed, L, Tj, V)
    P, TV = s[:, 14], s[:, 15]
    N = GAS_VOLUME * P * (101.325 / 14.696) / (8.314 * (TV + 273.15))
    dN = GAS_VOLUME * ours.dstates[:, 14] * (101.325 / 14.696) / (8.314 * (TV + 273.15))
    y = ours.vapour.x
    dy = np.zeros((1, 7))
    dy[:, list(SPECIES)] = ours.dstates[:, 8:14]
    dy[:, cst.C2H6] = -ours.dstates[:, 8:14].sum(axis=1)
    lhs = N[:, None] * dy + y * dN[:, None]
    rhs = ours.flash_vapour.F[:, None] * ours.flash_vapour.x - V[:, None] * y
    assert np.allclose(lhs, rhs, rtol=1e-10, atol=1e-12)
    dy_w3 = w3.dstates[:, 8:14]
    assert not np.allclose(dy_w3, ours.dstates[:, 8:14], rtol=1e-2)
    at_ss = separator(s, feed, *_mvs(), w3_exact=False).dstates
    assert np.allclose(at_ss[:, 8:14], separator(s, feed, *_mvs()).dstates[:, 8:14], atol=5e-6)


def test_no_feed_and_hot_jacket_stay_finite() -> None:
    """A stopped reactor effluent: nothing flashes (beta is clamped, flows are zero), the loop
    pressure falls at MV 10's rate; a jacket at 80 degC (top of its range) flashes a larger
    share of the feed; everything finite."""
    n = 2
    s = steady.states(n)[:, layout.SEPARATOR]
    L, Tj, V = _mvs(n)
    feed = _feed(n)
    feed = Stream(feed.F * np.array([0.0, 1.0]), feed.x, feed.T)
    Tj = np.array([Tj[0], 80.0])
    r = separator(s, feed, L, Tj, V)
    assert np.all(np.isfinite(r.dstates))
    assert r.flash_vapour.F[0] == 0.0 and r.flash_liquid.F[0] == 0.0
    assert r.dstates[0, 14] < 0.0 and r.dstates[0, 6] < 0.0
    assert 0.0 <= r.beta[1] <= 1.0 and r.beta[1] > 0.9
