"""The FEHE at W3's steady state (W2 Eq. 9, W3 ``ccode/FEHE.c``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.fehe import UA0_W3, effectiveness, fehe
from opsynth.simulator.vam.reactor import SPECIES, reactor
from opsynth.simulator.vam.streams import Stream

M = steady.MEASUREMENTS


def _reactor_outlet(n: int = 1) -> Stream:
    """The hot inlet: our reactor's effluent at W3's steady state (feed as W3 VAModel.c forms
    it, composition from W3's measurement block; see test_reactor.py)."""
    s, u = steady.states(n), steady.mvs(n)
    x = np.zeros((n, 7))
    x[:, list(SPECIES)] = s[:, 0:6]
    x[:, cst.C2H6] = 1.0 - s[:, 0:6].sum(axis=1)
    P, yv = thermo.bubble_pressure(x, s[:, layout.VAPORIZER_T])
    Fv, Fo = u[:, layout.MV_INDEX["F_vaporizer"]], u[:, layout.MV_INDEX["F_O2"]]
    F = Fv + Fo
    y = (Fv[:, None] * yv + Fo[:, None] * cst.FRESH_O2_X) / F[:, None]
    H = Fv * thermo.vapour_enthalpy(yv, s[:, layout.T_VAP_HEATER_OUT])
    H = (H + Fo * thermo.vapour_enthalpy(cst.FRESH_O2_X, cst.FEED_T)) / F
    T = thermo.vapour_temperature_from_enthalpy(y, H)
    feed = Stream(F, np.tile(M[36:43], (n, 1)), T)
    Ts = u[:, layout.MV_INDEX["T_shell_reactor"]]
    return reactor(s[:, layout.REACTOR], feed, P, Ts).outlet


def _cold_in(T: float, n: int = 1) -> Stream:
    """The cold inlet: (1 - bypass) of the gas recycle (W3 CO2_Remove.c), with W3's measured
    recycle flow (measurement 16 = to-vaporizer + to-FEHE) and composition (30-36)."""
    bypass = steady.MVS[layout.MV_INDEX["bypass"]]
    F = np.full(n, (1.0 - bypass) * M[15])
    return Stream(F, np.tile(M[29:36], (n, 1)), np.full(n, T))


def _lags(n: int = 1) -> np.ndarray:
    return steady.states(n)[:, [layout.T_FEHE_COLD_OUT, layout.T_FEHE_HOT_OUT]]


def _solve_cold_inlet_T(ua0: float) -> float:
    """The recycle-gas temperature is not a W3 state (it comes from the absorber top), so take
    it from the hot-side steady condition; the cold side is then an independent check."""
    hot = _reactor_outlet()
    return float(brentq(lambda T: fehe(_lags(), _cold_in(T), hot, ua0).dstates[0, 1], 0.0, 130.0))


def test_steady_state_both_outlets() -> None:
    """With W3's UA_0 = 108.05 the cold-side lag is steady to 1e-4 degC/min (observed 1.9e-5,
    i.e. 1e-4 degC of outlet temperature: the lag is 5 min) once the hot side is (that fixes
    the recycle gas at 39.42 degC); the outlets are App. 3's measurements 7 and 8 (97.1, 134)."""
    T_c = _solve_cold_inlet_T(UA0_W3)
    hot = _reactor_outlet()
    r = fehe(_lags(), _cold_in(T_c), hot)
    assert np.abs(r.dstates).max() < 1e-4
    assert r.T_cold_out_ss[0] == pytest.approx(M[6], rel=5e-3)
    assert r.T_hot_out_ss[0] == pytest.approx(M[7], rel=5e-3)
    assert r.hot_out.T[0] == pytest.approx(M[7], rel=1e-12)  # the lag state is passed on
    assert 30.0 < T_c < 60.0  # absorber top gas + fresh C2H4: a cool recycle
    # energy balance: what the cold side gains the hot side loses
    gain = thermo.vapour_enthalpy(hot.x, hot.T) - thermo.vapour_enthalpy(hot.x, r.T_hot_out_ss)
    cp_c = _cold_in(T_c).F * thermo.vapour_heat_capacity(_cold_in(T_c).x, T_c)
    assert r.duty[0] == pytest.approx(cp_c[0] * (r.T_cold_out_ss[0] - T_c), rel=1e-12)
    assert hot.F[0] * gain[0] == pytest.approx(r.duty[0], rel=2e-2)  # cp(T) vs cp(T_in)


def test_w2_ua_does_not_reproduce_w3_steady_state() -> None:
    """W2 Table 2's UA_0 = 113.35 (components.json value) leaves the cold side off the same
    steady state (observed 0.68 degC/min, cold outlet 100.5 degC): W3 was computed with 108.05
    (research note §7)."""
    ua_w2 = cst.equipment("FEHE", "reference UA")
    T_c = _solve_cold_inlet_T(ua_w2)
    r = fehe(_lags(), _cold_in(T_c), _reactor_outlet(), ua_w2)
    assert r.dstates[0, 0] > 0.3


def test_effectiveness_limits_and_stability() -> None:
    """Counter-current effectiveness: the C_r = 1 limit, C_r = 0, and no overflow for C_r >> 1."""
    NTU = np.array([0.5, 2.0, 2.0, 50.0, 3.0])
    Cr = np.array([1.0, 0.0, 1.0 + 1e-12, 10.0, 0.5])
    e = effectiveness(NTU, Cr)
    assert e[0] == pytest.approx(0.5 / 1.5)
    assert e[1] == pytest.approx(1 - np.exp(-2.0))
    assert e[2] == pytest.approx(2.0 / 3.0)
    assert e[3] == pytest.approx(0.1, rel=1e-9)  # cold side limited by C_h: eps -> 1/C_r
    a = 3.0 * 0.5
    assert e[4] == pytest.approx((1 - np.exp(-a)) / (1 - 0.5 * np.exp(-a)))
    assert np.all(np.isfinite(e))


def test_lag_dynamics_and_zero_flow() -> None:
    """The states relax to the e-NTU values with tau = 5 min; a stopped cold stream neither
    heats nor cools the hot side and gives finite numbers."""
    hot = _reactor_outlet(2)
    cold = _cold_in(45.0, 2)
    cold = Stream(cold.F * np.array([1.0, 0.0]), cold.x, cold.T)
    lags = _lags(2)
    r = fehe(lags, cold, hot)
    assert np.allclose(r.dstates, (np.stack([r.T_cold_out_ss, r.T_hot_out_ss], 1) - lags) / 5.0)
    assert np.all(np.isfinite(r.dstates))
    assert r.T_hot_out_ss[1] == pytest.approx(hot.T[1], abs=1e-9)
    assert r.duty[1] == pytest.approx(0.0, abs=1e-9)
