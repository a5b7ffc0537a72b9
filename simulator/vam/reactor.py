"""The catalytic plug-flow reactor: 10 axial sections, two reactions, shell-side cooling.

Sources: W1 (Luyben & Tyreus 1998) Eqs. 1-4 p.868-869 (reactions and kinetics), Eq. 8 p.871
(catalyst activity); W2 (Chen et al. 2003) §c p.5-6, Eqs. 6-8 and Table 2 p.19; W3
``ccode/Reactor.c`` (discretisation, property evaluation) and ``ccode/reaction_rate.c``
(rates with the activity factor); W3 ``ccode/VAModel.c`` (inlet concentration, pressure drop
and the effluent stream handed to the FEHE).

Model (per tube bundle of total cross-section A = 0.6724 m², Δz = 1 m, sections k = 1..10,
k = 0 the inlet; gas and catalyst share one temperature, W2 assumption p.6):

- Pressure: ΔP = f ρ_in V_in² (ρ kg/m³, V m³/min, f from components.json) over the whole
  tube, split linearly: P_k = P_in − k ΔP/10 (W2 Eq. 6; W3 ``VAModel.c``). P_in is the
  vaporizer pressure.
- Mass velocity G = F_in MW_in / A (kg/(min m²)), constant along the tube. Total
  concentration C_k = P_k / (R T_k) (ideal gas, kPa, 8.314, T_k + 273.16), C2H6 by
  difference; v_k = G / (C_k MW_k) (W3 ``Reactor.c``).
- Components (W2 Eq. 7, first-order upwind as W3):
  ε dC_jk/dt = −(C_jk v_k − C_j,k−1 v_k−1)/Δz + ρ_b (ν_1j r_1k + ν_2j r_2k).
- Energy (W2 Eq. 8):
  (ε C_k cp_k + ρ_b cp_b) dT_k/dt = −(G/MW_k) cp_k (T_k − T_k−1)/Δz
  − ρ_b (r_1k ΔH_1 + r_2k ΔH_2) − UA (T_k − T_shell),
  with cp_k = Σ y_jk MW_j (a_j + b_j T_k) the vapour molar heat capacity at T_k (W3 ``cp.c``).
- Kinetics at section k's outlet conditions (partial pressures psia, T in K = °C + 273.15 as
  W3 ``reaction_rate.c``), rates in kmol/(min kg cat), times ρ_b for kmol/(min m³):
  r_1 = k_1 e^(−E_1/T) p_O p_E p_A (1 + 1.7 p_W) / ([1 + 0.583 p_O (1 + 1.7 p_W)] (1 + 6.8 p_A)),
  r_2 = k_2 e^(−E_2/T) p_O (1 + 0.68 p_W) / (1 + 0.76 p_O (1 + 0.68 p_W)) (W1 Eqs. 3-4).
- Catalyst activity (W3 ``reaction_rate.c``, modified W1 Eq. 8): below 180 °C
  φ = exp(−t_yr/τ_W3), τ_W3 = 4.48 yr; at or above 180 °C φ = exp(−(T − 180)/50) exp(−t_yr/τ_W1),
  τ_W1 = 0.621 yr (research note §7: W3 is inconsistent with itself; kept as W3 has it).
  t_yr = time / (60 · 24 · 365), time in minutes.

States (W3 ``VAModel.c`` indices 8-77, this unit's order): C_O2[1..10], C_CO2[1..10],
C_C2H4[1..10], C_VAc[1..10], C_H2O[1..10], C_HAc[1..10] (kmol/m³), T[1..10] (°C).

Deviation from W3 [ours]: the partial pressures in the rate laws are clipped at 0, so a
transiently negative concentration cannot produce a negative (or exploding) rate; at physical
states this changes nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam.streams import Stream

FloatArray = NDArray[np.float64]

N_SECTIONS = 10
"""Axial sections (W2 §c p.6; W3 ``VAModel.c`` NR = 11 points incl. the inlet)."""
N_STATES = 7 * N_SECTIONS
SPECIES = (cst.O2, cst.CO2, cst.C2H4, cst.VAC, cst.H2O, cst.HAC)
"""Components carried as states, in W3's within-unit order (C2H6 follows from the total)."""

