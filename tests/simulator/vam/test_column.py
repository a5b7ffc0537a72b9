"""Column, reboiler, condenser and decanter against W3's steady state and W3's own equations."""

from __future__ import annotations

import numpy as np
import pytest

from opsynth.simulator.vam import column as col
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.streams import Stream

S = steady.STATES
MV = steady.MVS
MEAS = steady.MEASUREMENTS


def _mv(name: str, n: int = 1) -> np.ndarray:
    return np.full(n, MV[layout.MV_INDEX[name]])


def _liquid7(v: np.ndarray) -> np.ndarray:
    """W3's six stored fractions (O2, CO2, C2H4, VAc, H2O, HAc) -> 7-wide, C2H6 by difference."""
    x = np.zeros(7)
    x[[0, 1, 2, 4, 5, 6]] = v
    x[3] = 1.0 - v.sum()
    return x


def _steady_feed(n: int = 1) -> Stream:
    """The column feed at W3's steady state, as W3 ``VAModel.c`` forms it: the separator liquid
    (MV 8) and the absorber liquid (MV 12) mixed adiabatically (``mixer.c``, liquid), then the
    ideal gas removal (``Gas_Remove.c``) keeps the VAc/H2O/HAc part at the mixture T."""
    x_sep = _liquid7(S[78:84])
    x_abs = _liquid7(S[158:164])
    F1 = MV[layout.MV_INDEX["F_separator_liquid"]]
    F2 = MV[layout.MV_INDEX["F_absorber_liquid"]]
    F = F1 + F2
    x = (F1 * x_sep + F2 * x_abs) / F
    h = (F1 * thermo.liquid_enthalpy(x_sep, S[85]) + F2 * thermo.liquid_enthalpy(x_abs, S[165])) / F
    T = float(thermo.liquid_temperature_from_enthalpy(x, h))
    heavy = np.zeros(7)
    heavy[4:] = x[4:] / x[4:].sum()
    return Stream(np.full(n, F * x[4:].sum()), np.tile(heavy, (n, 1)), np.full(n, T))


def _inputs(n: int = 1) -> dict[str, object]:
    states = np.tile(S[layout.COLUMN], (n, 1))
    return {
        "states": states,
        "T_decanter": np.full(n, S[layout.T_DECANTER]),
        "feed": _steady_feed(n),
        "reflux": _mv("F_reflux", n),
        "reboiler_duty": _mv("Q_reboiler", n),
        "condenser_duty": _mv("Q_condenser", n),
        "organic_product": _mv("F_organic", n),
        "aqueous_product": _mv("F_aqueous", n),
        "bottoms": _mv("F_bottom", n),
        "T_guess": col.initial_column_temperatures(states),
    }


def _perturbed(n: int, seed: int = 0) -> dict[str, object]:
    """A batch of non-steady column states (compositions, holdups, levels moved)."""
    rng = np.random.default_rng(seed)
    inp = _inputs(n)
    s = np.array(inp["states"])
    s[:, 0:20] *= 1.0 + 0.1 * rng.standard_normal((n, 20))
    s[:, 20:40] *= 1.0 + 0.05 * rng.standard_normal((n, 20))
    s[:, 40:60] += 0.2 * rng.standard_normal((n, 20))
    s[:, [62, 65, 68]] += 0.1 * rng.standard_normal((n, 3))
    s[:, [60, 63, 66]] *= 1.0 + 0.1 * rng.standard_normal((n, 3))
    inp["states"] = s
    inp["T_guess"] = col.initial_column_temperatures(s)
    inp["reboiler_duty"] = np.asarray(inp["reboiler_duty"]) * (1 + 0.05 * rng.standard_normal(n))
    inp["reflux"] = np.asarray(inp["reflux"]) * (1 + 0.05 * rng.standard_normal(n))
    return inp


