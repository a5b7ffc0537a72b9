"""Azeotropic distillation column, reboiler, condenser and decanter of the VAM plant.

Sources: W2 §j p.9 (column, decanter) and Table 2 p.20 (equipment), W1 §5.5 p.876 (the
quasi-steady vapour energy balance), W3 ``ccode/Column.c``, ``bubpt_column.c``,
``enthalpy_3.c``, ``gamma_wilson_3.c``; research note ``docs/research/vam-plant-model.md``
§3.9 and §4. The HAc tank, which W3 ``Column.c`` also integrates, is not here (its own module).

The column carries only VAc, H2O and HAc (W2 assumption (1) p.3): its 3-component arrays use
index 0..2 = VAc, H2O, HAc, and H2O is always 1 - VAc - HAc. The plant-level streams it takes
and returns are 7-wide (O2 .. HAc), with zeros for the light gases.

States (n, 69), W3's within-unit order (``VAModel.c`` states 166-234):

====== ============================================================================
0-19   x_VAc on trays 1..20 (counted from the bottom)
20-39  x_HAc on trays 1..20
40-59  liquid holdup M on trays 1..20, kmol
60-62  column base (reboiler sump): x_VAc, x_HAc, level (fraction of 5.66 m3)
63-65  decanter organic phase: x_VAc, x_HAc, level (fraction of 1.7 m3)
66-68  decanter aqueous phase: x_VAc, x_HAc, level (fraction of 1.7 m3)
====== ============================================================================

The decanter temperature (W3 state 243, one of the first-order lags) is passed separately and
its derivative returned as ``dlag_decanter``.

Equations (W3 ``Column.c``; W2 §j):

- Tray pressures are fixed, P_i = 29.4 - 0.6 i psia (i = 0 the bottom tray, 18 psia at the
  top); the reboiler is at 30 psia. T_i and y_i follow from the bubble point at (P_i, x_i),
  3-component Wilson (W3 ``bubpt_column.c``, ``gamma_wilson_3.c``), here by a FIXED number of
  Newton steps warm-started from the previous call's temperatures (``T_guess``, (n, 21): the 20
  trays bottom to top, then the base), all 21 bubble points of all n plants in one array. W3
  starts every call from one fixed profile and iterates to 1e-10.
- Tray hydraulics: L_i = L0_i + (M_i - M0)/tau, tau = 0.1 min, M0 = 2.3 kmol, L0 = 8.7947
  kmol/min on trays 1-15 and 4.9741 above (W2 Table 2; W3 ``VAModel.c``).
- Vapour flows from the quasi-steady energy balance (dU/dt ignored, W1 p.876):
  H_B V_B = Q_R + h_1 L_1 - h_B L_B and H_n V_n = h_{n+1} L_{n+1} + H_{n-1} V_{n-1} - h_n L_n
  (+ h_F F on the feed tray 15; h_21 L_21 = the reflux at the decanter temperature). W3 runs
  this recursion tray by tray; it telescopes [ours] to
  H_n V_n = H_B V_B - h_1 L_1 + h_{n+1} L_{n+1} + h_F F [n >= 15], which we evaluate for all
  trays at once (the same numbers, no loop).
- Total and component balances on each tray, the base (outflows L_B = MV 25 and the boil-up),
  the organic phase (reflux MV 20 and product MV 23) and the aqueous phase (MV 24), as W3:
  levels change by dM/(c V_work), compositions by (sum F_in x_in - F_out x - x dM)/(c V) with
  c = 999 / sum x MW/SG the molar density of the vessel's liquid (the change of c is ignored,
  as in W3).
- Condenser (duty MV 22): all the top vapour condenses; the decanter temperature target solves
  h_L(y_20, T) = H_V(y_20, T_20) - Q_C / V_20 (a quadratic, W3 ``Column.c``) and the decanter
  temperature follows it with a 2 min lag (W2 assumption (7) p.4).
- Decanter: constant partition coefficients K = x_org/x_aq = 395 (VAc), 0.05 (H2O), 1 (HAc)
  (W2 Table 2); the organic fraction beta of the condensate z = y_20 solves the Rachford-Rice
  equation sum z_i (K_i - 1)/(1 + beta (K_i - 1)) = 0, which multiplied out is (at most) a
  quadratic in beta, solved in closed form [ours] (W3: a relaxed fixed point to 1e-10 and a 6x6
  LU solve for the phase compositions). x_aq = z/(1 + beta (K - 1)), x_org = K x_aq. The
  organic phase flow is beta V_20, the aqueous (1 - beta) V_20.

Guards [ours], all inactive at W3's steady state: the bubble-point vapour is renormalised to
sum 1 (so the component balances add up to the total balance exactly even before the Newton
steps have converged; W3 converges to 1e-10, where this changes nothing); liquid and vapour
flows are clipped at 0 (a tray below M0 - tau L0 = 1.8 kmol stops draining instead of
flowing backwards, a column without boil-up has V = 0); holdups in the composition
denominators are floored (``_M_FLOOR``, ``_LEVEL_FLOOR``); beta is clipped to [0, 1] and the
phase compositions renormalised (single liquid phase outside the two-phase region); when the
top vapour vanishes (loss of column feed, no boil-up) the decanter receives nothing, its
compositions are still the closed-form split of y_20 (no singular solve), and the decanter
temperature is held (its target is undefined with V_20 = 0); the condenser target is floored
at ``T_CONDENSATE_MIN``; the pumped outflows and the boil-up fall to 0 as their vessel runs
dry (``LEVEL_DRY``). With these, an open-loop loss of column feed at W3's fixed MVs (Euler,
h = 0.02 min) stays finite for 60 min: the organic phase, then the base run dry (~9 and
~20 min), the boil-up dies away, the trays keep the holdup M0 - tau L0 at which they stop
draining; without the guards (W3's equations) the same run goes non-finite within 10 min.

At W3's steady state (``steady_state.json``, the column feed formed as W3 does) the bubble
points give, trays 1-20 from the bottom [ours, computed: W2 Fig. 3 is a plot only, research
note §8]: 132.06, 126.86, 122.93, 119.13, 110.02, 96.88, 91.65, 90.13, 89.28, 88.51, 87.72,
86.92, 86.09, 85.25, 84.38, 80.04, 78.18, 76.95, 75.94, 75.02 degC, the reboiler 137.18 degC;
tray 5 is App. 3's 110 degC (TC205) within 0.02 %, the condenser target 45.835 against the
decanter's 45.845 degC, the boil-up 10.05 kmol/min, the top vapour 6.650 kmol/min, beta 0.8745.

Stiffness [ours, finite-difference Jacobian at W3's steady state]: the fastest mode is
-43 /min (VAc on the lower trays, where it is far more volatile than the liquid), then -34,
-24, -15 /min; the three levels integrate (eigenvalues ~0, the MVs being fixed flows), so
explicit Euler needs h < 0.046 min. W3's steady state drifts open loop by about +0.011 degC/min
on tray 5 and +8e-5 /min in the organic level (it is not exactly steady).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import thermo
from opsynth.simulator.vam.streams import Stream

FloatArray = NDArray[np.float64]

# ----------------------------------------------------------------------------- equipment
N_TRAYS = int(c.equipment("column", "theoretical stages"))
"""20 theoretical stages (W2 Table 2 p.20)."""
FEED_TRAY = int(c.equipment("column", "feed stage (from bottom)"))
"""Feed on stage 15 from the bottom (W2 Table 2 p.20); index FEED_TRAY - 1 in the arrays."""
N_STATES = 3 * N_TRAYS + 9
"""69 column states (W3 ``VAModel.c`` states 166-234)."""
P_BOTTOM_TRAY = c.equipment("column", "bottom pressure")
P_TOP_TRAY = c.equipment("column", "top pressure")
P_REBOILER = c.equipment("column", "reboiler pressure")
TRAY_PRESSURES: FloatArray = P_BOTTOM_TRAY - (P_BOTTOM_TRAY - P_TOP_TRAY) / (
    N_TRAYS - 1
) * np.arange(N_TRAYS, dtype=np.float64)
"""psia, bottom to top: 29.4 - 0.6 i (W3 ``VAModel.c``)."""
TRAY_PRESSURES.setflags(write=False)
BUBBLE_PRESSURES: FloatArray = np.append(TRAY_PRESSURES, P_REBOILER)
"""The 21 bubble-point pressures: the trays bottom to top, then the reboiler (30 psia)."""
BUBBLE_PRESSURES.setflags(write=False)
M0 = c.equipment("column", "tray holdup (reference)")
TAU_HYD = c.equipment("column", "hydraulic time constant")
_L0_BELOW, _L0_ABOVE = c.equipment_list("column", "reference liquid flow below / above the feed")
L0: FloatArray = np.where(np.arange(N_TRAYS) < FEED_TRAY, _L0_BELOW, _L0_ABOVE).astype(np.float64)
"""kmol/min, trays 1-15 then 16-20 (W3 ``VAModel.c``)."""
L0.setflags(write=False)
V_BASE = c.equipment("column", "base working level volume")
V_ORGANIC = c.equipment("decanter", "organic working level volume")
V_AQUEOUS = c.equipment("decanter", "aqueous working level volume")
K_DECANTER: FloatArray = np.array(
    [
        c.equipment("decanter", "partition coefficient VAc (organic/aqueous)"),
        c.equipment("decanter", "partition coefficient H2O"),
        c.equipment("decanter", "partition coefficient HAc"),
    ]
)
"""Organic/aqueous partition coefficients of VAc, H2O, HAc (W2 Table 2 p.20)."""
K_DECANTER.setflags(write=False)
TAU_DECANTER = c.equipment(
    "heaters and coolers",
    "exit temperature lag (vaporizer heater, compressor cooler, circulation cooler, "
    "scrub cooler, condenser)",
)
"""2 min lag of the decanter (condenser outlet) temperature (W2 assumption (7) p.4)."""

T_GUESS_W3: FloatArray = np.array(
    [131, 121, 106, 96, 93, 92, 91, 90, 89, 88, 88, 87, 86, 85, 84, 80, 78, 77, 76, 75, 130],
    dtype=np.float64,
)
"""W3's starting profile (``VAModel.c`` T_Column, trays bottom to top) and reboiler guess
(``Column.c``, 130 degC): a cold start for ``T_guess``, up to 23 degC off at W3's steady
state. Converge it once with ``initial_column_temperatures`` (20 steps); afterwards pass the
previous call's ``T_column``."""
T_GUESS_W3.setflags(write=False)

