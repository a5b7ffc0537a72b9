"""Whole-plant malfunction scenarios (issue 10 item 4) and the schedule that drives the model.

Scenarios are data (``simulator/data/vam_plant/scenarios.json``): each has parameters with
ranges, a one-line operator description, its sources (W1, W2, W3, W3s, W4 places, or "ours")
and the response the sources (or we) expect; its malfunctions name their parameters as
``"$name"`` (or ``"$name/k"``, divided by k). A scenario resolves to :class:`VamMalfunction`
objects (what fails, where, when, how much, how fast, for how long), and a
:class:`FaultSchedule` turns the malfunctions of a batch of plants into the model's
:class:`~opsynth.simulator.vam.model.Disturbances` at any time (``disturbances``), the
set-point moves a scenario makes (``setpoints``) and the values a frozen transmitter or a valve
stuck "where it is" keep (``capture``, carried in :class:`FaultMemory`).

Malfunction kinds and the model hook each acts through (``model.py`` documents the hooks):

====================  ==============================================  =======================
kind                  magnitude                                       hook
====================  ==============================================  =======================
c2h4_supply_pressure  x normal gauge pressure of the C2H4 header        c2h4_supply_pressure
c2h6_in_c2h4          C2H6 mole fraction of the fresh C2H4             c2h6_in_c2h4
feed_loss             fraction delivered (O2, HAc, column_feed)        o2_feed / hac_feed / ...
mv_factor             x what a final element delivers (MV tag)         mv_factor
valve_stuck           fraction of the MV range, or -1 = where it is    mv_stuck
compressor_head       x the compressor's pressure rise                 compressor_head
separator_cooling     fraction of the separator cooler's capacity      separator_cooling
reactor_cooling       fraction of the steam drum's heat removal        reactor_cooling
catalyst_activity     the activity reached (W3's T < 180 degC branch)  catalyst_age
analyser_zero         (1) the analyser reads 0 (W3 IDs 5-7)           analyser_*
sensor_bias           added to the reading, engineering units          measurement_bias
sensor_freeze         (1) the reading holds its value at onset         measurement_hold
sensor_fail           the reading shown, engineering units             measurement_hold
setpoint              the set point reached (loop tag)                 control.set_setpoint
====================  ==============================================  =======================

Timing: a malfunction starts at ``onset_min``, reaches full size after ``ramp_min`` (0 = step),
lasts ``duration_min`` (inf = until cleared) and then returns to normal over ``ramp_min``.
Stuck valves, frozen and failed readings and zeroed analysers act while the malfunction is on
(their ramp is not used). Scenarios start their malfunctions at t = 0; the procedure starts
``start_min`` later (the feed section's convention, ``opsynth.simulator.scenarios``).

Using a schedule with the model, per integration step from time t (``h`` long)::

    memory = schedule.capture(t, result.measurements, result.delivered_mv, memory)
    d = schedule.disturbances(t, memory)      # held over the step
    for tag, value, rows in schedule.setpoints(t):
        cstate = control.set_setpoint(cstate, tag, value, plants=rows)
    ... model.rhs(x, u, d, aux, time) inside the step ...

``result`` is the last ``model.rhs`` result at t (the readings and delivered MVs the capture
freezes). A new Jacobian is worth taking at the times of ``schedule.events()``.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from functools import cache
from importlib import resources
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.errors import ScenarioError
from opsynth.simulator.plants import MalfunctionHook
from opsynth.simulator.scenarios import ParamSpec, param_of, resolve_params
from opsynth.simulator.signals import SignalKind
from opsynth.simulator.vam import constants as cst
from opsynth.simulator.vam import layout as lay
from opsynth.simulator.vam import model
from opsynth.simulator.vam.control import default_loop_table
from opsynth.simulator.vam.signals import VAM_SIGNALS
from opsynth.simulator.vam.streams import FloatArray

P_ATM = 14.696
"""psia, the atmosphere (gauge = absolute - P_ATM)."""
IntArray = NDArray[np.int64]
_MIN_PER_YEAR = 365.0 * 24.0 * 60.0


class VamMalfunctionKind(StrEnum):
    """The model hooks a whole-plant malfunction acts through (module docstring table)."""

    C2H4_SUPPLY_PRESSURE = "c2h4_supply_pressure"
    C2H6_IN_C2H4 = "c2h6_in_c2h4"
    FEED_LOSS = "feed_loss"
    MV_FACTOR = "mv_factor"
    VALVE_STUCK = "valve_stuck"
    COMPRESSOR_HEAD = "compressor_head"
    SEPARATOR_COOLING = "separator_cooling"
    REACTOR_COOLING = "reactor_cooling"
    CATALYST_ACTIVITY = "catalyst_activity"
    ANALYSER_ZERO = "analyser_zero"
    SENSOR_BIAS = "sensor_bias"
    SENSOR_FREEZE = "sensor_freeze"
    SENSOR_FAIL = "sensor_fail"
    SETPOINT = "setpoint"


K = VamMalfunctionKind
FEEDS = ("O2", "HAc", "column_feed")
"""Elements of ``feed_loss``: the fresh O2 (FV102), fresh HAc (LCV220), the column feed pump."""
ANALYSERS = ("AI211", "AI200", "AI190")
"""Analysers of W3's IDs 5-7: organic product, column bottom, gas recycle."""
STUCK_WHERE_IT_IS = -1.0
"""``valve_stuck`` magnitude meaning: stuck at its position at onset."""