def test_w3_profile_and_pressures() -> None:
    assert col.N_STATES == layout.COLUMN.stop - layout.COLUMN.start == 69
    assert col.TRAY_PRESSURES[0] == pytest.approx(29.4)
    assert col.TRAY_PRESSURES[-1] == pytest.approx(18.0)
    assert np.allclose(np.diff(col.TRAY_PRESSURES), -0.6)
    assert col.L0[14] == pytest.approx(8.7947) and col.L0[15] == pytest.approx(4.9741)
    assert col.TAU_DECANTER == 2.0 and col.TAU_HYD == 0.1 and col.M0 == 2.3
    assert list(col.K_DECANTER) == [395.0, 0.05, 1.0]


def test_derivatives_vanish_at_w3_steady_state() -> None:
    """|d/dt| < 1e-3 x scale per minute: scale 1 for mole fractions and levels, 2.3 kmol (M0)
    for tray holdups, the App. 3 decanter T (45.845 degC) for the decanter lag. W3's steady
    state is not exactly steady: the largest residual derivatives are ~6.3e-4 /min (x_HAc on
    trays 2-3), 4.1e-4 kmol/min (M, tray 2), 8.2e-5 /min (organic level), 4.9e-3 degC/min
    (decanter T: W3 holds it at the set point 45.845, the condenser gives 45.835)."""
    r = col.column(**_inputs())
    d = r.dstates[0]
    assert np.all(np.abs(d[0:40]) < 1e-3)
    assert np.all(np.abs(d[40:60]) < 1e-3 * col.M0)
    assert np.all(np.abs(d[60:69]) < 1e-3)
    assert abs(r.dlag_decanter[0]) < 1e-3 * MEAS[19]
    assert np.abs(r.bubble_residual).max() < 1e-12


def test_steady_measurements_match_appendix3() -> None:
    r = col.column(**_inputs())
    # measurement 22 (index 21): tray 5 temperature, TC205, 110 degC
    assert r.T_control_tray[0] == pytest.approx(MEAS[21], rel=5e-3)
    assert r.T_column[0, 4] == r.T_control_tray[0]
    # measurement 20 (index 19): decanter temperature; the condenser target it lags to
    assert r.T_decanter_target[0] == pytest.approx(MEAS[19], rel=5e-3)
    # measurements 24-26: the organic phase the decanter forms equals the organic product
    assert r.x_organic_in[0] == pytest.approx(MEAS[23:26], rel=5e-3)
    assert r.organic_product.x[0, 4:] == pytest.approx(MEAS[23:26], rel=5e-3)
    # the split feeds the two phases at their outflows (MV 20 + 23 and MV 24)
    assert r.organic_in[0] == pytest.approx(MV[19] + MV[22], rel=5e-3)
    assert r.aqueous_in[0] == pytest.approx(MV[23], rel=5e-3)
    # the reboiler T is the HAc tank's bottoms inlet; base hotter than tray 1 (higher P)
    assert r.bottoms.T[0] > r.T_column[0, 0]
    assert np.all(np.diff(r.T_column[0, :20]) < 0)


