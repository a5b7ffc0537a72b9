"""Gas absorber C160: 8 rate-based stages, a base tank and the two liquid-feed coolers.

Sources: W2 §g p.8 (Eqs. 12-13), W2 Table 2 pp.19-20 (equipment data), W3 ``ccode/Absorber.c``
(the equations as coded) and ``ccode/VAModel.c`` (the constants and how the unit is wired). The
research note ``docs/research/vam-plant-model.md`` §3.7 summarises them.

Layout (W2 §g p.8; W3 ``VAModel.c`` NT = 8, NF = 2). Stage 0 is the bottom. Gas from the
compressor cooler enters stage 0 and rises through stages 0..7; the vapour has no holdup. The
scrub acid (HAc-tank liquid after the scrub cooler) enters stage 7 (the top). Stages 0-1 are the
bottom section; the circulation stream (base liquid after the circulation cooler) enters stage 1
(``NF - 1``), together with the liquid from stage 2. Stage 0's liquid drains into the base.

Per stage j, with the vapour inlet (F_in, y_in, T_in, H_in) from the stage below (W2 Eq. 12-13;
W3 ``Absorber.c``):

- interface vapour y_INT = gamma(x_j, T_Lj) P^s(T_Lj) x_j / P (VLE at the liquid state);
- transfer to the liquid N_i = clip(N_MT (y_in,i - y_INT,i), -0.5 F_in y_in,i, +0.5 F_in y_in,i).
  W2 Eq. 12 prints min{N_MT (y - y_INT), 0.5 F y}; W3 caps the magnitude in both directions
  (sign(d) min(|N_MT d|, 0.5 F y)), which is this clip;
- heat to the liquid Q_j = Q_MT,j (T_in - T_Lj) x 9/5. W2 Eq. 13 has no 9/5; W3 multiplies by
  9/5 ([ours] presumably TMODS's 400 and 200 Btu/(min degF) x 0.252 are per degF, so W2
  Table 2's "kcal/(degC min)" label would be a slip), and W3's steady state needs the 9/5;
- vapour out: F_out = F_in - sum N, y_out = (F_in y_in - N)/F_out, and
  F_out H_out = F_in H_in - sum_i N_i H_V,i(T_Lj) - Q_j (the transferred material carries its
  vapour enthalpy at the stage liquid temperature, W2 p.8), solved for T_out in closed form.
  The vapour recurrence runs stage by stage: it is a Python loop over the 8 stages (the only
  loop); the interface compositions, hydraulics and all liquid balances are vectorised over
  stages and the batch.

Liquid on each stage (states x_j (6 components, C2H6 by difference), M_j, T_Lj):

- linear hydraulics L_j = L0_j + (M_j - M0)/tau (W3 ``Absorber.c``; W2 Table 2 tau = 0.1 min);
- dM_j/dt = L_{j+1} + F_circ [j = 1] + sum N_j - L_j (L_8 = scrub flow);
- M_j dx_j/dt = L_{j+1} x_{j+1} + F_circ x_base [j = 1] + N_j - L_j x_j - x_j dM_j/dt;
- M_j cp_j dT_Lj/dt = L_{j+1} (h_{j+1} - h_j) + F_circ (h_circ - h_j) [j = 1]
  + sum_i N_i H_V,i(T_Lj) - sum N_j h_j + Q_j, with cp_j = sum x MW (a + b T_Lj) (W3).

Base (states x_b (6), level l_b, T_b; working volume V_w):

- molar density c_b = 999 / sum x MW/SG, holdup M_b = c_b l_b V_w (W3 ``Absorber.c``);
- dl_b/dt = (L_0 - F_out - F_circ)/(c_b V_w) (W3 neglects dc_b/dt);
- M_b dx_b/dt = L_0 (x_0 - x_b), M_b cp_b dT_b/dt = L_0 (h_0 - h_b).

The liquid energy balances are W3's non-conservative form (inflow enthalpy minus the stage's
own h, with cp dT on the left): with ideal-mixing enthalpies they differ from a strict
d(M h)/dt balance by L_in (h(x_in, T_j) - h(x_j, T_j)) + sum_i N_i (h_i(T_j) - h(x_j, T_j))
(h_i the pure liquid enthalpy) and likewise for the circulation and the base. Kept, because
W3's steady state satisfies this form.

Coolers (W3 ``Absorber.c``, tau = 2 min): the circulation cooler outlet target solves
h_L(x_b, T) = h_L(x_b, T_b) - Q_circ/F_circ, the scrub cooler's h_L(x_s, T) = h_L(x_s, T_s) -
Q_scrub/F_scrub (bounded below at ``COOLER_T_MIN`` [ours]); each outlet temperature is a
first-order lag (states 241 and 242 of W3's
vector) towards its target, and the streams enter the absorber at the lagged temperatures.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam.constants import equipment, equipment_list
from opsynth.simulator.vam.streams import FloatArray, Stream
from opsynth.simulator.vam.thermo import (
    gamma_wilson,
    liquid_enthalpy,
    liquid_heat_capacity,
    liquid_molar_density,
    liquid_temperature_from_enthalpy,
    vapour_enthalpy,
    vapour_pressure,
)

N_BOTTOM = int(equipment("absorber", "bottom section"))
"""The circulation enters the top stage of the bottom section, index N_BOTTOM - 1 = 1 (W3
``VAModel.c`` NF = 2)."""
N_STAGES = N_BOTTOM + int(equipment("absorber", "top section"))
"""Theoretical stages, 2 bottom + 6 top (W2 Table 2 p.19; W3 ``VAModel.c`` NT = 8)."""
CIRCULATION_STAGE = N_BOTTOM - 1
N_STATES = 8 * N_STAGES + 8
"""72 states (W2 §g p.8)."""

_STATE_COMPONENTS = (0, 1, 2, 4, 5, 6)
"""Components carried as states, in W3 order (C2H6, index 3, by difference)."""

L0: FloatArray = equipment_list("absorber", "reference liquid flows per stage (bottom first)")
"""kmol/min per stage, bottom first (W3 ``VAModel.c``)."""
TAU_HYD = equipment("absorber", "hydraulic time constant")
"""0.1 min (W2 Table 2)."""
M0 = 30.0 / 2.20462
"""Reference stage holdup, kmol: W3 ``VAModel.c`` uses 30 lb-mol = 13.6078 kmol. W2 Table 2
(components.json) rounds it to 13.61; the 0.0022 kmol difference moves every stage's liquid
flow by 0.022 kmol/min through tau = 0.1 min, 2.7 % of the top-section flow, so W3's steady
state needs W3's value."""
N_MT = 60.0 / 2.20462
"""Mass-transfer coefficient, kmol/min: W3 ``VAModel.c`` 60 lb-mol/min = 27.2156 (W2 Table 2
rounds to 27.22)."""
Q_MT: FloatArray = np.array(
    [equipment("absorber", "heat transfer coefficient, bottom section")] * N_BOTTOM
    + [equipment("absorber", "heat transfer coefficient, top section")] * (N_STAGES - N_BOTTOM)
)
"""kcal/(degC min) per stage: 100.8 bottom, 50.4 top (W2 Table 2; W3 400 x 0.252, 200 x 0.252)."""
Q_MT_FACTOR = 9.0 / 5.0
"""W3 ``Absorber.c`` multiplies Q_MT (T_V - T_L) by 9/5; W2 Eq. 13 does not."""
WORKING_VOLUME = equipment("absorber", "base working level volume")
"""m3, base (W2 Table 2 8.5; W3 ``VAModel.c``)."""
_F_MIN = 1e-9
"""kmol/min, floor of a cooler's flow in its Q/F [ours]: W3 divides by the flow unguarded; a
closed valve then gives a finite (very cold, unphysical) target instead of NaN."""
COOLER_T_MIN = 0.0
"""degC, lower bound of the cooler outlet targets [ours]. W3 has none: at a fixed duty a flow
near zero (a closed valve, a saturated flow loop) asks for thousands of degrees below zero.
A water cooler cannot take the liquid below its coolant; 0 degC is our stand-in for that
bound. Inactive at the base case (25 degC)."""
TAU_COOLER = 2.0
"""min, circulation and scrub cooler outlet lags (W3 ``Absorber.c``; W2 assumption (7) p.4)."""
_H_V_POLY: FloatArray = np.stack([cst.HVAP, cst.MW * cst.CPV_A, 0.5 * cst.MW * cst.CPV_B], axis=1)
"""(7, 3) pure-component vapour enthalpy H_i(T) = c0 + c1 T + c2 T^2, kcal/kmol (W1 Eq. 6;
W3 ``enthalpy_7.c``): the polynomial of ``thermo.vapour_enthalpy``, per component."""
_Q_COEF: FloatArray = Q_MT * Q_MT_FACTOR
"""(8,) kcal/(degC min) as W3 applies them: Q_MT x 9/5."""
for _a in (L0, Q_MT, _H_V_POLY, _Q_COEF):
    _a.setflags(write=False)


