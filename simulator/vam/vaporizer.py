"""Vaporizer V130 and its heater (outlet temperature lag).

Sources: W2 §b p.5 (Eqs. 3-5), W3 ``ccode/Vaporizer.c`` (the unit) and ``ccode/VAModel.c``
(bubble pressure, heater outlet and its 2-min lag); research note §3.2.

States (W3 0-7): liquid x of O2, CO2, C2H4, VAc, H2O, HAc (C2H6 by difference), level (fraction
of the 4 m3 working volume, W2 Table 2), T (degC). The lag state T_heater_out is W3 state 239.

Inlets: gas F1 (the FEHE cold outlet mixed with the bypass gas) and liquid F2 from the HAc tank
(MV 26). Outlets: vapour F_V (MV 5); heat Q (MV 4). As W3 codes it (``Vaporizer.c``), with the
molar density c = 999 / sum x MW/SG held constant in the holdup derivative:

- bubble point at the state T (explicit): P = sum x g Ps, y = x g Ps / P (W2 Eq. 5);
- dM/dt = F1 + F2 - F_V,   dlevel/dt = (dM/dt) / (c V_w)  (W2 Eq. 3 is a mass balance on the
  volume; W3 uses this molar form, and its steady state is computed with it);
- c V dx_i/dt = F1 y1_i + F2 x2_i - F_V y_i - x_i dM/dt,   V = level V_w   (W2 Eq. 4);
- c V cp dT/dt = F1 (H1 - h) + F2 (h2 - h) - F_V (H_V - h) + Q,  cp = sum x MW (a + b T),
  H1 the gas-inlet vapour enthalpy at its T, h2 the liquid inlet's (W2 Eq. 5; W3).

Heater (W3 ``VAModel.c``; W2 assumption (7) p.4): the target outlet T solves
H_V(y, T) = H_V(y, T_vap) + Q_heater / F_V (closed-form quadratic); the outlet temperature is
a first-order lag of 2 min towards it, and the heater outlet stream is the vapour at the lagged
temperature. Fresh O2 joins after the heater (done by the flowsheet).

Guards [ours]: the holdup in the denominators is floored at ``M_FLOOR`` and the heater target
capped at ``T_HEATER_MAX`` with the vapour flow floored at ``F_FLOOR``, so an empty pot or a
closed vapour valve gives finite numbers; at the operating point they change nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam.streams import FloatArray, Stream
from opsynth.simulator.vam.thermo import (
    bubble_pressure,
    liquid_enthalpy,
    liquid_heat_capacity,
    liquid_molar_density,
    vapour_enthalpy,
    vapour_temperature_from_enthalpy,
)

N_STATES = 8
WORKING_VOLUME = c.equipment("vaporizer", "working level volume")
"""m3 (W2 Table 2)."""
TAU_HEATER = c.equipment(
    "heaters and coolers",
    "exit temperature lag (vaporizer heater, compressor cooler, circulation cooler, scrub "
    "cooler, condenser)",
)
"""min, the heater outlet lag (W2 assumption (7); W3 ``VAModel.c``)."""
M_FLOOR = 1e-6
"""kmol, floor of the liquid holdup in the composition and energy denominators, so an empty
pot gives finite derivatives [ours]."""
F_FLOOR = 1e-6
"""kmol/min, floor of the vapour flow in the heater duty per kmol [ours]."""
T_HEATER_MAX = 400.0
"""degC, cap of the heater outlet target: with (almost) no vapour flow the duty per kmol is
unbounded; W2 gives no steam temperature, so this bound is ours and far above any operating
point (150 degC)."""
_STATE_COMPONENTS = (0, 1, 2, 4, 5, 6)
"""Components carried as states, W3 order (C2H6 by difference)."""


class VaporizerResult(NamedTuple):
    dstates: FloatArray
    """(n, 8) d/dt of the vaporizer states, W3 order."""
    dlag: FloatArray
    """(n,) d/dt of the heater outlet temperature (W3 state 239), degC/min."""
    heater_out: Stream
    """Vaporizer vapour after the heater: F = MV 5, y, T = the lag state (measurement 4)."""
    P: FloatArray
    """(n,) bubble pressure, psia (measurement 1, PC131; the reactor inlet pressure)."""
    level: FloatArray
    """(n,) level, fraction of the working volume (measurement 2, LC130)."""
    T: FloatArray
    """(n,) liquid temperature, degC (measurement 3, TI130)."""
    x: FloatArray
    """(n, 7) liquid composition."""
    y: FloatArray
    """(n, 7) vapour composition."""
    T_heater_target: FloatArray
    """(n,) heater outlet temperature the lag tends to, degC."""


def liquid_composition(states: FloatArray) -> FloatArray:
    """(n, 7) vaporizer liquid from its (n, 8) states (C2H6 by difference)."""
    six = states[:, :6]
    c2h6 = 1.0 - six.sum(axis=-1, keepdims=True)
    return np.concatenate([six[:, :3], c2h6, six[:, 3:]], axis=-1)


def vaporizer(
    states: FloatArray,
    T_heater_out: FloatArray,
    gas_in: Stream,
    liquid_in: Stream,
    F_vapour: FloatArray,
    Q_vaporizer: FloatArray,
    Q_heater: FloatArray,
) -> VaporizerResult:
    """Right-hand side of a batch of n vaporizers with their heaters (W3 ``Vaporizer.c``).

    Args:
        states: (n, 8) W3 states 0-7.
        T_heater_out: (n,) heater outlet temperature, the lag state (W3 state 239), degC.
        gas_in: FEHE cold outlet + bypass gas (F, y, T).
        liquid_in: HAc-tank liquid (F = MV 26, x 7-wide, T = tank T).
        F_vapour: (n,) vapour exit, kmol/min (MV 5).
        Q_vaporizer: (n,) vaporizer duty, kcal/min (MV 4).
        Q_heater: (n,) heater duty, kcal/min (MV 6).
    """
    x = liquid_composition(states)
    level = states[:, 6]
    T = states[:, 7]
    P, y = bubble_pressure(x, T)
    conc = liquid_molar_density(x)
    M = np.maximum(conc * level * WORKING_VOLUME, M_FLOOR)
    dM = gas_in.F + liquid_in.F - F_vapour
    dx = (
        gas_in.F[:, None] * gas_in.x
        + liquid_in.F[:, None] * liquid_in.x
        - F_vapour[:, None] * y
        - x * dM[:, None]
    ) / M[:, None]
    h = liquid_enthalpy(x, T)
    H_V = vapour_enthalpy(y, T)
    H_gas = vapour_enthalpy(gas_in.x, gas_in.T)
    h_liq = liquid_enthalpy(liquid_in.x, liquid_in.T)
    energy = gas_in.F * (H_gas - h) + liquid_in.F * (h_liq - h) - F_vapour * (H_V - h) + Q_vaporizer
    dT = energy / (M * liquid_heat_capacity(x, T))
    dstates = np.concatenate(
        [dx[:, _STATE_COMPONENTS], (dM / (conc * WORKING_VOLUME))[:, None], dT[:, None]], axis=-1
    )
    T_target = np.minimum(
        vapour_temperature_from_enthalpy(y, H_V + Q_heater / np.maximum(F_vapour, F_FLOOR)),
        T_HEATER_MAX,
    )
    return VaporizerResult(
        dstates=dstates,
        dlag=(T_target - T_heater_out) / TAU_HEATER,
        heater_out=Stream(F_vapour, y, T_heater_out),
        P=P,
        level=level,
        T=T,
        x=x,
        y=y,
        T_heater_target=T_target,
    )
