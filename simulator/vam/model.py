"""The whole VAM plant: W3's flowsheet wiring all units into one batched right-hand side.

:func:`rhs` maps W3's 246 states, 26 MVs, the disturbances and the warm-start auxiliaries to
d(states)/dt and the 43 measurements, as W3 ``ccode/VAModel.c`` wires the units (research note
§2, §3). Everything is batched over n plants, pure (inputs are not modified) and of fixed work,
so the same inputs give the same outputs bit for bit and row i of a batch equals plant i alone.

Flowsheet, in W3's order (``VAModel.c``):

1. Separator liquid (MV 8) + absorber base liquid (MV 12) -> liquid mixer -> ideal gas removal
   (``gas_removal``): light gases to the compressor suction, VAc/H2O/HAc to the column.
2. Compressor: separator vapour (MV 10) + those gases; discharge pressure = absorber pressure;
   cooler (MV 11) with its 2-min lag (state 240) (``compressor``, helper B).
3. Absorber with the HAc-tank liquid as scrub (MV 15) and its two cooler lags (states 241-242)
   (``absorber``, helper C).
4. CO2 removal (MV 17), purge (MV 18), fresh C2H4 (MV 2) and the FEHE bypass split (MV 19)
   (``gas_removal.co2_removal``).
5. Vaporizer bubble point, heater (MV 6) and its lag (state 239); the heater outlet mixed with
   fresh O2 (MV 1) is the reactor feed at the vaporizer pressure (``vaporizer``).
6. Reactor (MV 7) (``reactor``, helper B); its effluent is the FEHE hot inlet.
7. FEHE (states 244-245) (``fehe``, helper B): the cold outlet, mixed with the bypass gas, is the
   vaporizer gas feed; the vaporizer liquid feed is the HAc-tank liquid (MV 26).
8. Separator at T_jacket + 5 (MV 9) (``separator``, helper B).
9. Column, reboiler (MV 21), condenser (MV 22, decanter lag state 243), decanter, reflux
   (MV 20), products (MV 23, 24), bottoms (MV 25) (``column``, helper D), then the HAc tank with
   the fresh HAc (MV 3) (``hac_tank``).

Disturbances (``disturbances.json``; W3 ``VAModel.c`` disturbance IDs 1-7), all batched:

- ``c2h6_in_c2h4``: C2H6 fraction of the fresh ethylene (0.001; ID 1 sets 0.003);
- ``hac_feed``, ``o2_feed``: multipliers on the fresh HAc (MV 3; ID 3 = 0) and O2 (MV 1; ID 4 = 0)
  flows actually delivered;
- ``column_feed``: multiplier on the liquid pump of the gas removal. W3 (ID 2) deletes the column
  feed; here [ours, research note §6.5] the pump stops: the separator and absorber liquid
  outflows (MV 8, MV 12) are multiplied by it too, so no liquid vanishes and their levels rise;
- ``analyser_organic``, ``analyser_bottoms``, ``analyser_gas``: 1 = on line, 0 = the analyser
  reads 0 as W3 writes it (IDs 5-7: measurements 24-26, 27-29, 30-36);
- ``c2h4_supply_pressure``: psia of the fresh-ethylene header. W3 carries 128 psia but never
  uses it (MV 2 is a flow). Here [ours] MV 2 is the flow PCV101 passes at the base-case
  pressures (W1 Table 7's 150 psia header, the loop at W3's steady absorber pressure); at other
  header or loop pressures the same opening passes MV 2 * phi(P_supply, P_loop) / phi(150,
  P_loop,0), with phi = Y p1 sqrt(x) the ISA gas-valve shape (choked at x = F_gamma x_T) of the
  feed-section model (``FeedSectionModel._valve_shape``, same gamma and x_T). A falling header
  pressure (MAL03) thus needs more opening for the same flow, and no forward dP gives no flow.

Equipment and instrument faults (``simulator/vam/scenarios.py`` drives them; every field below
is optional, ``None`` = normal, so code that builds :class:`Disturbances` without them is
unchanged) [all ours]:

- ``mv_stuck`` (n, 26): NaN = the final element follows its controller; a number = the element
  is stuck there (engineering units of the MV: a stuck valve passes that flow or duty whatever
  the controller asks). ``mv_factor`` (n, 26): multiplier on what each element delivers
  (1 = normal; e.g. the vaporizer liquid inlet +20 %, W3s ID 4, is MV 26 x 1.2). Applied as
  delivered = (stuck if set else controller output) x factor, before the flowsheet uses it.
- ``compressor_head`` (n,): fraction of the compressor's pressure rise (degradation): the
  discharge (= absorber) pressure is P_sep + f (P_out - P_sep). The discharge temperature and
  the cooler are left at the undegraded compression (a second-order effect).
- ``separator_cooling`` (n,): fraction of the separator jacket's duty still removed
  (cooling-water loss). W3 removes a constant Q = UA (T_flash - T_jacket) = 5 UA and flashes at
  T_jacket + 5 whatever the jacket does; the duty not removed, (1 - f) Q, stays in the drum
  (added to the feed's enthalpy, so the liquid warms). The flash split itself is W3's (set by
  MV 9). (A hook on the flash temperature instead makes W3's liquid T fall, since there the
  extra vapour's latent heat comes out of the liquid at constant Q.)
- ``reactor_cooling`` (n,): fraction of the steam drum's heat removal (loss of boiler feed /
  cooling at the drum): the shell temperature the tubes see is T_mean - f (T_mean - MV 7),
  T_mean the mean of the ten section temperatures, so the total shell duty is f times the
  normal duty at the same tube temperatures (the profile's shape is kept).
- The vaporizer exit (MV 5) passes no more than the pressure across the reactor drives
  (``vapour_exit_limit``) [ours]: W3 takes MV 5 as a flow whatever the pressures, so a loop
  pressure that falls at once (a compressor losing head, a PC130 transmitter reading low:
  loop 5's set point tracks it) opened PCV131 to its 50 kmol/min limit, the reactor's
  f rho V^2 drop exceeded its inlet pressure and the outlet compositions went negative. At
  the base case the limit is ~7 % above MV 5 and inactive.
- ``catalyst_age`` (n,): minutes added to the catalyst age (``time``) the activity uses
  (W1 Eq. 8 / W3 ``reaction_rate.c``): a catalyst-decay scenario in compressed time.
- ``measurement_bias`` (n, 43): added to the readings (transmitter bias, engineering units);
  ``measurement_hold`` (n, 43): NaN = live, a number = the reading shows it (a frozen
  transmitter, an off-line analyser holding its last value, a failed level instrument).
  These act on ``ModelResult.measurements`` (what the controllers and the operator see);
  ``ModelResult.true_measurements`` are the process values (for alarms on the process, tests
  and balances). W3's analyser "reads 0" (``analyser_*``) is a reading fault too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.feed_section import FeedSectionParams
from opsynth.simulator.vam import constants as c
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam import steady, thermo
from opsynth.simulator.vam.absorber import absorber
from opsynth.simulator.vam.column import column, initial_column_temperatures
from opsynth.simulator.vam.compressor import compressor
from opsynth.simulator.vam.fehe import fehe
from opsynth.simulator.vam.gas_removal import co2_removal, gas_removal, mix
from opsynth.simulator.vam.hac_tank import hac_tank, tank_composition
from opsynth.simulator.vam.reactor import SECTION_VOLUME, reactor
from opsynth.simulator.vam.reactor import pressure_drop as reactor_pressure_drop
from opsynth.simulator.vam.separator import FLASH_OFFSET, separator
from opsynth.simulator.vam.separator import UA as SEPARATOR_UA
from opsynth.simulator.vam.streams import FloatArray, Stream
from opsynth.simulator.vam.vaporizer import VaporizerResult, vaporizer

C2H4_SUPPLY_P_NOMINAL = float(
    c.equipment_list("feeds", "fresh C2H4: 0.999 C2H4 + 0.001 C2H6 at")[1]
)
"""psia, fresh ethylene header pressure, W1 Table 7 (150)."""
LOOP_P_NOMINAL = float(steady.W3_MEASUREMENTS[11])
"""psia, the absorber (loop) pressure of W3's steady state, where PCV101 passes MV 2 [ours]."""
_FEED = FeedSectionParams()
X_CHOKE = _FEED.gamma_c2h4 / 1.4 * _FEED.x_t
"""Choked pressure-drop ratio F_gamma x_T of PCV101, as the feed-section model has it."""


