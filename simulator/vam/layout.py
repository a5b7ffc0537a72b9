"""Named slices of W3's 246-state vector and the order of the 26 MVs and 43 measurements.

State order as W3 ``ccode/VAModel.c`` maps ``states[]`` (research note §2). Within a unit the
order is W3's: "component-major" blocks (all sections' C_O2, then all C_CO2, ...) where W3 uses
them. C2H6 is never a state (by difference, or from the ideal-gas total in the reactor). The
column, decanter and HAc tank carry VAc and HAc only (H2O by difference).

MV order: W2 Appendix 1 = W3 ``steadystate.c`` mvs[] = ``reference.json`` manipulated_variables.
Measurement order: W2 Appendix 3 = W3 ``VAModel.c`` measurements[] = ``reference.json``
measurements.
"""

from __future__ import annotations

import json
from importlib import resources

N_STATES = 246
N_MVS = 26
N_MEASUREMENTS = 43

N_REACTOR_SECTIONS = 10
N_ABSORBER_STAGES = 8
N_COLUMN_TRAYS = 20

# ------------------------------------------------------------------ unit slices (W3 VAModel.c)
VAPORIZER = slice(0, 8)
"""x of O2, CO2, C2H4, VAc, H2O, HAc; level (fraction of 4 m3); T (degC)."""
REACTOR = slice(8, 78)
"""C_O2[10], C_CO2[10], C_C2H4[10], C_VAc[10], C_H2O[10], C_HAc[10] (kmol/m3, inlet first);
T[10] (degC)."""
SEPARATOR = slice(78, 94)
"""liquid x (O2, CO2, C2H4, VAc, H2O, HAc), level, T_L; vapour y (same six), P (psia), T_V."""
ABSORBER = slice(94, 166)
"""x_O2[8], x_CO2[8], x_C2H4[8], x_VAc[8], x_H2O[8], x_HAc[8], M[8] (kmol), T_L[8] (stage 0 =
bottom); base x (six), base level, base T."""
COLUMN = slice(166, 235)
"""x_VAc[20], x_HAc[20], M[20] (kmol; tray 0 = bottom); bottom x_VAc, x_HAc, level; organic
x_VAc, x_HAc, level; aqueous x_VAc, x_HAc, level."""
HAC_TANK = slice(235, 239)
"""x_VAc, x_HAc, level, T."""
LAGS = slice(239, 246)
"""First-order lagged outlet temperatures (below)."""

UNITS: dict[str, slice] = {
    "vaporizer": VAPORIZER,
    "reactor": REACTOR,
    "separator": SEPARATOR,
    "absorber": ABSORBER,
    "column": COLUMN,
    "hac_tank": HAC_TANK,
    "lags": LAGS,
}

# ------------------------------------------------------------------ single states
VAPORIZER_LEVEL = 6
VAPORIZER_T = 7
SEPARATOR_LEVEL = 84
SEPARATOR_TL = 85
SEPARATOR_P = 92
SEPARATOR_TV = 93
ABSORBER_BASE_LEVEL = 164
ABSORBER_BASE_T = 165
COLUMN_BOTTOM_LEVEL = 228
DECANTER_ORGANIC_LEVEL = 231
DECANTER_AQUEOUS_LEVEL = 234
HAC_TANK_LEVEL = 237
HAC_TANK_T = 238
T_VAP_HEATER_OUT = 239
"""Vaporizer heater outlet T, lag 2 min (W3 T_VapHeaterOut)."""
T_COMPRESSOR_COOLER_OUT = 240
"""Compressor cooler outlet = absorber gas inlet T, lag 2 min (W3 T_ABSIN_Gas)."""
T_CIRCULATION = 241
"""Absorber circulation cooler outlet T, lag 2 min (W3 T_Circulation)."""
T_SCRUB = 242
"""Absorber scrub cooler outlet T, lag 2 min (W3 T_Scrub)."""
T_DECANTER = 243
"""Decanter (condenser outlet) T, lag 2 min (W3 T_decanter)."""
T_FEHE_COLD_OUT = 244
"""FEHE cold outlet T, lag 5 min (W3 T_FEHEColdOut)."""
T_FEHE_HOT_OUT = 245
"""FEHE hot outlet = separator inlet T, lag 5 min (W3 T_SEPIN)."""

# ------------------------------------------------------------------ names
_SIX = ("O2", "CO2", "C2H4", "VAc", "H2O", "HAc")


