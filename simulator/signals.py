"""The signal table of the VAM feed section: the one owner of tag <-> state, scaling and limits.

Every tag says where its value lives inside the model (:class:`Location`: a state column, a
transmitter, an operator input or a process value), how the internal unit scales to the
display unit (:class:`Scaling`), which operator input a setting writes, its settable range and
its maximum change per minute (with the source of both), its alarm and trip limits. The plant
(``simulator.plant``) reads and sets by looping over this table; the agent takes its element
defaults from it and the knowledge linter checks a base against it (as plain data passed in by
the service and the CLI).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class SignalKind(StrEnum):
    """What a tag is, from the operator's point of view."""

    MEASUREMENT = "measurement"  # a transmitter reading (PV of a loop or an indicator)
    SETPOINT = "setpoint"  # a controller set value (SV), settable in AUTO
    OUTPUT = "output"  # a controller output / valve command (MV), settable in MAN
    MANUAL = "manual"  # a hand-operated element, always settable
    HIDDEN = "hidden"  # a true process value or disturbance the plant does not measure


class Origin(StrEnum):
    """Where the model holds a tag's value (in internal units)."""

    STATE = "state"  # a column of the state array, named as in ``feed_section.S``
    TRANSMITTER = "transmitter"  # ``FeedSectionModel.measured``: transmitter output with faults
    INPUT = "input"  # an operator input, a field of ``feed_section.Inputs``
    PROCESS = "process"  # ``FeedSectionModel.process_values``: hooks and derived values


@dataclass(frozen=True)
class Location:
    """A tag's value inside the model: ``origin`` and the name there."""

    origin: Origin
    name: str


@dataclass(frozen=True)
class Scaling:
    """Internal unit -> display unit: ``display = (internal - zero) * multiply / divide``.

    ``zero`` is the atmospheric pressure (kPa) for gauge pressures (``gauge=True``), else 0.
    Scale factors are given as an exact multiplier or divisor (100, 60, 1000) so that the
    conversion is one correctly rounded operation each way.
    """

    multiply: float = 1.0
    divide: float = 1.0
    gauge: bool = False

    def to_display(self, internal: Any, p_atm: float) -> Any:
        """``internal`` (array or scalar, internal unit) in the display unit."""
        return ((internal - p_atm) if self.gauge else internal) * self.multiply / self.divide

    def to_internal(self, display: Any, p_atm: float) -> Any:
        """``display`` (array or scalar, display unit) in the internal unit."""
        value = display * self.divide / self.multiply
        return p_atm + value if self.gauge else value

    def rate_to_internal(self, display_per_min: Any) -> Any:
        """A rate of change (display unit per minute) in internal units per minute."""
        return display_per_min * self.divide / self.multiply


KPA_ABS_TO_MPAG = Scaling(divide=1000.0, gauge=True)  # kPa abs -> MPaG
FRACTION_TO_PERCENT = Scaling(multiply=100.0)  # fraction 0-1 -> %
PER_MIN_TO_PER_H = Scaling(multiply=60.0)  # kmol/min -> kmol/h
KCAL_TO_MCAL = Scaling(divide=1000.0)  # kcal/min -> Mcal/min
SAME_UNIT = Scaling()  # degC -> degC


@dataclass(frozen=True)
class Signal:
    """One tag of the signal table.

    Values are in the tag's display unit (the unit an operator reads on the DCS faceplate).
    ``lo``/``hi`` is the instrument span; ``set_lo``/``set_hi`` the range an operator may set
    and ``max_step`` the largest change an operator makes in one minute (only for settable
    tags; ``setting_source`` says where both come from); alarm and trip limits are ``None``
    where the tag has none. ``read`` and ``scaling`` say where the value lives in the model and
    how it scales; ``writes`` is the operator input (a ``feed_section.Inputs`` field, internal
    unit) a setting goes to.
    """

    tag: str
    description: str
    unit: str
    kind: SignalKind
    lo: float
    hi: float
    normal: float
    read: Location
    scaling: Scaling
    alarm_lo: float | None = None
    alarm_hi: float | None = None
    trip_lo: float | None = None
    trip_hi: float | None = None
    set_lo: float | None = None
    set_hi: float | None = None
    max_step: float | None = None  # display unit per minute
    setting_source: str | None = None
    writes: str | None = None
    controller: str | None = None  # the loop a SV/MV belongs to ("PC130"), for mode checks

    @property
    def settable(self) -> bool:
        return self.set_lo is not None and self.set_hi is not None


