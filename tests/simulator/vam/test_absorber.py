"""The absorber at W3's steady state (W2 §g p.8, Eqs. 12-13; W3 ``ccode/Absorber.c``)."""

from __future__ import annotations

import functools
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.absorber import (
    CIRCULATION_STAGE,
    COOLER_T_MIN,
    N_STAGES,
    TAU_COOLER,
    AbsorberResult,
    _component_vapour_enthalpy,
    _vapour_temperature,
    absorber,
    unpack_states,
)
from opsynth.simulator.vam.streams import Stream

MV = layout.MV_INDEX
MEAS = steady.MEASUREMENTS
LEVEL = layout.ABSORBER_BASE_LEVEL - layout.ABSORBER.start
"""Index of the base level within the absorber's 72 states."""


def _full(six: np.ndarray) -> np.ndarray:
    """Six W3 state fractions (O2, CO2, C2H4, VAc, H2O, HAc) -> 7 with C2H6 by difference."""
    return np.concatenate([six[..., :3], 1.0 - six.sum(-1, keepdims=True), six[..., 3:]], -1)


def _inlets(s: np.ndarray, u: np.ndarray) -> tuple[Stream, np.ndarray, Stream]:
    """The steady absorber inlets as W3 ``VAModel.c`` forms them from the states and MVs.

    Gas: separator vapour (MV 10, W3 states 86-93) mixed (``mixer.c``, vapour enthalpies) with
    the light gases of the separator liquid (MV 8) and the absorber liquid (MV 12), which the
    gas removal (``Gas_Remove.c``) sends back; W3 ``Compressor.c`` then gives the pressure
    P + 15000 rho/144 (rho in lb/ft3 at the separator T_V); the gas enters at the compressor
    cooler lag (state 240). Scrub: MV 15 of HAc-tank liquid (states 235-238).
    """
    x_sep, TL_sep = _full(s[:, 78:84]), s[:, layout.SEPARATOR_TL]
    y_sep, P_sep, TV_sep = _full(s[:, 86:92]), s[:, layout.SEPARATOR_P], s[:, layout.SEPARATOR_TV]
    *_, x_base, _, T_base = unpack_states(s[:, layout.ABSORBER])
    F1, F2 = u[:, MV["F_separator_liquid"]], u[:, MV["F_absorber_liquid"]]
    F = F1 + F2
    x_mix = (F1[:, None] * x_sep + F2[:, None] * x_base) / F[:, None]
    F_light = F * x_mix[:, :4].sum(-1)
    y_light = np.zeros_like(x_mix)
    y_light[:, :4] = F[:, None] * x_mix[:, :4] / F_light[:, None]
    h = F1 * thermo.liquid_enthalpy(x_sep, TL_sep) + F2 * thermo.liquid_enthalpy(x_base, T_base)
    T_light = thermo.liquid_temperature_from_enthalpy(x_mix, h / F)
    Fv = u[:, MV["F_separator_vapour"]]
    F_gas = Fv + F_light
    y_gas = (Fv[:, None] * y_sep + F_light[:, None] * y_light) / F_gas[:, None]
    del T_light  # the compressor outlet T is not used: the gas enters at the cooler lag state
    rho_lb_ft3 = (
        (P_sep / 14.696 * 101.325 * thermo.molar_mass(y_gas) / 8.314 / (273.16 + TV_sep))
        * 2.20462
        / 3.2808**3
    )
    P = P_sep + cst.equipment("compressor", "compressor coefficient") * rho_lb_ft3 / 144.0
    gas = Stream(F_gas, y_gas, s[:, layout.T_COMPRESSOR_COOLER_OUT])
    x_tank = np.zeros((s.shape[0], 7))
    x_tank[:, cst.VAC] = s[:, 235]
    x_tank[:, cst.HAC] = s[:, 236]
    x_tank[:, cst.H2O] = 1.0 - s[:, 235] - s[:, 236]
    scrub = Stream(u[:, MV["F_scrub"]], x_tank, s[:, layout.HAC_TANK_T])
    return gas, P, scrub


