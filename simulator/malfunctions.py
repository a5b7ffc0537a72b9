"""Malfunctions of the feed section as data: what fails, where, when, how much and how fast.

A :class:`Malfunction` is applied through the hooks of the feed-section model
(``vam-feed-section``: supply pressures, steam, recycle gas, reactor uptake, valve
positioners, transmitters); its valves and transmitters are the feed section's. Every plant has
its own malfunction type behind its scenarios (the whole plant's is
``opsynth.simulator.vam.scenarios.VamMalfunction``); the agent and the service only shift their
``onset_min`` and hand them to the plant that made them. For a batch of
plants, :class:`DisturbanceSet` holds each active channel's parameters as arrays of shape (n,),
so every plant of a batch may run its own scenario.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from opsynth.simulator.errors import ScenarioError
from opsynth.simulator.signals import FEED_SECTION_SIGNALS, Origin

FloatArray = NDArray[np.float64]

PLANT_ID = "vam-feed-section"  # the plant whose hooks these malfunctions act through


class MalfunctionKind(StrEnum):
    """The hooks of the model a malfunction can act through."""

    SUPPLY_PRESSURE = "supply_pressure"  # fresh C2H4 supply, factor on gauge pressure
    PUMP_PRESSURE = "pump_pressure"  # HAc feed pump discharge, factor on gauge pressure
    STEAM_SUPPLY = "steam_supply"  # steam available to the V130 heater, factor on duty
    RECYCLE_GAS = "recycle_gas"  # recycle gas through V130, factor on flow
    C2H4_UPTAKE = "c2h4_uptake"  # reactor consumption of C2H4, factor on rate
    VALVE_STUCK = "valve_stuck"  # a valve's positioner fails: it goes to `magnitude` and stays
    SENSOR_BIAS = "sensor_bias"  # a transmitter reads (1 + magnitude) times the truth
    SENSOR_DRIFT = "sensor_drift"  # a transmitter's reading drifts by `magnitude` per minute


FACTOR_KINDS = frozenset(
    {
        MalfunctionKind.SUPPLY_PRESSURE,
        MalfunctionKind.PUMP_PRESSURE,
        MalfunctionKind.STEAM_SUPPLY,
        MalfunctionKind.RECYCLE_GAS,
        MalfunctionKind.C2H4_UPTAKE,
    }
)
VALVES = ("PCV101", "LCV130")
# The range of ``magnitude`` per kind (low, high, unit): factors cannot be negative (a
# factor above 2 is beyond any supply or reactor in this section), a stuck valve sits
# between closed and fully open, a relative bias of -1 would read zero. Drift rates are in
# the tag's display unit per minute and bounded only by being finite.
MAGNITUDE_RANGES: dict[MalfunctionKind, tuple[float, float, str]] = {
    **{k: (0.0, 2.0, "x normal") for k in FACTOR_KINDS},
    MalfunctionKind.VALVE_STUCK: (0.0, 1.0, "fraction open"),
    MalfunctionKind.SENSOR_BIAS: (-1.0, 1.0, "fraction of the reading"),
    MalfunctionKind.SENSOR_DRIFT: (-math.inf, math.inf, "display unit per minute"),
}
# the transmitter tags of the signal table (the ones a sensor fault can hit)
SENSORS = tuple(s.tag for s in FEED_SECTION_SIGNALS if s.read.origin is Origin.TRANSMITTER)


@dataclass(frozen=True)
class Malfunction:
    """One malfunction.

    ``onset_min`` is when it begins (minutes of simulation time), ``ramp_min`` how long it takes
    to reach full size (0 = step). ``magnitude`` is a factor for the factor kinds (1 = normal),
    the stuck opening (fraction 0-1) for ``valve_stuck``, the relative bias for
    ``sensor_bias``, and the drift rate in the tag's display unit per minute for
    ``sensor_drift``. ``element`` names the valve or the sensor tag where the kind needs one.
    """

    kind: MalfunctionKind
    magnitude: float
    onset_min: float = 0.0
    ramp_min: float = 0.0
    element: str | None = None

    def __post_init__(self) -> None:
        kinds = ", ".join(k.value for k in MalfunctionKind)
        if not isinstance(self.kind, MalfunctionKind):
            try:  # a plain string naming a kind is taken as that kind
                object.__setattr__(self, "kind", MalfunctionKind(self.kind))
            except ValueError:
                raise ScenarioError(
                    f"Malfunction.kind = {self.kind!r} is not a malfunction kind; valid: {kinds}"
                ) from None
        for name in ("magnitude", "onset_min", "ramp_min"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ScenarioError(f"Malfunction.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ScenarioError(f"Malfunction.{name} must be finite, got {value!r}")
        if self.ramp_min < 0:
            raise ScenarioError(f"Malfunction.ramp_min must be >= 0 min, got {self.ramp_min}")
        lo, hi, unit = MAGNITUDE_RANGES[self.kind]
        if not lo <= self.magnitude <= hi:
            raise ScenarioError(
                f"Malfunction.magnitude = {self.magnitude:g} is outside the range {lo:g}..{hi:g} "
                f"{unit} of {self.kind.value}"
            )
        if self.kind is MalfunctionKind.VALVE_STUCK and self.element not in VALVES:
            raise ScenarioError(
                f"Malfunction.element: valve_stuck needs one of {', '.join(VALVES)} (the valves "
                f"of {PLANT_ID}), got {self.element!r}"
            )
        sensor_kinds = (MalfunctionKind.SENSOR_BIAS, MalfunctionKind.SENSOR_DRIFT)
        if self.kind in sensor_kinds and self.element not in SENSORS:
            raise ScenarioError(
                f"Malfunction.element: {self.kind.value} needs one of {', '.join(SENSORS)} (the "
                f"transmitters of {PLANT_ID}), got {self.element!r}"
            )
        if self.kind in FACTOR_KINDS and self.element is not None:
            raise ScenarioError(
                f"Malfunction.element: {self.kind.value} acts on no element, got {self.element!r}"
            )

    @property
    def channel(self) -> tuple[MalfunctionKind, str | None]:
        return (self.kind, self.element)


@dataclass(frozen=True)
class Channel:
    """One active disturbance channel over a batch: parameters as arrays of shape (n,)."""

    kind: MalfunctionKind
    element: str | None
    magnitude: FloatArray
    onset: FloatArray
    ramp: FloatArray
    active: NDArray[np.bool_]  # plants this channel applies to

    def progress(self, t: float) -> FloatArray:
        """Fraction of the full size reached at time ``t`` (0 before onset, 1 after the ramp)."""
        ramping = np.clip((t - self.onset) / np.maximum(self.ramp, 1e-12), 0.0, 1.0)
        stepped = (t >= self.onset).astype(np.float64)
        return np.where(self.active, np.where(self.ramp > 0.0, ramping, stepped), 0.0)

    def factor(self, t: float) -> FloatArray:
        """Multiplier on the hooked quantity (1 where inactive)."""
        return 1.0 + (self.magnitude - 1.0) * self.progress(t)

    def elapsed(self, t: float) -> FloatArray:
        """Minutes since onset, 0 where inactive or before onset."""
        return np.where(self.active, np.maximum(t - self.onset, 0.0), 0.0)


@dataclass(frozen=True)
class DisturbanceSet:
    """The malfunctions of a batch of ``n`` plants, grouped into channels."""

    n: int
    channels: tuple[Channel, ...] = ()

    @classmethod
    def build(cls, per_plant: Sequence[Sequence[Malfunction]]) -> DisturbanceSet:
        """From one malfunction list per plant (a plant may have none)."""
        n = len(per_plant)
        keys: list[tuple[MalfunctionKind, str | None]] = []
        for plant in per_plant:
            for m in plant:
                if m.channel not in keys:
                    keys.append(m.channel)
        channels = []
        for kind, element in keys:
            mag = np.ones(n) if kind in FACTOR_KINDS else np.zeros(n)
            onset = np.zeros(n)
            ramp = np.zeros(n)
            active = np.zeros(n, dtype=bool)
            for i, plant in enumerate(per_plant):
                for m in plant:
                    if m.channel == (kind, element):
                        if active[i]:
                            raise ValueError(
                                f"plant {i}: two malfunctions on channel {kind.value}/{element}"
                            )
                        mag[i], onset[i], ramp[i], active[i] = (
                            m.magnitude,
                            m.onset_min,
                            m.ramp_min,
                            True,
                        )
            channels.append(Channel(kind, element, mag, onset, ramp, active))
        return cls(n=n, channels=tuple(channels))

    @classmethod
    def broadcast(cls, malfunctions: Sequence[Malfunction], n: int) -> DisturbanceSet:
        return cls.build([list(malfunctions)] * n)

    def find(self, kind: MalfunctionKind, element: str | None = None) -> Channel | None:
        for ch in self.channels:
            if ch.kind is kind and ch.element == element:
                return ch
        return None