def c2h4_valve_shape(p_up: FloatArray, p_down: FloatArray) -> FloatArray:
    """Y p1 sqrt(x) of the gas-valve equation (ISA 75.01; the feed-section model's
    ``_valve_shape``): x = dP/p1 clamped to [0, X_CHOKE], Y = 1 - x/(3 X_CHOKE)."""
    x = np.clip((p_up - p_down) / p_up, 0.0, X_CHOKE)
    result: FloatArray = (1.0 - x / (3.0 * X_CHOKE)) * p_up * np.sqrt(x)
    return result


_SEPARATOR_DUTY = float(SEPARATOR_UA * FLASH_OFFSET)
"""kcal/min the separator jacket removes, W3's constant UA (T_flash - T_jacket) = 5 UA."""

_SHAPE_NOMINAL = float(
    c2h4_valve_shape(np.array([C2H4_SUPPLY_P_NOMINAL]), np.array([LOOP_P_NOMINAL]))[0]
)


def _full(n: int, v: float) -> FloatArray:
    return np.full(n, v, dtype=np.float64)


@dataclass(frozen=True)
class Disturbances:
    """Batched disturbance inputs of :func:`rhs`; every field is (n,). See the module docstring.

    Build the base case with :meth:`none` and change fields with ``dataclasses.replace``.
    Catalyst decay (W1 Eq. 8) is the ``time`` argument of :func:`rhs` (catalyst age, min).
    """

    c2h6_in_c2h4: FloatArray
    hac_feed: FloatArray
    o2_feed: FloatArray
    column_feed: FloatArray
    analyser_organic: FloatArray
    analyser_bottoms: FloatArray
    analyser_gas: FloatArray
    c2h4_supply_pressure: FloatArray
    mv_stuck: FloatArray | None = None
    """(n, 26) NaN = follows the controller, else the stuck element's MV value."""
    mv_factor: FloatArray | None = None
    """(n, 26) multiplier on what each final element delivers (1 = normal)."""
    compressor_head: FloatArray | None = None
    """(n,) fraction of the compressor's pressure rise (1 = normal)."""
    separator_cooling: FloatArray | None = None
    """(n,) fraction of the separator cooler's capacity (1 = normal)."""
    reactor_cooling: FloatArray | None = None
    """(n,) fraction of the reactor steam drum's heat removal (1 = normal)."""
    catalyst_age: FloatArray | None = None
    """(n,) minutes added to the catalyst age (0 = normal)."""
    measurement_bias: FloatArray | None = None
    """(n, 43) added to the readings, engineering units (0 = normal)."""
    measurement_hold: FloatArray | None = None
    """(n, 43) NaN = live reading, else the value the reading shows."""

    @classmethod
    def none(cls, n: int) -> Disturbances:
        """No disturbance: W3's base case (C2H6 0.1 %, all feeds and analysers on, 150 psia)."""
        return cls(
            c2h6_in_c2h4=_full(n, float(c.FRESH_C2H4_X[c.C2H6])),
            hac_feed=_full(n, 1.0),
            o2_feed=_full(n, 1.0),
            column_feed=_full(n, 1.0),
            analyser_organic=_full(n, 1.0),
            analyser_bottoms=_full(n, 1.0),
            analyser_gas=_full(n, 1.0),
            c2h4_supply_pressure=_full(n, C2H4_SUPPLY_P_NOMINAL),
        )


