"""The 10-section reactor at W3's steady state (W2 Eqs. 6-8, W3 ``ccode/Reactor.c``)."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout, steady, thermo
from opsynth.simulator.vam.reactor import (
    EPS,
    N_SECTIONS,
    SPECIES,
    ReactorResult,
    catalyst_activity,
    reaction_rates,
    reactor,
)
from opsynth.simulator.vam.streams import Stream


def _w3_profile() -> list[float]:
    text = (resources.files("opsynth.simulator") / "data/vam_plant/reference.json").read_text(
        encoding="utf-8"
    )
    for entry in json.loads(text)["other_steady_values"]:
        if entry["description"].startswith("Reactor tube temperature at the end of sections"):
            return list(entry["value"])
    raise LookupError("reactor profile not in reference.json")


W3_PROFILE = _w3_profile()


def _inlet(n: int = 1, composition: str = "measured") -> tuple[Stream, np.ndarray]:
    """The steady reactor feed as W3 ``VAModel.c`` forms it: vaporizer vapour (bubble point of
    the vaporizer states) at the heater-lag temperature, mixed with the fresh O2 at 30 degC;
    pressure = vaporizer bubble pressure. ``composition="measured"`` takes y from W3's own
    measurement block (measurements 37-43, y_RCTIN), see test_inlet_composition."""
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
    if composition == "measured":
        y = np.tile(steady.MEASUREMENTS[36:43], (n, 1))
    return Stream(F, y, T), P


def _shell(n: int = 1) -> np.ndarray:
    return steady.mvs(n)[:, layout.MV_INDEX["T_shell_reactor"]]


def _flux_residual(
    states: np.ndarray, feed: Stream, P: np.ndarray, Ts: np.ndarray
) -> tuple[np.ndarray, ReactorResult]:
    """Concentration derivatives as a fraction of each section's convective throughput,
    eps dC/dt dz / (C v): the relative steady-state mismatch of the section's balance."""
    r = reactor(states, feed, P, Ts)
    n = states.shape[0]
    C = states[:, :60].reshape(n, 6, N_SECTIONS)
    dC = r.dstates[:, :60].reshape(n, 6, N_SECTIONS)
    v = 114.0  # m/min, order of the gas velocity (research note §5); only scales the bound
    return EPS * dC / (C * v), r


def test_inlet_composition_vaporizer_states_vs_w3_measurements() -> None:
    """W3's printed vaporizer states give a reactor-feed H2O 0.25 % below W3's own printed
    measurement (0.0085367 vs 0.0085577): the two W3 blocks are not from exactly one point.
    The reactor states are consistent with the measured composition (next test)."""
    feed, P = _inlet(composition="computed")
    y_meas = steady.MEASUREMENTS[36:43]
    assert np.allclose(feed.x[0], y_meas, rtol=3e-3, atol=1e-6)
    assert feed.x[0, cst.H2O] / y_meas[cst.H2O] - 1 == pytest.approx(-2.5e-3, abs=5e-4)
    assert feed.F[0] == pytest.approx(19.2517, rel=1e-4)
    assert P[0] == pytest.approx(128.0, rel=5e-4)  # App. 3 measurement 1


