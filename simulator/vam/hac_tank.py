"""HAc tank: the acid buffer between the column bottoms and the scrub / vaporizer feeds.

Sources: W2 §k p.10, W3 ``ccode/Column.c`` (the tank part; W3 solves it with the column) and
``mixer.c``; research note §3.9. States (W3 235-238): x_VAc, x_HAc (H2O by difference; the
tank holds no light gas), level (fraction of the 2.83 m3 working volume, W2 Table 2), T (degC).

Inlets: fresh HAc (MV 3, pure, 30 degC) and the column bottoms (MV 25 at the bottoms
composition and reboiler temperature), first mixed adiabatically (W3 ``mixer.c``, liquid).
Outlets at the tank state: the scrub (MV 15) and the vaporizer liquid (MV 26). With the molar
density c = 999 / sum x MW/SG held constant in the holdup derivative, as W3 does:

- dM/dt = F_in - F_scrub - F_vap,   dlevel/dt = (dM/dt) / (c V_w),
- c V dx_i/dt = F_in x_in,i - (F_scrub + F_vap) x_i - x_i dM/dt,   V = level V_w,
- c V cp dT/dt = F_in (h_in - h),  cp = sum x MW (a + b T) (W3 ``Column.c``).

Guard [ours]: the holdup in the denominators is floored at ``M_FLOOR`` (an empty tank gives
finite derivatives).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam.gas_removal import mix
from opsynth.simulator.vam.streams import FloatArray, Stream
from opsynth.simulator.vam.thermo import (
    liquid_enthalpy,
    liquid_heat_capacity,
    liquid_molar_density,
)

N_STATES = 4
M_FLOOR = 1e-6
"""kmol, floor of the holdup in the composition and energy denominators, so an empty tank
gives finite derivatives [ours]."""
WORKING_VOLUME = c.equipment("HAc tank", "working level volume")
"""m3 (W2 Table 2)."""


class HacTankResult(NamedTuple):
    dstates: FloatArray
    """(n, 4) d/dt of x_VAc, x_HAc, level, T."""
    scrub: Stream
    """Tank liquid at the scrub flow (MV 15), before the scrub cooler."""
    to_vaporizer: Stream
    """Tank liquid at the vaporizer liquid-feed flow (MV 26)."""
    x: FloatArray
    """(n, 7) tank composition (gases zero)."""
    level: FloatArray
    """(n,) level, fraction of the working volume (measurement 23, LC220)."""
    T: FloatArray
    """(n,) tank temperature, degC."""


def tank_composition(states: FloatArray) -> FloatArray:
    """(n, 7) composition from the (n, 4) tank states (H2O by difference)."""
    n = states.shape[0]
    x = np.zeros((n, 7))
    x[:, c.VAC] = states[:, 0]
    x[:, c.HAC] = states[:, 1]
    x[:, c.H2O] = 1.0 - states[:, 0] - states[:, 1]
    return x


def hac_tank(
    states: FloatArray,
    fresh_hac: Stream,
    bottoms: Stream,
    F_scrub: FloatArray,
    F_vaporizer: FloatArray,
) -> HacTankResult:
    """Right-hand side of a batch of n HAc tanks (W3 ``Column.c``, tank part).

    Args:
        states: (n, 4) x_VAc, x_HAc, level, T (W3 states 235-238).
        fresh_hac: fresh acid (F = MV 3, pure HAc at 30 degC).
        bottoms: column bottoms (F = MV 25, bottoms x 7-wide, reboiler T).
        F_scrub: (n,) scrub flow to the absorber, kmol/min (MV 15).
        F_vaporizer: (n,) liquid feed to the vaporizer, kmol/min (MV 26).
    """
    x = tank_composition(states)
    level = states[:, 2]
    T = states[:, 3]
    feed = mix(fresh_hac, bottoms, vapour=False)
    conc = liquid_molar_density(x)
    M = np.maximum(conc * level * WORKING_VOLUME, M_FLOOR)
    F_out = F_scrub + F_vaporizer
    dM = feed.F - F_out
    dx = (feed.F[:, None] * feed.x - F_out[:, None] * x - x * dM[:, None]) / M[:, None]
    cp = liquid_heat_capacity(x, T)
    dT = feed.F * (liquid_enthalpy(feed.x, feed.T) - liquid_enthalpy(x, T)) / (M * cp)
    dstates = np.stack([dx[:, c.VAC], dx[:, c.HAC], dM / (conc * WORKING_VOLUME), dT], axis=-1)
    return HacTankResult(
        dstates=dstates,
        scrub=Stream(F_scrub, x, T),
        to_vaporizer=Stream(F_vaporizer, x, T),
        x=x,
        level=level,
        T=T,
    )