_R_KPA = 8.314
"""kPa m³/(kmol K), the gas constant W3 uses for the ideal-gas law (``Reactor.c``)."""
_KPA_PER_PSI = 101.325 / 14.696
"""W3's psia -> kPa conversion (``Reactor.c``, ``VAModel.c``)."""
_KELVIN_RATE = 273.15
"""W3 ``reaction_rate.c`` (and the volumetric flow in ``VAModel.c``) add 273.15; the
concentrations use T_ref = 273.16 (``constants.T_REF_K``)."""
_MIN_PER_YEAR = 60.0 * 24.0 * 365.0
_ACTIVITY_T = 180.0
"""degC above which the activity falls with temperature (W1 Eq. 8)."""
_ACTIVITY_DT = 50.0
"""degC, e-folding of the high-temperature activity loss (W1 Eq. 8)."""


def _equipment_w3(unit_op: str, item: str) -> float:
    """W3's number for an equipment datum where components.json gives one, else ``value``.

    Private helper [ours]: ``constants.equipment`` returns W2's ``value``; the W3 steady state
    was computed with ``w3_value`` (e.g. the friction factor 0.000794745 against 0.000795).
    """
    for entry in cst._DATA["equipment"]:
        if entry["unit_op"] == unit_op and entry["item"] == item:
            return float(entry.get("w3_value", entry["value"]))
    raise KeyError((unit_op, item))


AREA = cst.equipment("reactor", "total tube cross-section")
"""m², Σ cross-section of the 622 tubes (W2 Table 2; W3 ``VAModel.c``)."""
DZ = cst.equipment("reactor", "tube length") / N_SECTIONS
"""m, section length."""
RHO_B = cst.equipment("reactor", "catalyst bulk density")
"""kg/m³."""
CP_B = cst.equipment("reactor", "catalyst heat capacity")
"""kcal/(kg °C)."""
EPS = cst.equipment("reactor", "catalyst porosity")
UA = cst.equipment("reactor", "UA per unit tube volume")
"""kcal/(min °C m³) of tube volume (W2 Table 2)."""
FRICTION = _equipment_w3("reactor", "friction factor")
"""psia min²/(kg m³): ΔP = f ρ_in V_in² (W2 Eq. 6; W3's 0.000794745)."""
SECTION_VOLUME = AREA * DZ
"""m³ of tube per section."""

_SP = list(SPECIES)
_FRACTION = np.arange(N_SECTIONS + 1, dtype=np.float64) / N_SECTIONS
_MW6 = cst.MW[_SP]
_MW_E = float(cst.MW[cst.C2H6])
_MWA6 = (cst.MW * cst.CPV_A)[_SP]
_MWA_E = float(cst.MW[cst.C2H6] * cst.CPV_A[cst.C2H6])
_MWB6 = (cst.MW * cst.CPV_B)[_SP]
_MWB_E = float(cst.MW[cst.C2H6] * cst.CPV_B[cst.C2H6])
_RATE_ROWS = [_SP.index(j) for j in (cst.O2, cst.C2H4, cst.H2O, cst.HAC)]
"""Rows of the six state species that enter the rate laws."""
_NU1_6 = cst.NU_R1[_SP]
_NU2_6 = cst.NU_R2[_SP]
if cst.NU_R1[cst.C2H6] != 0 or cst.NU_R2[cst.C2H6] != 0:
    raise RuntimeError("reactor: C2H6 must be inert (it is not a state)")