@dataclass(frozen=True)
class Loop:
    """A PI loop's mode and manual-output inputs (``Inputs`` fields) and its output column."""

    controller: str
    auto: str  # Inputs field, True while the loop is in AUTO
    manual: str  # Inputs field, the output (fraction) while in MAN
    output: str  # state column of the controller output (fraction)


_M = SignalKind.MEASUREMENT
_S = SignalKind.SETPOINT
_O = SignalKind.OUTPUT
_H = SignalKind.HIDDEN
_MAN = SignalKind.MANUAL


def _state(name: str) -> Location:
    return Location(Origin.STATE, name)


def _tx(name: str) -> Location:
    return Location(Origin.TRANSMITTER, name)


def _input(name: str) -> Location:
    return Location(Origin.INPUT, name)


def _process(name: str) -> Location:
    return Location(Origin.PROCESS, name)


# Sources of the settable ranges and rate limits.
_MANUAL_PC = "operating manual (knowledge/bases/vam-feed), section pressure-control; seed paper"
_MANUAL_LC = "operating manual (knowledge/bases/vam-feed), section level-control"
_MANUAL_HV = "operating manual (knowledge/bases/vam-feed), section steam-valve"
_ASSUMED_MV = "assumption: full valve span, a tenth of it per minute (as HV130 in the manual)"

