"""Feed-effluent heat exchanger (FEHE): effectiveness-NTU with lagged outlet temperatures.

Sources: W2 (Chen et al. 2003) §d p.6-7, Eq. 9 and Table 2 p.19; W3 ``ccode/FEHE.c`` (the
exchanger) and ``ccode/VAModel.c`` (its streams); research note §3.4.

Cold side: the recycle gas not bypassed (MV 19), to the vaporizer. Hot side: the reactor
effluent, to the separator. No holdup: the outlet temperatures are the steady e-NTU values,
passed through first-order lags of τ = 5 min (W3: "to simulate the temperature dynamics as a
first-order system"), which are the two states (W3 indices 244, 245).

- UA = UA_0 [(W_h/W_h,ref)^0.8 + (W_c/W_c,ref)^0.8] / 2, W mass flows in kg/min (W2 Eq. 9).
- C_c = F_c Σ x_c cp(T_c,in), C_h = F_h Σ x_h cp(T_h,in) (molar vapour cp at each inlet T, W3
  ``cp.c``); NTU = UA / C_c and C_r = C_c / C_h (W3 takes the cold side as C_min).
- Counter-current: ε = (1 − e^(−NTU(1−C_r))) / (1 − C_r e^(−NTU(1−C_r))), written in a form
  that cannot overflow for C_r > 1 and with the limit NTU/(1 + NTU) at C_r = 1 [ours].
- T_c,out = T_c,in + ε (T_h,in − T_c,in); T_h,out = T_h,in − C_r (T_c,out − T_c,in).
- dT_lag/dt = (T_out − T_lag) / τ for both sides.

UA_0: W3 uses 6483/60 = 108.05 kcal/(min °C) where W2 Table 2 prints 113.35 (research note §7);
the default here is W3's, with which W3's steady state was computed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam.streams import Stream

FloatArray = NDArray[np.float64]

N_STATES = 2
"""T_cold_out (W3 T_FEHEColdOut, index 244) and T_hot_out (W3 T_SEPIN, index 245)."""


def _equipment_w3(unit_op: str, item: str) -> float:
    """W3's number for an equipment datum where components.json gives one, else ``value``
    (private helper [ours]: ``constants.equipment`` returns W2's ``value``)."""
    for entry in cst._DATA["equipment"]:
        if entry["unit_op"] == unit_op and entry["item"] == item:
            return float(entry.get("w3_value", entry["value"]))
    raise KeyError((unit_op, item))


UA0_W3 = _equipment_w3("FEHE", "reference UA")
"""kcal/(min °C), W3's 6483/60 = 108.05 (W2 Table 2: 113.35)."""
W_COLD_REF = cst.equipment("FEHE", "reference cold-stream mass flow")
"""kg/min (W2 Table 2; W3 498.952)."""
W_HOT_REF = cst.equipment("FEHE", "reference hot-stream mass flow")
"""kg/min (W2 Table 2; W3 589.670)."""
UA_EXPONENT = cst.equipment("FEHE", "UA flow exponent")
TAU = cst.equipment("FEHE", "exit temperature lag")
"""min, outlet-temperature lag (W3 ``FEHE.c``)."""
_TINY = 1e-12
"""kcal/(min °C): floor on the heat-capacity flows so a stopped stream gives finite numbers."""


class FEHEResult(NamedTuple):
    """Derivatives and outputs of :func:`fehe` for a batch of n plants."""

    dstates: FloatArray
    """(n, 2) d/dt of [T_cold_out_lag, T_hot_out_lag], °C/min."""
    cold_out: Stream
    """Cold outlet to the vaporizer mixer, at the LAGGED temperature (as W3 passes it on)."""
    hot_out: Stream
    """Hot outlet to the separator, at the lagged temperature (W3 T_SEPIN)."""
    T_cold_out_ss: FloatArray
    """(n,) °C, un-lagged e-NTU cold outlet temperature."""
    T_hot_out_ss: FloatArray
    """(n,) °C, un-lagged hot outlet temperature."""
    duty: FloatArray
    """(n,) kcal/min transferred (un-lagged), ε C_c (T_h,in − T_c,in)."""
    UA: FloatArray
    """(n,) kcal/(min °C), the flow-corrected UA."""


def _molar_cp(x: FloatArray, T: FloatArray) -> FloatArray:
    """Σ x_i MW_i (a_i + b_i T), vapour, kcal/(kmol °C) (W3 ``cp.c``)."""
    return np.asarray(x @ (cst.MW * cst.CPV_A) + T * (x @ (cst.MW * cst.CPV_B)), dtype=np.float64)


def effectiveness(NTU: FloatArray, Cr: FloatArray) -> FloatArray:
    """Counter-current effectiveness (W2 Eq. 9), stable for any C_r >= 0 [ours].

    With a = NTU (1 − C_r) and E = e^(−|a|): ε = (1 − E)/(1 − C_r E) for a >= 0 and
    ε = (1 − E)/(C_r − E) for a < 0 (the same function, multiplied through by e^a); where
    |1 − C_r| < 1e-9 the limit NTU/(1 + NTU) is used.
    """
    a = NTU * (1.0 - Cr)
    E = np.exp(-np.abs(a))
    one_minus_E = -np.expm1(-np.abs(a))
    near = np.abs(1.0 - Cr) < 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        den = np.where(a >= 0.0, 1.0 - Cr * E, Cr - E)
        eps = one_minus_E / np.where(near, 1.0, den)
    return np.asarray(np.where(near, NTU / (1.0 + NTU), eps), dtype=np.float64)


def fehe(
    states: FloatArray,
    cold_in: Stream,
    hot_in: Stream,
    ua0: float = UA0_W3,
) -> FEHEResult:
    """Right-hand side and outlets of the FEHE (equations in the module docstring).

    states: (n, 2) lagged [T_cold_out, T_hot_out] (°C); cold_in: recycle gas to the FEHE
    (after the bypass split); hot_in: the reactor effluent; ua0: reference UA, kcal/(min °C).
    """
    w_cold = cold_in.F * (cold_in.x @ cst.MW)
    w_hot = hot_in.F * (hot_in.x @ cst.MW)
    UA = (
        ua0
        * (
            (np.maximum(w_hot, 0.0) / W_HOT_REF) ** UA_EXPONENT
            + (np.maximum(w_cold, 0.0) / W_COLD_REF) ** UA_EXPONENT
        )
        / 2.0
    )
    Cc = np.maximum(cold_in.F * _molar_cp(cold_in.x, cold_in.T), _TINY)
    Ch = np.maximum(hot_in.F * _molar_cp(hot_in.x, hot_in.T), _TINY)
    Cr = Cc / Ch
    eps = effectiveness(UA / Cc, Cr)
    dT_cold = eps * (hot_in.T - cold_in.T)
    T_cold_out = cold_in.T + dT_cold
    T_hot_out = hot_in.T - Cr * dT_cold
    dstates = np.stack([(T_cold_out - states[:, 0]), (T_hot_out - states[:, 1])], axis=1) / TAU
    return FEHEResult(
        dstates=dstates,
        cold_out=Stream(cold_in.F, cold_in.x, states[:, 0].copy()),
        hot_out=Stream(hot_in.F, hot_in.x, states[:, 1].copy()),
        T_cold_out_ss=T_cold_out,
        T_hot_out_ss=T_hot_out,
        duty=Cc * dT_cold,
        UA=UA,
    )