class ReactorResult(NamedTuple):
    """Derivatives and outputs of :func:`reactor` for a batch of n plants."""

    dstates: FloatArray
    """(n, 70) d/dt of the states, W3 order."""
    outlet: Stream
    """Effluent to the FEHE hot side: F (kmol/min), y (n, 7), T = section 10 (°C)."""
    outlet_pressure: FloatArray
    """(n,) psia, P_in − ΔP."""
    pressure_drop: FloatArray
    """(n,) psia, whole-tube ΔP (37.9 psi at the base case). W3 uses the outlet pressure only
    for the effluent's concentration; the separator pressure (84.25 psia) is its own state,
    so the 5.9 psi between reactor exit (90.1) and separator is not modelled."""
    temperatures: FloatArray
    """(n, 10) °C at the end of sections 1..10 (W2 Fig. 2)."""
    peak_temperature: FloatArray
    """(n,) °C, the hottest section (W2 constraint: <= 200 °C)."""
    r1: FloatArray
    """(n, 10) rate of reaction 1, kmol/(min m³ of tube), activity included."""
    r2: FloatArray
    """(n, 10) rate of reaction 2, kmol/(min m³ of tube)."""
    shell_duty: FloatArray
    """(n,) kcal/min removed to the shell (steam generated), Σ_k UA V_k (T_k − T_shell)."""


def catalyst_activity(T: FloatArray, time: FloatArray | float) -> FloatArray:
    """Activity φ(T, t) as W3 ``reaction_rate.c`` computes it (T °C, time min)."""
    t_yr = np.asarray(time, dtype=np.float64) / _MIN_PER_YEAR
    if np.ndim(t_yr) == 1:
        t_yr = t_yr[:, None]
    cold = np.exp(-t_yr / cst.TAU_ACTIVITY_W3)
    hot = np.exp(-(T - _ACTIVITY_T) / _ACTIVITY_DT) * np.exp(-t_yr / cst.TAU_ACTIVITY_W1)
    return np.asarray(np.where(T < _ACTIVITY_T, cold, hot), dtype=np.float64)