# Normal values: research note vam-feed-section.md §3 (S1, S2, S6). Alarm limits are our
# assumptions [A]; trip limits from Luyben & Tyreus 1998 (S1): loop pressure <= 140 psia
# (0.864 MPaG), vessel levels within 10-90 %.
FEED_SECTION_SIGNALS: tuple[Signal, ...] = (
    Signal(
        "PC130.PV",
        "V130 vaporizer pressure (= gas-loop pressure)",
        "MPaG",
        _M,
        0.0,
        1.5,
        0.784,
        read=_tx("PC130.PV"),
        scaling=KPA_ABS_TO_MPAG,
        alarm_lo=0.744,
        alarm_hi=0.834,
        trip_hi=0.864,
    ),
    Signal(
        "PC130.SV",
        "V130 pressure controller set value",
        "MPaG",
        _S,
        0.0,
        1.5,
        0.784,
        read=_input("sv_p"),
        scaling=KPA_ABS_TO_MPAG,
        set_lo=0.50,
        set_hi=0.86,
        max_step=0.1,
        setting_source=_MANUAL_PC,
        writes="sv_p",
        controller="PC130",
    ),
    Signal(
        "PC130.MV",
        "PC130 output = PCV101 opening command (fresh C2H4 valve)",
        "%",
        _O,
        0.0,
        100.0,
        50.0,
        read=_state("OUTP"),
        scaling=FRACTION_TO_PERCENT,
        set_lo=0.0,
        set_hi=100.0,
        max_step=10.0,
        setting_source=_ASSUMED_MV,
        writes="man_p",
        controller="PC130",
    ),
    Signal(
        "FI101.PV",
        "fresh C2H4 feed flow through PCV101",
        "kmol/h",
        _M,
        0.0,
        150.0,
        50.1,
        read=_tx("FI101.PV"),
        scaling=PER_MIN_TO_PER_H,
        alarm_hi=90.0,
    ),
    Signal(
        "LC130.PV",
        "V130 liquid level",
        "%",
        _M,
        0.0,
        100.0,
        70.0,
        read=_tx("LC130.PV"),
        scaling=FRACTION_TO_PERCENT,
        alarm_lo=20.0,
        alarm_hi=80.0,
        trip_lo=10.0,
        trip_hi=90.0,
    ),
    Signal(
        "LC130.SV",
        "V130 level controller set value",
        "%",
        _S,
        0.0,
        100.0,
        70.0,
        read=_input("sv_l"),
        scaling=FRACTION_TO_PERCENT,
        set_lo=20.0,
        set_hi=80.0,
        max_step=5.0,
        setting_source=_MANUAL_LC,
        writes="sv_l",
        controller="LC130",
    ),
    Signal(
        "LC130.MV",
        "LC130 output = LCV130 opening command (HAc liquid feed valve)",
        "%",
        _O,
        0.0,
        100.0,
        50.0,
        read=_state("OUTL"),
        scaling=FRACTION_TO_PERCENT,
        set_lo=0.0,
        set_hi=100.0,
        max_step=10.0,
        setting_source=_ASSUMED_MV,
        writes="man_l",
        controller="LC130",
    ),
    Signal(
        "FI130.PV",
        "HAc liquid feed flow to V130 through LCV130",
        "kmol/h",
        _M,
        0.0,
        300.0,
        131.5,
        read=_tx("FI130.PV"),
        scaling=PER_MIN_TO_PER_H,
        alarm_lo=60.0,
    ),
    Signal(
        "TI130.PV",
        "V130 liquid temperature",
        "degC",
        _M,
        80.0,
        160.0,
        119.1,
        read=_tx("TI130.PV"),
        scaling=SAME_UNIT,
        alarm_lo=112.0,
        alarm_hi=126.0,
    ),
    Signal(
        "HV130.MV",
        "steam valve opening to the V130 heater (hand valve)",
        "%",
        _MAN,
        0.0,
        100.0,
        50.0,
        read=_input("hv"),
        scaling=FRACTION_TO_PERCENT,
        set_lo=0.0,
        set_hi=100.0,
        max_step=10.0,
        setting_source=_MANUAL_HV,
        writes="hv",
    ),
    Signal(
        "V130.P",
        "true V130 pressure (what PC130.PV would read with a healthy transmitter)",
        "MPaG",
        _H,
        0.0,
        1.5,
        0.784,
        read=_state("P"),
        scaling=KPA_ABS_TO_MPAG,
        trip_hi=0.864,
    ),
    Signal(
        "FEED.C2H4.P",
        "fresh C2H4 supply pressure upstream of PCV101 (not measured)",
        "MPaG",
        _H,
        0.0,
        1.5,
        0.933,
        read=_process("p_supply"),
        scaling=KPA_ABS_TO_MPAG,
    ),
    Signal(
        "PCV101.POS",
        "actual PCV101 stem position",
        "%",
        _H,
        0.0,
        100.0,
        50.0,
        read=_state("UP"),
        scaling=FRACTION_TO_PERCENT,
    ),
    Signal(
        "LCV130.POS",
        "actual LCV130 stem position",
        "%",
        _H,
        0.0,
        100.0,
        50.0,
        read=_state("UL"),
        scaling=FRACTION_TO_PERCENT,
    ),
    Signal(
        "V130.L",
        "true V130 level (what the level trip switches see; LC130.PV with a healthy transmitter)",
        "%",
        _H,
        0.0,
        100.0,
        70.0,
        read=_process("level"),
        scaling=FRACTION_TO_PERCENT,
    ),
    Signal(
        "V130.VAPOUR",
        "condensable vapour (HAc, H2O, VAc) V130 sends into the gas loop, carry-over included",
        "kmol/h",
        _H,
        0.0,
        300.0,
        131.5,
        read=_process("vapour"),
        scaling=PER_MIN_TO_PER_H,
    ),
    Signal(
        "V130.CARRYOVER",
        "liquid carried over from a full V130 into the gas (vaporised in the trim heater)",
        "kmol/h",
        _H,
        0.0,
        300.0,
        0.0,
        read=_process("carryover"),
        scaling=PER_MIN_TO_PER_H,
    ),
    Signal(
        "V130.STEAM",
        "steam duty into V130",
        "Mcal/min",
        _H,
        0.0,
        60.0,
        22.2,
        read=_process("steam_duty"),
        scaling=KCAL_TO_MCAL,
    ),
)