def _loop_tags() -> tuple[str, ...]:
    return default_loop_table().tag


def _sensor_elements() -> tuple[str, ...]:
    return (*lay.MEASUREMENT_TAGS, *ANALYSERS)


# kind -> (magnitude lo, hi, unit, elements or None, description)
_KIND_INFO: dict[K, tuple[float, float, str, tuple[str, ...] | None, str]] = {
    K.C2H4_SUPPLY_PRESSURE: (
        0.0,
        2.0,
        "x normal",
        None,
        "fresh C2H4 header gauge pressure upstream of PCV101, factor on normal (150 psia)",
    ),
    K.C2H6_IN_C2H4: (0.0, 0.05, "mol fraction", None, "C2H6 fraction of the fresh C2H4"),
    K.FEED_LOSS: (0.0, 1.0, "fraction delivered", FEEDS, "a fresh feed or the column feed lost"),
    K.MV_FACTOR: (0.0, 2.0, "x normal", lay.MV_TAGS, "a final element delivers a factor more"),
    K.VALVE_STUCK: (
        -1.0,
        1.0,
        "fraction of the MV range (-1 = where it is)",
        lay.MV_TAGS,
        "a final element's positioner fails: it stays at one opening",
    ),
    K.COMPRESSOR_HEAD: (0.0, 1.5, "x normal", None, "compressor pressure rise (degradation)"),
    K.SEPARATOR_COOLING: (0.0, 1.0, "fraction", None, "separator cooler capacity (CW loss)"),
    K.REACTOR_COOLING: (0.0, 1.0, "fraction", None, "reactor steam drum heat removal"),
    K.CATALYST_ACTIVITY: (0.05, 1.0, "activity", None, "catalyst activity (decay)"),
    K.ANALYSER_ZERO: (1.0, 1.0, "flag", ANALYSERS, "an analyser off line reads 0 (W3)"),
    K.SENSOR_BIAS: (
        -math.inf,
        math.inf,
        "engineering units of the tag",
        lay.MEASUREMENT_TAGS,
        "a transmitter reads high or low by a fixed amount",
    ),
    K.SENSOR_FREEZE: (
        1.0,
        1.0,
        "flag",
        (*lay.MEASUREMENT_TAGS, *ANALYSERS),
        "a transmitter or analyser holds its last value",
    ),
    K.SENSOR_FAIL: (
        -math.inf,
        math.inf,
        "engineering units of the tag",
        lay.MEASUREMENT_TAGS,
        "a transmitter fails to a fixed reading",
    ),
    K.SETPOINT: (-math.inf, math.inf, "engineering units of the loop's CV", None, "set point"),
}