def reaction_rates(
    p: FloatArray, T: FloatArray, time: FloatArray | float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """(r1, r2) in kmol/(min kg cat) (W1 Eqs. 3-4, W3 ``reaction_rate.c``).

    p: (..., 7) partial pressures in psia (clipped at 0 [ours]); T: (...) in °C; the activity
    factor of :func:`catalyst_activity` is included.
    """
    pc = np.maximum(p, 0.0)
    return _rates(pc[..., cst.O2], pc[..., cst.C2H4], pc[..., cst.H2O], pc[..., cst.HAC], T, time)


def _rates(
    pO: FloatArray,
    pE: FloatArray,
    pW: FloatArray,
    pA: FloatArray,
    T: FloatArray,
    time: FloatArray | float,
) -> tuple[FloatArray, FloatArray]:
    """W1 Eqs. 3-4 times the activity, from the four partial pressures that enter (psia)."""
    TK = T + _KELVIN_RATE
    phi = catalyst_activity(T, time)
    w1 = 1.0 + 1.7 * pW
    r1 = cst.K1 * np.exp(-cst.E1_OVER_R / TK) * pO * pE * pA * w1
    r1 = r1 / ((1.0 + 0.583 * pO * w1) * (1.0 + 6.8 * pA))
    w2 = 1.0 + 0.68 * pW
    r2 = cst.K2 * np.exp(-cst.E2_OVER_R / TK) * pO * w2 / (1.0 + 0.76 * pO * w2)
    return phi * r1, phi * r2


def pressure_drop(feed: Stream, inlet_pressure: FloatArray) -> FloatArray:
    """Whole-tube ΔP = f ρ_in V_in² in psia (W2 Eq. 6; W3 ``VAModel.c``)."""
    RT_over_P = _R_KPA * (feed.T + _KELVIN_RATE) / (inlet_pressure * _KPA_PER_PSI)
    V = feed.F * RT_over_P  # m³/min
    rho = (feed.x @ cst.MW) / RT_over_P  # kg/m³ (= F MW / V, finite at F = 0)
    return np.asarray(FRICTION * rho * V * V, dtype=np.float64)


def reactor(
    states: FloatArray,
    feed: Stream,
    inlet_pressure: FloatArray,
    shell_temperature: FloatArray,
    time: FloatArray | float = 0.0,
) -> ReactorResult:
    """Right-hand side of the 10-section reactor (see the module docstring for the equations).

    states: (n, 70) in W3's order; feed: the reactor inlet (vaporizer vapour after the heater,
    mixed with the fresh O2); inlet_pressure: (n,) psia (the vaporizer pressure);
    shell_temperature: (n,) °C (MV 7); time: minutes of catalyst age (W3 passes the simulation
    time; scalar or (n,)).
    """
    n = states.shape[0]
    s = states.reshape(n, 7, N_SECTIONS)
    dP = pressure_drop(feed, inlet_pressure)
    P = inlet_pressure[:, None] - dP[:, None] * _FRACTION  # (n, 11) psia
    T = np.empty((n, N_SECTIONS + 1))
    T[:, 0] = feed.T
    T[:, 1:] = s[:, 6, :]
    C_tot = P * (_KPA_PER_PSI / _R_KPA) / (T + cst.T_REF_K)  # kmol/m³
    C = np.empty((n, 6, N_SECTIONS + 1))  # the six state species, inlet first
    C[:, :, 0] = C_tot[:, :1] * feed.x[:, SPECIES]
    C[:, :, 1:] = s[:, :6, :]
    C_e = C_tot - C.sum(axis=1)  # C2H6 from the ideal-gas total (W3 Reactor.c)
    rho = _MW6 @ C + _MW_E * C_e  # kg/m³
    G = feed.F * (feed.x @ cst.MW) / AREA  # kg/(min m²), constant along the tube
    v = G[:, None] / rho  # m/min
    # Σ_j C_j MW_j (a_j + b_j T): volumetric heat capacity of the gas, kcal/(m³ °C); the
    # convective term (G/MW) Σ y cp = v · that (W3's FCP).
    CCP = _MWA6 @ C + _MWA_E * C_e + T * (_MWB6 @ C + _MWB_E * C_e)

    Tk = T[:, 1:]
    # partial pressures p_j = C_j P / C_tot of O2, C2H4, H2O, HAc (psia), clipped at 0 [ours]
    p = np.maximum(C[:, _RATE_ROWS, 1:] * (P[:, None, 1:] / C_tot[:, None, 1:]), 0.0)
    r1, r2 = _rates(p[:, 0], p[:, 1], p[:, 2], p[:, 3], Tk, time)
    r1 = r1 * RHO_B  # kmol/(min m³)
    r2 = r2 * RHO_B
    flux = C * v[:, None, :]
    gen = _NU1_6[None, :, None] * r1[:, None, :] + _NU2_6[None, :, None] * r2[:, None, :]
    dC = (-(flux[:, :, 1:] - flux[:, :, :-1]) / DZ + gen) / EPS
    heat_shell = UA * (Tk - shell_temperature[:, None])
    heat_rxn = -(r1 * cst.DH_R1 + r2 * cst.DH_R2)
    conv = v[:, 1:] * CCP[:, 1:] * (Tk - T[:, :-1]) / DZ
    dT = (heat_rxn - conv - heat_shell) / (EPS * CCP[:, 1:] + CP_B * RHO_B)
    dstates = np.concatenate([dC.reshape(n, 6 * N_SECTIONS), dT], axis=1)

    y_out = np.empty((n, 7))
    y_out[:, SPECIES] = C[:, :, -1] / C_tot[:, -1:]
    y_out[:, cst.C2H6] = C_e[:, -1] / C_tot[:, -1]
    F_out = G * AREA * C_tot[:, -1] / rho[:, -1]  # mass flow / outlet molar mass
    return ReactorResult(
        dstates=dstates,
        outlet=Stream(F_out, y_out, Tk[:, -1].copy()),
        outlet_pressure=P[:, -1].copy(),
        pressure_drop=dP,
        temperatures=Tk.copy(),
        peak_temperature=Tk.max(axis=1),
        r1=r1,
        r2=r2,
        shell_duty=heat_shell.sum(axis=1) * SECTION_VOLUME,
    )
