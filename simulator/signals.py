"""The signal table of the VAM feed section: every tag with unit, range, normal value and limits."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class SignalKind(StrEnum):
    """What a tag is, from the operator's point of view."""

    MEASUREMENT = "measurement"  # a transmitter reading (PV of a loop or an indicator)
    SETPOINT = "setpoint"  # a controller set value (SV), settable in AUTO
    OUTPUT = "output"  # a controller output / valve command (MV), settable in MAN
    MANUAL = "manual"  # a hand-operated element, always settable
    HIDDEN = "hidden"  # a true process value or disturbance the plant does not measure


@dataclass(frozen=True)
class Signal:
    """One tag of the signal table.

    Values are in the tag's display unit (the unit an operator reads on the DCS faceplate).
    ``lo``/``hi`` is the instrument span; ``set_lo``/``set_hi`` the range an operator may set
    (only for settable tags); alarm and trip limits are ``None`` where the tag has none.
    """

    tag: str
    description: str
    unit: str
    kind: SignalKind
    lo: float
    hi: float
    normal: float
    alarm_lo: float | None = None
    alarm_hi: float | None = None
    trip_lo: float | None = None
    trip_hi: float | None = None
    set_lo: float | None = None
    set_hi: float | None = None
    controller: str | None = None  # the loop a SV/MV belongs to ("PC130"), for mode checks

    @property
    def settable(self) -> bool:
        return self.set_lo is not None and self.set_hi is not None

    @property
    def hidden(self) -> bool:
        return self.kind is SignalKind.HIDDEN


_M = SignalKind.MEASUREMENT
_S = SignalKind.SETPOINT
_O = SignalKind.OUTPUT
_H = SignalKind.HIDDEN
_MAN = SignalKind.MANUAL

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
        set_lo=0.50,
        set_hi=0.86,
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
        set_lo=0.0,
        set_hi=100.0,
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
        set_lo=20.0,
        set_hi=80.0,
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
        set_lo=0.0,
        set_hi=100.0,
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
        set_lo=0.0,
        set_hi=100.0,
    ),
    Signal(
        "V130.P",
        "true V130 pressure (what PC130.PV would read with a healthy transmitter)",
        "MPaG",
        _H,
        0.0,
        1.5,
        0.784,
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
    ),
    Signal("PCV101.POS", "actual PCV101 stem position", "%", _H, 0.0, 100.0, 50.0),
    Signal("LCV130.POS", "actual LCV130 stem position", "%", _H, 0.0, 100.0, 50.0),
    Signal("V130.STEAM", "steam duty into V130", "Mcal/min", _H, 0.0, 60.0, 22.2),
)

SIGNALS_BY_TAG: dict[str, Signal] = {s.tag: s for s in FEED_SECTION_SIGNALS}

CONTROLLERS: tuple[str, ...] = ("PC130", "LC130")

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


def signal(tag: str) -> Signal:
    """The signal of ``tag``; raises KeyError listing the valid tags."""
    try:
        return SIGNALS_BY_TAG[tag]
    except KeyError:
        valid = ", ".join(SIGNALS_BY_TAG)
        raise KeyError(f"unknown tag {tag!r}; valid tags: {valid}") from None
