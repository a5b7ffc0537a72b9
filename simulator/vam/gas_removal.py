"""Light units of the gas loop: stream mixers, the ideal gas removal, CO2 removal and purge.

No states. Sources: W2 §h-i p.9, W1 Eq. 11 p.873, W3 ``ccode/mixer.c``, ``Gas_Remove.c``,
``CO2_Remove.c``, ``ComponentSeparator.c``; research note §3.8.

- :func:`mix` (W3 ``mixer.c``): adiabatic mixing of two streams; the outlet temperature solves
  F h(x_out, T) = F1 h1 + F2 h2 (vapour or liquid enthalpy, a quadratic in T).
- :func:`gas_removal` (W3 ``Gas_Remove.c``; W2 assumption (1) p.3): an ideal splitter of the
  separator + absorber liquids. O2, CO2, C2H4, C2H6 go back to the compressor suction, VAc, H2O
  and HAc form the column feed; both at the inlet temperature.
- :func:`co2_removal` (W3 ``CO2_Remove.c``; W2 §h p.9): MV 17 of the absorber gas enters the
  CO2 removal, which takes out CO2 only, with efficiency
  Eff = 0.995 - 3.14e-3 (F - 6.4136) - 32.5 (y_CO2 - 0.013424), capped at 1 (W1 Eq. 11 in
  kmol/min as W3 codes it; W2 Eq. 14 prints 3.14e-6, a unit slip: research note §7).
  The purge (MV 18) has the composition of the CO2-removal exit (W3), the rest of the gas is
  mixed with the fresh C2H4 (MV 2) and split by the bypass ratio (MV 19) into the vaporizer
  bypass and the FEHE cold inlet.

Division guards [ours]: flows enter weighted averages with a 1e-30 kmol/min floor, so that an
empty stream (a lost feed, a closed valve) gives finite compositions and temperatures; at real
flows this changes nothing at double precision.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam.streams import FloatArray, Stream
from opsynth.simulator.vam.thermo import (
    liquid_enthalpy,
    liquid_temperature_from_enthalpy,
    vapour_enthalpy,
    vapour_temperature_from_enthalpy,
)

TINY = 1e-30
"""kmol/min, the flow floor of the weighted averages [ours]."""

_EFF = c.equipment_list("CO2 removal", "efficiency correlation")
EFF_0, EFF_SLOPE_F, EFF_F_REF, EFF_SLOPE_X, EFF_X_REF = (float(v) for v in _EFF)
"""CO2 removal efficiency correlation (W1 Eq. 11; W3 ``ComponentSeparator.c``)."""

_GAS = np.array([1.0, 1, 1, 1, 0, 0, 0])
_GAS.setflags(write=False)


def mix(a: Stream, b: Stream, vapour: bool) -> Stream:
    """Adiabatic mixer of two batched streams (W3 ``mixer.c``): F = F_a + F_b, x the
    flow-weighted mean, T from the mixture enthalpy (vapour or liquid)."""
    wa = a.F + TINY
    wb = b.F + TINY
    w = wa + wb
    x = (wa[:, None] * a.x + wb[:, None] * b.x) / w[:, None]
    if vapour:
        H = (wa * vapour_enthalpy(a.x, a.T) + wb * vapour_enthalpy(b.x, b.T)) / w
        T = vapour_temperature_from_enthalpy(x, H)
    else:
        h = (wa * liquid_enthalpy(a.x, a.T) + wb * liquid_enthalpy(b.x, b.T)) / w
        T = liquid_temperature_from_enthalpy(x, h)
    return Stream(a.F + b.F, x, T)


class GasRemovalResult(NamedTuple):
    gas: Stream
    """Light gases (O2, CO2, C2H4, C2H6) to the compressor suction."""
    liquid: Stream
    """VAc, H2O, HAc: the column feed (7-wide, gases zero)."""


def gas_removal(feed: Stream) -> GasRemovalResult:
    """Ideal split of the combined separator + absorber liquid (W3 ``Gas_Remove.c``)."""
    flows = feed.F[:, None] * feed.x
    gas_flows = flows * _GAS
    liq_flows = flows - gas_flows
    Fg = gas_flows.sum(axis=-1)
    Fl = liq_flows.sum(axis=-1)
    xg = gas_flows / (Fg + TINY)[:, None]
    xl = liq_flows / (Fl + TINY)[:, None]
    return GasRemovalResult(Stream(Fg, xg, feed.T), Stream(Fl, xl, feed.T))


def co2_removal_efficiency(F_co2: FloatArray, y_co2: FloatArray) -> FloatArray:
    """Fraction of the entering CO2 removed (W1 Eq. 11; W3 ``ComponentSeparator.c``): capped
    at 1 as W3 does, and at 0 from below [ours]."""
    eff = EFF_0 - EFF_SLOPE_F * (F_co2 - EFF_F_REF) - EFF_SLOPE_X * (y_co2 - EFF_X_REF)
    return np.clip(eff, 0.0, 1.0)


class Co2RemovalResult(NamedTuple):
    co2: Stream
    """Pure CO2 taken out by the CO2 removal."""
    purge: Stream
    """Purge (MV 18) at the CO2-removal exit composition."""
    recycle: Stream
    """Gas after the purge plus the fresh C2H4: the whole recycle (measurement 16 is its F,
    30-36 its composition)."""
    to_vaporizer: Stream
    """The bypass share (MV 19) straight to the vaporizer."""
    to_fehe: Stream
    """The rest, to the FEHE cold inlet."""
    efficiency: FloatArray
    """(n,) CO2 removal efficiency."""


def co2_removal(
    gas_in: Stream,
    F_co2: FloatArray,
    F_purge: FloatArray,
    fresh_c2h4: Stream,
    bypass: FloatArray,
) -> Co2RemovalResult:
    """CO2 removal, purge, fresh C2H4 addition and bypass split (W3 ``CO2_Remove.c``).

    Args:
        gas_in: absorber top gas.
        F_co2: (n,) gas flow into the CO2 removal, kmol/min (MV 17).
        F_purge: (n,) purge flow, kmol/min (MV 18).
        fresh_c2h4: fresh ethylene (F = MV 2; x 0.999/0.001 C2H4/C2H6, or the disturbed
            composition; T = 30 degC) (W3 ``VAModel.c``).
        bypass: (n,) fraction of the recycle sent round the FEHE to the vaporizer (MV 19).
    """
    n = gas_in.F.shape[0]
    y = gas_in.x
    eff = co2_removal_efficiency(F_co2, y[:, c.CO2])
    F_removed = F_co2 * y[:, c.CO2] * eff
    e_co2 = np.zeros((n, 7))
    e_co2[:, c.CO2] = 1.0
    # exit of the CO2 removal: its inlet minus the removed CO2
    exit_flows = F_co2[:, None] * y - F_removed[:, None] * e_co2
    y_exit = exit_flows / (F_co2 - F_removed + TINY)[:, None]
    F_rest = gas_in.F - F_removed - F_purge
    rest_flows = gas_in.F[:, None] * y - F_removed[:, None] * e_co2 - F_purge[:, None] * y_exit
    y_rest = rest_flows / (F_rest + TINY)[:, None]
    recycle = mix(Stream(F_rest, y_rest, gas_in.T), fresh_c2h4, vapour=True)
    F_bypass = recycle.F * bypass
    return Co2RemovalResult(
        co2=Stream(F_removed, e_co2, gas_in.T),
        purge=Stream(F_purge, y_exit, gas_in.T),
        recycle=recycle,
        to_vaporizer=Stream(F_bypass, recycle.x, recycle.T),
        to_fehe=Stream(recycle.F - F_bypass, recycle.x, recycle.T),
        efficiency=eff,
    )