def test_vapour_flows_equal_w3_tray_recursion() -> None:
    """The telescoped energy balance gives W3 Column.c's tray-by-tray recursion."""
    inp = _perturbed(2, seed=1)
    r = col.column(**inp)
    s = np.asarray(inp["states"])
    feed = inp["feed"]
    assert isinstance(feed, Stream)
    for b in range(2):
        T = r.T_column[b]
        x = np.stack([s[b, 0:20], 1 - s[b, 0:20] - s[b, 20:40], s[b, 20:40]], axis=-1)
        xb = np.array([s[b, 60], 1 - s[b, 60] - s[b, 61], s[b, 61]])
        xo = np.array([s[b, 63], 1 - s[b, 63] - s[b, 64], s[b, 64]])
        y = r.y[b]
        hl = [float(thermo.liquid_enthalpy(x[i], T[i], comps=col._LIQ)) for i in range(20)]
        hv = [float(thermo.vapour_enthalpy(y[i], T[i], comps=col._LIQ)) for i in range(20)]
        hlb = float(thermo.liquid_enthalpy(xb, T[20], comps=col._LIQ))
        hvb = float(thermo.vapour_enthalpy(y[20], T[20], comps=col._LIQ))
        hlf = float(thermo.liquid_enthalpy(feed.x[b, 4:], feed.T[b], comps=col._LIQ))
        hlo = float(thermo.liquid_enthalpy(xo, np.asarray(inp["T_decanter"])[b], comps=col._LIQ))
        L = [col.L0[i] + (s[b, 40 + i] - col.M0) / col.TAU_HYD for i in range(20)]
        LR = float(np.asarray(inp["reflux"])[b])
        QR = float(np.asarray(inp["reboiler_duty"])[b])
        LB = float(np.asarray(inp["bottoms"])[b])
        VB = (QR + L[0] * hl[0] - LB * hlb) / hvb
        V = [0.0] * 20
        V[0] = (hl[1] * L[1] + hvb * VB - hl[0] * L[0]) / hv[0]
        for k in range(1, 19):
            V[k] = (hl[k + 1] * L[k + 1] + hv[k - 1] * V[k - 1] - hl[k] * L[k]) / hv[k]
            if k == col.FEED_TRAY - 1:
                V[k] += hlf * feed.F[b] / hv[k]
        V[19] = (hlo * LR + hv[18] * V[18] - hl[19] * L[19]) / hv[19]
        assert r.V_boilup[b] == pytest.approx(VB, rel=1e-12)
        assert r.V[b] == pytest.approx(V, rel=1e-10)
        assert r.L[b] == pytest.approx(L, rel=1e-12)


def test_total_and_component_balances_close() -> None:
    """Away from steady state: accumulation = feed - bottoms - organic product - aqueous product
    for the total and for VAc and HAc (vessel holdups c V_work level, W3's convention)."""
    inp = _perturbed(3, seed=2)
    r = col.column(**inp)
    s = np.asarray(inp["states"])
    d = r.dstates
    feed = inp["feed"]
    assert isinstance(feed, Stream)
    vessels = ((60, col.V_BASE), (63, col.V_ORGANIC), (66, col.V_AQUEOUS))
    acc_tot = d[:, 40:60].sum(axis=1)
    acc = {0: (d[:, 40:60] * s[:, 0:20] + s[:, 40:60] * d[:, 0:20]).sum(axis=1)}
    acc[2] = (d[:, 40:60] * s[:, 20:40] + s[:, 40:60] * d[:, 20:40]).sum(axis=1)
    for i0, vol in vessels:
        x3 = np.stack([s[:, i0], 1 - s[:, i0] - s[:, i0 + 1], s[:, i0 + 1]], axis=-1)
        cv = thermo.liquid_molar_density(x3, comps=col._LIQ) * vol
        acc_tot = acc_tot + cv * d[:, i0 + 2]
        acc[0] = acc[0] + cv * (s[:, i0 + 2] * d[:, i0] + s[:, i0] * d[:, i0 + 2])
        acc[2] = acc[2] + cv * (s[:, i0 + 2] * d[:, i0 + 1] + s[:, i0 + 1] * d[:, i0 + 2])
    out = {
        k: r.bottoms.F * r.bottoms.x[:, 4 + k]
        + r.organic_product.F * r.organic_product.x[:, 4 + k]
        + r.aqueous_product.F * r.aqueous_product.x[:, 4 + k]
        for k in (0, 2)
    }
    out_tot = r.bottoms.F + r.organic_product.F + r.aqueous_product.F
    assert acc_tot == pytest.approx(feed.F - out_tot, abs=1e-10)
    for k in (0, 2):
        assert acc[k] == pytest.approx(feed.F * feed.x[:, 4 + k] - out[k], abs=1e-10)
    assert np.all(np.abs(r.dstates).max(axis=1) > 1e-3)  # the point is really not steady