SIGNALS_BY_TAG: dict[str, Signal] = {s.tag: s for s in FEED_SECTION_SIGNALS}


class Side(StrEnum):
    """Which side of a limit is the bad one."""

    LO = "lo"
    HI = "hi"


@dataclass(frozen=True)
class Trip:
    """An interlock: when the true value behind ``tag`` (``reads``, a healthy trip sensor
    independent of the control transmitter) passes the tag's ``trip_lo``/``trip_hi``, the
    trip valve ``closes`` (an ``Inputs`` field) shuts and stays shut until the trip is reset.
    """

    tag: str
    side: Side
    reads: Location
    closes: str
    action: str
    source: str

    @property
    def limit(self) -> float:
        """The trip limit in the tag's display unit, from the signal table."""
        sig = SIGNALS_BY_TAG[self.tag]
        value = sig.trip_lo if self.side is Side.LO else sig.trip_hi
        if value is None:
            raise ValueError(f"{self.tag} has no trip_{self.side.value} in the signal table")
        return value


_TRIP_SOURCE = "limit: Luyben & Tyreus 1998 (S1); the trip valve and its action: ours"

# PC130.PV carries the same 0.864 MPaG trip_hi as V130.P for the operator's faceplate; the
# interlock reads the true pressure, so it is one trip (V130.P's).
TRIPS: tuple[Trip, ...] = (
    Trip(
        "V130.P",
        Side.HI,
        _state("P"),
        "xv_gas",
        "XV101 shuts the fresh C2H4 feed (in series with PCV101)",
        _TRIP_SOURCE,
    ),
    Trip(
        "LC130.PV",
        Side.LO,
        _process("level"),
        "xv_steam",
        "XV131 shuts the steam to the V130 heater (the coil must not run dry)",
        _TRIP_SOURCE,
    ),
    Trip(
        "LC130.PV",
        Side.HI,
        _process("level"),
        "xv_liquid",
        "XV130 shuts the HAc liquid feed to V130 (in series with LCV130)",
        _TRIP_SOURCE,
    ),
)


@dataclass(frozen=True)
class AlarmLimit:
    """One alarm limit of the signal table: ``tag``'s ``alarm_lo`` or ``alarm_hi``, judged on
    the reading the DCS shows (transmitter faults included)."""

    tag: str
    side: Side
    limit: float  # display unit


ALARM_LIMITS: tuple[AlarmLimit, ...] = tuple(
    AlarmLimit(s.tag, side, value)
    for s in FEED_SECTION_SIGNALS
    for side, value in ((Side.LO, s.alarm_lo), (Side.HI, s.alarm_hi))
    if value is not None
)

LOOPS: tuple[Loop, ...] = (
    Loop("PC130", auto="auto_p", manual="man_p", output="OUTP"),
    Loop("LC130", auto="auto_l", manual="man_l", output="OUTL"),
)
LOOPS_BY_CONTROLLER: dict[str, Loop] = {loop.controller: loop for loop in LOOPS}
CONTROLLERS: tuple[str, ...] = tuple(LOOPS_BY_CONTROLLER)

SETTABLE_SIGNALS: tuple[Signal, ...] = tuple(s for s in FEED_SECTION_SIGNALS if s.settable)

# The seed experiment's single manipulated element (seed paper S6: PC130's set value).
SEED_ELEMENTS: tuple[str, ...] = ("PC130.SV",)

# The seven observations of the seed experiment (research note §7, our inference).
SEED_OBSERVATIONS: tuple[str, ...] = (
    "FI101.PV",
    "PC130.PV",
    "PC130.SV",
    "PC130.MV",
    "LC130.PV",
    "LC130.SV",
    "LC130.MV",
)