def _state_names() -> tuple[tuple[str, str], ...]:
    """(our name, W3's name) for each of the 246 states."""
    out: list[tuple[str, str]] = []
    idx7 = (0, 1, 2, 4, 5, 6)
    out += [(f"vaporizer.x_{c}", f"x_vaporizer[{i}]") for c, i in zip(_SIX, idx7, strict=True)]
    out += [("vaporizer.level", "hup_vaporizer"), ("vaporizer.T", "T_vaporizer")]
    for c in (*_SIX, "T"):
        w3 = "T_reactor" if c == "T" else f"C_{c}"
        pre = "reactor.T" if c == "T" else f"reactor.C_{c}"
        out += [(f"{pre}[{k}]", f"{w3}[{k + 1}]") for k in range(N_REACTOR_SECTIONS)]
    out += [(f"separator.x_{c}", f"x_separator[{i}]") for c, i in zip(_SIX, idx7, strict=True)]
    out += [("separator.level", "hup_separator"), ("separator.T_L", "TL_separator")]
    out += [(f"separator.y_{c}", f"y_separator[{i}]") for c, i in zip(_SIX, idx7, strict=True)]
    out += [("separator.P", "P_separator"), ("separator.T_V", "TV_separator")]
    for c, i in zip(_SIX, idx7, strict=True):
        out += [(f"absorber.x_{c}[{k}]", f"x_absorber[{k}][{i}]") for k in range(N_ABSORBER_STAGES)]
    out += [(f"absorber.M[{k}]", f"M_absorber[{k}]") for k in range(N_ABSORBER_STAGES)]
    out += [(f"absorber.T_L[{k}]", f"TL_absorber[{k}]") for k in range(N_ABSORBER_STAGES)]
    out += [(f"absorber.base.x_{c}", f"x_base[{i}]") for c, i in zip(_SIX, idx7, strict=True)]
    out += [("absorber.base.level", "hup_base"), ("absorber.base.T", "T_base")]
    out += [(f"column.x_VAc[{k}]", f"x_column[{k}][0]") for k in range(N_COLUMN_TRAYS)]
    out += [(f"column.x_HAc[{k}]", f"x_column[{k}][2]") for k in range(N_COLUMN_TRAYS)]
    out += [(f"column.M[{k}]", f"M_column[{k}]") for k in range(N_COLUMN_TRAYS)]
    for part, w3 in (("bottom", "bottom"), ("organic", "organic"), ("aqueous", "aqueous")):
        out += [
            (f"column.{part}.x_VAc", f"x_{w3}[0]"),
            (f"column.{part}.x_HAc", f"x_{w3}[2]"),
            (f"column.{part}.level", f"hup_{w3}"),
        ]
    out += [
        ("hac_tank.x_VAc", "x_HAcTank[0]"),
        ("hac_tank.x_HAc", "x_HAcTank[2]"),
        ("hac_tank.level", "hup_HAcTank"),
        ("hac_tank.T", "T_HAcTank"),
    ]
    out += [
        ("lag.T_vaporizer_heater_out", "T_VapHeaterOut"),
        ("lag.T_compressor_cooler_out", "T_ABSIN_Gas"),
        ("lag.T_circulation_cooler_out", "T_Circulation"),
        ("lag.T_scrub_cooler_out", "T_Scrub"),
        ("lag.T_decanter", "T_decanter"),
        ("lag.T_fehe_cold_out", "T_FEHEColdOut"),
        ("lag.T_fehe_hot_out", "T_SEPIN"),
    ]
    return tuple(out)


_NAMES = _state_names()
STATE_NAMES: tuple[str, ...] = tuple(n for n, _ in _NAMES)
"""Our name of each of the 246 states, e.g. ``reactor.T[9]`` (0-based section/stage/tray)."""
W3_STATE_NAMES: tuple[str, ...] = tuple(w for _, w in _NAMES)
"""W3's variable for each state as ``VAModel.c`` names it (``T_reactor[10]`` is 1-based)."""
STATE_INDEX: dict[str, int] = {n: i for i, n in enumerate(STATE_NAMES)}

MV_NAMES: tuple[str, ...] = (
    "F_O2",
    "F_C2H4",
    "F_HAc",
    "Q_vaporizer",
    "F_vaporizer",
    "Q_heater",
    "T_shell_reactor",
    "F_separator_liquid",
    "T_jacket_separator",
    "F_separator_vapour",
    "Q_compressor_cooler",
    "F_absorber_liquid",
    "F_circulation",
    "Q_circulation_cooler",
    "F_scrub",
    "Q_scrub_cooler",
    "F_CO2_removal",
    "F_purge",
    "bypass",
    "F_reflux",
    "Q_reboiler",
    "Q_condenser",
    "F_organic",
    "F_aqueous",
    "F_bottom",
    "F_vaporizer_liquid",
)
"""The 26 MVs in W2 Appendix 1 / W3 order (W3 VAModel.c's variable meaning)."""
MV_INDEX: dict[str, int] = {n: i for i, n in enumerate(MV_NAMES)}

_REF = json.loads(
    (resources.files("opsynth.simulator") / "data" / "vam_plant" / "reference.json").read_text(
        encoding="utf-8"
    )
)
MV_TAGS: tuple[str, ...] = tuple(m["tag"] for m in _REF["manipulated_variables"])
"""Proposed tag of each MV, App. 1 order (reference.json), e.g. ``FV102`` for MV 1."""
MEASUREMENT_TAGS: tuple[str, ...] = tuple(m["tag"] for m in _REF["measurements"])
"""Tag of each of the 43 measurements, App. 3 order (reference.json), e.g. ``PC131.PV``."""
MEASUREMENT_INDEX: dict[str, int] = {t: i for i, t in enumerate(MEASUREMENT_TAGS)}

if len(MV_TAGS) != N_MVS or len(MEASUREMENT_TAGS) != N_MEASUREMENTS:
    raise RuntimeError("reference.json: not 26 MVs and 43 measurements")
if len(STATE_NAMES) != N_STATES or len(set(STATE_NAMES)) != N_STATES:
    raise RuntimeError("state layout: names are not 246 unique entries")
