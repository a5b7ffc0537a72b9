"""Dynamic model of the VAM raw-material feed section: vaporizer V130 inside the gas loop.

One model, many consumers: the pure right-hand side :meth:`FeedSectionModel.rhs` (for
``scipy.integrate.solve_ivp``, controllers as continuous PI) and the fixed-step DCS scheme
:meth:`FeedSectionModel.step` (controllers scanned every ``dt``) share the same process rates,
:meth:`FeedSectionModel.rates`. Everything works on batches: state arrays have shape
(n, N_STATES), one row per independent plant.

The model is the reduced model of ``shared/research/vam-feed-section.md`` §5 (sources S1-S11
there): one lumped gas inventory for the whole recycle loop whose pressure PC130 measures at
V130, the PCV101 gas valve in the IEC 60534-2-1 form with choked flow, a lumped liquid pool in
V130 (holdup and temperature) whose evaporation saturates the carrier gas with the condensables
(ideal vapour, Wilson liquid), the LCV130 liquid valve from the HAc feed pump, the steam hand
valve HV130, actuator and transmitter lags, and the PI loops PC130 and LC130. V130's vapour
joins the loop inventory and leaves it at the separator; V130 boils dry and fills up within
its limits (docs/simulator.md, "What is modelled").

Internal units: time min, pressure kPa absolute, flow kmol/min, energy kcal, openings and
levels as fractions 0-1. The signal table (``simulator.signals``) gives display units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.errors import InputError, IntegrationError
from opsynth.simulator.malfunctions import DisturbanceSet, MalfunctionKind
from opsynth.simulator.pid import PIParams, pi_scan
from opsynth.simulator.properties import CondensableTable
from opsynth.simulator.signals import SIGNALS_BY_TAG

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

R_GAS = 8.314462  # kPa·m3/(kmol·K)
N6_KV = 3.16  # IEC 60534-2-1 numerical constant: W[kg/h], Kv[m3/h], p[kPa], rho[kg/m3]


def _p(value: Any, unit: str, source: str) -> Any:
    """A parameter field with its unit and its source ("assumption" marks our own choices)."""
    return field(default=value, metadata={"unit": unit, "source": source})


@dataclass(frozen=True)
class FeedSectionParams:
    """Every constant of the feed-section model, with unit and source (see module docstring)."""

    p_atm: float = _p(101.325, "kPa", "standard atmosphere")
    p_normal_g: float = _p(0.784, "MPaG", "S6 (Omega VAM model, seed paper); Luyben 128 psia")
    p_supply_g: float = _p(0.933, "MPaG", "S1 Table 7: fresh C2H4 at 150 psia")
    t_supply: float = _p(30.0, "degC", "S1 Table 7")
    mw_c2h4: float = _p(28.052, "kg/kmol", "S3")
    z_supply: float = _p(1.0, "-", "assumption: ideal gas upstream of PCV101")
    gamma_c2h4: float = _p(1.24, "-", "S11: heat-capacity ratio of ethylene")
    x_t: float = _p(0.72, "-", "S11: pressure-drop ratio factor of a globe valve")
    u_pcv101: float = _p(0.5, "fraction", "assumption: PCV101 half open at the normal point")
    v_gas: float = _p(170.0, "m3", "S1 Table 9: gas-loop volume")
    t_gas: float = _p(360.0, "K", "assumption: mean loop gas temperature (calibration knob)")
    f_uptake: float = _p(0.835, "kmol/min", "S2 App. 1: fresh C2H4 = net C2H4 consumption")
    alpha_uptake: float = _p(1.0, "-", "assumption from S1 kinetics: uptake ~ p_C2H4")
    g_total: float = _p(16.536, "kmol/min", "S2 App. 3: gas into V130 (recycle + fresh C2H4)")
    g_condensable: float = _p(0.109, "kmol/min", "S2 App. 3: VAc+H2O+HAc in the recycle gas")
    f_liquid: float = _p(2.1924, "kmol/min", "S2 App. 1 (MV26): liquid feed to V130")
    v_work: float = _p(4.0, "m3", "S1 Table 8: V130 working volume")
    level_normal: float = _p(0.70, "fraction", "S2")
    c_liquid: float = _p(16.7, "kmol/m3", "S3: c_L = 999 / sum(x_i MW_i / SG_i)")
    t_liquid: float = _p(119.1, "degC", "S2 App. 3, S1 Table 8")
    t_gas_in: float = _p(80.0, "degC", "research note §3: mix of FEHE outlet and bypass")
    t_liquid_in: float = _p(108.0, "degC", "research note §3: own energy closure")
    cp_liquid: float = _p(35.4, "kcal/(kmol·K)", "S1 Table 2 at nominal composition")
    cp_gas: float = _p(12.8, "kcal/(kmol·K)", "S1 Table 2 at the recycle composition")
    latent: float = _p(5970.0, "kcal/kmol", "S1 Table 2: HAc/H2O vapour at 119 degC")
    p_pump_g: float = _p(0.9329, "MPaG", "assumption: HAc feed pump at 150 psia (S1 fresh HAc)")
    u_lcv130: float = _p(0.5, "fraction", "assumption: LCV130 half open at the normal point")
    hv_normal: float = _p(0.5, "fraction", "assumption: steam valve HV130 half open")
    tau_valve: float = _p(0.1, "min", "assumption: actuator time constant")
    tau_transmitter: float = _p(0.05, "min", "S3: 3 s transmitter lag")
    tau_thermowell: float = _p(0.5, "min", "assumption: thermowell lag of TI130")
    pc130: PIParams = _p(  # noqa: RUF009 - PIParams is frozen, sharing it is safe
        PIParams(kc=1.5, ti=20.0, span=1500.0, bias=0.5),
        "kc -, ti min, span kPa",
        "research note §6: Luyben's 0.3 / 20 min converted to a 0-1.5 MPaG span",
    )
    lc130: PIParams = _p(  # noqa: RUF009
        PIParams(kc=2.0, ti=30.0, span=1.0, bias=0.5),
        "kc -, ti min, span fraction",
        "research note §6 (assumption)",
    )
    level_dry: float = _p(
        0.05,
        "fraction",
        "assumption: below this level the heater coil and the gas sparger uncover, so steam "
        "duty, gas contact and evaporation shrink in proportion to the holdup; the coil and "
        "vessel-bottom metal keep the heat capacity of this much liquid",
    )
    level_carryover: float = _p(
        0.98,
        "fraction",
        "assumption: above this level liquid is entrained with the gas; at 100 % all liquid "
        "the vessel cannot hold is carried over to the trim heater and vaporised into the loop",
    )
    dt: float = _p(0.25, "min", "assumption: DCS scan and integration step (15 s)")

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Every parameter with value, unit and source, for documentation."""
        out = []
        default = cls()
        for f in fields(cls):
            out.append(
                {
                    "name": f.name,
                    "value": getattr(default, f.name),
                    "unit": f.metadata["unit"],
                    "source": f.metadata["source"],
                }
            )
        return out