class Aux(NamedTuple):
    """Warm starts carried from one call to the next (not integrated)."""

    T_column: FloatArray
    """(n, 21) column bubble temperatures, trays bottom to top then the base, degC."""
    beta_separator: FloatArray
    """(n,) separator flash vapour fraction."""


class ModelResult(NamedTuple):
    dx: FloatArray
    """(n, 246) d(states)/dt, per minute, W3 order."""
    measurements: FloatArray
    """(n, 43) W2 App. 3 / W3 ``VAModel.c`` measurements, reference.json order."""
    aux_next: Aux
    """Updated warm starts: pass to the next call."""
    column_bubble_residual: FloatArray
    """(n,) max |sum y - 1| over the column's bubble points (health signal)."""
    flash_residual: FloatArray
    """(n,) separator flash residual (health signal)."""
    reactor_peak_temperature: FloatArray
    """(n,) hottest reactor section, degC (W2 constraint: <= 200)."""
    absorber_pressure: FloatArray
    """(n,) compressor discharge = absorber pressure, psia."""
    fresh_c2h4: FloatArray
    """(n,) fresh ethylene actually delivered, kmol/min."""
    true_measurements: FloatArray
    """(n, 43) the process values behind ``measurements`` (no transmitter or analyser fault)."""
    delivered_mv: FloatArray
    """(n, 26) what the final elements deliver (stuck elements and factors applied)."""
    boundary_in: FloatArray
    """(n, 7) kmol/min of each component entering the plant: fresh O2, C2H4 and HAc."""
    boundary_out: FloatArray
    """(n, 7) kmol/min leaving: CO2 removed, purge, organic and aqueous products."""
    reaction_extents: FloatArray
    """(n, 2) kmol/min of reactions 1 (VAc) and 2 (combustion), summed over the tube."""


