"""The separator: isothermal flash of the cooled reactor effluent, liquid tank and gas loop.

Sources: W2 (Chen et al. 2003) §e p.7 and Table 2 p.19; W3 ``ccode/Separator.c`` and
``ccode/Beta_Separator.c``; research note §3.5 and §4 (fixed-step flash).

The feed (FEHE hot outlet) is flashed at T_flash = T_jacket + 5 °C (MV 9; W3: "the flash
temperature is always 5 °C above the cooling jacket temperature") and at the separator pressure
state P. The flash liquid goes to the liquid holdup, the flash vapour to the gas-loop holdup
(the separator vapour space stands for the whole 170 m³ gas loop, W2 assumption (2) p.3).

Flash (replacing W3's unbounded β fixed point, research note §4): ``thermo.flash`` with
``outer`` γ updates × ``inner`` Newton steps on Rachford-Rice, β clamped to [0, 1], γ first
evaluated at the separator's liquid composition (W3's starting guess) and β warm-started from
``beta0`` (default W3's start F_vapour_out / F). The flash vapour is taken from the component
balance y_f = (F z − F_L x_f)/F_V, as W3 does, so the flash conserves every component exactly
whatever the residual.

Liquid (level fraction ℓ of the 8 m³ working volume, molar density c_L = 999/Σ x MW/SG):
- dM/dt = F_L − L (L = MV 8), dℓ/dt = (dM/dt) / (c_L V_work);
- M dx_i/dt = F_L x_f,i − L x_i − x_i dM/dt;
- M cp_L dT_L/dt = F (H_feed − h_L) − F_V (H_f − h_L) − Q, with H_feed the feed's vapour
  enthalpy at its temperature, H_f the flash vapour's at T_flash, and the jacket duty
  Q = UA (T_flash − T_jacket) = 5 UA, a constant (W3; research note §3.5).

Gas loop (V_gas = 170 m³, N = V_gas P/(R T_V)):
- dP/dt = (F_V − V) R (T_V + 273.15) / V_gas (psia/min; V = MV 10);
- composition and temperature as W3 writes them (``w3_exact=True``, the default):
  dy_i/dt = (F_V y_f,i − V y_i − N_psi y_i dP/dt) / N, and
  dT_V/dt = F_V (H_f − H_V) / (N_psi Σ y MW cp_L(T_V)),
  where N_psi = V_gas P_psia/(R T) mixes psia into a kPa-based holdup (0.145 N) and cp_L is
  the LIQUID heat capacity; both are W3's (they vanish at steady state). With
  ``w3_exact=False`` the balances are the consistent ones [ours]: N dy_i/dt = F_V (y_f,i − y_i)
  and N cp_V dT_V/dt = F_V (H_f − H_V).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import thermo
from opsynth.simulator.vam.streams import Stream

FloatArray = NDArray[np.float64]

N_STATES = 16
SIX = (cst.O2, cst.CO2, cst.C2H4, cst.VAC, cst.H2O, cst.HAC)
"""The six components carried as states (C2H6 by difference), W3 order."""
_SIX = list(SIX)

WORKING_VOLUME = cst.equipment("separator", "working level volume")
"""m³, 100 % level (W2 Table 2; W3 ``VAModel.c``)."""
GAS_VOLUME = cst.equipment("separator", "vapour (gas loop) volume")
"""m³, the whole gas loop (W2 Table 2; W3 ``VAModel.c``)."""
UA = cst.equipment("separator", "UA")
"""kcal/(min °C) (W2 Table 2; W3 20007 · 0.252 · 9/5)."""
FLASH_OFFSET = cst.equipment("separator", "flash temperature above jacket")
"""°C, T_flash − T_jacket (W3 ``Separator.c``)."""

_R_KPA = 8.314
"""kPa m³/(kmol K), W3's ideal-gas constant (``Separator.c``)."""
_KPA_PER_PSI = 101.325 / 14.696
_KELVIN = 273.15
"""W3 ``Separator.c`` uses 273.15 for the gas holdup."""
_TINY = 1e-12


class SeparatorResult(NamedTuple):
    """Derivatives and outputs of :func:`separator` for a batch of n plants."""

    dstates: FloatArray
    """(n, 16) d/dt of the states in W3 order."""
    liquid: Stream
    """Liquid outlet (MV 8) at the holdup composition and T_L, to the gas removal."""
    vapour: Stream
    """Vapour outlet (MV 10) at the gas-loop composition and T_V, to the compressor."""
    pressure: FloatArray
    """(n,) psia, separator = compressor suction pressure (state)."""
    level: FloatArray
    """(n,) fraction of the working volume (App. 3 measurement 9)."""
    temperature: FloatArray
    """(n,) °C, liquid temperature T_L (App. 3 measurement 10)."""
    beta: FloatArray
    """(n,) flash vapour fraction: pass back as ``beta0`` next call (warm start)."""
    flash_residual: FloatArray
    """(n,) Σx − Σy of the fixed-step flash (health signal; ~0 when converged)."""
    flash_liquid: Stream
    """The flash liquid F_L, x_f at T_flash (into the holdup)."""
    flash_vapour: Stream
    """The flash vapour F_V, y_f at T_flash (into the gas loop)."""