def kind_elements(kind: VamMalfunctionKind) -> tuple[str, ...]:
    """Valid elements of ``kind`` (empty for a plant-wide kind)."""
    if kind is K.SETPOINT:
        return _loop_tags()
    return _KIND_INFO[kind][3] or ()


def malfunction_hooks() -> tuple[MalfunctionHook, ...]:
    """The whole plant's malfunction hooks, for its ``PlantDefinition``."""
    return tuple(
        MalfunctionHook(k.value, info[4], kind_elements(k), info[0], info[1], info[2])
        for k, info in _KIND_INFO.items()
    )


def _measurement_columns(element: str) -> list[int]:
    if element in ANALYSERS:
        return [i for i, t in enumerate(lay.MEASUREMENT_TAGS) if t.startswith(element + ".")]
    return [lay.MEASUREMENT_INDEX[element]]


@dataclass(frozen=True)
class VamMalfunction:
    """One whole-plant malfunction (see the module docstring for kinds and timing)."""

    kind: VamMalfunctionKind
    magnitude: float = 1.0
    onset_min: float = 0.0
    ramp_min: float = 0.0
    duration_min: float = math.inf
    element: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, VamMalfunctionKind):
            try:
                object.__setattr__(self, "kind", VamMalfunctionKind(self.kind))
            except ValueError:
                kinds = ", ".join(k.value for k in VamMalfunctionKind)
                raise ScenarioError(
                    f"VamMalfunction.kind = {self.kind!r} is not a kind; valid: {kinds}"
                ) from None
        for name in ("magnitude", "onset_min", "ramp_min", "duration_min"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v):
                raise ScenarioError(f"VamMalfunction.{name} must be a number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not math.isfinite(self.magnitude) or not math.isfinite(self.onset_min):
            raise ScenarioError("VamMalfunction: magnitude and onset_min must be finite")
        if self.ramp_min < 0 or not math.isfinite(self.ramp_min) or self.duration_min <= 0:
            raise ScenarioError("VamMalfunction: ramp_min >= 0 finite and duration_min > 0")
        lo, hi, unit, _, _ = _KIND_INFO[self.kind]
        if not lo <= self.magnitude <= hi:
            raise ScenarioError(
                f"VamMalfunction.magnitude = {self.magnitude:g} is outside {lo:g}..{hi:g} "
                f"{unit} of {self.kind.value}"
            )
        valid = kind_elements(self.kind)
        if valid and self.element not in valid:
            raise ScenarioError(
                f"VamMalfunction.element: {self.kind.value} needs one of {', '.join(valid)}, "
                f"got {self.element!r}"
            )
        if not valid and self.element is not None:
            raise ScenarioError(
                f"VamMalfunction.element: {self.kind.value} acts on no element, "
                f"got {self.element!r}"
            )

    def progress(self, t: float) -> float:
        """Fraction of full size at time t: ramps up from onset, holds for the duration, ramps
        back down (steps where ramp_min = 0)."""
        r = self.ramp_min
        end = self.onset_min + self.duration_min
        if r > 0:
            rise = min(max((t - self.onset_min) / r, 0.0), 1.0)
            fall = 1.0 if math.isinf(end) else min(max((end + r - t) / r, 0.0), 1.0)
        else:
            rise = 1.0 if t >= self.onset_min else 0.0
            fall = 1.0 if t < end else 0.0
        return min(rise, fall)

    def active(self, t: float) -> bool:
        """On at time t (the switch of the stuck/frozen/failed/zero kinds)."""
        end = self.onset_min + self.duration_min
        return self.onset_min <= t < end


class FaultMemory(NamedTuple):
    """What a schedule remembers from the run: readings frozen at onset (n, 43) and MVs of
    valves stuck where they were (n, 26); NaN = nothing captured."""

    hold: FloatArray
    stuck: FloatArray

    @classmethod
    def empty(cls, n: int) -> FaultMemory:
        return cls(np.full((n, lay.N_MEASUREMENTS), np.nan), np.full((n, lay.N_MVS), np.nan))

    def take(self, rows: Sequence[int] | FloatArray) -> FaultMemory:
        idx = np.asarray(rows, dtype=np.int64)
        return FaultMemory(self.hold[idx].copy(), self.stuck[idx].copy())


class SetpointMove(NamedTuple):
    """A scenario's set-point move at one time: loop tag, value (n,), plants it applies to."""

    loop: str
    value: FloatArray
    plants: IntArray


@dataclass(frozen=True, eq=False)
class FaultSchedule:
    """The malfunctions of n plants (one tuple per plant) as model inputs over time."""

    per_plant: tuple[tuple[VamMalfunction, ...], ...]

    @classmethod
    def build(cls, per_plant: Sequence[Sequence[VamMalfunction]]) -> FaultSchedule:
        return cls(tuple(tuple(p) for p in per_plant))

    @classmethod
    def broadcast(cls, malfunctions: Sequence[VamMalfunction], n: int) -> FaultSchedule:
        return cls.build([tuple(malfunctions)] * n)

    @property
    def n(self) -> int:
        return len(self.per_plant)

    def _items(self) -> list[tuple[int, VamMalfunction]]:
        return [(i, m) for i, p in enumerate(self.per_plant) for m in p]

    def events(self) -> tuple[float, ...]:
        """Times at which a malfunction switches or a ramp starts or ends (sorted)."""
        out: set[float] = set()
        for _, m in self._items():
            end = m.onset_min + m.duration_min
            out.update({m.onset_min, m.onset_min + m.ramp_min})
            if math.isfinite(end):
                out.update({end, end + m.ramp_min})
        return tuple(sorted(out))

    def capture(
        self,
        t: float,
        measurements: FloatArray,
        delivered_mv: FloatArray,
        memory: FaultMemory | None = None,
    ) -> FaultMemory:
        """Freeze what a malfunction active at t holds: readings of ``sensor_freeze`` and the
        MVs of valves stuck where they are, from the current readings and delivered MVs (n,
        43 / 26), once (already captured values are kept). Cleared when the fault ends."""
        mem = FaultMemory.empty(self.n) if memory is None else memory
        hold, stuck = mem.hold.copy(), mem.stuck.copy()
        live_hold = np.zeros(hold.shape, dtype=bool)
        live_stuck = np.zeros(stuck.shape, dtype=bool)
        for i, m in self._items():
            if not m.active(t):
                continue
            if m.kind is K.SENSOR_FREEZE:
                assert m.element is not None
                for col in _measurement_columns(m.element):
                    live_hold[i, col] = True
                    if np.isnan(hold[i, col]):
                        hold[i, col] = measurements[i, col]
            elif m.kind is K.VALVE_STUCK and m.magnitude == STUCK_WHERE_IT_IS:
                assert m.element is not None
                col = lay.MV_TAGS.index(m.element)
                live_stuck[i, col] = True
                if np.isnan(stuck[i, col]):
                    stuck[i, col] = delivered_mv[i, col]
        return FaultMemory(np.where(live_hold, hold, np.nan), np.where(live_stuck, stuck, np.nan))

    def disturbances(self, t: float, memory: FaultMemory | None = None) -> model.Disturbances:
        """The model's disturbances of the n plants at time t (held over an integration
        step). ``memory`` from :meth:`capture` supplies frozen readings and stuck-where-it-is
        MVs (without it those faults have no effect yet)."""
        n = self.n
        d = model.Disturbances.none(n)
        fields: dict[str, FloatArray] = {}

        def vec(name: str, base: FloatArray | float) -> FloatArray:
            if name not in fields:
                fields[name] = np.broadcast_to(np.asarray(base, dtype=np.float64), (n,)).copy()
            return fields[name]

        def mat(name: str, width: int, fill: float) -> FloatArray:
            if name not in fields:
                fields[name] = np.full((n, width), fill)
            return fields[name]

        table = default_loop_table()
        p_nom = model.C2H4_SUPPLY_P_NOMINAL
        for i, m in self._items():
            p = m.progress(t)
            on = m.active(t)
            k = m.kind
            if k is K.C2H4_SUPPLY_PRESSURE:
                f = 1.0 + (m.magnitude - 1.0) * p
                vec("c2h4_supply_pressure", d.c2h4_supply_pressure)[i] = P_ATM + f * (p_nom - P_ATM)
            elif k is K.C2H6_IN_C2H4:
                base = float(d.c2h6_in_c2h4[i])
                vec("c2h6_in_c2h4", d.c2h6_in_c2h4)[i] = base + (m.magnitude - base) * p
            elif k is K.FEED_LOSS:
                feed = {"O2": "o2_feed", "HAc": "hac_feed", "column_feed": "column_feed"}
                assert m.element is not None
                vec(feed[m.element], 1.0)[i] = 1.0 + (m.magnitude - 1.0) * p
            elif k is K.MV_FACTOR:
                assert m.element is not None
                col = lay.MV_TAGS.index(m.element)
                mat("mv_factor", lay.N_MVS, 1.0)[i, col] = 1.0 + (m.magnitude - 1.0) * p
            elif k is K.VALVE_STUCK and on:
                assert m.element is not None
                col = lay.MV_TAGS.index(m.element)
                if m.magnitude == STUCK_WHERE_IT_IS:
                    value = np.nan if memory is None else float(memory.stuck[i, col])
                else:
                    lp = int(table.mv_loop[col])
                    value = float(table.u_lo[lp] + m.magnitude * (table.u_hi[lp] - table.u_lo[lp]))
                mat("mv_stuck", lay.N_MVS, np.nan)[i, col] = value
            elif k in (K.COMPRESSOR_HEAD, K.SEPARATOR_COOLING, K.REACTOR_COOLING):
                vec(k.value, 1.0)[i] = 1.0 + (m.magnitude - 1.0) * p
            elif k is K.CATALYST_ACTIVITY:
                a = 1.0 + (m.magnitude - 1.0) * p
                vec("catalyst_age", 0.0)[i] += (
                    -math.log(a) * float(cst.TAU_ACTIVITY_W3) * _MIN_PER_YEAR
                )
            elif k is K.ANALYSER_ZERO and on:
                assert m.element is not None
                name = {"AI211": "analyser_organic", "AI200": "analyser_bottoms"}.get(
                    m.element, "analyser_gas"
                )
                vec(name, 1.0)[i] = 0.0
            elif k is K.SENSOR_BIAS:
                assert m.element is not None
                col = lay.MEASUREMENT_INDEX[m.element]
                mat("measurement_bias", lay.N_MEASUREMENTS, 0.0)[i, col] += m.magnitude * p
            elif k is K.SENSOR_FREEZE and on and memory is not None:
                assert m.element is not None
                hold = mat("measurement_hold", lay.N_MEASUREMENTS, np.nan)
                for col in _measurement_columns(m.element):
                    hold[i, col] = memory.hold[i, col]
            elif k is K.SENSOR_FAIL and on:
                assert m.element is not None
                col = lay.MEASUREMENT_INDEX[m.element]
                mat("measurement_hold", lay.N_MEASUREMENTS, np.nan)[i, col] = m.magnitude
        return replace(d, **fields) if fields else d

    def setpoints(self, t: float, dt: float = 0.0) -> tuple[SetpointMove, ...]:
        """Set-point moves due at t: each ``setpoint`` malfunction sets its loop's SP to
        normal + (magnitude - normal) x progress while it ramps or returns (apply them with
        ``control.set_setpoint``); outside those windows it leaves the SP to the operator.

        ``dt``: the caller's step. A move is due while onset <= t <= onset + ramp, or, with
        dt > 0, onset <= t < onset + ramp + dt, so that a step (or a ramp's end) that falls
        between two calls is applied at the first call after it (likewise for the return)."""
        table = default_loop_table()
        moves: dict[str, tuple[FloatArray, FloatArray]] = {}

        def due(start: float, ramp: float) -> bool:
            if dt > 0:
                return start <= t < start + ramp + dt
            return start <= t <= start + ramp

        for i, m in self._items():
            if m.kind is not K.SETPOINT or t < m.onset_min:
                continue
            assert m.element is not None
            end = m.onset_min + m.duration_min
            if not (due(m.onset_min, m.ramp_min) or due(end, m.ramp_min)):
                continue
            sp0 = float(table.setpoint[table.column(m.element)])
            value, rows = moves.setdefault(m.element, (np.zeros(self.n), np.zeros(self.n)))
            value[i] = sp0 + (m.magnitude - sp0) * m.progress(t)
            rows[i] = 1.0
        return tuple(
            SetpointMove(tag, value, np.flatnonzero(rows).astype(np.int64))
            for tag, (value, rows) in moves.items()
        )


# ----------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class VamScenario:
    """A named whole-plant scenario (``ScenarioLike``): parameters, malfunctions, sources."""

    name: str
    title: str
    description: str
    params: tuple[ParamSpec, ...]
    specs: tuple[Mapping[str, Any], ...]
    """The malfunctions as data: values are numbers or ``"$param"`` references."""
    sources: tuple[Mapping[str, Any], ...]
    expected: tuple[str, ...]
    """The response the sources describe (or we expect; each line says which)."""
    notes: str = ""
    """What to know when running it (e.g. the step size a transient needs)."""
    target: str | None = None
    """The measurement a procedure for this scenario holds by default (``scenario_target``)."""
    target_why: str = ""
    """Why that measurement (ours: the protected tag furthest off normal under PID alone)."""

    def param(self, name: str) -> ParamSpec:
        return param_of(self.name, self.params, name)

    def resolve(self, values: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Every parameter with defaults filled in; ScenarioError names a bad one."""
        return resolve_params(self.name, self.params, values)

    def malfunctions(self, values: Mapping[str, Any] | None = None) -> tuple[VamMalfunction, ...]:
        v = self.resolve(values)

        def val(x: Any) -> Any:
            if isinstance(x, str) and x.startswith("$"):
                name, _, divisor = x[1:].partition("/")
                return v[name] / float(divisor) if divisor else v[name]
            return x

        out = []
        for spec in self.specs:
            kw = {key: val(x) for key, x in spec.items()}
            if kw.get("duration_min") is None:
                kw["duration_min"] = math.inf
            out.append(VamMalfunction(**kw))
        return tuple(out)


def measurement_tags() -> frozenset[str]:
    """The whole plant's measured tags (what a scenario's objective may hold)."""
    return frozenset(s.tag for s in VAM_SIGNALS if s.kind is SignalKind.MEASUREMENT)


def _load() -> dict[str, VamScenario]:
    text = (
        resources.files("opsynth.simulator") / "data" / "vam_plant" / "scenarios.json"
    ).read_text(encoding="utf-8")
    data = json.loads(text)
    out: dict[str, VamScenario] = {}
    for s in data["scenarios"]:
        params = tuple(
            ParamSpec(p["name"], p["lo"], p["hi"], p["default"], p["unit"], p["description"])
            for p in s["params"]
        )
        sc = VamScenario(
            s["name"],
            s["title"],
            s["description"],
            params,
            tuple(s["malfunctions"]),
            tuple(s["source"]),
            tuple(s["expected"]),
            s.get("notes", ""),
            s.get("objective", {}).get("target"),
            s.get("objective", {}).get("why", ""),
        )
        if sc.name in out or "start_min" not in {p.name for p in params}:
            raise RuntimeError(f"scenarios.json: {sc.name!r} repeated or without start_min")
        if sc.target is not None and sc.target not in measurement_tags():
            raise RuntimeError(
                f"scenarios.json: {sc.name!r} objective.target {sc.target!r} is not a "
                "measurement of the plant"
            )
        sc.malfunctions()  # the defaults build valid malfunctions
        out[sc.name] = sc
    return out


@cache
def scenarios() -> Mapping[str, VamScenario]:
    """Every whole-plant scenario by name (``scenarios.json``), loaded once."""
    return _load()


DEFAULT_SCENARIO = "mal03"


def get_scenario(name: str) -> VamScenario:
    """The scenario ``name``; ScenarioError lists the valid names."""
    try:
        return scenarios()[name]
    except KeyError:
        raise ScenarioError(
            f"unknown scenario {name!r}; valid scenarios: {', '.join(scenarios())}"
        ) from None