def _rr_bisect(z: np.ndarray, K: np.ndarray) -> float:
    lo, hi = 1.0 / (1.0 - K.max()) + 1e-12, 1.0 / (1.0 - K.min()) - 1e-12
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (z * (K - 1) / (1 + mid * (K - 1))).sum() > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize(
    "K", [col.K_DECANTER, np.array([50.0, 0.1, 2.0]), np.array([8.0, 0.02, 0.5])]
)
def test_decanter_split_closed_form(K: np.ndarray) -> None:
    rng = np.random.default_rng(3)
    z = rng.dirichlet([2.0, 2.0, 0.5], size=40)
    beta, x_org, x_aq = col.decanter_split(z, K)
    two_phase = 0
    for i in range(40):
        b = _rr_bisect(z[i], K)
        if 0.0 < b < 1.0:
            two_phase += 1
            assert beta[i] == pytest.approx(b, abs=1e-9)
            assert x_org[i] == pytest.approx(K * x_aq[i], rel=1e-9)
            assert beta[i] * x_org[i] + (1 - beta[i]) * x_aq[i] == pytest.approx(z[i], abs=1e-12)
        else:
            assert beta[i] == (0.0 if b <= 0 else 1.0)
    assert two_phase > 10
    assert np.allclose(x_org.sum(axis=1), 1.0) and np.allclose(x_aq.sum(axis=1), 1.0)