def _full(six: FloatArray) -> FloatArray:
    """(n, 6) state fractions -> (n, 7) with C2H6 = 1 − Σ (W3 ``Separator.c``)."""
    x = np.empty((six.shape[0], 7))
    x[:, _SIX] = six
    x[:, cst.C2H6] = 1.0 - six.sum(axis=1)
    return x


def separator(
    states: FloatArray,
    feed: Stream,
    liquid_out: FloatArray,
    jacket_temperature: FloatArray,
    vapour_out: FloatArray,
    beta0: FloatArray | None = None,
    outer: int = 2,
    inner: int = 4,
    w3_exact: bool = True,
) -> SeparatorResult:
    """Right-hand side and outlets of the separator (equations in the module docstring).

    states: (n, 16) = x (6), level, T_L, y (6), P, T_V; feed: the FEHE hot outlet;
    liquid_out: MV 8 (kmol/min); jacket_temperature: MV 9 (°C); vapour_out: MV 10 (kmol/min);
    beta0: warm start of the flash vapour fraction (default W3's vapour_out / F).
    """
    x = _full(states[:, 0:6])
    level = states[:, 6]
    TL = states[:, 7]
    y = _full(states[:, 8:14])
    P = states[:, 14]
    TV = states[:, 15]

    T_flash = jacket_temperature + FLASH_OFFSET
    F = feed.F
    if beta0 is None:
        beta0 = vapour_out / np.maximum(F, _TINY)
    fl = thermo.flash(feed.x, T_flash, P, beta0, outer=outer, inner=inner, x0=x)
    F_V = F * fl.beta
    F_L = F - F_V
    x_f = fl.x
    with np.errstate(divide="ignore", invalid="ignore"):
        y_bal = (F[:, None] * feed.x - F_L[:, None] * x_f) / F_V[:, None]
    y_f = np.where((F_V > _TINY)[:, None], y_bal, fl.y)

    # liquid holdup
    c_L = thermo.liquid_molar_density(x)
    M = c_L * level * WORKING_VOLUME
    dM = F_L - liquid_out
    dlevel = dM / (c_L * WORKING_VOLUME)
    dx = (F_L[:, None] * x_f - liquid_out[:, None] * x - x * dM[:, None]) / M[:, None]
    h_L = thermo.liquid_enthalpy(x, TL)
    H_feed = thermo.vapour_enthalpy(feed.x, feed.T)
    H_f = thermo.vapour_enthalpy(y_f, T_flash)
    Q = UA * (T_flash - jacket_temperature)
    cp_L = thermo.liquid_heat_capacity(x, TL)
    dTL = (F * (H_feed - h_L) - F_V * (H_f - h_L) - Q) / (M * cp_L)

    # gas loop
    VRT = GAS_VOLUME / (_R_KPA * (TV + _KELVIN))  # kmol/kPa
    N = VRT * P * _KPA_PER_PSI  # kmol in the gas loop
    dP = (F_V - vapour_out) / VRT / _KPA_PER_PSI  # psia/min
    H_V = thermo.vapour_enthalpy(y, TV)
    if w3_exact:
        N_psi = VRT * P
        dy = (F_V[:, None] * y_f - vapour_out[:, None] * y - (VRT * dP)[:, None] * y) / N[:, None]
        cp_g = thermo.liquid_heat_capacity(y, TV)
        dTV = F_V * (H_f - H_V) / (N_psi * cp_g)
    else:
        dy = F_V[:, None] * (y_f - y) / N[:, None]
        dTV = F_V * (H_f - H_V) / (N * thermo.vapour_heat_capacity(y, TV))

    dstates = np.concatenate(
        [
            dx[:, _SIX],
            dlevel[:, None],
            dTL[:, None],
            dy[:, _SIX],
            dP[:, None],
            dTV[:, None],
        ],
        axis=1,
    )
    return SeparatorResult(
        dstates=dstates,
        liquid=Stream(np.asarray(liquid_out, dtype=np.float64), x, TL.copy()),
        vapour=Stream(np.asarray(vapour_out, dtype=np.float64), y, TV.copy()),
        pressure=P.copy(),
        level=level.copy(),
        temperature=TL.copy(),
        beta=fl.beta,
        flash_residual=fl.residual,
        flash_liquid=Stream(F_L, x_f, T_flash),
        flash_vapour=Stream(F_V, y_f, T_flash),
    )
