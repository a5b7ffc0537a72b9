"""Physical properties of the VAM components and the vapour pressure over V130's liquid.

Pure-component data: Luyben & Tyreus 1998, Tables 1-3 (S1 in the research note
``shared/research/vam-feed-section.md`` §4); molecular weights and Antoine C as in Chen's
public model (S3); Wilson molar volumes from Chen et al. 2003 (S2). Vapour: ideal gas;
liquid: Wilson activity coefficients, so ``y_i·P = x_i·γ_i·P_i^s(T)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

COMPONENTS: tuple[str, ...] = ("O2", "CO2", "C2H4", "C2H6", "VAc", "H2O", "HAc")
CONDENSABLES: tuple[str, ...] = ("VAc", "H2O", "HAc")

PSIA_TO_KPA = 6.894757  # kPa per psia
R_CAL = 1.987  # cal/(mol·K), gas constant as used with the Wilson energies (S1)

# Antoine constants, ln P[psia] = A + B / (T[degC] + C)   (S1 Table 3, C from S3)
ANTOINE: dict[str, tuple[float, float, float]] = {
    "O2": (9.2, 0.0, 273.16),
    "CO2": (7.937, 0.0, 273.16),
    "C2H4": (9.497, -313.0, 273.16),
    "C2H6": (9.497, -313.0, 273.16),
    "VAc": (12.6564, -2984.45, 226.66),
    "H2O": (14.6394, -3984.92, 233.426),
    "HAc": (14.5236, -4457.83, 258.45),
}

# Wilson molar volumes, ml/mol (S2)
MOLAR_VOLUME: dict[str, float] = {
    "O2": 64.178,
    "CO2": 37.400,
    "C2H4": 49.347,
    "C2H6": 52.866,
    "VAc": 101.564,
    "H2O": 18.01,
    "HAc": 61.445,
}

# Non-zero Wilson interaction energies a_ij, cal/mol (S1 Table 2); all others are zero.
WILSON_A: dict[tuple[str, str], float] = {
    ("VAc", "H2O"): 1384.6,
    ("VAc", "HAc"): -136.1,
    ("H2O", "VAc"): 2266.4,
    ("H2O", "HAc"): 670.7,
    ("HAc", "VAc"): 726.7,
    ("HAc", "H2O"): 230.6,
}

# Nominal V130 liquid composition, mole fractions (S3 steadystate.c, research note §3).
NOMINAL_LIQUID: dict[str, float] = {
    "O2": 6.6e-4,
    "CO2": 3.3e-4,
    "C2H4": 0.0135,
    "C2H6": 0.0049,
    "VAc": 0.0016,
    "H2O": 0.0271,
    "HAc": 0.9519,
}


def vapour_pressure_kpa(component: str, t_c: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Antoine vapour pressure of ``component`` in kPa at ``t_c`` in degC."""
    a, b, c = ANTOINE[component]
    return np.asarray(np.exp(a + b / (np.asarray(t_c) + c)) * PSIA_TO_KPA)


def wilson_gamma(x: NDArray[np.float64], t_c: float) -> NDArray[np.float64]:
    """Wilson activity coefficients γ_i (shape (7,)) for liquid mole fractions ``x`` at ``t_c``."""
    t_k = t_c + 273.15
    n = len(COMPONENTS)
    lam = np.empty((n, n))
    for i, ci in enumerate(COMPONENTS):
        for j, cj in enumerate(COMPONENTS):
            a_ij = WILSON_A.get((ci, cj), 0.0)
            lam[i, j] = MOLAR_VOLUME[cj] / MOLAR_VOLUME[ci] * np.exp(-a_ij / (R_CAL * t_k))
    s = lam @ x  # s_i = Σ_j x_j Λ_ij
    ln_gamma = 1.0 - np.log(s) - (lam * x[:, None] / s[:, None]).sum(axis=0)
    return np.asarray(np.exp(ln_gamma))


def condensable_pressure_kpa(t_c: float, liquid: dict[str, float] | None = None) -> float:
    """Σ over VAc, H2O, HAc of x_i·γ_i·P_i^s(T) in kPa: their partial pressure over the liquid."""
    comp = NOMINAL_LIQUID if liquid is None else liquid
    x = np.array([comp[c] for c in COMPONENTS])
    gamma = wilson_gamma(x, t_c)
    total = 0.0
    for i, c in enumerate(COMPONENTS):
        if c in CONDENSABLES:
            total += float(x[i] * gamma[i] * vapour_pressure_kpa(c, t_c))
    return total


@dataclass(frozen=True)
class CondensableTable:
    """ln p_c(T) tabulated on a uniform grid from the full Wilson/Antoine model.

    The liquid composition is held at its nominal value [assumption: V130's composition
    barely moves within an episode], so p_c depends on temperature alone; a fine table
    with linear interpolation of ln p_c is exact to ~1e-5 relative and costs a few
    arithmetic operations per evaluation, for one plant or a batch.
    """

    t0: float  # degC, first grid point
    dt: float  # K, grid spacing
    ln_pc: NDArray[np.float64]  # ln(kPa), shape (m,)

    @classmethod
    def build(cls, t_lo: float = 20.0, t_hi: float = 220.0, dt: float = 0.25) -> CondensableTable:
        """The table on this grid; built once per process (every model shares it read-only)."""
        return _condensable_table(t_lo, t_hi, dt)

    def __call__(self, t_c: NDArray[np.float64]) -> NDArray[np.float64]:
        """p_c in kPa at temperatures ``t_c`` (degC, any shape); clamped to the grid's ends."""
        # fmax/fmin map NaN (a diverged integration) to the grid's start; the model's domain
        # check reports it. (np.clip is avoided on this hot path: its wrapper costs more.)
        pos = np.fmin(np.fmax((t_c - self.t0) / self.dt, 0.0), len(self.ln_pc) - 1.000001)
        i = pos.astype(np.intp)
        frac = pos - i
        lo = self.ln_pc[i]
        return np.asarray(np.exp(lo + (self.ln_pc[i + 1] - lo) * frac))


@functools.cache
def _condensable_table(t_lo: float, t_hi: float, dt: float) -> CondensableTable:
    grid = np.arange(t_lo, t_hi + dt / 2, dt)
    values = np.array([np.log(condensable_pressure_kpa(float(t))) for t in grid])
    values.flags.writeable = False
    return CondensableTable(t0=t_lo, dt=dt, ln_pc=values)