def _run(s: np.ndarray, u: np.ndarray, abs_states: np.ndarray | None = None) -> AbsorberResult:
    gas, P, scrub = _inlets(s, u)
    return absorber(
        s[:, layout.ABSORBER] if abs_states is None else abs_states,
        s[:, [layout.T_CIRCULATION, layout.T_SCRUB]],
        gas,
        P,
        scrub,
        u[:, MV["F_absorber_liquid"]],
        u[:, MV["F_circulation"]],
        u[:, MV["Q_circulation_cooler"]],
        u[:, MV["Q_scrub_cooler"]],
    )


@functools.cache
def _own_steady_state() -> tuple[np.ndarray, AbsorberResult]:
    """The absorber's own steady state at W3's steady inlets: all 72 derivatives except the
    integrating base level solved to zero from W3's states (the level is held at W3's)."""
    s, u = steady.states(1), steady.mvs(1)
    z0 = s[0, layout.ABSORBER].copy()
    free = np.array([i for i in range(72) if i != LEVEL])

    def f(z: np.ndarray) -> np.ndarray:
        st = z0.copy()
        st[free] = z
        return _run(s, u, st[None]).dstates[0, free]

    sol = root(f, z0[free], method="hybr", options={"xtol": 1e-12})
    assert sol.success, sol.message
    z = z0.copy()
    z[free] = sol.x
    return z, _run(s, u, z[None])


def test_inlet_pressure_is_the_absorber_pressure() -> None:
    """W3's compressor at the steady separator gives App. 3's absorber pressure (128 psia)."""
    _, P, _ = _inlets(steady.states(1), steady.mvs(1))
    assert P[0] == pytest.approx(128.0, rel=1e-4)


def test_derivatives_at_w3_steady_state() -> None:
    """At W3's steady state every derivative is small against its state's scale per minute.

    Observed maxima: |dT_L| 5.0e-3 degC/min (stage 1), |dM| 3.3e-3 kmol/min (stages 0-1),
    |dx| 1.6e-4 /min (C2H4, stages 0-1), base level 1e-5 /min, cooler lags 4.6e-4 degC/min.
    Tolerances 1e-3 x scale per minute: T 40 degC, M 13.6 kmol, level 1, lag T 25 degC, mole
    fractions 1 (and, tighter for the small ones, 1e-2 x max(x, 0.03) per minute). Relative
    1e-3 per minute is out of reach for the light gases: their transfer has a 0.4-0.8 s time
    constant (research note §5), so their derivative magnifies the 1e-4 relative offset of W3's
    printed state from its quasi-steady value into 6e-3 relative per minute (C2H4, stage 1);
    the next test shows that offset is W3's, not ours.
    """
    r = _run(steady.states(1), steady.mvs(1))
    d = r.dstates[0]
    st = steady.STATES[layout.ABSORBER]
    n8 = N_STAGES
    x_idx = np.r_[0 : 6 * n8, 64:70]
    assert np.all(np.abs(d[x_idx]) < 1e-3)
    assert np.all(np.abs(d[x_idx]) < 1e-2 * np.maximum(st[x_idx], 0.03))
    assert np.all(np.abs(d[6 * n8 : 7 * n8]) < 1e-3 * 13.6)
    assert np.all(np.abs(d[7 * n8 : 8 * n8]) < 1e-3 * 40.0)
    assert abs(d[70]) < 1e-3
    assert abs(d[71]) < 1e-3 * 40.0
    assert np.all(np.abs(r.dlags) < 1e-3 * 25.0)


def test_own_steady_state_is_w3s() -> None:
    """Solving the absorber alone to its steady state at W3's inlets moves no state by more
    than 1e-3 relative (observed 6.3e-4, x_H2O on stage 3), and the base level, left free,
    then integrates at < 1e-6 /min (observed 2.7e-7): the total balance closes at W3's MVs.
    The gas leaving is 15.7895 kmol/min (0.0068 above the value at W3's printed states)."""
    z, r = _own_steady_state()
    st = steady.STATES[layout.ABSORBER]
    assert np.max(np.abs(z - st) / np.abs(st)) < 1e-3
    assert abs(r.dstates[0, LEVEL]) < 1e-6