def test_decanter_split_single_phase_edges() -> None:
    """Pure water and water-HAc (no VAc) stay one aqueous phase, pure VAc one organic phase,
    pure HAc (K = 1) either: the multiplied-out polynomial's spurious root at a pole is not
    taken."""
    z = np.array([[0.0, 1.0, 0.0], [0.0, 0.6, 0.4], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    beta, x_org, x_aq = col.decanter_split(z)
    assert list(beta[:3]) == [0.0, 0.0, 1.0]
    assert x_aq[0] == pytest.approx([0.0, 1.0, 0.0]) and x_aq[1] == pytest.approx(z[1])
    assert x_org[2] == pytest.approx([1.0, 0.0, 0.0])
    assert x_org[3] == pytest.approx(z[3]) and x_aq[3] == pytest.approx(z[3])
    assert np.all(np.isfinite(x_org)) and np.all(np.isfinite(x_aq))


def test_fast_bubble_point_equals_thermo() -> None:
    inp = _perturbed(2, seed=4)
    x = col._liquid_compositions(np.asarray(inp["states"]))
    T0 = np.asarray(inp["T_guess"]) + 3.0 * np.sin(np.arange(21))
    for steps, w3 in ((4, False), (2, False), (6, True)):
        ref = thermo.bubble_point_temperature(x, col.BUBBLE_PRESSURES, T0, steps, w3_slope=w3)
        xt = np.ascontiguousarray(np.moveaxis(x, -1, 0)).reshape(3, -1)
        P = np.broadcast_to(col.BUBBLE_PRESSURES, (2, 21)).reshape(-1)
        T, pp = col._bubble_point3(xt, P, T0.reshape(-1), steps, w3_slope=w3)
        assert T.reshape(2, 21) == pytest.approx(ref.T, abs=1e-9)
        assert np.moveaxis(pp.reshape(3, 2, 21), 0, -1) / col.BUBBLE_PRESSURES[:, None] == (
            pytest.approx(ref.y, abs=1e-12)
        )


def test_warm_start_converges_in_the_fixed_steps() -> None:
    """From tray temperatures 5 K off (far more than one integration step moves them), the
    default 4 Newton steps reach W3's 1e-10 tolerance."""
    inp = _inputs()
    converged = np.asarray(inp["T_guess"])
    inp["T_guess"] = converged + 5.0 * np.cos(np.arange(21))
    r = col.column(**inp)
    assert np.abs(r.bubble_residual).max() < 1e-10
    assert r.T_column == pytest.approx(converged, abs=1e-8)
    # and the W3 cold-start profile converges with initial_column_temperatures
    assert np.abs(converged - col.T_GUESS_W3).max() > 10.0


def test_batch_rows_are_independent_and_pure() -> None:
    inp = _perturbed(3, seed=5)
    copies = {k: (np.array(v) if isinstance(v, np.ndarray) else v) for k, v in inp.items()}
    r = col.column(**inp)
    for k, v in copies.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, np.asarray(inp[k])), k
    r2 = col.column(**inp)
    assert np.array_equal(r.dstates, r2.dstates) and np.array_equal(r.T_column, r2.T_column)
    for b in range(3):
        one = {
            k: (
                Stream(v.F[b : b + 1], v.x[b : b + 1], v.T[b : b + 1])
                if isinstance(v, Stream)
                else np.asarray(v)[b : b + 1]
            )
            for k, v in inp.items()
        }
        rb = col.column(**one)
        assert np.allclose(rb.dstates[0], r.dstates[b], rtol=1e-13, atol=1e-15)
        assert np.allclose(rb.dlag_decanter[0], r.dlag_decanter[b], rtol=1e-13, atol=1e-15)


def test_loss_of_column_feed_and_vanishing_top_vapour() -> None:
    """W3's loss of column feed (disturbance 2): no feed, and here also no boil-up, so the top
    vapour vanishes. The decanter must not fail (W3's LU solve is singular there): nothing
    enters it, its temperature is held, everything stays finite."""
    inp = _inputs(2)
    inp["feed"] = Stream(np.zeros(2), np.zeros((2, 7)), np.zeros(2))
    r_feedloss = col.column(**inp)
    assert np.all(np.isfinite(r_feedloss.dstates))
    assert np.all(r_feedloss.V[:, -1] > 0)  # the reboiler still boils
    # feed tray loses its liquid feed: it drains
    assert np.all(r_feedloss.dstates[:, 40 + col.FEED_TRAY - 1] < -1.0)

    inp["reboiler_duty"] = np.array([-1e6, 0.0])
    inp["reflux"] = np.array([0.0, 0.0])
    r = col.column(**inp)
    assert r.V_boilup[0] == 0.0 and r.V[0, -1] == 0.0
    for res in (r.dstates, r.dlag_decanter, r.x_organic_in, r.x_aqueous_in, r.beta):
        assert np.all(np.isfinite(res))
    assert r.organic_in[0] == 0.0 and r.aqueous_in[0] == 0.0
    assert r.dlag_decanter[0] == 0.0
    assert r.x_organic_in[0].sum() == pytest.approx(1.0)
    # without reflux the organic phase only drains (MV 23) and the aqueous (MV 24)
    assert r.dstates[0, 65] < 0 and r.dstates[0, 68] < 0


def test_condenser_target_follows_duty() -> None:
    """More condenser duty, colder condensate; a duty far above the vapour's heat gives the
    guarded floor instead of W3's NaN."""
    inp = _inputs(3)
    inp["condenser_duty"] = np.array([MV[21], 1.01 * MV[21], 1e7])
    r = col.column(**inp)
    assert r.T_decanter_target[1] < r.T_decanter_target[0]
    assert r.T_decanter_target[2] == col.T_CONDENSATE_MIN
    assert r.dlag_decanter[0] == pytest.approx(
        (r.T_decanter_target[0] - S[layout.T_DECANTER]) / col.TAU_DECANTER
    )


def test_open_loop_minutes_stay_near_w3_steady_state() -> None:
    """Five open-loop minutes at W3's MVs (explicit Euler, h = 0.02 min: the column's fastest
    mode is -43 /min, tray VAc on the lower trays, so Euler needs h < 0.046; warm starts
    carried from call to call): the column drifts only as slowly as W3's steady state is
    unsteady (tray 5 +0.011 degC/min, the organic level +8e-5 /min) and the fixed Newton steps
    stay converged."""
    inp = _inputs()
    s = np.array(inp["states"])
    s0 = s.copy()
    Td = np.array(inp["T_decanter"])
    h = 0.02
    for _ in range(250):
        r = col.column(**{**inp, "states": s, "T_decanter": Td})
        assert np.abs(r.bubble_residual).max() < 1e-10
        inp["T_guess"] = r.T_column
        s = s + h * r.dstates
        Td = Td + h * r.dlag_decanter
    assert r.T_control_tray[0] == pytest.approx(MEAS[21], abs=0.3)
    assert Td[0] == pytest.approx(MEAS[19], abs=0.05)
    assert np.abs(s - s0)[0, 40:60].max() < 0.01  # tray holdups, kmol
    assert np.abs(s - s0)[0, [62, 65, 68]].max() < 2e-3  # levels
    assert np.abs(s - s0)[0, [60, 61, 63, 64, 66, 67]].max() < 1e-3  # vessel compositions


def test_random_states_and_mvs_stay_finite() -> None:
    """Any composition on the simplex, holdups from empty to 2.6 x M0, levels 0-1, MVs 0-2x
    W3's: everything finite, flows >= 0, beta in [0, 1], the bubble points converged from
    W3's cold-start profile (initial_column_temperatures)."""
    rng = np.random.default_rng(6)
    n = 200
    inp = _inputs(n)
    s = np.array(inp["states"])
    x = rng.dirichlet([1.0, 1.0, 1.0], size=(n, 23))
    s[:, 0:20], s[:, 20:40] = x[:, :20, 0], x[:, :20, 2]
    s[:, [60, 63, 66]], s[:, [61, 64, 67]] = x[:, 20:, 0], x[:, 20:, 2]
    s[:, 40:60] = rng.uniform(0.0, 6.0, (n, 20))
    s[:, [62, 65, 68]] = rng.uniform(0.0, 1.0, (n, 3))
    inp["states"] = s
    inp["T_guess"] = col.initial_column_temperatures(s)
    for k in ("reflux", "reboiler_duty", "condenser_duty", "organic_product", "aqueous_product"):
        inp[k] = np.asarray(inp[k]) * rng.uniform(0.0, 2.0, n)
    inp["bottoms"] = np.asarray(inp["bottoms"]) * rng.uniform(0.0, 2.0, n)
    feed = inp["feed"]
    assert isinstance(feed, Stream)
    inp["feed"] = Stream(feed.F * rng.uniform(0.0, 2.0, n), feed.x, feed.T)
    inp["T_decanter"] = rng.uniform(20.0, 80.0, n)
    r = col.column(**inp)
    assert np.all(np.isfinite(r.dstates)) and np.all(np.isfinite(r.dlag_decanter))
    assert np.abs(r.bubble_residual).max() < 1e-10
    assert np.all(r.L >= 0) and np.all(r.V >= 0) and np.all(r.V_boilup >= 0)
    assert np.all((r.beta >= 0) & (r.beta <= 1))
    assert np.all((r.organic_in >= 0) & (r.aqueous_in >= 0))


def test_empty_vessels_stop_their_pumps_and_the_reboiler() -> None:
    """Below LEVEL_DRY (1 %) the MV flows out of a vessel fall linearly to 0, and a dry sump
    stops boiling, so no level is driven negative (W3 draws the MV flows from empty drums). At
    1 % and above the MVs pass unchanged."""
    inp = _inputs(3)
    s = np.array(inp["states"])
    s[:, 62] = [0.5, 0.005, 0.0]  # base level
    s[:, 65] = [0.01, 0.005, 0.0]  # organic level
    s[:, 68] = [0.5, 0.005, 0.0]  # aqueous level
    inp["states"] = s
    r = col.column(**inp)
    for stream, mv in (
        (r.reflux, "F_reflux"),
        (r.organic_product, "F_organic"),
        (r.aqueous_product, "F_aqueous"),
        (r.bottoms, "F_bottom"),
    ):
        np.testing.assert_allclose(stream.F, _mv(mv)[0] * np.array([1.0, 0.5, 0.0]), atol=1e-15)
    assert r.V_boilup[2] == 0.0 and r.V_boilup[1] < 0.6 * r.V_boilup[0]
    assert r.dstates[2, 62] > 0 and r.dstates[2, 65] >= 0 and r.dstates[2, 68] >= 0
    assert np.all(np.isfinite(r.dstates))