class S(IntEnum):
    """Column of each state in a state array of shape (n, N_STATES)."""

    P = 0  # gas-loop / V130 pressure, kPa abs
    ML = 1  # V130 liquid holdup, kmol
    TL = 2  # V130 liquid temperature, degC
    UP = 3  # PCV101 stem position, fraction
    UL = 4  # LCV130 stem position, fraction
    IP = 5  # PC130 integral term (error·min / Ti)
    IL = 6  # LC130 integral term
    YP = 7  # pressure transmitter output (healthy), kPa abs
    YL = 8  # level transmitter output, fraction
    YF = 9  # FI101 transmitter output, kmol/min
    YT = 10  # TI130 output, degC
    YFL = 11  # FI130 transmitter output, kmol/min
    OUTP = 12  # PC130 output (PCV101 command), fraction
    OUTL = 13  # LC130 output (LCV130 command), fraction
    N_F101 = 14  # integrated fresh C2H4 in, kmol
    N_UPTAKE = 15  # integrated C2H4 uptake, kmol
    N_LIQ = 16  # integrated liquid feed, kmol
    N_EVAP = 17  # integrated evaporation, kmol
    NC = (
        18  # condensable vapour from V130 in the loop gas, not yet condensed at the separator, kmol
    )
    N_CARRY = 19  # integrated liquid carry-over from V130 into the gas, kmol
    N_COND = 20  # integrated condensation of V130's vapour at the separator, kmol


