"""Component constants, kinetics and equipment data of the VAM plant, loaded once from data.

Every number comes from ``simulator/data/vam_plant/components.json`` (each entry there carries
its source: W1 Tables 1-3 p.870, W2 Tables 1-2 pp.18-19, W3 ``ccode/VAModel.c``). Arrays are in
W3's component order O2, CO2, C2H4, C2H6, VAc, H2O, HAc (index 0..6).

Heat capacities are per kg (cp = a + b t, kcal/(kg degC), t in degC); multiply by ``MW`` for
molar values, as W3 ``ccode/enthalpy_7.c`` does.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

COMPONENTS: tuple[str, ...] = ("O2", "CO2", "C2H4", "C2H6", "VAc", "H2O", "HAc")
N_COMPONENTS = 7
O2, CO2, C2H4, C2H6, VAC, H2O, HAC = range(7)
LIQUIDS: tuple[int, int, int] = (VAC, H2O, HAC)
"""The three condensables; the column, decanter and HAc tank carry only these (W2 assumption
(1) p.3)."""
GASES: tuple[int, int, int, int] = (O2, CO2, C2H4, C2H6)


def _load(name: str) -> Any:
    text = (resources.files("opsynth.simulator") / "data" / "vam_plant" / name).read_text(
        encoding="utf-8"
    )
    return json.loads(text)


_DATA: dict[str, Any] = _load("components.json")
_COMPS: list[dict[str, Any]] = _DATA["components"]
if tuple(c["id"] for c in _COMPS) != COMPONENTS:
    raise RuntimeError("components.json: component order is not W3's O2..HAc")


def _arr(*keys: str) -> FloatArray:
    out = []
    for comp in _COMPS:
        node: Any = comp
        for key in keys:
            node = node[key]
        out.append(float(node["value"]))
    arr = np.array(out, dtype=np.float64)
    arr.setflags(write=False)
    return arr


MW: FloatArray = _arr("molecular_weight")
"""kg/kmol (W3 ``VAModel.c``)."""
SPG: FloatArray = _arr("liquid_specific_gravity")
"""Liquid specific gravity relative to water at 0 degC (W1 Table 2)."""
HVAP: FloatArray = _arr("heat_of_vaporisation")
"""Latent heat at 0 degC, kcal/kmol (W1 Table 2)."""
CPL_A: FloatArray = _arr("liquid_heat_capacity", "a")
CPL_B: FloatArray = _arr("liquid_heat_capacity", "b")
CPV_A: FloatArray = _arr("vapour_heat_capacity", "a")
CPV_B: FloatArray = _arr("vapour_heat_capacity", "b")
ANT_A: FloatArray = _arr("antoine", "A")
ANT_B: FloatArray = _arr("antoine", "B")
ANT_C: FloatArray = _arr("antoine", "C")
"""Antoine ln(Ps/psia) = A + B/(t + C), t in degC (W1 Table 3, C as in W3)."""
WILSON_V: FloatArray = _arr("wilson_molar_volume")
"""Wilson molar volumes, ml/mol (W2 Table 1)."""
WILSON_A: FloatArray = np.array(_DATA["wilson"]["a_ij"]["value"], dtype=np.float64)
"""Wilson energies a_ij, cal/mol, (7, 7); only VAc/H2O/HAc pairs non-zero (W2 Table 1)."""
WILSON_A.setflags(write=False)
WILSON_VR: FloatArray = WILSON_V[None, :] / WILSON_V[:, None]
"""V_j / V_i, (7, 7) (W3 ``VAModel.c`` VIJ)."""
WILSON_VR.setflags(write=False)

R_GAS: float = float(_DATA["wilson"]["gas_constant"]["value"])
"""1.987 cal/(mol K) = kcal/(kmol K) (W1 Eq. 5)."""
DENSITY_WATER = 999.0
"""kg/m3, water at 0 degC as W3 uses it for all liquid densities (``Vaporizer.c``)."""
T_REF_K = 273.16
"""K at 0 degC as W3 uses it (``VAModel.c`` T_ref)."""

# ----------------------------------------------------------------------------- kinetics
_KIN: dict[str, Any] = _DATA["kinetics"]
NU_R1: FloatArray = np.array(_KIN["nu_r1"]["value"], dtype=np.float64)
"""Stoichiometry of r1 (C2H4 + HAc + 1/2 O2 -> VAc + H2O), W1 Eq. 1."""
NU_R2: FloatArray = np.array(_KIN["nu_r2"]["value"], dtype=np.float64)
"""Stoichiometry of r2 (C2H4 + 3 O2 -> 2 CO2 + 2 H2O), W1 Eq. 2."""
K1: float = float(_KIN["r1"]["k1"]["value"])
E1_OVER_R: float = float(_KIN["r1"]["E1_over_R"]["value"])
K2: float = float(_KIN["r2"]["k2"]["value"])
E2_OVER_R: float = float(_KIN["r2"]["E2_over_R"]["value"])
DH_R1: float = float(_KIN["heat_of_reaction_r1"]["value"])
"""kcal/kmol VAc (W2 Table 2)."""
DH_R2: float = float(_KIN["heat_of_reaction_r2"]["value"])
"""kcal/kmol C2H4 (W2 Table 2)."""
TAU_ACTIVITY_W1: float = float(_KIN["catalyst_activity"]["tau"]["value"])
TAU_ACTIVITY_W3: float = float(_KIN["catalyst_activity"]["tau_w3"]["value"])

# ----------------------------------------------------------------------------- feeds
FRESH_O2_X: FloatArray = np.array([1.0, 0, 0, 0, 0, 0, 0])
"""Fresh O2 is pure O2 (W1 Table 7; W3 ``VAModel.c``)."""
FRESH_C2H4_X: FloatArray = np.array([0, 0, 0.999, 0.001, 0, 0, 0])
"""Fresh ethylene with 0.1 % ethane (W1 Table 7; W3 ``VAModel.c``)."""
FRESH_HAC_X: FloatArray = np.array([0, 0, 0, 0, 0, 0, 1.0])
FEED_T = 30.0
"""degC, all three fresh feeds (W1 Table 7; W3 ``VAModel.c``)."""
FRESH_C2H4_P_W3 = 128.0
"""psia, fresh C2H4 supply pressure in W3 (``VAModel.c``); W1 Table 7 gives 150 (research
note §7)."""
for _a in (FRESH_O2_X, FRESH_C2H4_X, FRESH_HAC_X):
    _a.setflags(write=False)

# ----------------------------------------------------------------------------- equipment
_EQUIPMENT: dict[tuple[str, str], Any] = {
    (e["unit_op"], e["item"]): e["value"] for e in _DATA["equipment"]
}


def equipment(unit_op: str, item: str) -> float:
    """One scalar equipment datum of components.json, e.g. ``equipment("separator", "UA")``."""
    value = _EQUIPMENT[(unit_op, item)]
    if isinstance(value, list):
        raise TypeError(f"{unit_op!r} / {item!r} is a list; use equipment_list()")
    return float(value)


def equipment_list(unit_op: str, item: str) -> FloatArray:
    """A list-valued equipment datum (e.g. the absorber's reference liquid flows) as an array."""
    value = _EQUIPMENT[(unit_op, item)]
    return np.atleast_1d(np.asarray(value, dtype=np.float64))
