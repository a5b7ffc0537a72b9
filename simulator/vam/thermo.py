"""Thermodynamics of the VAM plant: Antoine, Wilson, enthalpies, densities, bubble point, flash.

Sources: W1 §3 pp.869-870 (Eqs. 5-6, Tables 1-3), W2 §a p.4, W3 ``ccode/enthalpy_7.c``,
``enthalpy_3.c``, ``gamma_wilson_7.c``, ``gamma_wilson_3.c``, ``bubpt_column.c``,
``Beta_Separator.c``, ``Vaporizer.c``; research note ``docs/research/vam-plant-model.md`` §3.1, §4.

Everything is batched over leading axes; the last axis holds the components. By default that is
all seven (O2, CO2, C2H4, C2H6, VAc, H2O, HAc). Functions that take ``comps`` also work on a
subset, e.g. ``comps=LIQUIDS`` = (4, 5, 6) for the column's VAc/H2O/HAc arrays: the constants
(and the Wilson matrix, W3 ``gamma_wilson_3.c``) are then restricted to that subset.

Wilson (W3 ``gamma_wilson_7.c``): Lambda_ij = (V_j/V_i) exp(-a_ij/(R (t + 273.16))). The a_ij of
the light gases are zero but their molar-volume ratios are not, so W3's gases do NOT get
gamma = 1; we follow W3 (its steady state was computed that way).

Iterations are a FIXED number of steps with no data-dependent control flow: the same inputs
give the same outputs bit for bit.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator.vam import constants as c

FloatArray = NDArray[np.float64]
Comps = tuple[int, ...] | None
LIQUIDS = c.LIQUIDS


class _Props(NamedTuple):
    mw: FloatArray
    spg: FloatArray
    hvap: FloatArray
    cpl_a: FloatArray
    cpl_b: FloatArray
    cpv_a: FloatArray
    cpv_b: FloatArray
    ant_a: FloatArray
    ant_b: FloatArray
    ant_c: FloatArray
    vr: FloatArray
    a: FloatArray
    # precomputed for speed: mixture properties are (..., k) @ (k, m) products
    hv_coef: FloatArray
    """(k, 3): H_V = y @ [hvap, MW a_V, MW b_V / 2] . [1, T, T^2]."""
    hl_coef: FloatArray
    """(k, 2): h_L = x @ [MW a_L, MW b_L / 2] . [T, T^2]."""
    cpl_coef: FloatArray
    """(k, 2): cp_L = x @ [MW a_L, MW b_L] . [1, T]."""
    cpv_coef: FloatArray
    """(k, 2): cp_V = y @ [MW a_V, MW b_V] . [1, T]."""
    mw_spg: FloatArray
    """(k,) MW / SG, kg/kmol per density ratio."""
    vr_t: FloatArray
    """(k, k) transpose of V_j / V_i."""
    liq: slice
    """Positions (in the subset, contiguous) of the components with a non-zero Wilson a_ij."""
    dense: bool
    """True when every component of the subset is in that block (the column's 3)."""
    a_r: FloatArray
    """(k, k) Wilson a_ij / R (K)."""
    a_liq: FloatArray
    """(m, m) their Wilson energies / R (K)."""
    vr_liq: FloatArray
    """(m, m) their molar-volume ratios."""
    vr_rows: FloatArray
    """(m, k) the rows of V_j / V_i of those components."""


@lru_cache(maxsize=8)
def _props(comps: Comps) -> _Props:
    idx = np.arange(7) if comps is None else np.asarray(comps, dtype=np.intp)
    mw = c.MW[idx]
    vr = c.WILSON_VR[np.ix_(idx, idx)]
    a = c.WILSON_A[np.ix_(idx, idx)]
    nz = np.nonzero((a != 0).any(axis=0) | (a != 0).any(axis=1))[0]
    if nz.size == 0 or not np.array_equal(nz, np.arange(nz[0], nz[-1] + 1)):
        raise ValueError(f"Wilson block of components {comps} is not contiguous")
    liq = slice(int(nz[0]), int(nz[-1]) + 1)
    out = _Props(
        mw,
        c.SPG[idx],
        c.HVAP[idx],
        c.CPL_A[idx],
        c.CPL_B[idx],
        c.CPV_A[idx],
        c.CPV_B[idx],
        c.ANT_A[idx],
        c.ANT_B[idx],
        c.ANT_C[idx],
        vr,
        a,
        np.stack([c.HVAP[idx], mw * c.CPV_A[idx], 0.5 * mw * c.CPV_B[idx]], axis=1),
        np.stack([mw * c.CPL_A[idx], 0.5 * mw * c.CPL_B[idx]], axis=1),
        np.stack([mw * c.CPL_A[idx], mw * c.CPL_B[idx]], axis=1),
        np.stack([mw * c.CPV_A[idx], mw * c.CPV_B[idx]], axis=1),
        mw / c.SPG[idx],
        np.ascontiguousarray(vr.T),
        liq,
        nz.size == len(idx),
        a / c.R_GAS,
        a[liq, liq] / c.R_GAS,
        np.ascontiguousarray(vr[liq, liq]),
        np.ascontiguousarray(vr[liq, :]),
    )
    for arr in out:
        if isinstance(arr, np.ndarray):
            arr.setflags(write=False)
    return out


def _f(a: ArrayLike) -> FloatArray:
    return np.asarray(a, dtype=np.float64)


def _dot(x: FloatArray, coef: FloatArray) -> FloatArray:
    """x (..., k) times a constant (k, m) or (k,). numpy's einsum loops, not BLAS: a row's
    result does not depend on how many rows are in the batch (BLAS matmul picks different
    kernels for different batch sizes, which changes the last bit) [ours]."""
    if coef.ndim == 1:
        return np.einsum("...i,i->...", x, coef)
    return np.einsum("...i,ij->...j", x, coef)


# --------------------------------------------------------------------------- pure properties
def vapour_pressure(T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Antoine vapour pressures (..., k) in psia at T (...,) degC: ln Ps = A + B/(T + C) (W1
    Table 3)."""
    p = _props(comps)
    t = _f(T)[..., None]
    return np.exp(p.ant_a + p.ant_b / (t + p.ant_c))


def _wilson_dense(
    x: FloatArray, inv_t: FloatArray, p: _Props, slope: bool
) -> tuple[FloatArray, FloatArray | None]:
    """Wilson on a subset whose pairs all interact (the column's VAc/H2O/HAc)."""
    lam = p.vr * np.exp(-p.a_r * inv_t[..., None, None])
    s = np.einsum("...ij,...j->...i", lam, x)
    w = x / s
    term = np.einsum("...k,...ki->...i", w, lam)
    g: FloatArray = np.exp(1.0 - np.log(s) - term)
    if not slope:
        return g, None
    dlam = lam * (p.a_r * (inv_t * inv_t)[..., None, None])
    ds = np.einsum("...ij,...j->...i", dlam, x)
    dterm = np.einsum("...k,...ki->...i", w, dlam) - np.einsum("...k,...ki->...i", w * ds / s, lam)
    dlng: FloatArray = -ds / s - dterm
    return g, dlng


def _wilson(
    x: FloatArray, T: FloatArray, comps: Comps, slope: bool
) -> tuple[FloatArray, FloatArray | None]:
    """Wilson g and, if ``slope``, d ln g / dT.

    L = V_r * E with E_ij = exp(-a_ij / (R T_K)); E = 1 wherever a_ij = 0 (every pair with a
    light gas), so L = V_r + D with D = V_r (E - 1) non-zero only on the VAc/H2O/HAc block:
    S = x V_r^T + D x and sum_k w_k L_ki = w V_r + w D, a constant matrix product plus a
    (..., 3, 3) correction (the same numbers as the full formula, with 3x3 exponentials).
    """
    p = _props(comps)
    inv_t = 1.0 / (T + c.T_REF_K)
    if p.dense:
        return _wilson_dense(x, inv_t, p, slope)
    liq = p.liq
    E = np.exp(-p.a_liq * inv_t[..., None, None])
    D = p.vr_liq * (E - 1.0)
    x_l = x[..., liq]
    s = _dot(x, p.vr_t)
    s[..., liq] += np.einsum("...ij,...j->...i", D, x_l)
    w = x / s
    w_l = w[..., liq]
    term = _dot(w, p.vr)
    term[..., liq] += np.einsum("...k,...ki->...i", w_l, D)
    g: FloatArray = np.exp(1.0 - np.log(s) - term)
    if not slope:
        return g, None
    # dL_ij/dT = L_ij a_ij / (R T_K^2), non-zero only on the block
    dlam = (p.vr_liq * E) * (p.a_liq * (inv_t * inv_t)[..., None, None])
    ds_l = np.einsum("...ij,...j->...i", dlam, x_l)
    u_l = w_l * ds_l / s[..., liq]
    # sum_k u_k L_ki over the block rows k (u = 0 elsewhere): u V_r[liq, :] + (u D on the block)
    uL = _dot(u_l, p.vr_rows)
    uL[..., liq] += np.einsum("...k,...ki->...i", u_l, D)
    dterm = -uL
    dterm[..., liq] += np.einsum("...k,...ki->...i", w_l, dlam)
    dlng: FloatArray = -dterm
    dlng[..., liq] -= ds_l / s[..., liq]
    return g, dlng


def gamma_wilson(x: ArrayLike, T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Wilson activity coefficients (..., k) of liquid x (..., k) at T (...,) degC (W1 Eq. 5).

    ln g_i = 1 - ln S_i - sum_k x_k L_ki / S_k, S_i = sum_j L_ij x_j,
    L_ij = (V_j/V_i) exp(-a_ij / (R (T + 273.16))) (W3 ``gamma_wilson_7.c``).
    """
    return _wilson(_f(x), _f(T), comps, slope=False)[0]


def gamma_wilson_dT(
    x: ArrayLike, T: ArrayLike, comps: Comps = None
) -> tuple[FloatArray, FloatArray]:
    """Wilson g (..., k) and d ln g / dT (..., k) in 1/degC, analytic [ours]."""
    g, dlng = _wilson(_f(x), _f(T), comps, slope=True)
    assert dlng is not None
    return g, dlng


def k_values(x: ArrayLike, T: ArrayLike, P: ArrayLike, comps: Comps = None) -> FloatArray:
    """Equilibrium ratios K_i = g_i(x, T) Ps_i(T) / P (..., k); ideal vapour (W1 p.869)."""
    return gamma_wilson(x, T, comps) * vapour_pressure(T, comps) / _f(P)[..., None]


def bubble_pressure(
    x: ArrayLike, T: ArrayLike, comps: Comps = None
) -> tuple[FloatArray, FloatArray]:
    """Bubble pressure P = sum x g Ps (psia) and vapour y = x g Ps / P at a known T (W2 Eq. 5;
    W3 ``Vaporizer.c``). Explicit: no iteration."""
    xx = _f(x)
    pp = xx * gamma_wilson(xx, T, comps) * vapour_pressure(T, comps)
    P = pp.sum(axis=-1)
    return P, pp / P[..., None]


def liquid_enthalpy(x: ArrayLike, T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Liquid mixture enthalpy, kcal/kmol, reference liquid at 0 degC:
    sum x_i MW_i (a_i T + b_i T^2/2) (W1 Eq. 6; W3 ``enthalpy_7.c``)."""
    p = _props(comps)
    t = _f(T)
    a = _dot(_f(x), p.hl_coef)
    result: FloatArray = t * (a[..., 0] + t * a[..., 1])
    return result


def vapour_enthalpy(y: ArrayLike, T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Vapour mixture enthalpy, kcal/kmol: sum y_i (dHvap_i + MW_i (a_i T + b_i T^2/2)) (W1
    Eq. 6; W3 ``enthalpy_7.c``)."""
    p = _props(comps)
    t = _f(T)
    a = _dot(_f(y), p.hv_coef)
    result: FloatArray = a[..., 0] + t * (a[..., 1] + t * a[..., 2])
    return result


def liquid_heat_capacity(x: ArrayLike, T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Liquid molar heat capacity sum x_i MW_i (a_i + b_i T), kcal/(kmol degC) (W3
    ``Vaporizer.c``)."""
    a = _dot(_f(x), _props(comps).cpl_coef)
    result: FloatArray = a[..., 0] + _f(T) * a[..., 1]
    return result


def vapour_heat_capacity(y: ArrayLike, T: ArrayLike, comps: Comps = None) -> FloatArray:
    """Vapour molar heat capacity sum y_i MW_i (a_i + b_i T), kcal/(kmol degC)."""
    a = _dot(_f(y), _props(comps).cpv_coef)
    result: FloatArray = a[..., 0] + _f(T) * a[..., 1]
    return result


def liquid_molar_density(x: ArrayLike, comps: Comps = None) -> FloatArray:
    """Liquid molar density 999 / sum x_i MW_i / SG_i, kmol/m3 (W3 ``Vaporizer.c``; water at
    0 degC taken as 999 kg/m3)."""
    result: FloatArray = c.DENSITY_WATER / _dot(_f(x), _props(comps).mw_spg)
    return result


def molar_mass(x: ArrayLike, comps: Comps = None) -> FloatArray:
    """Mixture molar mass sum x_i MW_i, kg/kmol."""
    result: FloatArray = _dot(_f(x), _props(comps).mw)
    return result


# --------------------------------------------------------------------------- T from enthalpy
def _quadratic_root(a2: FloatArray, a1: FloatArray, c0: FloatArray) -> FloatArray:
    """Root T of a2 T^2 + a1 T + c0 = 0 that tends to -c0/a1 as a2 -> 0.

    This is W3's (-a1 + sqrt(a1^2 - 4 a2 c0)) / (2 a2), written as -2 c0 / (a1 + sqrt(D)) so
    that it stays finite for a2 = 0; a negative discriminant (where W3 only prints an error)
    is clamped to 0 and a zero denominator (no heat capacity) gives T = 0 [ours].
    """
    disc = np.maximum(a1 * a1 - 4.0 * a2 * c0, 0.0)
    den = a1 + np.sqrt(disc)
    # an empty composition (x = 0, e.g. a stream with no flow) has no heat capacity: T = 0
    return -2.0 * c0 / np.where(den == 0.0, 1.0, den)


def vapour_temperature_from_enthalpy(y: ArrayLike, H: ArrayLike, comps: Comps = None) -> FloatArray:
    """T (degC) with vapour_enthalpy(y, T) = H: the quadratic of W3 ``VAModel.c`` (heater and
    compressor cooler outlets), closed form and guarded."""
    a = _dot(_f(y), _props(comps).hv_coef)
    return _quadratic_root(a[..., 2], a[..., 1], a[..., 0] - _f(H))


def liquid_temperature_from_enthalpy(x: ArrayLike, h: ArrayLike, comps: Comps = None) -> FloatArray:
    """T (degC) with liquid_enthalpy(x, T) = h (closed-form quadratic, guarded)."""
    a = _dot(_f(x), _props(comps).hl_coef)
    return _quadratic_root(a[..., 1], a[..., 0], -_f(h))


# --------------------------------------------------------------------------- bubble point
class BubblePoint(NamedTuple):
    T: FloatArray
    """(...,) bubble temperature, degC."""
    y: FloatArray
    """(..., k) vapour x g Ps / P at T (not renormalised: sums to 1 + residual)."""
    residual: FloatArray
    """(...,) sum(y) - 1 at T: the health signal of the fixed-step solve."""


def bubble_point_temperature(
    x: ArrayLike,
    P: ArrayLike,
    T0: ArrayLike,
    iterations: int = 6,
    comps: Comps = LIQUIDS,
    max_step: float = 40.0,
    w3_slope: bool = False,
) -> BubblePoint:
    """Bubble temperature at pressure P (psia) by a FIXED number of Newton steps from T0.

    As W3 ``bubpt_column.c``: f(T) = sum x g(x, T) Ps(T) - P with g re-evaluated each step.
    W3's slope uses the Antoine part only (d Ps/dT = -B Ps/(T + C)^2) and iterates to
    |sum y - 1| < 1e-10 (at most 100 passes). Here the slope by default also carries the
    analytic d ln g/dT [ours], so that a FIXED ``iterations`` Newton steps from a warm start
    reach W3's tolerance (the root is the same; ``w3_slope=True`` restores W3's slope). Each
    step is limited to +-max_step degC [ours]; then one evaluation at the final T gives y and
    the residual. Default components: the column's VAc/H2O/HAc.
    """
    p = _props(comps)
    xx = _f(x)
    Pa = _f(P)
    T = np.array(np.broadcast_to(_f(T0), xx.shape[:-1]), dtype=np.float64)
    for _ in range(iterations):
        ps = vapour_pressure(T, comps)
        g, dlng = _wilson(xx, T, comps, slope=not w3_slope)
        pp = xx * g * ps
        f = pp.sum(axis=-1) - Pa
        dln = -p.ant_b / (T[..., None] + p.ant_c) ** 2
        if dlng is not None:
            dln = dln + dlng
        slope = (pp * dln).sum(axis=-1)
        T = T - np.clip(f / slope, -max_step, max_step)
    pp = xx * gamma_wilson(xx, T, comps) * vapour_pressure(T, comps)
    y = pp / Pa[..., None]
    return BubblePoint(T, y, y.sum(axis=-1) - 1.0)


# --------------------------------------------------------------------------- flash
class Flash(NamedTuple):
    beta: FloatArray
    """(...,) vapour fraction of the feed, in [0, 1]."""
    x: FloatArray
    """(..., k) liquid z / (1 + beta (K - 1))."""
    y: FloatArray
    """(..., k) vapour K x."""
    residual: FloatArray
    """(...,) sum(x) - sum(y) at the final beta and K (W3 ``Beta_Separator.c``'s error)."""


def flash(
    z: ArrayLike,
    T: ArrayLike,
    P: ArrayLike,
    beta0: ArrayLike,
    outer: int = 2,
    inner: int = 4,
    x0: ArrayLike | None = None,
    comps: Comps = None,
) -> Flash:
    """Isothermal flash of feed z (..., k) at T (degC) and P (psia): FIXED steps.

    K = g(x, T) Ps(T) / P (W3 ``Beta_Separator.c``). ``outer`` updates of g (at the current
    liquid x, first at ``x0``, default z), each followed by ``inner`` Newton steps on the
    Rachford-Rice function f(b) = sum z (K-1)/(1 + b (K-1)), f' = -sum z (K-1)^2/(1+b(K-1))^2,
    with b clamped to [0, 1] after every step (research note §4; W3 instead iterates
    b <- b - 0.1 (sum x - sum y) to 1e-10 with no bound). Because f is decreasing, a feed
    below its bubble point is driven to b = 0 and one above its dew point to b = 1.

    x and y are not renormalised: (1 - b) x + b y = z holds exactly for any b, so the flash
    conserves every component even when not fully converged; sum x - sum y is the residual.
    """
    zz = _f(z)
    Tt = _f(T)
    beta = np.clip(np.array(np.broadcast_to(_f(beta0), zz.shape[:-1]), dtype=np.float64), 0.0, 1.0)
    ps = vapour_pressure(Tt, comps) / _f(P)[..., None]
    x = zz if x0 is None else _f(x0)
    K = ps
    for _ in range(outer):
        K = gamma_wilson(x, Tt, comps) * ps
        km1 = K - 1.0
        for _ in range(inner):
            den = 1.0 + beta[..., None] * km1
            f = (zz * km1 / den).sum(axis=-1)
            df = -(zz * km1 * km1 / (den * den)).sum(axis=-1)
            beta = np.clip(beta - f / df, 0.0, 1.0)
        x = zz / (1.0 + beta[..., None] * km1)
    y = K * x
    return Flash(beta, x, y, x.sum(axis=-1) - y.sum(axis=-1))