def test_outputs_match_appendix_3() -> None:
    """Measurements 13-15 (base level, circulation and scrub cooler exits) within 0.5 %, and
    the cooler targets they lag towards too. Downstream, W3 ``CO2_Remove.c`` with our gas
    outlet at the absorber's own steady state gives W3's gas recycle flow (measurement 16) to
    2e-6 relative and its composition (measurements 30-36) to 2e-6 for the gases, 2e-8 for CO2
    and 2.3e-3 at most for VAc/H2O/HAc (at W3's printed states: flow 4e-4, CO2 3e-4):
    W3's measurement block was taken where the absorber had settled, and our absorber
    reproduces it (tolerances: flow 2e-5, CO2 1e-6, other gases 1e-5, VAc/H2O/HAc 0.5 %)."""
    s, u = steady.states(1), steady.mvs(1)
    r = _run(s, u)
    assert r.level[0] == pytest.approx(MEAS[12], rel=5e-3)
    assert r.T_circulation[0] == pytest.approx(MEAS[13], rel=5e-3)
    assert r.T_scrub[0] == pytest.approx(MEAS[14], rel=5e-3)
    targets = np.array([r.T_circulation[0], r.T_scrub[0]]) + 2.0 * r.dlags[0]
    np.testing.assert_allclose(targets, MEAS[13:15], rtol=5e-3)
    _, r = _own_steady_state()
    g = r.gas_out
    F_co2 = u[0, MV["F_CO2_removal"]]
    e0, e_f, f_ref, e_x, x_ref = cst.equipment_list("CO2 removal", "efficiency correlation")
    eff = min(1.0, e0 - e_f * (F_co2 - f_ref) - e_x * (g.x[0, 1] - x_ref))
    assert eff == 1.0  # capped at W3's steady state (the correlation gives 1.006)
    removed = F_co2 * g.x[0, 1] * eff
    e_co2 = np.eye(7)[cst.CO2]
    y_purge = (F_co2 * g.x[0] - removed * e_co2) / (F_co2 - removed)
    v = g.F[0] * g.x[0] - removed * e_co2 - u[0, MV["F_purge"]] * y_purge
    v += u[0, MV["F_C2H4"]] * cst.FRESH_C2H4_X
    assert v.sum() == pytest.approx(MEAS[15], rel=2e-5)
    y = v / v.sum()
    assert y[cst.CO2] == pytest.approx(MEAS[30], rel=1e-6)
    # The light gases to 1e-5; VAc, H2O and HAc (the scrubbing) within the contract's 0.5 %
    # (observed 1.4e-4, -2.3e-3, 5.9e-5: the upstream inputs are W3's printed, not settled).
    np.testing.assert_allclose(y[:4], MEAS[29:33], rtol=1e-5)
    np.testing.assert_allclose(y[4:], MEAS[33:36], rtol=5e-3)


def test_component_balance_closes_off_steady() -> None:
    """Away from the steady state (random perturbation), the component inventory of stages and
    base changes exactly as in minus out: gas in - gas out + scrub - liquid exit (W3's base
    holdup c l V with dc/dt neglected, as W3 does)."""
    rng = np.random.default_rng(7)
    n = 4
    s, u = steady.states(n), steady.mvs(n)
    s[:, layout.ABSORBER] *= 1.0 + 0.02 * rng.standard_normal((n, 72))
    u[:, MV["F_circulation"]] *= 1.0 + 0.1 * rng.standard_normal(n)
    gas, _, scrub = _inlets(s, u)
    r = _run(s, u)
    x, M, _, x_b, lev, _ = unpack_states(s[:, layout.ABSORBER])
    dx = _full(np.stack([r.dstates[:, k * 8 : (k + 1) * 8] for k in range(6)], axis=-1))
    dx[..., 3] = -np.delete(dx, 3, axis=-1).sum(-1)
    dM = r.dstates[:, 48:56]
    c_b = thermo.liquid_molar_density(x_b)
    V = 8.5
    dMb = c_b * V * r.dstates[:, LEVEL]
    dxb = np.concatenate([r.dstates[:, 64:67], np.zeros((n, 1)), r.dstates[:, 67:70]], -1)
    dxb[:, 3] = -dxb.sum(-1)
    inventory = (dM[..., None] * x + M[..., None] * dx).sum(1) + dMb[:, None] * x_b
    inventory += (c_b * lev * V)[:, None] * dxb
    flows = (
        gas.F[:, None] * gas.x
        - r.gas_out.F[:, None] * r.gas_out.x
        + scrub.F[:, None] * scrub.x
        - r.liquid_out.F[:, None] * r.liquid_out.x
    )
    np.testing.assert_allclose(inventory, flows, atol=1e-10)
    # The vapour loses exactly what the liquid gains.
    np.testing.assert_allclose(
        gas.F[:, None] * gas.x - r.gas_out.F[:, None] * r.gas_out.x,
        r.transfer.sum(axis=1),
        atol=1e-12,
    )