def initial_aux(x: FloatArray, u: FloatArray) -> Aux:
    """Warm starts for states x (n, 246) and MVs u (n, 26): converged column bubble points,
    and W3's flash start (vapour out / feed, the feed estimated by MV 5 + MV 1)."""
    n = x.shape[0]
    beta = np.clip(u[:, 9] / np.maximum(u[:, 4] + u[:, 0], 1e-12), 0.0, 1.0)
    return Aux(initial_column_temperatures(x[:, lay.COLUMN]), beta.reshape(n))


def _six_to_seven(six: FloatArray) -> FloatArray:
    return np.concatenate([six[:, :3], 1.0 - six.sum(-1, keepdims=True), six[:, 3:]], axis=-1)


_W7 = c.MW / c.SPG
"""m3/kmol x 999: the molar volume weights of W3's density c = 999 / sum x MW/SG."""
_SIX_VESSELS = (
    (lay.VAPORIZER.start, lay.VAPORIZER_LEVEL),
    (lay.SEPARATOR.start, lay.SEPARATOR_LEVEL),
    (lay.ABSORBER.start + 64, lay.ABSORBER_BASE_LEVEL),
)
"""(first of the six fractions O2, CO2, C2H4, VAc, H2O, HAc; level) of the 7-component vessels."""
_THREE_VESSELS = (
    (lay.COLUMN_BOTTOM_LEVEL - 2, lay.COLUMN_BOTTOM_LEVEL),
    (lay.DECANTER_ORGANIC_LEVEL - 2, lay.DECANTER_ORGANIC_LEVEL),
    (lay.DECANTER_AQUEOUS_LEVEL - 2, lay.DECANTER_AQUEOUS_LEVEL),
    (lay.HAC_TANK.start, lay.HAC_TANK_LEVEL),
)
"""(x_VAc, then x_HAc; level) of the VAc/H2O/HAc vessels (H2O by difference)."""
_SIX_W = _W7[[c.O2, c.CO2, c.C2H4, c.VAC, c.H2O, c.HAC]] - _W7[c.C2H6]
_THREE_W = np.array([_W7[c.VAC] - _W7[c.H2O], _W7[c.HAC] - _W7[c.H2O]])


def conserve_holdups(x: FloatArray, dx: FloatArray) -> None:
    """Make every level-based vessel conserve its moles (in place on dx) [ours].

    W3 (and our units, as W3) write dlevel/dt = (dM/dt) / (c V) with the molar density
    c = 999 / sum x_i MW_i/SG_i held constant, so the holdup c level V drifts from the mole
    balance whenever the composition moves. With S = sum x_i MW_i/SG_i (c = 999/S), M = c l V
    has dM/dt = c V dl/dt - c l V (dS/dt)/S, so dl/dt += l (dS/dt)/S makes dM/dt the balance's
    in - out. At a steady state (dx = 0) nothing changes. Row-wise sums (no BLAS), so rows
    do not depend on the batch size.
    """
    for first, lev in _SIX_VESSELS:
        six = x[:, first : first + 6]
        S = (six * _SIX_W).sum(axis=1) + _W7[c.C2H6]
        dS = (dx[:, first : first + 6] * _SIX_W).sum(axis=1)
        dx[:, lev] += x[:, lev] * dS / S
    for first, lev in _THREE_VESSELS:
        two = x[:, first : first + 2]
        S = (two * _THREE_W).sum(axis=1) + _W7[c.H2O]
        dS = (dx[:, first : first + 2] * _THREE_W).sum(axis=1)
        dx[:, lev] += x[:, lev] * dS / S
    # gas loop: N = V_gas P / (R (T_V + 273.15)); dN/dt = F_V - V needs dP/dt to follow T_V
    P = x[:, lay.SEPARATOR_P]
    dx[:, lay.SEPARATOR_P] += P * dx[:, lay.SEPARATOR_TV] / (x[:, lay.SEPARATOR_TV] + 273.15)


def _fraction_groups() -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    six = [list(range(first, first + 6)) for first, _ in _SIX_VESSELS]
    six.append(list(range(lay.SEPARATOR.start + 8, lay.SEPARATOR.start + 14)))  # gas loop y
    a0 = lay.ABSORBER.start
    six += [[a0 + 8 * j + k for j in range(6)] for k in range(lay.N_ABSORBER_STAGES)]
    c0 = lay.COLUMN.start
    two = [[c0 + k, c0 + 20 + k] for k in range(lay.N_COLUMN_TRAYS)]
    two += [[first, first + 1] for first, _ in _THREE_VESSELS]
    return np.array(six, dtype=np.intp), np.array(two, dtype=np.intp)