def _component_vapour_enthalpy(T: FloatArray) -> FloatArray:
    """(..., 7) pure-component vapour enthalpies at T (...,) degC, kcal/kmol.

    ``thermo.vapour_enthalpy`` gives mixtures only; the transfer term needs sum_i N_i H_i(T_L)
    per stage, i.e. the pure values (private here; equal to thermo's for unit vectors, tested).
    """
    t = T[..., None]
    return _H_V_POLY[:, 0] + t * (_H_V_POLY[:, 1] + t * _H_V_POLY[:, 2])


def _vapour_temperature(y: FloatArray, H: FloatArray) -> FloatArray:
    """T with vapour_enthalpy(y, T) = H for (n, 7) y: the closed-form root of
    ``thermo.vapour_temperature_from_enthalpy`` (same guarded form -2c/(b + sqrt(D)), D >= 0),
    with the mixture coefficients from one (n, 7) @ (7, 3) product. Private fast path for the
    stage-by-stage loop (8 calls per evaluation); equality with thermo's is tested. Linear in
    (y, H) jointly, so component flows v = F y and E = F H give the same T."""
    coef = y @ _H_V_POLY
    c0 = coef[:, 0] - H
    b = coef[:, 1]
    a = coef[:, 2]
    disc = np.maximum(b * b - 4.0 * a * c0, 0.0)
    out: FloatArray = -2.0 * c0 / (b + np.sqrt(disc))
    return out