NEWTON_STEPS = 4
"""Default fixed number of warm-started bubble-point Newton steps per call (research note §4
suggests 4-6). With the analytic slope, 4 steps from temperatures 10 degC off reach
|sum y - 1| ~ 1e-13 (3 steps: 3e-7; W3's Antoine-only slope would need ~8)."""
T_CONDENSATE_MIN = 0.0
"""degC, floor of the condenser outlet target [ours]: with the duty far above what the vapour
can give up, W3's quadratic has no root (W3 prints an error and goes on)."""
LEVEL_DRY = 0.01
"""Level (fraction of the working volume) below which the pumped outflows of the base (MV 25)
and of the decanter phases (MVs 20, 23, 24), and the boil-up, fall linearly to 0 at an empty
vessel [ours]: a pump cannot draw from an empty drum nor a reboiler boil a dry sump. W3 draws
the MV flows regardless, which drives the level negative and the compositions to infinity (an
open-loop loss of column feed empties the organic phase in ~9 min). Inactive above 1 % level,
far below W2's 10 % limit."""
_V_EPS = 1e-9
"""kmol/min: below this top vapour the decanter temperature is held [ours]."""
_M_FLOOR = 1e-6
"""kmol, floor of the tray holdups in the composition denominators [ours]."""
_LEVEL_FLOOR = 1e-6
"""Floor of the vessel levels in the composition denominators [ours]."""