_BUBBLE_STATES = np.r_[0 : 2 * lay.N_COLUMN_TRAYS, 60, 61]
"""The column states (of ``lay.COLUMN``) its bubble points read: the trays' and the base's
x_VAc and x_HAc."""
_FRACTIONS_6, _FRACTIONS_2 = _fraction_groups()
"""Mole-fraction states of each vessel or stage (the last component by difference)."""
_NON_NEGATIVE = np.concatenate(
    [
        np.arange(lay.REACTOR.start, lay.REACTOR.start + 60),  # reactor concentrations
        np.arange(lay.ABSORBER.start + 48, lay.ABSORBER.start + 56),  # absorber stage holdups
        np.arange(lay.COLUMN.start + 40, lay.COLUMN.start + 60),  # column tray holdups
    ]
)


def physical_states(x: FloatArray) -> FloatArray:
    """x (n, 246) projected onto the physical set [ours]: every vessel's mole fractions in
    [0, 1] with the one by difference >= 0 (negative fractions set to 0, then the fractions
    divided by their sum where it exceeds 1), concentrations and holdups >= 0. A physical
    state is returned unchanged (bit for bit); rows are treated independently."""
    out = x.copy()
    for groups in (_FRACTIONS_6, _FRACTIONS_2):
        f = np.maximum(out[:, groups], 0.0)
        total = f.sum(axis=2, keepdims=True)
        out[:, groups] = np.where(total > 1.0, f / np.where(total > 1.0, total, 1.0), f)
    out[:, _NON_NEGATIVE] = np.maximum(out[:, _NON_NEGATIVE], 0.0)
    return out


def delivered_mvs(u: FloatArray, d: Disturbances) -> FloatArray:
    """(n, 26) what the final elements deliver for controller outputs u (n, 26): the stuck
    value where ``d.mv_stuck`` is set, times ``d.mv_factor``."""
    out = u
    if d.mv_stuck is not None:
        out = np.where(np.isnan(d.mv_stuck), out, d.mv_stuck)
    if d.mv_factor is not None:
        out = out * d.mv_factor
    return np.asarray(out, dtype=np.float64)


def seen_measurements(m: FloatArray, d: Disturbances) -> FloatArray:
    """(n, 43) what the transmitters and analysers show for process values m (n, 43): W3's
    analyser zeros, then the bias, then held readings."""
    seen = m.copy()
    seen[:, 23:26] *= d.analyser_organic[:, None]
    seen[:, 26:29] *= d.analyser_bottoms[:, None]
    seen[:, 29:36] *= d.analyser_gas[:, None]
    if d.measurement_bias is not None:
        seen = seen + d.measurement_bias
    if d.measurement_hold is not None:
        seen = np.where(np.isnan(d.measurement_hold), seen, d.measurement_hold)
    return seen


def vapour_exit_limit(
    F_vapour: FloatArray,
    F_o2: FloatArray,
    feed: Stream,
    P_vaporizer: FloatArray,
    P_separator: FloatArray,
) -> FloatArray:
    """The vaporizer vapour (MV 5, kmol/min) the path through the reactor passes [ours]: the
    reactor's pressure drop f rho V^2 (W2 Eq. 6) grows with the square of its feed
    ``feed.F`` = MV 5 + O2, and the gas reaches the separator, so the drop cannot exceed
    P_vaporizer - P_separator; at a larger asked-for MV 5 the flow is the one whose drop equals
    that difference (no difference, no flow). At the base case the limit is ~7 % above MV 5."""
    drop = reactor_pressure_drop(feed, P_vaporizer)
    avail = np.maximum(P_vaporizer - P_separator, 0.0)
    over = drop > avail
    ratio = np.sqrt(avail / np.where(over, drop, 1.0))
    F_max = np.maximum(feed.F * ratio - F_o2, 0.0)
    out: FloatArray = np.where(over, np.minimum(F_vapour, F_max), F_vapour)
    return out


def first_equal_rows(*parts: FloatArray) -> NDArray[np.intp]:
    """(N,) for each row of the inputs (each (N, ...), N rows), the first row whose inputs are
    the same bytes: a unit evaluated on those first rows only and gathered back gives every
    row its own answer bit for bit (a unit is a row-wise function of its inputs)."""
    n = parts[0].shape[0]
    flat = np.ascontiguousarray(
        np.concatenate([np.asarray(p, dtype=np.float64).reshape(n, -1) for p in parts], axis=1)
    )
    keys = flat.view(np.dtype((np.void, flat.dtype.itemsize * flat.shape[1]))).reshape(n)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    out: NDArray[np.intp] = first[inverse.reshape(n)].astype(np.intp)
    return out


def _take_rows(obj: Any, idx: NDArray[np.intp]) -> Any:
    """Rows ``idx`` of every array of a unit's result (NamedTuples and Streams nested)."""
    if isinstance(obj, tuple):
        return type(obj)(*(_take_rows(v, idx) for v in obj))
    return obj[idx]