N_STATES = len(S)


@dataclass
class Inputs:
    """What operators set, one entry per plant of a batch (arrays of shape (n,))."""

    sv_p: FloatArray  # PC130 set value, kPa abs
    sv_l: FloatArray  # LC130 set value, fraction
    auto_p: BoolArray  # PC130 in AUTO
    auto_l: BoolArray  # LC130 in AUTO
    man_p: FloatArray  # PC130 output in MAN, fraction
    man_l: FloatArray  # LC130 output in MAN, fraction
    hv: FloatArray  # HV130 steam valve opening, fraction
    xv_gas: BoolArray  # trip valve XV101 on the fresh C2H4 (in series with PCV101) open
    xv_liquid: BoolArray  # trip valve XV130 on the HAc liquid feed (with LCV130) open
    xv_steam: BoolArray  # trip valve XV131 on the steam to the V130 heater open

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`InputError` naming the field if an input is not a valid array.

        Every field must be an array of shape (n,) with the same n; the mode and trip-valve
        fields booleans; the others finite and inside the instrument span of the tag that
        writes them (signal table), converted to internal units (kPa abs for ``sv_p``,
        fractions for the rest).
        """
        n = None
        for f in fields(self):
            a = getattr(self, f.name)
            if not isinstance(a, np.ndarray) or a.ndim != 1:
                raise InputError(f"Inputs.{f.name} must be a 1-d numpy array, got {a!r}")
            if n is None:
                n = len(a)
            elif len(a) != n:
                raise InputError(f"Inputs.{f.name} has {len(a)} entries, the other fields {n}")
            if f.name in _MODE_FIELDS:
                if a.dtype != np.bool_:
                    raise InputError(f"Inputs.{f.name} must be booleans, got dtype {a.dtype}")
                continue
            if not np.issubdtype(a.dtype, np.number):
                raise InputError(f"Inputs.{f.name} must be numbers, got dtype {a.dtype}")
            lo, hi, tag, shown = _INPUT_RANGES[f.name]
            bad = ~np.isfinite(a) | (a < lo) | (a > hi)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise InputError(
                    f"Inputs.{f.name}[{i}] = {float(a[i])!r} is outside {lo:g}..{hi:g} "
                    f"(internal unit; {tag} spans {shown})"
                )

    def copy(self) -> Inputs:
        return Inputs(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


_MODE_FIELDS = ("auto_p", "auto_l", "xv_gas", "xv_liquid", "xv_steam")


def _input_ranges() -> dict[str, tuple[float, float, str, str]]:
    """Each numeric ``Inputs`` field's valid range in internal units, from the instrument span
    of the signal that writes it (the manual outputs from their controller's output tag)."""
    p_atm = FeedSectionParams.p_atm
    out: dict[str, tuple[float, float, str, str]] = {}
    writes = {s.writes: s for s in SIGNALS_BY_TAG.values() if s.writes is not None}
    for name, sig in writes.items():
        lo = float(sig.scaling.to_internal(sig.lo, p_atm))
        hi = float(sig.scaling.to_internal(sig.hi, p_atm))
        out[name] = (lo, hi, sig.tag, f"{sig.lo:g}..{sig.hi:g} {sig.unit}")
    return out


_INPUT_RANGES = _input_ranges()


@dataclass(frozen=True)
class Hooks:
    """The disturbance hooks at one instant, arrays of shape (n,) or scalars when inactive."""

    p_supply: FloatArray | float  # kPa abs
    p_pump: FloatArray | float  # kPa abs
    steam: FloatArray | float  # factor on available steam
    recycle: FloatArray | float  # factor on recycle gas
    uptake: FloatArray | float  # factor on C2H4 uptake


@dataclass(frozen=True)
class Rates:
    """Process rates at one state (arrays of shape (n,)); flows in kmol/min."""

    dp: FloatArray
    dml: FloatArray
    dtl: FloatArray
    dnc: FloatArray
    f101: FloatArray
    uptake: FloatArray
    f_liquid: FloatArray
    evap: FloatArray
    carry: FloatArray  # liquid carried over from V130 into the gas
    cond: FloatArray  # V130 vapour condensed out of the loop at the separator


def hv_duty(hv: Any, steam: Any, xv_steam: Any) -> Any:
    """Fraction of the maximum steam duty: HV130 opening x steam available x trip valve."""
    return hv * steam * xv_steam


class FeedSectionModel:
    """The feed-section model with its parameters and the constants calibrated from them.

    Calibration makes the normal point an exact steady state: PCV101's capacity from the
    normal fresh-C2H4 flow, LCV130's from the normal liquid feed, the evaporation efficiency
    from the liquid balance and the normal steam duty from the energy balance.
    """

    def __init__(self, params: FeedSectionParams | None = None) -> None:
        p = params or FeedSectionParams()
        self.params = p
        self.p_normal = p.p_atm + 1000.0 * p.p_normal_g
        self.p_supply = p.p_atm + 1000.0 * p.p_supply_g
        self.p_pump = p.p_atm + 1000.0 * p.p_pump_g
        self.cap_gas = p.v_gas / (R_GAS * p.t_gas)  # kmol/kPa
        self.f_gamma = p.gamma_c2h4 / 1.4
        self.x_choke = self.f_gamma * p.x_t
        # PCV101: F = k_gas · u · Y · p1 · sqrt(x), from W = N6·Kv·Y·sqrt(x·p1·rho1).
        per_kv = N6_KV * math.sqrt(p.mw_c2h4 / (p.z_supply * R_GAS * (p.t_supply + 273.15)))
        per_kv /= p.mw_c2h4 * 60.0  # kg/h -> kmol/min
        shape = self._valve_shape(self.p_supply, self.p_normal)
        self.k_gas = p.f_uptake / (p.u_pcv101 * shape)
        self.kv_max = self.k_gas / per_kv  # m3/h at full opening (for documentation)
        self.k_liquid = p.f_liquid / (p.u_lcv130 * math.sqrt(self.p_pump - self.p_normal))
        self.g_recycle_inert = p.g_total - p.g_condensable - p.f_uptake
        self.pc_table = CondensableTable.build()
        pc0 = float(self.pc_table(np.array([p.t_liquid]))[0])
        g_inert0 = self.g_recycle_inert + p.f_uptake
        self.eta = p.f_liquid / (g_inert0 * pc0 / (self.p_normal - pc0) - p.g_condensable)
        self.holdup_full = p.c_liquid * p.v_work  # kmol at 100 % level
        self.holdup_normal = p.level_normal * self.holdup_full
        self.holdup_dry = p.level_dry * self.holdup_full
        self.holdup_carryover = p.level_carryover * self.holdup_full
        # The loop gas as one well-mixed inventory: V130's vapour leaves it at the separator
        # at the rate it is carried there, NC / tau_loop, with the loop's residence time.
        self.tau_loop = self.cap_gas * self.p_normal / (p.g_total + p.f_liquid)  # min
        sensible = p.f_liquid * p.cp_liquid * (p.t_liquid_in - p.t_liquid)
        sensible += p.g_total * p.cp_gas * (p.t_gas_in - p.t_liquid)
        self.q_normal = p.f_liquid * p.latent - sensible  # kcal/min
        self.q_max = self.q_normal / p.hv_normal
        self.a_valve = math.exp(-p.dt / p.tau_valve)
        self.a_tx = math.exp(-p.dt / p.tau_transmitter)
        self.a_tw = math.exp(-p.dt / p.tau_thermowell)
        # per transmitter column YP, YL, YF, YT, YFL
        self._a_tx_columns = np.array([self.a_tx, self.a_tx, self.a_tx, self.a_tw, self.a_tx])

    # ----- process physics -------------------------------------------------------------
    def _valve_shape(self, p_up: Any, p_down: Any) -> Any:
        """Y·p1·sqrt(x) of the gas valve equation; choked at x = Fγ·xT, 0 without forward ΔP."""
        x = np.minimum(np.maximum((p_up - p_down) / p_up, 0.0), self.x_choke)
        y = 1.0 - x / (3.0 * self.x_choke)
        return y * p_up * np.sqrt(x)

    def gas_valve_flow(self, p_supply: Any, p: Any, u: Any) -> Any:
        """PCV101 molar flow (kmol/min) from supply ``p_supply`` to ``p`` (kPa abs) at opening u."""
        return self.k_gas * u * self._valve_shape(p_supply, p)

    def liquid_valve_flow(self, p_pump: Any, p: Any, u: Any) -> Any:
        """LCV130 liquid flow (kmol/min): C·u·sqrt(Δp), no reverse flow."""
        return self.k_liquid * u * np.sqrt(np.maximum(p_pump - p, 0.0))

    def hooks(self, dist: DisturbanceSet, t: float) -> Hooks:
        """The disturbance hooks at time ``t`` (minutes)."""
        p = self.params
        values: dict[str, Any] = {
            "p_supply": self.p_supply,
            "p_pump": self.p_pump,
            "steam": 1.0,
            "recycle": 1.0,
            "uptake": 1.0,
        }
        for ch in dist.channels:
            k = ch.kind
            if k is MalfunctionKind.SUPPLY_PRESSURE:
                values["p_supply"] = p.p_atm + (self.p_supply - p.p_atm) * ch.factor(t)
            elif k is MalfunctionKind.PUMP_PRESSURE:
                values["p_pump"] = p.p_atm + (self.p_pump - p.p_atm) * ch.factor(t)
            elif k is MalfunctionKind.STEAM_SUPPLY:
                values["steam"] = ch.factor(t)
            elif k is MalfunctionKind.RECYCLE_GAS:
                values["recycle"] = ch.factor(t)
            elif k is MalfunctionKind.C2H4_UPTAKE:
                values["uptake"] = ch.factor(t)
        return Hooks(**values)

    def rates(
        self,
        x_p: Any,
        x_ml: Any,
        x_tl: Any,
        x_nc: Any,
        u_p: Any,
        u_l: Any,
        u: Inputs,
        h: Hooks,
    ) -> Rates:
        """Derivatives of pressure, holdup, temperature and loop vapour, and the flows behind.

        ``u_p``/``u_l`` are the valve stem positions, ``u`` supplies the steam valve and the
        trip valves (a closed trip valve stops its flow whatever the control valve does).
        """
        p = self.params
        f101 = self.gas_valve_flow(h.p_supply, x_p, u_p) * u.xv_gas
        uptake = p.f_uptake * h.uptake * (x_p / self.p_normal) ** p.alpha_uptake
        f_liq = self.liquid_valve_flow(h.p_pump, x_p, u_l) * u.xv_liquid
        g_inert = self.g_recycle_inert * h.recycle + f101
        g_cond = p.g_condensable * h.recycle
        # wetted fraction of heater coil and gas contact: 1 above the dry level, -> 0 when empty
        wet = np.clip(x_ml / self.holdup_dry, 0.0, 1.0)
        pc = self.pc_table(x_tl)
        evap = wet * self.eta * (g_inert * pc / np.maximum(x_p - pc, 1.0) - g_cond)
        # entrainment: the excess of feed over evaporation, in full once V130 is full
        excess = np.maximum(f_liq - evap, 0.0)
        entrained = (x_ml - self.holdup_carryover) / (self.holdup_full - self.holdup_carryover)
        carry = excess * np.maximum(entrained, 0.0)
        cond = x_nc / self.tau_loop
        q = self.q_max * hv_duty(u.hv, h.steam, u.xv_steam)
        heat = (
            wet * q
            + f_liq * p.cp_liquid * (p.t_liquid_in - x_tl)
            + wet * (g_inert + g_cond) * p.cp_gas * (p.t_gas_in - x_tl)
            - evap * p.latent
        )
        return Rates(
            dp=(f101 - uptake + evap + carry - cond) / self.cap_gas,
            dml=f_liq - evap - carry,
            dtl=heat / (np.maximum(x_ml, self.holdup_dry) * p.cp_liquid),
            dnc=evap + carry - cond,
            f101=f101,
            uptake=uptake,
            f_liquid=f_liq,
            evap=evap,
            carry=carry,
            cond=cond,
        )

    # ----- states --------------------------------------------------------------------
    def normal_inputs(self, n: int) -> Inputs:
        p = self.params
        return Inputs(
            sv_p=np.full(n, self.p_normal),
            sv_l=np.full(n, p.level_normal),
            auto_p=np.ones(n, dtype=bool),
            auto_l=np.ones(n, dtype=bool),
            man_p=np.full(n, p.pc130.bias),
            man_l=np.full(n, p.lc130.bias),
            hv=np.full(n, p.hv_normal),
            xv_gas=np.ones(n, dtype=bool),
            xv_liquid=np.ones(n, dtype=bool),
            xv_steam=np.ones(n, dtype=bool),
        )

    def normal_state(self, n: int = 1) -> FloatArray:
        """The normal operating point for ``n`` plants, shape (n, N_STATES)."""
        p = self.params
        x = np.zeros((n, N_STATES))
        x[:, S.P] = self.p_normal
        x[:, S.ML] = self.holdup_normal
        x[:, S.TL] = p.t_liquid
        x[:, S.UP] = p.u_pcv101
        x[:, S.UL] = p.u_lcv130
        x[:, S.IP] = (p.u_pcv101 - p.pc130.bias) / p.pc130.kc
        x[:, S.IL] = (p.u_lcv130 - p.lc130.bias) / p.lc130.kc
        x[:, S.YP] = self.p_normal
        x[:, S.YL] = p.level_normal
        x[:, S.YF] = p.f_uptake
        x[:, S.YT] = p.t_liquid
        x[:, S.YFL] = p.f_liquid
        x[:, S.OUTP] = p.u_pcv101
        x[:, S.OUTL] = p.u_lcv130
        x[:, S.NC] = p.f_liquid * self.tau_loop
        return x

    def level(self, holdup: Any) -> Any:
        """The V130 level (fraction 0-1) of a holdup (kmol)."""
        return holdup / self.holdup_full

    # ----- measurements ----------------------------------------------------------------
    def measured(self, x: FloatArray, dist: DisturbanceSet, t: float) -> dict[str, FloatArray]:
        """Transmitter readings with sensor faults applied, internal units, arrays (n,)."""
        out = {
            "PC130.PV": x[:, S.YP],
            "FI101.PV": x[:, S.YF],
            "LC130.PV": x[:, S.YL],
            "TI130.PV": x[:, S.YT],
            "FI130.PV": x[:, S.YFL],
        }
        for ch in dist.channels:
            if ch.kind is MalfunctionKind.SENSOR_BIAS and ch.element is not None:
                out[ch.element] = out[ch.element] * (1.0 + ch.magnitude * ch.progress(t))
            elif ch.kind is MalfunctionKind.SENSOR_DRIFT and ch.element is not None:
                # the drift rate is in the tag's display unit per minute (signal table scaling)
                rate = SIGNALS_BY_TAG[ch.element].scaling.rate_to_internal(ch.magnitude)
                out[ch.element] = out[ch.element] + rate * ch.elapsed(t)
        return out

    def process_values(
        self, x: FloatArray, u: Inputs, dist: DisturbanceSet, t: float
    ) -> dict[str, Any]:
        """Process values the state does not hold, internal units, arrays (n,) or scalars:
        ``p_supply`` the C2H4 supply pressure (kPa abs), ``steam_duty`` the steam duty into
        V130 (kcal/min, on the wetted part of the coil), ``level`` the true V130 level
        (fraction), ``vapour`` the condensable vapour V130 sends into the loop (evaporation
        plus liquid carry-over, kmol/min) and ``carryover`` the liquid carried over
        (kmol/min)."""
        hooks = self.hooks(dist, t)
        r = self.rates(
            x[:, S.P], x[:, S.ML], x[:, S.TL], x[:, S.NC], x[:, S.UP], x[:, S.UL], u, hooks
        )
        wet = np.clip(x[:, S.ML] / self.holdup_dry, 0.0, 1.0)
        return {
            "p_supply": hooks.p_supply,
            "steam_duty": wet * self.q_max * hv_duty(u.hv, hooks.steam, u.xv_steam),
            "level": self.level(x[:, S.ML]),
            "vapour": r.evap + r.carry,
            "carryover": r.carry,
        }

    def _valve_targets(
        self, out_p: FloatArray, out_l: FloatArray, dist: DisturbanceSet, t: float
    ) -> tuple[FloatArray, FloatArray]:
        for ch in dist.channels:
            if ch.kind is MalfunctionKind.VALVE_STUCK:
                stuck = ch.progress(t) > 0.0
                if ch.element == "PCV101":
                    out_p = np.where(stuck, ch.magnitude, out_p)
                else:
                    out_l = np.where(stuck, ch.magnitude, out_l)
        return out_p, out_l

    # ----- fixed-step DCS scheme ------------------------------------------------------
    def step(self, x: FloatArray, u: Inputs, dist: DisturbanceSet, t: float) -> FloatArray:
        """Advance the batch ``x`` by one scan ``dt`` from time ``t``; returns the new state.

        Per scan: the PI loops read the transmitters and set their outputs (zero-order hold
        over the scan, as a DCS does); the valves follow with their first-order lag, solved
        exactly; pressure, holdup and temperature advance by Heun's method (explicit
        trapezoid, second order); the transmitters lag the new process values, solved
        exactly. The lags are linear and solved in closed form, so the step may be longer
        than the 3 s transmitter lag without instability.
        """
        p = self.params
        dt = p.dt
        pv = self.measured(x, dist, t)
        out_p, i_p = pi_scan(p.pc130, u.sv_p, pv["PC130.PV"], x[:, S.IP], u.auto_p, u.man_p, dt)
        out_l, i_l = pi_scan(p.lc130, u.sv_l, pv["LC130.PV"], x[:, S.IL], u.auto_l, u.man_l, dt)
        tgt_p, tgt_l = self._valve_targets(out_p, out_l, dist, t)
        up0, ul0 = x[:, S.UP], x[:, S.UL]
        up1 = tgt_p + (up0 - tgt_p) * self.a_valve
        ul1 = tgt_l + (ul0 - tgt_l) * self.a_valve
        hooks = self.hooks(dist, t + 0.5 * dt)
        ml0, tl0 = x[:, S.ML], x[:, S.TL]
        pr0, nc0 = x[:, S.P], x[:, S.NC]
        k1 = self.rates(pr0, ml0, tl0, nc0, up0, ul0, u, hooks)
        k2 = self.rates(
            pr0 + dt * k1.dp,
            np.maximum(ml0 + dt * k1.dml, 0.0),
            tl0 + dt * k1.dtl,
            nc0 + dt * k1.dnc,
            up1,
            ul1,
            u,
            hooks,
        )
        h2 = 0.5 * dt
        new = np.empty_like(x)
        pr1 = pr0 + h2 * (k1.dp + k2.dp)
        ml1 = ml0 + h2 * (k1.dml + k2.dml)
        tl1 = tl0 + h2 * (k1.dtl + k2.dtl)
        nc1 = nc0 + h2 * (k1.dnc + k2.dnc)
        carry = h2 * (k1.carry + k2.carry)
        # the vessel holds no more than full: what the trapezoid puts above goes over with the
        # gas (into the loop as vapour), so the balances still close; it cannot go below empty
        over = np.maximum(ml1 - self.holdup_full, 0.0)
        ml1 = np.maximum(ml1 - over, 0.0)
        carry = carry + over
        pr1 = pr1 + over / self.cap_gas
        nc1 = nc1 + over
        new[:, S.P] = pr1
        new[:, S.ML] = ml1
        new[:, S.TL] = tl1
        new[:, S.NC] = nc1
        new[:, S.UP] = up1
        new[:, S.UL] = ul1
        new[:, S.IP] = i_p
        new[:, S.IL] = i_l
        new[:, S.OUTP] = out_p
        new[:, S.OUTL] = out_l
        f101 = self.gas_valve_flow(hooks.p_supply, pr1, up1) * u.xv_gas
        f_liq = self.liquid_valve_flow(hooks.p_pump, pr1, ul1) * u.xv_liquid
        # transmitters (YP, YL, YF, YT, YFL are adjacent columns) lag the new values exactly
        measured = np.stack((pr1, self.level(ml1), f101, tl1, f_liq), axis=1)
        tx = slice(S.YP, S.YFL + 1)
        new[:, tx] = measured + (x[:, tx] - measured) * self._a_tx_columns
        # integrated flows (N_F101 .. N_EVAP adjacent), trapezoid like the states
        k1f = np.stack((k1.f101, k1.uptake, k1.f_liquid, k1.evap), axis=1)
        k2f = np.stack((k2.f101, k2.uptake, k2.f_liquid, k2.evap), axis=1)
        acc = slice(S.N_F101, S.N_EVAP + 1)
        new[:, acc] = x[:, acc] + h2 * (k1f + k2f)
        new[:, S.N_CARRY] = x[:, S.N_CARRY] + carry
        new[:, S.N_COND] = x[:, S.N_COND] + h2 * (k1.cond + k2.cond)
        return new

    # ----- continuous right-hand side --------------------------------------------------
    def rhs(self, t: float, x: FloatArray, u: Inputs, dist: DisturbanceSet) -> FloatArray:
        """dx/dt of the batch ``x`` (shape (n, N_STATES)) with the PI loops as continuous.

        The reference form of the model for ``solve_ivp``: the controller outputs are
        algebraic in the integral states and the transmitter readings (no anti-windup; use it
        where the outputs stay inside 0-1). Columns OUTP/OUTL do not move.
        """
        p = self.params
        pv = self.measured(x, dist, t)
        dx = np.zeros_like(x)
        outs = []
        for loop, sv, key, col, auto, man in (
            (p.pc130, u.sv_p, "PC130.PV", S.IP, u.auto_p, u.man_p),
            (p.lc130, u.sv_l, "LC130.PV", S.IL, u.auto_l, u.man_l),
        ):
            e = loop.action * (sv - pv[key]) / loop.span
            dx[:, col] = np.where(auto, e / loop.ti, 0.0)
            outs.append(np.where(auto, np.clip(loop.bias + loop.kc * (e + x[:, col]), 0, 1), man))
        tgt_p, tgt_l = self._valve_targets(outs[0], outs[1], dist, t)
        hooks = self.hooks(dist, t)
        r = self.rates(
            x[:, S.P], x[:, S.ML], x[:, S.TL], x[:, S.NC], x[:, S.UP], x[:, S.UL], u, hooks
        )
        dx[:, S.P] = r.dp
        dx[:, S.ML] = r.dml
        dx[:, S.TL] = r.dtl
        dx[:, S.NC] = r.dnc
        dx[:, S.UP] = (tgt_p - x[:, S.UP]) / p.tau_valve
        dx[:, S.UL] = (tgt_l - x[:, S.UL]) / p.tau_valve
        tau = p.tau_transmitter
        dx[:, S.YP] = (x[:, S.P] - x[:, S.YP]) / tau
        dx[:, S.YL] = (self.level(x[:, S.ML]) - x[:, S.YL]) / tau
        dx[:, S.YF] = (r.f101 - x[:, S.YF]) / tau
        dx[:, S.YT] = (x[:, S.TL] - x[:, S.YT]) / p.tau_thermowell
        dx[:, S.YFL] = (r.f_liquid - x[:, S.YFL]) / tau
        dx[:, S.N_F101] = r.f101
        dx[:, S.N_UPTAKE] = r.uptake
        dx[:, S.N_LIQ] = r.f_liquid
        dx[:, S.N_EVAP] = r.evap
        dx[:, S.N_CARRY] = r.carry
        dx[:, S.N_COND] = r.cond
        return dx

    def check(self, x: FloatArray, t: float) -> None:
        """Raise :class:`IntegrationError` if any plant left the finite, physical domain."""
        bad = ~np.isfinite(x).all(axis=1)
        bad |= x[:, S.P] <= 0.0
        bad |= (x[:, S.ML] < 0.0) | (x[:, S.ML] > self.holdup_full * (1.0 + 1e-9))
        bad |= (x[:, S.TL] < -50.0) | (x[:, S.TL] > 400.0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            row = ", ".join(f"{s.name}={x[i, s]:.6g}" for s in S)
            raise IntegrationError(
                f"integration left the physical domain at t={t:.3f} min in plant {i} of "
                f"{len(x)}: {row}"
            )