def test_transfer_is_capped_at_half_the_inlet() -> None:
    """W2 Eq. 12 / W3: a component absent from the liquid (y_INT = 0) is driven at
    N_MT y = 27.2 y, which exceeds half its inlet flow (0.5 x 16.2 y): the cap binds."""
    s, u = steady.states(1), steady.mvs(1)
    st = s[:, layout.ABSORBER].copy()
    st[:, 5 * 8] = 0.0  # x_HAc on stage 0 (C2H6 takes the difference)
    gas, _, _ = _inlets(s, u)
    r = _run(s, u, st)
    assert r.transfer[0, 0, cst.HAC] == pytest.approx(0.5 * gas.F[0] * gas.x[0, cst.HAC], rel=1e-12)


def test_circulation_enters_stage_nf_minus_1() -> None:
    """More circulation raises the holdup derivative of stage NF - 1 = 1 only (W3 NF = 2),
    by exactly the added flow; the base loses it."""
    s, u = steady.states(1), steady.mvs(1)
    r0 = _run(s, u)
    u2 = u.copy()
    u2[:, MV["F_circulation"]] += 0.5
    r1 = _run(s, u2)
    dM = r1.dstates[0, 48:56] - r0.dstates[0, 48:56]
    expect = np.zeros(8)
    expect[CIRCULATION_STAGE] = 0.5
    np.testing.assert_allclose(dM, expect, atol=1e-9)
    assert r1.dstates[0, LEVEL] < r0.dstates[0, LEVEL]


def test_batched_deterministic_and_fast() -> None:
    """Rows of a batch are independent (each equals the n=1 call), two calls agree bit for bit,
    and n = 64 costs well under a millisecond per plant."""
    rng = np.random.default_rng(3)
    n = 64
    s, u = steady.states(n), steady.mvs(n)
    s[:, layout.ABSORBER] *= 1.0 + 0.01 * rng.standard_normal((n, 72))
    a = _run(s, u)
    b = _run(s, u)
    assert np.array_equal(a.dstates, b.dstates) and np.array_equal(a.dlags, b.dlags)
    for i in (0, 17, 63):
        one = _run(s[i : i + 1], u[i : i + 1])
        np.testing.assert_allclose(one.dstates[0], a.dstates[i], rtol=1e-12, atol=1e-15)
    gas, P, scrub = _inlets(s, u)
    lags = s[:, [layout.T_CIRCULATION, layout.T_SCRUB]]
    args = (
        s[:, layout.ABSORBER],
        lags,
        gas,
        P,
        scrub,
        u[:, MV["F_absorber_liquid"]],
        u[:, MV["F_circulation"]],
        u[:, MV["Q_circulation_cooler"]],
        u[:, MV["Q_scrub_cooler"]],
    )
    t0 = time.perf_counter()
    for _ in range(20):
        absorber(*args)
    per_call = (time.perf_counter() - t0) / 20
    assert per_call < 64 * 1e-3
    assert np.all(np.isfinite(a.dstates))


def test_private_fast_paths_equal_thermo() -> None:
    """The two private helpers of the stage loop agree with thermo's functions."""
    rng = np.random.default_rng(11)
    y = rng.random((5, 7))
    y /= y.sum(-1, keepdims=True)
    T = rng.uniform(20.0, 160.0, 5)
    H_pure = _component_vapour_enthalpy(T)
    for i in range(7):
        e = np.zeros(7)
        e[i] = 1.0
        np.testing.assert_allclose(H_pure[:, i], thermo.vapour_enthalpy(e, T), rtol=1e-13)
    H = thermo.vapour_enthalpy(y, T)
    np.testing.assert_allclose(_vapour_temperature(y, H), T, rtol=1e-11)
    np.testing.assert_allclose(
        _vapour_temperature(y, H), thermo.vapour_temperature_from_enthalpy(y, H), rtol=1e-12
    )