def test_steady_state_derivatives_and_outputs() -> None:
    """At W3's steady state every section balance closes.

    Tolerance: a section's gas residence time is ~0.007 min (research note §5), so the natural
    scale of dC/dt is C v/(eps dz); we require |eps dC/dt dz/(C v)| < 5e-5 (observed <= 1.6e-5,
    from W3 printing the inlet composition to 7-8 digits) and |dT/dt| < 1e-3 degC/min
    (observed 3.0e-4, the largest in section 10; W2 prints UA = 269.84 where W3 has 269.8391)."""
    feed, P = _inlet()
    s = steady.states(1)[:, layout.REACTOR]
    rel, r = _flux_residual(s, feed, P, _shell())
    assert np.abs(rel).max() < 5e-5
    assert np.abs(r.dstates[:, 60:]).max() < 1e-3
    M = steady.MEASUREMENTS
    assert r.outlet.T[0] == pytest.approx(M[4], rel=5e-3)  # 159.17 degC
    assert r.outlet.F[0] == pytest.approx(M[5], rel=5e-3)  # 18.857 kmol/min
    assert r.outlet.x[0].sum() == pytest.approx(1.0, abs=1e-12)
    # W3: 128 psia in, 37.9 psi across the tubes; the separator (84.25 psia, W2 §e p.7) is a
    # separate state: the 5.9 psi between the reactor exit and the separator is not modelled
    assert r.outlet_pressure[0] == pytest.approx(90.1, abs=0.5)
    assert r.peak_temperature[0] == pytest.approx(161.473, abs=1e-3)


def test_steady_profile_solved_from_a_flat_start_matches_w3() -> None:
    """Solve f(states) = 0 from a flat start (inlet gas, 150 degC everywhere): the profile we
    converge to is W3's (reference.json, other_steady_values) within 0.02 degC."""
    feed, P = _inlet()
    Ts = _shell()
    x0 = np.empty((1, 70))
    C_in = P[0] * (101.325 / 14.696) / (8.314 * (feed.T[0] + cst.T_REF_K))
    x0[0, :60] = np.repeat(C_in * feed.x[0, list(SPECIES)], N_SECTIONS)
    x0[0, 60:] = 150.0
    scale = np.abs(steady.STATES[layout.REACTOR])

    def f(z: np.ndarray) -> np.ndarray:
        return reactor((z * scale)[None], feed, P, Ts).dstates[0] / scale

    sol = root(f, x0[0] / scale, method="hybr", tol=1e-12)
    assert sol.success
    prof = (sol.x * scale)[60:]
    assert np.abs(prof - np.asarray(W3_PROFILE)).max() < 0.02
    assert np.allclose(sol.x * scale, steady.STATES[layout.REACTOR], rtol=2e-3)


def test_atom_balances_close_at_steady_state() -> None:
    """C, H and O atoms entering = leaving at the steady profile (the outlet flow follows from
    constant mass flux; W3's molecular weights leave ~1e-4, research note §6.5)."""
    feed, P = _inlet()
    r = reactor(steady.states(1)[:, layout.REACTOR], feed, P, _shell())
    #            O2 CO2 C2H4 C2H6 VAc H2O HAc
    atoms = np.array(
        [[0, 1, 2, 2, 4, 0, 2], [0, 0, 4, 6, 6, 2, 4], [2, 2, 0, 0, 2, 1, 2]], dtype=float
    )
    inflow = atoms @ (feed.F[0] * feed.x[0])
    outflow = atoms @ (r.outlet.F[0] * r.outlet.x[0])
    assert np.allclose(inflow, outflow, rtol=2e-4)


def test_batch_rows_are_independent_and_shell_temperature_acts() -> None:
    """A batch of three plants with shell T -5, 0, +5 degC: each row equals its own n=1 call,
    and a hotter shell heats every section (dT/dt > 0) and speeds up both reactions."""
    feed, P = _inlet(3)
    s = steady.states(3)[:, layout.REACTOR]
    Ts = _shell(3) + np.array([-5.0, 0.0, 5.0])
    r = reactor(s, feed, P, Ts)
    for i in range(3):
        one = reactor(
            s[i : i + 1], Stream(*(a[i : i + 1] for a in feed)), P[i : i + 1], Ts[i : i + 1]
        )
        assert np.array_equal(one.dstates[0], r.dstates[i])
    assert np.all(r.dstates[2, 60:] > 0) and np.all(r.dstates[0, 60:] < 0)
    # the rates are evaluated at the state T; only the T derivative sees the shell directly
    assert np.array_equal(r.r1[0], r.r1[2])
    assert np.all(np.diff(r.shell_duty) < 0)


