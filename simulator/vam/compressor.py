"""The recycle-gas compressor and its after-cooler.

Sources: W2 (Chen et al. 2003) §f p.7, Eqs. 10-11 and Table 2 p.19; W3 ``ccode/Compressor.c``
(compressor) and ``ccode/VAModel.c`` (suction mixer, cooler outlet and its lag); research note
§3.6.

- Suction: the separator vapour (MV 10) mixed with the light gases of the gas removal (the
  lights dissolved in the separator and absorber liquids, W3 ``Gas_Remove.c``); flow and
  composition add up, no holdup.
- Discharge pressure (W2 Eq. 10): P_out = P_in + γ ρ_in / 144, ρ_in in lb/ft³ from the ideal
  gas at the suction (kPa, 8.314, T + 273.16, the mixed molar mass), γ = 15,000.
- Discharge temperature: W2 says isentropic; W3 scales the absolute temperature with the
  pressure ratio, T_out,K = T_in,K P_out/P_in (273.15), and we follow W3 (research note §7).
- W3 evaluates the suction density and the compression with the SEPARATOR vapour temperature
  T_V, not the temperature of the mixed suction stream (W3 computes that mixture temperature
  but does not use it); ``suction="separator"`` (default) follows W3, ``suction="mixed"``
  uses the mixed-stream temperature [ours].
- After-cooler (duty MV 11, a cooling duty): its outlet T solves H_V(T) = H_V(T_out) − Q/F
  (closed-form quadratic, ``thermo.vapour_temperature_from_enthalpy``), lagged with τ = 2 min
  (W3 ``VAModel.c``); the lag is the state (W3 T_ABSIN_Gas, index 240), and the absorber gas
  inlet is at the lagged temperature and at P_out.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import thermo
from opsynth.simulator.vam.streams import Stream

FloatArray = NDArray[np.float64]

N_STATES = 1
"""The lagged cooler outlet temperature (W3 T_ABSIN_Gas, index 240)."""
GAMMA = cst.equipment("compressor", "compressor coefficient")
"""psia ft³/lb: ΔP = γ ρ / 144 (W2 Eq. 10; W3 ``VAModel.c`` 15000)."""
TAU = cst.equipment(
    "heaters and coolers",
    "exit temperature lag (vaporizer heater, compressor cooler, circulation cooler, scrub "
    "cooler, condenser)",
)
"""min (W3 ``VAModel.c``)."""

_R_KPA = 8.314
_KPA_PER_PSI = 101.325 / 14.696
_LB_FT3_PER_KG_M3 = 2.20462 / 3.2808**3
"""W3's kg/m³ -> lb/ft³ (``Compressor.c``)."""
_KELVIN_RATIO = 273.15
"""W3 ``Compressor.c`` uses 273.16 in the density and 273.15 in the temperature ratio."""
_TINY = 1e-12


class CompressorResult(NamedTuple):
    """Derivatives and outputs of :func:`compressor` for a batch of n plants."""

    dstates: FloatArray
    """(n, 1) d/dt of the lagged cooler outlet temperature, °C/min."""
    outlet: Stream
    """Gas to the absorber: suction flow and composition at the lagged cooler outlet T."""
    discharge_pressure: FloatArray
    """(n,) psia = absorber pressure (App. 3 measurement 12)."""
    discharge_temperature: FloatArray
    """(n,) °C at the compressor exit, before the cooler."""
    cooler_outlet_ss: FloatArray
    """(n,) °C, un-lagged cooler outlet temperature."""
    suction: Stream
    """The mixed suction stream (T = its adiabatic mixing temperature)."""


def compressor(
    states: FloatArray,
    separator_vapour: Stream,
    gas_removal: Stream,
    suction_pressure: FloatArray,
    cooler_duty: FloatArray,
    suction: Literal["separator", "mixed"] = "separator",
) -> CompressorResult:
    """Right-hand side and outlets of the compressor and cooler (module docstring).

    states: (n, 1) lagged cooler outlet T (°C); separator_vapour: MV 10 at the gas-loop
    composition and T_V; gas_removal: the light gases from the gas removal; suction_pressure:
    the separator pressure (psia); cooler_duty: MV 11 (kcal/min removed).
    """
    F = separator_vapour.F + gas_removal.F
    Fs = np.maximum(F, _TINY)
    y_mix = (
        separator_vapour.F[:, None] * separator_vapour.x + gas_removal.F[:, None] * gas_removal.x
    ) / Fs[:, None]
    # no flow at all: keep the separator vapour's composition so every number stays finite
    y = np.where((F > _TINY)[:, None], y_mix, separator_vapour.x)
    H_sep = thermo.vapour_enthalpy(separator_vapour.x, separator_vapour.T)
    H_mix = (
        separator_vapour.F * H_sep
        + gas_removal.F * thermo.vapour_enthalpy(gas_removal.x, gas_removal.T)
    ) / Fs
    H_mix = np.where(F > _TINY, H_mix, H_sep)
    T_mix = thermo.vapour_temperature_from_enthalpy(y, H_mix)
    T_in = separator_vapour.T if suction == "separator" else T_mix
    P_in = suction_pressure
    rho = P_in * _KPA_PER_PSI * (y @ cst.MW) / (_R_KPA * (T_in + cst.T_REF_K))  # kg/m³
    P_out = P_in + GAMMA * rho * _LB_FT3_PER_KG_M3 / 144.0
    T_out = P_out / P_in * (T_in + _KELVIN_RATIO) - _KELVIN_RATIO
    H_cool = thermo.vapour_enthalpy(y, T_out) - cooler_duty / Fs
    T_cool = thermo.vapour_temperature_from_enthalpy(y, H_cool)
    dstates = ((T_cool - states[:, 0]) / TAU)[:, None]
    return CompressorResult(
        dstates=dstates,
        outlet=Stream(F, y, states[:, 0].copy()),
        discharge_pressure=P_out,
        discharge_temperature=T_out,
        cooler_outlet_ss=T_cool,
        suction=Stream(F, y, T_mix),
    )