def test_more_scrub_absorbs_more_vac() -> None:
    """Integrated alone (BDF) for 30 min from W3's steady state at its inlets, a 20 % larger
    scrub flow lets less VAc escape overhead (0.00167 -> 0.00148) while more HAc is stripped
    into the gas and the base level (liquid exit fixed) rises; the scrub cooler, at a fixed
    duty, runs warmer."""

    def integrate(scale: float) -> tuple[AbsorberResult, np.ndarray]:
        s, u = steady.states(1), steady.mvs(1)
        u[:, MV["F_scrub"]] *= scale
        gas, P, scrub = _inlets(s, u)
        args = (
            gas,
            P,
            scrub,
            u[:, MV["F_absorber_liquid"]],
            u[:, MV["F_circulation"]],
            u[:, MV["Q_circulation_cooler"]],
            u[:, MV["Q_scrub_cooler"]],
        )

        def f(_t: float, z: np.ndarray) -> np.ndarray:
            r = absorber(z[None, :72], z[None, 72:], *args)
            return np.concatenate([r.dstates[0], r.dlags[0]])

        z0 = np.concatenate([s[0, layout.ABSORBER], s[0, [layout.T_CIRCULATION, layout.T_SCRUB]]])
        sol = solve_ivp(f, (0.0, 30.0), z0, method="BDF", rtol=1e-6, atol=1e-9)
        assert sol.status == 0
        z = sol.y[:, -1]
        return absorber(z[None, :72], z[None, 72:], *args), z

    base = _run(steady.states(1), steady.mvs(1))  # steady: see the tests above
    more, z_more = integrate(1.2)
    assert more.gas_out.x[0, cst.VAC] < base.gas_out.x[0, cst.VAC] - 1e-4
    assert more.gas_out.x[0, cst.HAC] > base.gas_out.x[0, cst.HAC]
    assert z_more[LEVEL] > base.level[0] + 0.01
    assert more.T_scrub[0] > base.T_scrub[0] + 5.0


def test_random_in_range_inputs_stay_finite() -> None:
    """MVs 12-16 anywhere in their App. 1 ranges (including closed circulation and scrub
    valves), holdups 0.5-1.5 x, temperatures -20..+40 degC off W3's: every output is finite,
    the gas still leaves (each stage keeps at least half of each component: the transfer cap),
    and the cooler targets lie
    between COOLER_T_MIN [ours] and the cooler inlet temperature."""
    rng = np.random.default_rng(5)
    n = 64
    s, u = steady.states(n), steady.mvs(n)
    for name, hi in (
        ("F_absorber_liquid", 4.536),
        ("F_circulation", 50.0),
        ("Q_circulation_cooler", 30000.0),
        ("F_scrub", 7.56),
        ("Q_scrub_cooler", 5000.0),
    ):
        u[:, MV[name]] = rng.uniform(0.0, hi, n)
    u[:4, MV["F_circulation"]] = 0.0
    u[4:8, MV["F_scrub"]] = 0.0
    ab = s[:, layout.ABSORBER]
    ab[:, 48:56] *= rng.uniform(0.5, 1.5, (n, 8))
    ab[:, 56:64] += rng.uniform(-20.0, 40.0, (n, 8))
    ab[:, 70] = rng.uniform(0.05, 1.0, n)
    ab[:, 71] += rng.uniform(-20.0, 40.0, n)
    s[:, [layout.T_CIRCULATION, layout.T_SCRUB]] += rng.uniform(-20.0, 40.0, (n, 2))
    gas, _, scrub = _inlets(s, u)
    with np.errstate(all="raise"):
        r = _run(s, u)
    for a in (r.dstates, r.dlags, r.gas_out.F, r.gas_out.x, r.gas_out.T, r.TV, r.transfer):
        assert np.all(np.isfinite(a))
    assert np.all(r.gas_out.F > 0.5**N_STAGES * gas.F)
    assert np.all(r.gas_out.x >= 0.0)
    target = s[:, [layout.T_CIRCULATION, layout.T_SCRUB]] + TAU_COOLER * r.dlags
    T_in = np.stack([s[:, layout.ABSORBER_BASE_T], scrub.T], axis=1)
    assert np.all(target >= COOLER_T_MIN - 1e-9)
    assert np.all(target <= T_in + 1e-9)