def test_kinetics_and_catalyst_activity() -> None:
    """W1 Eqs. 3-4 at a hand-computed point, and W3's activity factor."""
    p = np.zeros(7)
    p[[cst.O2, cst.C2H4, cst.H2O, cst.HAC]] = [6.0, 50.0, 1.0, 9.0]
    r1, r2 = reaction_rates(p[None], np.array([150.0]))
    TK = 423.15
    e1 = 0.1036 * np.exp(-3674 / TK) * 6 * 50 * 9 * 2.7 / ((1 + 0.583 * 6 * 2.7) * (1 + 6.8 * 9))
    e2 = 1.9365e5 * np.exp(-10116 / TK) * 6 * 1.68 / (1 + 0.76 * 6 * 1.68)
    assert r1[0] == pytest.approx(e1, rel=1e-12)
    assert r2[0] == pytest.approx(e2, rel=1e-12)
    year = 60 * 24 * 365.0
    T = np.array([[150.0, 190.0]])
    assert np.allclose(catalyst_activity(T, 0.0), [[1.0, np.exp(-0.2)]])
    a = catalyst_activity(T, np.array([year]))
    assert np.allclose(a, [[np.exp(-1 / 4.481420117724551), np.exp(-0.2) * np.exp(-1 / 0.621)]])


def test_shell_step_settles_in_minutes_to_the_new_steady_state() -> None:
    """A +2 degC shell step from W3's steady state, integrated with BDF for 10 min: the exit
    temperature rises monotonically and settles within ~5 min (W2 Fig. 5: the reactor loops
    are fast) on the steady state that a direct solve finds. The tube is parametrically
    sensitive (W1 §4): observed exit +7.5 degC (159.17 -> 166.68) for the +2 degC step."""
    feed, P = _inlet()
    Ts = _shell() + 2.0
    x0 = steady.STATES[layout.REACTOR].copy()
    sol = solve_ivp(
        lambda _t, z: reactor(z[None], feed, P, Ts).dstates[0],
        (0.0, 10.0),
        x0,
        method="BDF",
        rtol=1e-6,
        atol=1e-8,
        dense_output=True,
    )
    assert sol.status == 0
    T_exit = np.array([sol.sol(t)[-1] for t in np.linspace(0.0, 10.0, 41)])
    assert np.all(np.diff(T_exit) > -1e-4)  # monotone up to the BDF tolerance
    assert T_exit[-1] - T_exit[20] < 0.02  # within 0.02 degC of final after 5 min
    scale = np.abs(x0)
    ss = root(
        lambda z: reactor((z * scale)[None], feed, P, Ts).dstates[0] / scale,
        x0 / scale,
        method="hybr",
        tol=1e-12,
    )
    assert ss.success
    assert np.allclose(sol.y[:, -1], ss.x * scale, rtol=1e-4)
    assert 5.0 < T_exit[-1] - x0[-1] < 10.0


def test_no_oxygen_and_no_flow_stay_finite() -> None:
    """Loss of O2 (disturbance 1 of W3s): both rates vanish and the gas heats/cools only by
    convection and the shell; a stopped feed gives zero flow out, no pressure drop, finite
    derivatives."""
    feed, P = _inlet(2)
    x = feed.x.copy()
    x[0, cst.O2] = 0.0
    x[0] /= x[0].sum()
    F = feed.F * np.array([1.0, 0.0])
    s = steady.states(2)[:, layout.REACTOR].copy()
    s[0, 0:N_SECTIONS] = 0.0  # no O2 left in the tube either
    r = reactor(s, Stream(F, x, feed.T), P, _shell(2))
    assert np.all(np.isfinite(r.dstates))
    assert np.all(r.r1[0] == 0.0) and np.all(r.r2[0] == 0.0)
    assert r.outlet.F[1] == 0.0 and r.pressure_drop[1] == 0.0
    # without reaction heat the hot tube cools towards the 135 degC shell
    assert np.all(r.dstates[0, 60:] < 0.0)
