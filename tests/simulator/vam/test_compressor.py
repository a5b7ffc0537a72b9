"""The compressor and its cooler at W3's steady state (W2 Eqs. 10-11, W3 ``Compressor.c``)."""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.compressor import compressor
from opsynth.simulator.vam.streams import Stream

M = steady.MEASUREMENTS
MV = layout.MV_INDEX
SIX = [cst.O2, cst.CO2, cst.C2H4, cst.VAC, cst.H2O, cst.HAC]


def _full(six: np.ndarray) -> np.ndarray:
    x = np.zeros((six.shape[0], 7))
    x[:, SIX] = six
    x[:, cst.C2H6] = 1.0 - six.sum(axis=1)
    return x


def _inputs(n: int = 1) -> tuple[Stream, Stream, np.ndarray, np.ndarray]:
    """Suction streams from W3's steady states: the separator vapour (MV 10, gas-loop y, T_V)
    and the gas removal's lights (W3 Gas_Remove.c) from the separator liquid (MV 8) and the
    absorber base liquid (MV 12), mixed as liquids (W3 mixer.c)."""
    s, u = steady.states(n), steady.mvs(n)
    sep = layout.SEPARATOR.start
    vap = Stream(u[:, MV["F_separator_vapour"]], _full(s[:, sep + 8 : sep + 14]), s[:, sep + 15])
    base = layout.ABSORBER.start + 64
    L1, x1, T1 = u[:, MV["F_separator_liquid"]], _full(s[:, sep : sep + 6]), s[:, sep + 7]
    L2, x2, T2 = u[:, MV["F_absorber_liquid"]], _full(s[:, base : base + 6]), s[:, base + 7]
    L = L1 + L2
    z = (L1[:, None] * x1 + L2[:, None] * x2) / L[:, None]
    h = (L1 * thermo.liquid_enthalpy(x1, T1) + L2 * thermo.liquid_enthalpy(x2, T2)) / L
    T = thermo.liquid_temperature_from_enthalpy(z, h)
    lights = z[:, : cst.VAC]
    F_gas = L * lights.sum(axis=1)
    y_gas = np.zeros((n, 7))
    y_gas[:, : cst.VAC] = lights / lights.sum(axis=1, keepdims=True)
    return (
        vap,
        Stream(F_gas, y_gas, T),
        s[:, layout.SEPARATOR_P],
        u[:, MV["Q_compressor_cooler"]],
    )


def _lag(n: int = 1) -> np.ndarray:
    return steady.states(n)[:, [layout.T_COMPRESSOR_COOLER_OUT]]


def test_steady_state_lag_and_measurements() -> None:
    """The cooler-outlet lag is steady: |dT/dt| < 1e-3 x 80 degC per min, observed -0.0038
    degC/min, i.e. the un-lagged outlet is 79.9924 against the state's 80.0000 (1e-4
    relative; P_out 127.9990 against W3's 128.00002 psia). The outputs are App. 3's
    measurements 11 (80 degC) and 12 (absorber pressure 128 psia)."""
    vap, gas, P, Q = _inputs()
    r = compressor(_lag(), vap, gas, P, Q)
    assert abs(r.dstates[0, 0]) < 1e-3 * 80.0
    assert r.outlet.T[0] == pytest.approx(M[10], rel=5e-3)
    assert r.cooler_outlet_ss[0] == pytest.approx(M[10], rel=5e-4)
    assert r.discharge_pressure[0] == pytest.approx(M[11], rel=5e-3)
    assert r.outlet.F[0] == pytest.approx(vap.F[0] + gas.F[0], rel=1e-12)
    assert r.outlet.x[0].sum() == pytest.approx(1.0, abs=1e-12)
    # a hot discharge (ratio 1.52 on 314 K) that the cooler brings down to 80 degC
    assert r.discharge_temperature[0] == pytest.approx(
        (M[11] / P[0]) * (vap.T[0] + 273.15) - 273.15, rel=1e-3
    )


def test_cooler_and_pressure_respond_in_the_right_direction() -> None:
    """More cooling duty -> colder gas to the absorber; higher suction pressure -> higher
    discharge pressure (denser gas, W2 Eq. 10); the lag relaxes with tau = 2 min."""
    vap, gas, P, Q = _inputs(3)
    Q = Q * np.array([1.0, 1.1, 1.0])
    P = P + np.array([0.0, 0.0, 5.0])
    lag = _lag(3)
    r = compressor(lag, vap, gas, P, Q)
    assert r.cooler_outlet_ss[1] < r.cooler_outlet_ss[0] - 1.0
    assert r.discharge_pressure[2] > r.discharge_pressure[0] + 5.0
    assert np.allclose(r.dstates[:, 0], (r.cooler_outlet_ss - lag[:, 0]) / 2.0)
    # energy: the duty is what the gas loses between compressor exit and cooler outlet
    dH = thermo.vapour_enthalpy(r.outlet.x, r.discharge_temperature) - thermo.vapour_enthalpy(
        r.outlet.x, r.cooler_outlet_ss
    )
    assert np.allclose(r.outlet.F * dH, Q, rtol=1e-9)


def test_mixed_suction_option() -> None:
    """W3 compresses at the separator vapour T; the mixed-stream option [ours] differs only
    through the small, cooler gas-removal stream."""
    vap, gas, P, Q = _inputs()
    a = compressor(_lag(), vap, gas, P, Q)
    b = compressor(_lag(), vap, gas, P, Q, suction="mixed")
    assert gas.F[0] / vap.F[0] < 0.01
    assert abs(a.suction.T[0] - vap.T[0]) < 0.5
    assert b.discharge_pressure[0] == pytest.approx(a.discharge_pressure[0], rel=1e-3)


def test_zero_suction_flow_stays_finite() -> None:
    """MV 10 at 0 and no gas from the gas removal: finite outputs (no 0/0), the discharge
    pressure still follows the suction density (W3's static dP)."""
    vap, gas, P, _ = _inputs(1)
    vap = Stream(np.zeros(1), vap.x, vap.T)
    gas = Stream(np.zeros(1), gas.x, gas.T)
    r = compressor(_lag(), vap, gas, P, np.zeros(1))
    assert np.all(np.isfinite(r.dstates)) and np.isfinite(r.discharge_pressure[0])
    assert r.outlet.F[0] == 0.0
    assert r.cooler_outlet_ss[0] == pytest.approx(r.discharge_temperature[0])