class AbsorberResult(NamedTuple):
    """Derivatives and outlets of a batch of n absorbers."""

    dstates: FloatArray
    """(n, 72) d/dt of the absorber states, W3 order (``Absorber.c``)."""
    dlags: FloatArray
    """(n, 2) d/dt of the circulation and scrub cooler outlet temperatures (W3 states 241,
    242), degC/min."""
    gas_out: Stream
    """Vapour leaving the top stage (to the CO2 removal)."""
    liquid_out: Stream
    """Base liquid exit (MV 12) at the base composition and temperature."""
    level: FloatArray
    """(n,) base level, fraction of the working volume (measurement 13, LC180)."""
    T_circulation: FloatArray
    """(n,) circulation cooler outlet temperature, the lag state (measurement 14, TC182)."""
    T_scrub: FloatArray
    """(n,) scrub cooler outlet temperature, the lag state (measurement 15, TC181)."""
    TV: FloatArray
    """(n, 8) vapour outlet temperature per stage, bottom first, degC."""
    TL: FloatArray
    """(n, 8) liquid temperature per stage, bottom first, degC."""
    transfer: FloatArray
    """(n, 8, 7) component transfer vapour -> liquid per stage, kmol/min."""


def unpack_states(states: FloatArray) -> tuple[FloatArray, ...]:
    """Split (n, 72) W3-ordered states into (x (n, 8, 7), M (n, 8), TL (n, 8), x_base (n, 7),
    level (n,), T_base (n,)). C2H6 is one minus the other six (W3 ``Absorber.c``)."""
    n = states.shape[0]
    comp = states[:, : 6 * N_STAGES].reshape(n, 6, N_STAGES).transpose(0, 2, 1)
    x = _full_composition(comp)
    M = states[:, 6 * N_STAGES : 7 * N_STAGES]
    TL = states[:, 7 * N_STAGES : 8 * N_STAGES]
    base = 8 * N_STAGES
    x_base = _full_composition(states[:, base : base + 6])
    return x, M, TL, x_base, states[:, base + 6], states[:, base + 7]