def _unique_rows(src: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(rows to evaluate, for each row the position of its source among them)."""
    n = src.shape[0]
    own = np.flatnonzero(src == np.arange(n))
    where = np.empty(n, dtype=np.intp)
    where[own] = np.arange(own.size)
    if own.size == 1 and n > 1:
        # one row alone takes numpy's size-1 paths, which round 1 ulp apart from a batch's
        # (see the plant's single-row evaluation): evaluate it with a copy of itself
        own = np.array([own[0], (own[0] + 1) % n], dtype=np.intp)
    return own, where[src]


def rhs(
    x: FloatArray,
    u: FloatArray,
    d: Disturbances,
    aux: Aux,
    time: FloatArray | float = 0.0,
    w3_exact: bool = False,
    dedupe: bool = False,
) -> ModelResult:
    """Right-hand side of n whole plants (W3 ``VAModel.c``).

    Args:
        x: (n, 246) states, W3 order (``layout``).
        u: (n, 26) MVs, W2 App. 1 order (``layout.MV_NAMES``).
        d: disturbances (:class:`Disturbances`), each (n,).
        aux: warm starts (:class:`Aux`, e.g. :func:`initial_aux`, then ``aux_next``).
        time: minutes, the catalyst age the reactor's activity uses (W3 passes the time).
        w3_exact: W3's balances as coded (for comparing with W3's C model). The default
            (False) conserves every component [ours]: the separator's consistent gas balances
            (``separator(w3_exact=False)``), the gas-loop pressure following T_V as well
            (N = V P/(R T_V) changes only by F_V - V), and the liquid levels carrying the
            change of the molar density (W3 holds c constant in dlevel/dt; see
            :func:`conserve_holdups`).
        dedupe: rows whose inputs to the reactor, the column or the column's bubble points
            are the same bytes share one evaluation of that unit (the same bits as evaluating
            each). For the plant's stacked finite-difference Jacobian, whose copies of a plant
            differ in one colour's states only: 78 of 106 colours leave the reactor's inputs
            alone, 71 the column's, 95 its compositions [ours, for speed].
    """
    n = x.shape[0]
    dx = np.empty_like(x)
    u = delivered_mvs(u, d)
    if d.catalyst_age is not None:
        time = np.asarray(time, dtype=np.float64) + d.catalyst_age
    # --- liquids to the gas removal (MV 8, MV 12; the pump factor [ours])
    F_sep_liq = u[:, 7] * d.column_feed
    F_abs_liq = u[:, 11] * d.column_feed
    sep_s = x[:, lay.SEPARATOR]
    abs_s = x[:, lay.ABSORBER]
    x_sep = _six_to_seven(sep_s[:, 0:6])
    x_base = _six_to_seven(abs_s[:, 64:70])
    liquids = mix(
        Stream(F_sep_liq, x_sep, sep_s[:, 7]),
        Stream(F_abs_liq, x_base, abs_s[:, 71]),
        vapour=False,
    )
    gr = gas_removal(liquids)

    # --- compressor and cooler (state 240)
    y_sep = _six_to_seven(sep_s[:, 8:14])
    P_sep = sep_s[:, 14]
    comp = compressor(
        x[:, lay.T_COMPRESSOR_COOLER_OUT : lay.T_COMPRESSOR_COOLER_OUT + 1],
        Stream(u[:, 9], y_sep, sep_s[:, 15]),
        gr.gas,
        P_sep,
        u[:, 10],
    )
    P_abs = comp.discharge_pressure
    # (each equipment hook leaves a row at its normal value 1 bit for bit as without the hook,
    # so that a batch mixing scenarios equals its plants run alone)
    if d.compressor_head is not None:
        P_abs = np.where(
            d.compressor_head == 1.0, P_abs, P_sep + d.compressor_head * (P_abs - P_sep)
        )

    # --- HAc tank composition (its derivatives come last, after the column)
    tank_s = x[:, lay.HAC_TANK]
    x_tank = tank_composition(tank_s)
    T_tank = tank_s[:, 3]

    # --- absorber (states 94-165, lags 241-242)
    ab = absorber(
        abs_s,
        x[:, lay.T_CIRCULATION : lay.T_SCRUB + 1],
        comp.outlet,
        P_abs,
        Stream(u[:, 14], x_tank, T_tank),
        F_abs_liq,
        u[:, 12],
        u[:, 13],
        u[:, 15],
    )

    # --- CO2 removal, purge, fresh C2H4 (supply-limited [ours]) and bypass
    F_c2h4 = u[:, 1] * (c2h4_valve_shape(d.c2h4_supply_pressure, P_abs) / _SHAPE_NOMINAL)
    y_c2h4 = np.zeros((n, 7))
    y_c2h4[:, c.C2H6] = d.c2h6_in_c2h4
    y_c2h4[:, c.C2H4] = 1.0 - d.c2h6_in_c2h4
    co = co2_removal(
        ab.gas_out, u[:, 16], u[:, 17], Stream(F_c2h4, y_c2h4, _full(n, c.FEED_T)), u[:, 18]
    )

    # --- FEHE (states 244-245) needs the reactor effluent; the reactor needs the vaporizer
    #     vapour. The vaporizer's vapour and heater lag depend only on its own states, so it is
    #     evaluated with its gas feed built from the FEHE cold outlet lag state (as W3: the cold
    #     outlet stream is at the lagged temperature, the same as ``fehe(...).cold_out``).
    vap_gas = mix(
        Stream(co.to_fehe.F, co.to_fehe.x, x[:, lay.T_FEHE_COLD_OUT]), co.to_vaporizer, vapour=True
    )

    def vaporize(u: FloatArray) -> VaporizerResult:
        return vaporizer(
            x[:, lay.VAPORIZER],
            x[:, lay.T_VAP_HEATER_OUT],
            vap_gas,
            Stream(u[:, 25], x_tank, T_tank),
            u[:, 4],
            u[:, 3],
            u[:, 5],
        )

    vap = vaporize(u)
    o2 = Stream(u[:, 0] * d.o2_feed, np.tile(c.FRESH_O2_X, (n, 1)), _full(n, c.FEED_T))
    rct_feed = mix(vap.heater_out, o2, vapour=True)
    # the vaporizer exit valve passes no more than the pressure across the reactor drives:
    # the tube's drop f rho V^2 cannot exceed vaporizer minus separator pressure [ours]
    F_vap = vapour_exit_limit(u[:, 4], o2.F, rct_feed, vap.P, P_sep)
    if np.any(F_vap < u[:, 4]):
        u = u.copy()
        u[:, 4] = F_vap
        vap = vaporize(u)
        rct_feed = mix(vap.heater_out, o2, vapour=True)
    T_shell = u[:, 6]
    if d.reactor_cooling is not None:
        T_mean = x[:, lay.REACTOR][:, 60:70].mean(axis=1)
        T_shell = np.where(
            d.reactor_cooling == 1.0, T_shell, T_mean - d.reactor_cooling * (T_mean - T_shell)
        )
    if dedupe:
        time_rows = np.broadcast_to(np.asarray(time, dtype=np.float64), (n,))
        own, back = _unique_rows(
            first_equal_rows(
                x[:, lay.REACTOR], rct_feed.F, rct_feed.x, rct_feed.T, vap.P, T_shell, time_rows
            )
        )
        rct = _take_rows(
            reactor(
                x[own][:, lay.REACTOR],
                _take_rows(rct_feed, own),
                vap.P[own],
                T_shell[own],
                time_rows[own],
            ),
            back,
        )
    else:
        rct = reactor(x[:, lay.REACTOR], rct_feed, vap.P, T_shell, time)
    fh = fehe(x[:, lay.T_FEHE_COLD_OUT : lay.T_FEHE_HOT_OUT + 1], co.to_fehe, rct.outlet)

    # --- separator (states 78-93), warm-started flash
    sep_feed = fh.hot_out
    if d.separator_cooling is not None:
        # the duty the jacket fails to remove stays in the drum: W3's energy balance sees it as
        # feed enthalpy (the isothermal flash at T_jacket + 5 does not use the feed T)
        F_in = np.maximum(sep_feed.F, 1e-12)
        H_in = thermo.vapour_enthalpy(sep_feed.x, sep_feed.T)
        H_in = H_in + (1.0 - d.separator_cooling) * _SEPARATOR_DUTY / F_in
        T_in = thermo.vapour_temperature_from_enthalpy(sep_feed.x, H_in)
        sep_feed = Stream(
            sep_feed.F, sep_feed.x, np.where(d.separator_cooling == 1.0, sep_feed.T, T_in)
        )
    sep = separator(
        sep_s, sep_feed, F_sep_liq, u[:, 8], u[:, 9], beta0=aux.beta_separator, w3_exact=w3_exact
    )

    # --- column + decanter (states 166-234, lag 243), then the HAc tank (235-238)
    if dedupe:
        own, back = _unique_rows(
            first_equal_rows(
                x[:, lay.COLUMN], x[:, lay.T_DECANTER], *gr.liquid, u[:, 19:25], aux.T_column
            )
        )
        s_own = x[own][:, lay.COLUMN]
        bubble = first_equal_rows(s_own[:, _BUBBLE_STATES], aux.T_column[own])
        col = _take_rows(
            column(
                s_own,
                x[own, lay.T_DECANTER],
                _take_rows(gr.liquid, own),
                u[own, 19],
                u[own, 20],
                u[own, 21],
                u[own, 22],
                u[own, 23],
                u[own, 24],
                aux.T_column[own],
                bubble_from=bubble,
            ),
            back,
        )
    else:
        col = column(
            x[:, lay.COLUMN],
            x[:, lay.T_DECANTER],
            gr.liquid,
            u[:, 19],
            u[:, 20],
            u[:, 21],
            u[:, 22],
            u[:, 23],
            u[:, 24],
            aux.T_column,
        )
    fresh_hac = Stream(u[:, 2] * d.hac_feed, np.tile(c.FRESH_HAC_X, (n, 1)), _full(n, c.FEED_T))
    tank = hac_tank(tank_s, fresh_hac, col.bottoms, u[:, 14], u[:, 25])

    # --- assemble d/dt in W3's order
    dx[:, lay.VAPORIZER] = vap.dstates
    dx[:, lay.REACTOR] = rct.dstates
    dx[:, lay.SEPARATOR] = sep.dstates
    dx[:, lay.ABSORBER] = ab.dstates
    dx[:, lay.COLUMN] = col.dstates
    dx[:, lay.HAC_TANK] = tank.dstates
    dx[:, lay.T_VAP_HEATER_OUT] = vap.dlag
    dx[:, lay.T_COMPRESSOR_COOLER_OUT] = comp.dstates[:, 0]
    dx[:, lay.T_CIRCULATION : lay.T_SCRUB + 1] = ab.dlags
    dx[:, lay.T_DECANTER] = col.dlag_decanter
    dx[:, lay.T_FEHE_COLD_OUT : lay.T_FEHE_HOT_OUT + 1] = fh.dstates
    if not w3_exact:
        conserve_holdups(x, dx)

    # --- the 43 measurements (W3 VAModel.c order)
    m = np.empty((n, lay.N_MEASUREMENTS))
    m[:, 0] = vap.P
    m[:, 1] = vap.level
    m[:, 2] = vap.T
    m[:, 3] = x[:, lay.T_VAP_HEATER_OUT]
    m[:, 4] = rct.outlet.T
    m[:, 5] = rct.outlet.F
    m[:, 6] = x[:, lay.T_FEHE_COLD_OUT]
    m[:, 7] = x[:, lay.T_FEHE_HOT_OUT]
    m[:, 8] = sep.level
    m[:, 9] = sep.temperature
    m[:, 10] = x[:, lay.T_COMPRESSOR_COOLER_OUT]
    m[:, 11] = P_abs
    m[:, 12] = ab.level
    m[:, 13] = ab.T_circulation
    m[:, 14] = ab.T_scrub
    m[:, 15] = co.recycle.F
    m[:, 16] = u[:, 22]
    m[:, 17] = col.level_organic
    m[:, 18] = col.level_aqueous
    m[:, 19] = x[:, lay.T_DECANTER]
    m[:, 20] = col.level_base
    m[:, 21] = col.T_control_tray
    m[:, 22] = tank.level
    m[:, 23:26] = col.organic_product.x[:, 4:7]
    m[:, 26:29] = col.bottoms.x[:, 4:7]
    m[:, 29:36] = co.to_vaporizer.x
    m[:, 36:43] = rct_feed.x

    return ModelResult(
        dx=dx,
        measurements=seen_measurements(m, d),
        aux_next=Aux(col.T_column, sep.beta),
        column_bubble_residual=np.abs(col.bubble_residual).max(axis=1),
        flash_residual=sep.flash_residual,
        reactor_peak_temperature=rct.peak_temperature,
        absorber_pressure=P_abs,
        fresh_c2h4=F_c2h4,
        true_measurements=m,
        delivered_mv=u,
        boundary_in=(
            o2.F[:, None] * o2.x + F_c2h4[:, None] * y_c2h4 + fresh_hac.F[:, None] * fresh_hac.x
        ),
        boundary_out=(
            co.co2.F[:, None] * co.co2.x
            + co.purge.F[:, None] * co.purge.x
            + col.organic_product.F[:, None] * col.organic_product.x
            + col.aqueous_product.F[:, None] * col.aqueous_product.x
        ),
        reaction_extents=np.stack([rct.r1.sum(axis=1), rct.r2.sum(axis=1)], axis=1)
        * SECTION_VOLUME,
    )
