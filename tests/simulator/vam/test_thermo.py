"""Thermodynamics of the whole-plant model against W1/W3's formulas and W3's steady state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import layout, steady
from opsynth.simulator.vam import thermo as t

S = steady.STATES


def _wilson_reference(x: list[float], T: float, idx: list[int]) -> list[float]:
    """W1 Eq. 5 written out with scalar loops (W3 gamma_wilson_7.c's formula)."""
    k = len(idx)
    lam = [
        [
            c.WILSON_V[idx[j]]
            / c.WILSON_V[idx[i]]
            * math.exp(-c.WILSON_A[idx[i], idx[j]] / (1.987 * (T + 273.16)))
            for j in range(k)
        ]
        for i in range(k)
    ]
    s = [sum(lam[i][j] * x[j] for j in range(k)) for i in range(k)]
    return [
        math.exp(1 - math.log(s[i]) - sum(x[m] * lam[m][i] / s[m] for m in range(k)))
        for i in range(k)
    ]


def _vaporizer_x() -> np.ndarray:
    x = np.zeros(7)
    x[[0, 1, 2, 4, 5, 6]] = S[0:6]
    x[3] = 1.0 - x.sum()
    return x


def test_antoine_matches_w1_table_3_and_water_boils_near_one_atmosphere():
    T = np.array([100.0, 60.0])
    ps = t.vapour_pressure(T)
    assert ps.shape == (2, 7)
    for k in range(7):
        assert ps[1, k] == pytest.approx(
            math.exp(c.ANT_A[k] + c.ANT_B[k] / (60.0 + c.ANT_C[k])), rel=1e-14
        )
    assert ps[0, 5] == pytest.approx(14.696, rel=0.01)  # H2O at 100 degC
    assert ps[0, 0] == pytest.approx(math.exp(9.2))  # O2: B = 0 (W1 p.870)


def test_wilson_matches_the_scalar_formula_for_seven_and_three_components():
    x7 = _vaporizer_x()
    g7 = t.gamma_wilson(x7[None], np.array([119.0]))[0]
    np.testing.assert_allclose(g7, _wilson_reference(list(x7), 119.0, list(range(7))), rtol=1e-13)
    # W3's gases are not ideal: the molar-volume ratios act even with a_ij = 0
    assert abs(g7[0] - 1.0) > 1e-3
    x3 = np.array([0.2, 0.3, 0.5])
    g3 = t.gamma_wilson(x3, 80.0, comps=t.LIQUIDS)
    np.testing.assert_allclose(g3, _wilson_reference(list(x3), 80.0, [4, 5, 6]), rtol=1e-13)
    # with no gas present the 7-wide Wilson reduces to W3's 3-component one (gamma_wilson_3.c)
    x7b = np.zeros(7)
    x7b[4:] = x3
    np.testing.assert_allclose(t.gamma_wilson(x7b, 80.0)[4:], g3, rtol=1e-13)


def test_pure_liquid_has_unit_activity():
    for k in range(7):
        x = np.zeros(7)
        x[k] = 1.0
        assert t.gamma_wilson(x, 50.0)[k] == pytest.approx(1.0, abs=1e-14)


def test_vaporizer_bubble_pressure_at_the_steady_state_is_appendix_3s_128_psia():
    P, y = t.bubble_pressure(_vaporizer_x()[None], S[layout.VAPORIZER_T : layout.VAPORIZER_T + 1])
    # W3's own C code at these states gives 127.99805206 (W3_MEASUREMENTS); the commented
    # block of steadystate.c reads 128.0000205, printed elsewhere (steady_state.json)
    assert P[0] == pytest.approx(steady.W3_MEASUREMENTS[0], rel=1e-13)
    assert P[0] == pytest.approx(steady.MEASUREMENTS[0], rel=5e-5)
    assert P[0] == pytest.approx(128.0, rel=0.005)  # W2 Appendix 3
    assert y.sum() == pytest.approx(1.0, abs=1e-14)


def test_enthalpies_follow_w1_eq_6_and_invert_in_closed_form():
    rng = np.random.default_rng(0)
    x = rng.dirichlet(np.ones(7), size=5)
    x[0] = [0, 0, 0, 0, 0, 1.0, 0]  # pure water: negative vapour cp slope b
    T = np.array([25.0, 80.0, 150.0, 0.0, 200.0])
    H = t.vapour_enthalpy(x, T)
    h = t.liquid_enthalpy(x, T)
    ref = [
        sum(
            x[n, k] * (c.HVAP[k] + c.MW[k] * (c.CPV_A[k] * T[n] + 0.5 * c.CPV_B[k] * T[n] ** 2))
            for k in range(7)
        )
        for n in range(5)
    ]
    np.testing.assert_allclose(H, ref, rtol=1e-13)
    np.testing.assert_allclose(t.vapour_temperature_from_enthalpy(x, H), T, atol=1e-9)
    np.testing.assert_allclose(t.liquid_temperature_from_enthalpy(x, h), T, atol=1e-9)
    # the molar cp is dH/dT
    dT = 1e-4
    cpv = (t.vapour_enthalpy(x, T + dT) - t.vapour_enthalpy(x, T - dT)) / (2 * dT)
    np.testing.assert_allclose(t.vapour_heat_capacity(x, T), cpv, rtol=1e-7)
    cpl = (t.liquid_enthalpy(x, T + dT) - t.liquid_enthalpy(x, T - dT)) / (2 * dT)
    np.testing.assert_allclose(t.liquid_heat_capacity(x, T), cpl, rtol=1e-7)


def test_liquid_molar_density_is_w3s_999_over_sum_x_mw_over_sg():
    x = np.zeros(7)
    x[5] = 1.0
    assert t.liquid_molar_density(x) == pytest.approx(999.0 / 18.008)
    x3 = np.array([0.5, 0.0, 0.5])
    assert t.liquid_molar_density(x3, comps=t.LIQUIDS) == pytest.approx(
        999.0 / (0.5 * 86.088 / 0.85 + 0.5 * 60.052 / 0.98)
    )


def test_bubble_point_of_the_fifth_tray_is_appendix_3s_110_degc():
    """Tray 4 (0-based from the bottom) at P = 29.4 - 0.6*4 psia (W3 VAModel.c), cold start."""
    k = 4
    xv, xh = S[layout.COLUMN.start + k], S[layout.COLUMN.start + 20 + k]
    x = np.array([[xv, 1 - xv - xh, xh]])
    bp = t.bubble_point_temperature(x, np.array([29.4 - 0.6 * k]), np.array([90.0]))
    assert bp.T[0] == pytest.approx(110.0, rel=0.005)  # W2 App. 3
    # W3's C code at these states: 110.01788 (steadystate.c's comment block: 110.00000015)
    assert bp.T[0] == pytest.approx(steady.W3_MEASUREMENTS[21], abs=1e-8)
    assert abs(bp.residual[0]) < 1e-7  # 6 Newton steps from 20 degC off
    # warm-started (as the column will be), 4 steps converge to W3's 1e-10 criterion
    warm = t.bubble_point_temperature(x, np.array([27.0]), bp.T + 0.5, iterations=4)
    assert abs(warm.residual[0]) < 1e-10
    assert warm.T[0] == pytest.approx(bp.T[0], abs=1e-5)
    # W3's slope (Antoine part only) reaches the same root, more slowly
    w3 = t.bubble_point_temperature(x, np.array([27.0]), bp.T + 0.5, iterations=30, w3_slope=True)
    assert w3.T[0] == pytest.approx(warm.T[0], abs=1e-8)


def test_wilson_temperature_derivative_is_analytic():
    x = np.array([0.1, 0.3, 0.6])
    g, dlng = t.gamma_wilson_dT(x, 90.0, comps=t.LIQUIDS)
    h = 1e-4
    num = (
        np.log(t.gamma_wilson(x, 90.0 + h, comps=t.LIQUIDS))
        - np.log(t.gamma_wilson(x, 90.0 - h, comps=t.LIQUIDS))
    ) / (2 * h)
    np.testing.assert_allclose(dlng, num, rtol=1e-6)
    np.testing.assert_allclose(g, t.gamma_wilson(x, 90.0, comps=t.LIQUIDS))


def test_flash_conserves_components_converges_and_clamps():
    xs = np.zeros(7)
    xs[[0, 1, 2, 4, 5, 6]] = S[78:84]
    xs[3] = 1 - xs.sum()
    ys = np.zeros(7)
    ys[[0, 1, 2, 4, 5, 6]] = S[86:92]
    ys[3] = 1 - ys.sum()
    z = np.stack([0.2 * xs + 0.8 * ys, xs * 0.999 + 0.001 * ys, ys])
    T = np.array([41.0, 41.0, 300.0])
    P = np.array([84.25, 84.25, 84.25])
    # gamma first evaluated at a liquid guess (the separator passes its liquid state)
    fl = t.flash(z, T, P, beta0=np.full(3, 0.5), outer=3, inner=6, x0=np.stack([xs, xs, xs]))
    np.testing.assert_allclose(
        (1 - fl.beta)[:, None] * fl.x + fl.beta[:, None] * fl.y, z, rtol=0, atol=1e-15
    )
    assert abs(fl.residual[0]) < 1e-8
    assert 0.7 < fl.beta[0] < 0.9
    assert fl.beta[2] == 1.0  # superheated gas
    # the converged K are those of the liquid it returns
    K = t.k_values(fl.x[0], T[0], P[0])
    np.testing.assert_allclose(fl.y[0], K * fl.x[0], rtol=1e-5)
    # a feed well below its bubble point stays liquid
    sub = t.flash(np.array([0, 0, 0, 0, 0.1, 0.2, 0.7]), 30.0, 100.0, 0.5)
    assert sub.beta == 0.0


def test_batched_rows_equal_single_rows_bit_for_bit():
    rng = np.random.default_rng(1)
    x = rng.dirichlet(np.ones(3), size=4)
    P = np.array([20.0, 25.0, 30.0, 18.0])
    T0 = np.full(4, 100.0)
    batch = t.bubble_point_temperature(x, P, T0)
    for n in range(4):
        one = t.bubble_point_temperature(x[n : n + 1], P[n : n + 1], T0[n : n + 1])
        assert one.T[0] == batch.T[n]


def test_every_function_is_batch_size_invariant_bit_for_bit():
    """A row's result does not depend on the batch it is in (no BLAS kernels whose summation
    order changes with the batch size)."""
    rng = np.random.default_rng(5)
    x = rng.dirichlet(np.ones(7), 17)
    T = rng.uniform(20, 150, 17)
    P = rng.uniform(20, 130, 17)
    fns = {
        "gamma": lambda k: t.gamma_wilson(x[:k], T[:k]),
        "dlng": lambda k: t.gamma_wilson_dT(x[:k], T[:k])[1],
        "gamma3": lambda k: t.gamma_wilson(x[:k, 4:], T[:k], comps=t.LIQUIDS),
        "H": lambda k: t.vapour_enthalpy(x[:k], T[:k]),
        "h": lambda k: t.liquid_enthalpy(x[:k], T[:k]),
        "cp": lambda k: t.liquid_heat_capacity(x[:k], T[:k]),
        "rho": lambda k: t.liquid_molar_density(x[:k]),
        "T(H)": lambda k: t.vapour_temperature_from_enthalpy(x[:k], 5000 + T[:k]),
        "flash": lambda k: t.flash(x[:k], T[:k], P[:k], np.full(k, 0.5)).x,
    }
    for name, f in fns.items():
        full = f(17)
        for k in (1, 2, 3, 8):
            assert np.array_equal(f(k), full[:k]), (name, k)


def test_wilson_block_form_equals_the_full_seven_by_seven_formula():
    rng = np.random.default_rng(6)
    x = rng.dirichlet(np.ones(7), 5)
    T = rng.uniform(20, 150, 5)
    for n in range(5):
        ref = _wilson_reference(list(x[n]), T[n], list(range(7)))
        np.testing.assert_allclose(t.gamma_wilson(x[n], T[n]), ref, rtol=1e-13)
    _, dlng = t.gamma_wilson_dT(x, T)
    h = 1e-4
    num = (np.log(t.gamma_wilson(x, T + h)) - np.log(t.gamma_wilson(x, T - h))) / (2 * h)
    np.testing.assert_allclose(dlng, num, rtol=1e-6, atol=1e-12)