def _full_composition(six: FloatArray) -> FloatArray:
    """(..., 6) state fractions in W3 order -> (..., 7) with C2H6 by difference."""
    c2h6 = 1.0 - six.sum(axis=-1, keepdims=True)
    return np.concatenate([six[..., :3], c2h6, six[..., 3:]], axis=-1)


def absorber(
    states: FloatArray,
    lags: FloatArray,
    gas_in: Stream,
    pressure: FloatArray,
    scrub_feed: Stream,
    F_liquid_out: FloatArray,
    F_circulation: FloatArray,
    Q_circulation: FloatArray,
    Q_scrub: FloatArray,
) -> AbsorberResult:
    """Right-hand side of a batch of n absorbers (W2 §g p.8, Eqs. 12-13; W3 ``Absorber.c``).

    Args:
        states: (n, 72) absorber states in W3 order: x_O2, x_CO2, x_C2H4, x_VAc, x_H2O, x_HAc
            for stages 0..7 (8 each, bottom first), then M (8, kmol), T_L (8, degC), then the
            base x (6), level (fraction of 8.5 m3) and T (degC). W3 states 94-165.
        lags: (n, 2) circulation and scrub cooler outlet temperatures, degC (W3 states 241,
            242).
        gas_in: compressor-cooler outlet gas (F, y, T = W3 state 240).
        pressure: (n,) absorber pressure = compressor exit pressure, psia (W2 assumption (2)).
        scrub_feed: the scrub stream before its cooler: F = scrub flow (MV 15), x = HAc-tank
            liquid (7-wide, gases zero), T = HAc-tank temperature.
        F_liquid_out: (n,) base liquid exit, kmol/min (MV 12).
        F_circulation: (n,) circulation flow, kmol/min (MV 13).
        Q_circulation: (n,) circulation cooler duty, kcal/min (MV 14).
        Q_scrub: (n,) scrub cooler duty, kcal/min (MV 16).
    """
    n = states.shape[0]
    x, M, TL, x_base, level, T_base = unpack_states(states)
    T_circ = lags[:, 0]
    T_scrub = lags[:, 1]

    # Liquid enthalpies in one call: the 8 stages, the base, the circulation at its lagged T,
    # the scrub before and after its cooler.
    x_all = np.concatenate(
        [x, x_base[:, None], x_base[:, None], scrub_feed.x[:, None], scrub_feed.x[:, None]], axis=1
    )
    T_all = np.concatenate(
        [TL, T_base[:, None], T_circ[:, None], scrub_feed.T[:, None], T_scrub[:, None]], axis=1
    )
    h_all = liquid_enthalpy(x_all, T_all)
    h = h_all[:, :N_STAGES]
    h_base, h_circ, h_scrub_in, h_scrub = (h_all[:, N_STAGES + k] for k in range(4))
    cp_all = liquid_heat_capacity(x_all[:, : N_STAGES + 1], T_all[:, : N_STAGES + 1])
    cp, cp_base = cp_all[:, :N_STAGES], cp_all[:, N_STAGES]

    # Coolers (W3 Absorber.c): outlet targets h(T_out) = h(T_in) - Q/F, then the 2-min lags.
    h_target = np.stack(
        [
            h_base - Q_circulation / np.maximum(F_circulation, _F_MIN),
            h_scrub_in - Q_scrub / np.maximum(scrub_feed.F, _F_MIN),
        ],
        axis=1,
    )
    T_target = np.maximum(
        liquid_temperature_from_enthalpy(x_all[:, [N_STAGES, N_STAGES + 2]], h_target),
        COOLER_T_MIN,
    )
    dlags = (T_target - lags) / TAU_COOLER

    # Interface vapour in equilibrium with each stage's liquid (vectorised over stages), and
    # the pure-component vapour enthalpies at the stage liquid temperatures; stage-major
    # copies (8, n, 7) for the loop.
    y_int = gamma_wilson(x, TL) * vapour_pressure(TL) * x / pressure[:, None, None]
    y_int_s = np.ascontiguousarray(y_int.transpose(1, 0, 2))
    H_comp = _component_vapour_enthalpy(TL)
    H_comp_s = np.ascontiguousarray(H_comp.transpose(1, 0, 2))
    TL_s = np.ascontiguousarray(TL.T)

    # Vapour recurrence, stage by stage (bottom to top): the only Python loop. It carries the
    # component flows v = F y and the enthalpy flow E = F H, which is W3's balance without
    # its divisions by F: v_out = v - N, E_out = E - sum_i N_i H_V,i(T_L) - Q, and T_out
    # solves sum_i v_out,i H_V,i(T_out) = E_out (the root of ``_vapour_temperature``).
    v = gas_in.F[:, None] * gas_in.x
    E = gas_in.F * vapour_enthalpy(gas_in.x, gas_in.T)
    T_v = gas_in.T
    N_st = np.empty((N_STAGES, n, 7))
    TV = np.empty((N_STAGES, n))
    for j in range(N_STAGES):
        cap = 0.5 * v
        drive = N_MT * (v / v.sum(axis=-1, keepdims=True) - y_int_s[j])
        N = np.minimum(np.maximum(drive, -cap), cap)
        v = v - N
        E = E - (N * H_comp_s[j]).sum(axis=-1) - _Q_COEF[j] * (T_v - TL_s[j])
        T_v = _vapour_temperature(v, E)
        N_st[j] = N
        TV[j] = T_v
    F_out = v.sum(axis=-1)
    y_out = v / F_out[:, None]
    N_st = N_st.transpose(1, 0, 2)  # (n, 8, 7)
    TV = TV.T
    # Heat to each stage's liquid, from its vapour inlet temperature (W2 Eq. 13, W3 x 9/5).
    TV_in = np.concatenate([gas_in.T[:, None], TV[:, :-1]], axis=1)
    Q_st = _Q_COEF * (TV_in - TL)
    sum_N_st = N_st.sum(axis=-1)

    # Liquid on the stages (vectorised over stages).
    FL = L0 + (M - M0) / TAU_HYD  # (n, 8)
    # Liquid entering each stage from above: stage j+1, and the scrub on the top stage.
    L_in = np.concatenate([FL[:, 1:], scrub_feed.F[:, None]], axis=1)
    x_in = np.concatenate([x[:, 1:], scrub_feed.x[:, None, :]], axis=1)
    h_in = np.concatenate([h[:, 1:], h_scrub[:, None]], axis=1)
    # The circulation enters stage NF - 1 only.
    circ = np.zeros((n, N_STAGES))
    circ[:, CIRCULATION_STAGE] = F_circulation
    dM = L_in + circ + sum_N_st - FL
    dx = (
        L_in[..., None] * x_in
        + circ[..., None] * x_base[:, None, :]
        + N_st
        - FL[..., None] * x
        - x * dM[..., None]
    ) / M[..., None]
    H_N = (N_st * H_comp).sum(axis=-1)
    dTL = (L_in * (h_in - h) + circ * (h_circ[:, None] - h) + H_N - sum_N_st * h + Q_st) / (M * cp)

    # Base tank.
    c_base = liquid_molar_density(x_base)
    M_base = c_base * level * WORKING_VOLUME
    dM_base = FL[:, 0] - F_liquid_out - F_circulation
    dlevel = dM_base / c_base / WORKING_VOLUME
    dx_base = FL[:, 0, None] * (x[:, 0] - x_base) / M_base[:, None]
    dT_base = FL[:, 0] * (h[:, 0] - h_base) / (M_base * cp_base)

    sel = list(_STATE_COMPONENTS)
    dstates = np.concatenate(
        [
            dx[:, :, sel].transpose(0, 2, 1).reshape(n, 6 * N_STAGES),
            dM,
            dTL,
            dx_base[:, sel],
            dlevel[:, None],
            dT_base[:, None],
        ],
        axis=1,
    )
    gas_out = Stream(F_out, y_out, T_v)
    liquid_out = Stream(F_liquid_out, x_base, T_base)
    return AbsorberResult(
        dstates=dstates,
        dlags=dlags,
        gas_out=gas_out,
        liquid_out=liquid_out,
        level=level,
        T_circulation=T_circ,
        T_scrub=T_scrub,
        TV=TV,
        TL=TL,
        transfer=N_st,
    )