_LIQ = c.LIQUIDS


# ----------------------------------------------------------------------------- bubble point
_P3 = np.array(list(_LIQ), dtype=np.intp)
_ANT_A3 = c.ANT_A[_P3]
_ANT_B3 = c.ANT_B[_P3]
_ANT_C3 = c.ANT_C[_P3]
_VR3 = c.WILSON_VR[np.ix_(_P3, _P3)]
_WA3 = c.WILSON_A[np.ix_(_P3, _P3)]
_OFF = np.array([1, 2, 3, 5, 6, 7], dtype=np.intp)
"""Flat indices of the off-diagonal entries of a 3x3 matrix."""
if np.any(np.diag(_WA3) != 0.0) or np.any(np.diag(_VR3) != 1.0):
    raise RuntimeError("column: the Wilson diagonal is not Lambda_ii = 1 (a_ii = 0)")
_VR6 = _VR3.reshape(9)[_OFF][:, None]
_WA6 = _WA3.reshape(9)[_OFF][:, None]
_WA3N = _WA3[:, :, None]
_ANT_A3N1 = 1.0 + _ANT_A3[:, None]
_ANT_B3N = _ANT_B3[:, None]
_ANT_C3N = _ANT_C3[:, None]


def _bubble_point3(
    x: FloatArray,
    P: FloatArray,
    T0: FloatArray,
    steps: int,
    max_step: float = 40.0,
    w3_slope: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """Fixed-step bubble point of the VAc/H2O/HAc liquid x (3, N) at P (N,), from T0 (N,).

    The iteration of ``thermo.bubble_point_temperature`` (W3 ``bubpt_column.c``: Newton on
    f(T) = sum x g Ps - P, g re-evaluated every step; each step limited to +-max_step degC),
    written with the components on the leading axis (one exp for the six off-diagonal Lambda,
    Lambda_ii = 1, one for the three x g Ps per step), because the column solves 21 of them
    per plant per call [ours, for speed, ~2x thermo's general form; the tests check that both
    agree].
    The slope carries the analytic d ln g/dT as thermo's does [ours], so a few steps from a
    warm start converge quadratically; ``w3_slope=True`` gives W3's Antoine-only slope (linear
    convergence, ~30x per step here). Wilson as W3 ``gamma_wilson_3.c``.

    Returns (T (N,), partial pressures x g Ps (3, N) at the final T, psia).
    """
    T = T0
    pp = x
    for it in range(steps + 1):
        tk = T + c.T_REF_K
        inv_rt = 1.0 / (c.R_GAS * tk)
        lam9 = np.ones((9, T.shape[0]))  # Lambda_ii = 1: only the 6 off-diagonals need exp
        lam9[_OFF] = _VR6 * np.exp(_WA6 * -inv_rt)
        lam = lam9.reshape(3, 3, -1)
        s = np.einsum("ijn,jn->in", lam, x)
        w = x / s
        t = np.einsum("kn,kin->in", w, lam)
        dtc = T + _ANT_C3N
        # x_i g_i Ps_i = (x_i / S_i) exp(1 - t_i + A_i + B_i/(T + C_i))
        pp = w * np.exp(_ANT_A3N1 - t + _ANT_B3N / dtc)
        if it == steps:
            break
        f = pp.sum(axis=0) - P
        dln = -_ANT_B3N / (dtc * dtc)
        if not w3_slope:
            # dL_ij/dT = L_ij a_ij / (R T_K^2)
            dlam = lam * (_WA3N * (inv_rt / tk))
            ds = np.einsum("ijn,jn->in", dlam, x)
            u = w * ds / s
            dterm = np.einsum("kn,kin->in", w, dlam) - np.einsum("kn,kin->in", u, lam)
            dln = dln - ds / s - dterm
        slope = (pp * dln).sum(axis=0)
        T = T - np.clip(f / slope, -max_step, max_step)
    return T, pp


# ----------------------------------------------------------------------------- result
class ColumnResult(NamedTuple):
    """Derivatives and every outlet and measured quantity of the column and decanter."""

    dstates: FloatArray
    """(n, 69) d/dt of the column states, per minute."""
    dlag_decanter: FloatArray
    """(n,) d/dt of the decanter temperature lag state (W3 state 243), degC/min."""
    T_column: FloatArray
    """(n, 21) bubble temperatures, degC: trays 1..20 bottom to top, then the base. Pass it
    back as the next call's ``T_guess`` (a warm start, not integrated)."""
    bubble_residual: FloatArray
    """(n, 21) sum(y) - 1 of each bubble point after the fixed Newton steps (health signal)."""
    y: FloatArray
    """(n, 21, 3) vapour compositions (VAc, H2O, HAc) leaving the trays and the base."""
    L: FloatArray
    """(n, 20) liquid flows leaving trays 1..20 (downwards), kmol/min."""
    V: FloatArray
    """(n, 20) vapour flows leaving trays 1..20 (upwards); V[:, -1] goes to the condenser."""
    V_boilup: FloatArray
    """(n,) vapour from the reboiler, kmol/min."""
    T_decanter_target: FloatArray
    """(n,) condenser outlet temperature the decanter lag follows, degC."""
    beta: FloatArray
    """(n,) organic fraction of the condensate (W3 ``beta_out``)."""
    x_organic_in: FloatArray
    """(n, 3) organic phase composition formed by the split of the condensate."""
    x_aqueous_in: FloatArray
    """(n, 3) aqueous phase composition formed by the split."""
    organic_in: FloatArray
    """(n,) organic phase flow into the decanter's organic side, kmol/min."""
    aqueous_in: FloatArray
    """(n,) aqueous phase flow into the aqueous side, kmol/min."""
    organic_product: Stream
    """Organic product (MV 23; less only if the organic phase is nearly empty, ``LEVEL_DRY``)
    at the organic state composition and the decanter T."""
    reflux: Stream
    """Reflux (MV 20, same cut-back), same composition and temperature as the product."""
    aqueous_product: Stream
    """Aqueous product (MV 24, same cut-back) at the aqueous composition and the decanter T."""
    bottoms: Stream
    """Column bottoms (MV 25, same cut-back on the base level) at the base composition and
    the reboiler temperature (to the HAc tank)."""
    level_base: FloatArray
    """(n,) base level, fraction of 5.66 m3 (measurement 21, LC200)."""
    level_organic: FloatArray
    """(n,) organic level, fraction of 1.7 m3 (measurement 18, LC211)."""
    level_aqueous: FloatArray
    """(n,) aqueous level, fraction of 1.7 m3 (measurement 19, LC212)."""
    T_control_tray: FloatArray
    """(n,) temperature of tray 5 from the bottom (W3 measurement 22 = T_Column[4], TC205)."""


# ----------------------------------------------------------------------------- helpers
def _three(xa: FloatArray, xc: FloatArray) -> FloatArray:
    """(..., 3) VAc, H2O, HAc from the two stored fractions, H2O by difference (W3)."""
    return np.stack([xa, 1.0 - xa - xc, xc], axis=-1)


def _seven(x3: FloatArray) -> FloatArray:
    """(n, 7) plant-wide composition with zeros for the four light gases."""
    out = np.zeros((*x3.shape[:-1], 7), dtype=np.float64)
    out[..., list(_LIQ)] = x3
    return out


def decanter_split(
    z: FloatArray, K: FloatArray = K_DECANTER
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Two-liquid split of z (n, 3) with constant partition coefficients K (3,), closed form.

    Rachford-Rice in the organic fraction b, f(b) = sum z_i k_i / (1 + b k_i) with k = K - 1
    (W2 §j p.9, W3 ``Column.c``), times prod_j (1 + b k_j) is the polynomial
    a2 b^2 + a1 b + a0 with a2 = k1 k2 k3 sum z, a1 = sum z_i k_i (sum k - k_i), a0 = sum z_i k_i
    [ours]; with K_HAc = 1 it is linear. With all K > 0 the poles -1/k lie outside [0, 1]
    and f decreases, so f has at most one root in [0, 1], the root of the polynomial there,
    taken from the stable pair q/a2 and a0/q, q = -(a1 + sign(a1) sqrt(a1^2 - 4 a2 a0))/2.
    If f(0) <= 0 the condensate is one aqueous phase (b = 0), if f(1) >= 0 one organic phase
    (b = 1). x_aq = z/(1 + b k), x_org = K x_aq, each renormalised (a no-op inside the
    two-phase region, where both already sum to sum z).

    Returns (beta (n,), x_organic (n, 3), x_aqueous (n, 3)).
    """
    zz = np.asarray(z, dtype=np.float64)
    KK = np.asarray(K, dtype=np.float64)
    k = KK - 1.0
    coef = np.stack([np.full(3, float(np.prod(k))), k * (k.sum() - k), k, k / KK], axis=1)
    a2, a1, a0, f1 = np.moveaxis(zz @ coef, -1, 0)  # f(0) = a0, f(1) = sum z k / K
    disc = np.sqrt(np.maximum(a1 * a1 - 4.0 * a2 * a0, 0.0))
    q = -0.5 * (a1 + np.where(a1 >= 0.0, disc, -disc))
    q = np.where(np.abs(q) > 1e-300, q, 1e-300)
    root_a = a0 / q
    root_b = q / np.where(a2 != 0.0, a2, 1.0)  # a2 = 0: linear, root_a is the root
    beta = np.where((root_a >= 0.0) & (root_a <= 1.0), root_a, root_b)
    beta = np.where(a0 <= 0.0, 0.0, np.where(f1 >= 0.0, 1.0, beta))
    beta = np.clip(beta, 0.0, 1.0)
    x_aq = zz / (1.0 + beta[..., None] * k)
    x_org = K * x_aq
    x_aq = x_aq / x_aq.sum(axis=-1, keepdims=True)
    x_org = x_org / x_org.sum(axis=-1, keepdims=True)
    return beta, x_org, x_aq


def condensate_temperature(y: FloatArray, h: FloatArray) -> FloatArray:
    """T (degC) with h_L(y, T) = h for the 3-component condensate, floored at
    ``T_CONDENSATE_MIN`` (W3 ``Column.c`` decanter quadratic; closed form guarded by
    ``thermo.liquid_temperature_from_enthalpy``)."""
    T = thermo.liquid_temperature_from_enthalpy(y, h, comps=_LIQ)
    return np.maximum(T, T_CONDENSATE_MIN)


def initial_column_temperatures(states: FloatArray, iterations: int = 20) -> FloatArray:
    """(n, 21) converged bubble temperatures at the column states, from W3's starting profile:
    the ``T_guess`` for the first call."""
    s = np.asarray(states, dtype=np.float64)
    x = _liquid_compositions(s)
    n = x.shape[0]
    xt = np.ascontiguousarray(np.moveaxis(x, -1, 0)).reshape(3, -1)
    P_all = np.broadcast_to(BUBBLE_PRESSURES, (n, N_TRAYS + 1)).reshape(-1)
    T0 = np.broadcast_to(T_GUESS_W3, (n, N_TRAYS + 1)).reshape(-1)
    T, _ = _bubble_point3(xt, P_all, T0, iterations)
    return T.reshape(n, N_TRAYS + 1)


def _liquid_compositions(s: FloatArray) -> FloatArray:
    """(n, 21, 3): the 20 trays bottom to top, then the base."""
    nt = N_TRAYS
    x_trays = _three(s[:, 0:nt], s[:, nt : 2 * nt])
    x_base = _three(s[:, 3 * nt], s[:, 3 * nt + 1])
    return np.concatenate([x_trays, x_base[:, None, :]], axis=1)


# ----------------------------------------------------------------------------- the unit
def column(
    states: FloatArray,
    T_decanter: FloatArray,
    feed: Stream,
    reflux: FloatArray,
    reboiler_duty: FloatArray,
    condenser_duty: FloatArray,
    organic_product: FloatArray,
    aqueous_product: FloatArray,
    bottoms: FloatArray,
    T_guess: FloatArray,
    newton_steps: int = NEWTON_STEPS,
    bubble_from: NDArray[np.intp] | None = None,
) -> ColumnResult:
    """Right-hand side of the column, reboiler, condenser and decanter (W3 ``Column.c``).

    Args:
        states: (n, 69) column states in W3's order (module docstring).
        T_decanter: (n,) decanter temperature lag state (W3 state 243), degC.
        feed: column feed from the gas removal (7-wide; only its VAc/H2O/HAc fractions are
            used, as W3 does: the gas removal leaves no light gas in it), liquid at feed.T.
        reflux: (n,) MV 20, kmol/min (organic phase back to tray 20).
        reboiler_duty: (n,) MV 21, kcal/min.
        condenser_duty: (n,) MV 22, kcal/min (heat removed).
        organic_product: (n,) MV 23, kmol/min.
        aqueous_product: (n,) MV 24, kmol/min.
        bottoms: (n,) MV 25, kmol/min.
        T_guess: (n, 21) warm start of the bubble temperatures (trays bottom to top, base);
            the previous call's ``T_column``.
        newton_steps: fixed number of bubble-point Newton steps.
        bubble_from: (n,) optional: row j takes its 21 bubble points from row
            ``bubble_from[j]``, which the caller guarantees has the same liquid compositions
            (trays and base) and ``T_guess`` (so the same bits); only the rows with
            ``bubble_from[j] == j`` are solved. The plant's finite-difference Jacobian uses it
            for the stacked copies whose perturbation leaves the column's compositions alone
            (95 of 106 colours) [ours, for speed].

    Returns:
        ColumnResult; pure function of its inputs (no mutation, fixed work).
    """
    s = np.asarray(states, dtype=np.float64)
    n = s.shape[0]
    nt = N_TRAYS
    f = FEED_TRAY - 1
    QR = np.asarray(reboiler_duty, dtype=np.float64)
    QC = np.asarray(condenser_duty, dtype=np.float64)
    Td = np.asarray(T_decanter, dtype=np.float64)

    # --- states
    x_all = _liquid_compositions(s)  # (n, 21, 3)
    x = x_all[:, :nt]
    x_b = x_all[:, nt]
    M = s[:, 2 * nt : 3 * nt]
    lev_b = s[:, 3 * nt + 2]
    x_o = _three(s[:, 3 * nt + 3], s[:, 3 * nt + 4])
    lev_o = s[:, 3 * nt + 5]
    x_a = _three(s[:, 3 * nt + 6], s[:, 3 * nt + 7])
    lev_a = s[:, 3 * nt + 8]

    # --- pumped outflows: an MV flow, cut back only when its vessel runs dry [ours]
    avail_o = np.clip(lev_o / LEVEL_DRY, 0.0, 1.0)
    avail_b = np.clip(lev_b / LEVEL_DRY, 0.0, 1.0)
    LR = np.asarray(reflux, dtype=np.float64) * avail_o
    LO = np.asarray(organic_product, dtype=np.float64) * avail_o
    LA = np.asarray(aqueous_product, dtype=np.float64) * np.clip(lev_a / LEVEL_DRY, 0.0, 1.0)
    LB = np.asarray(bottoms, dtype=np.float64) * avail_b

    # --- bubble points: 20 trays and the reboiler in one (n, 21) solve
    xt = np.ascontiguousarray(np.moveaxis(x_all, -1, 0)).reshape(3, -1)
    P_all = np.broadcast_to(BUBBLE_PRESSURES, (n, nt + 1)).reshape(-1)
    T0_flat = np.asarray(T_guess, dtype=np.float64).reshape(-1)
    if bubble_from is None:
        T_flat, pp = _bubble_point3(xt, P_all, T0_flat, newton_steps)
    else:
        src = np.asarray(bubble_from, dtype=np.intp)
        own = np.flatnonzero(src == np.arange(n))
        trays = np.arange(nt + 1)
        solve = (own[:, None] * (nt + 1) + trays).reshape(-1)
        T_own, pp_own = _bubble_point3(xt[:, solve], P_all[solve], T0_flat[solve], newton_steps)
        where = np.empty(n, dtype=np.intp)
        where[own] = np.arange(own.size)
        gather = (where[src][:, None] * (nt + 1) + trays).reshape(-1)
        T_flat, pp = T_own[gather], pp_own[:, gather]
    T_all = T_flat.reshape(n, nt + 1)
    pp_all = np.moveaxis(pp.reshape(3, n, nt + 1), 0, -1)
    p_sum = pp_all.sum(axis=-1)
    residual = p_sum / BUBBLE_PRESSURES - 1.0
    y_all = pp_all / p_sum[..., None]
    h_all = thermo.liquid_enthalpy(x_all, T_all, comps=_LIQ)
    H_all = thermo.vapour_enthalpy(y_all, T_all, comps=_LIQ)
    y, y_b = y_all[:, :nt], y_all[:, nt]
    hL, HV = h_all[:, :nt], H_all[:, :nt]
    h_b, H_b = h_all[:, nt], H_all[:, nt]

    # --- feed, reflux enthalpies
    FL = np.asarray(feed.F, dtype=np.float64)
    x_F = np.asarray(feed.x, dtype=np.float64)[:, list(_LIQ)]
    h_F = thermo.liquid_enthalpy(x_F, feed.T, comps=_LIQ)
    h_R = thermo.liquid_enthalpy(x_o, Td, comps=_LIQ)

    # --- hydraulics and the quasi-steady energy balance (telescoped W3 recursion)
    L = np.maximum(L0 + (M - M0) / TAU_HYD, 0.0)
    HB_VB = np.maximum(QR + hL[:, 0] * L[:, 0] - LB * h_b, 0.0) * avail_b  # dry sump: no boil-up
    V_B = HB_VB / H_b
    hL_up = np.concatenate([(hL * L)[:, 1:], (h_R * LR)[:, None]], axis=1)  # h_{n+1} L_{n+1}
    feed_term = np.where(np.arange(nt) >= f, 1.0, 0.0) * (h_F * FL)[:, None]
    V = np.maximum((HB_VB - hL[:, 0] * L[:, 0])[:, None] + hL_up + feed_term, 0.0) / HV

    # --- tray balances
    L_in = np.concatenate([L[:, 1:], LR[:, None]], axis=1)
    x_in = np.concatenate([x[:, 1:], x_o[:, None, :]], axis=1)
    V_in = np.concatenate([V_B[:, None], V[:, :-1]], axis=1)
    y_in = np.concatenate([y_b[:, None, :], y[:, :-1]], axis=1)
    F_tray = np.zeros((n, nt), dtype=np.float64)
    F_tray[:, f] = FL
    dM = L_in - L + V_in - V + F_tray
    dMx = (
        (L_in[..., None] * x_in - L[..., None] * x)
        + (V_in[..., None] * y_in - V[..., None] * y)
        + F_tray[..., None] * x_F[:, None, :]
    )
    dx = (dMx - x * dM[..., None]) / np.maximum(M, _M_FLOOR)[..., None]

    # --- base (reboiler sump)
    c_b = thermo.liquid_molar_density(x_b, comps=_LIQ)
    dM_b = L[:, 0] - LB - V_B
    dlev_b = dM_b / (c_b * V_BASE)
    dx_b = (
        L[:, 0, None] * x[:, 0] - LB[:, None] * x_b - V_B[:, None] * y_b - x_b * dM_b[:, None]
    ) / (c_b * np.maximum(lev_b, _LEVEL_FLOOR) * V_BASE)[:, None]

    # --- condenser and decanter temperature lag
    V_top = V[:, -1]
    y_top = y[:, -1]
    live = V_top > _V_EPS
    h_cond = H_all[:, nt - 1] - QC / np.where(live, V_top, 1.0)
    T_target = np.where(live, condensate_temperature(y_top, h_cond), Td)
    dTd = (T_target - Td) / TAU_DECANTER

    # --- decanter split and phase balances
    beta, x_org_in, x_aq_in = decanter_split(y_top)
    F_org = beta * V_top
    F_aq = V_top - F_org
    c_o = thermo.liquid_molar_density(x_o, comps=_LIQ)
    dM_o = F_org - LR - LO
    dlev_o = dM_o / (c_o * V_ORGANIC)
    dx_o = (F_org[:, None] * x_org_in - (LR + LO)[:, None] * x_o - x_o * dM_o[:, None]) / (
        c_o * np.maximum(lev_o, _LEVEL_FLOOR) * V_ORGANIC
    )[:, None]
    c_a = thermo.liquid_molar_density(x_a, comps=_LIQ)
    dM_a = F_aq - LA
    dlev_a = dM_a / (c_a * V_AQUEOUS)
    dx_a = (F_aq[:, None] * x_aq_in - LA[:, None] * x_a - x_a * dM_a[:, None]) / (
        c_a * np.maximum(lev_a, _LEVEL_FLOOR) * V_AQUEOUS
    )[:, None]

    dstates = np.concatenate(
        [
            dx[..., 0],
            dx[..., 2],
            dM,
            np.stack(
                [
                    dx_b[:, 0],
                    dx_b[:, 2],
                    dlev_b,
                    dx_o[:, 0],
                    dx_o[:, 2],
                    dlev_o,
                    dx_a[:, 0],
                    dx_a[:, 2],
                    dlev_a,
                ],
                axis=1,
            ),
        ],
        axis=1,
    )
    x_o7 = _seven(x_o)
    return ColumnResult(
        dstates=dstates,
        dlag_decanter=dTd,
        T_column=T_all,
        bubble_residual=residual,
        y=y_all,
        L=L,
        V=V,
        V_boilup=V_B,
        T_decanter_target=T_target,
        beta=beta,
        x_organic_in=x_org_in,
        x_aqueous_in=x_aq_in,
        organic_in=F_org,
        aqueous_in=F_aq,
        organic_product=Stream(LO, x_o7, Td),
        reflux=Stream(LR, x_o7.copy(), Td),
        aqueous_product=Stream(LA, _seven(x_a), Td),
        bottoms=Stream(LB, _seven(x_b), T_all[:, nt]),
        level_base=lev_b,
        level_organic=lev_o,
        level_aqueous=lev_a,
        T_control_tray=T_all[:, 4],
    )
