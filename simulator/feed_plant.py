"""The VAM raw-material feed section as a :class:`~opsynth.simulator.plants.PlantDefinition`.

Registered as ``vam-feed-section`` (pyproject's ``opsynth.plants`` entry points). Everything
here is read from the feed section's own tables (``signals``, ``scenarios``, ``malfunctions``);
:meth:`FeedSectionDefinition.plant` starts a :class:`~opsynth.simulator.plant.Plant`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from opsynth.simulator.feed_section import FeedSectionModel
from opsynth.simulator.malfunctions import (
    FACTOR_KINDS,
    MAGNITUDE_RANGES,
    SENSORS,
    VALVES,
    Malfunction,
    MalfunctionKind,
)
from opsynth.simulator.plant import Mode, Plant, PlantSnapshot
from opsynth.simulator.plants import (
    ControllerInfo,
    MalfunctionHook,
    PlantDefinition,
    RunningPlant,
    ScenarioLike,
)
from opsynth.simulator.scenarios import SCENARIOS, get_scenario
from opsynth.simulator.signals import (
    FEED_SECTION_SIGNALS,
    LOOPS,
    SETTABLE_SIGNALS,
    SIGNALS_BY_TAG,
    Signal,
    SignalKind,
)

_HOOK_TEXT = {
    MalfunctionKind.SUPPLY_PRESSURE: "fresh C2H4 supply pressure upstream of PCV101 (factor)",
    MalfunctionKind.PUMP_PRESSURE: "HAc feed pump discharge pressure (factor)",
    MalfunctionKind.STEAM_SUPPLY: "steam available to the V130 heater (factor)",
    MalfunctionKind.RECYCLE_GAS: "recycle gas flow through V130 (factor)",
    MalfunctionKind.C2H4_UPTAKE: "reactor C2H4 uptake (factor)",
    MalfunctionKind.VALVE_STUCK: "a valve's positioner fails: it goes to the opening and stays",
    MalfunctionKind.SENSOR_BIAS: "a transmitter reads (1 + magnitude) times the truth",
    MalfunctionKind.SENSOR_DRIFT: "a transmitter's reading drifts by magnitude per minute",
}


def _elements(kind: MalfunctionKind) -> tuple[str, ...]:
    if kind in FACTOR_KINDS:
        return ()
    return VALVES if kind is MalfunctionKind.VALVE_STUCK else SENSORS


def _controllers() -> tuple[ControllerInfo, ...]:
    out = []
    for loop in LOOPS:
        tags = {
            s.kind: s.tag for s in FEED_SECTION_SIGNALS if s.tag.startswith(loop.controller + ".")
        }
        out.append(
            ControllerInfo(
                loop.controller,
                tuple(m.value for m in Mode),
                tags.get(SignalKind.MEASUREMENT),
                tags.get(SignalKind.SETPOINT),
                tags.get(SignalKind.OUTPUT),
            )
        )
    return tuple(out)


@dataclass(frozen=True)
class FeedSectionDefinition:
    """The feed section (vaporizer V130, PC130 -> PCV101, LC130 -> LCV130) as a plant.

    ``model`` is the model every plant it starts runs on (None: :class:`FeedSectionModel` with
    its normal parameters, built on first use, since its calibration takes a moment).
    """

    model: FeedSectionModel | None = field(default=None, compare=False, repr=False)
    id: str = "vam-feed-section"
    title: str = "VAM raw-material feed section (vaporizer V130)"
    description: str = (
        "The seed experiment's plant: vaporizer V130 of the vinyl acetate monomer process, its "
        "pressure loop PC130 -> PCV101 on the fresh ethylene line and its level loop "
        "LC130 -> LCV130 on the acetic acid feed."
    )
    default_scenario: str = "mal03"
    reward_tag: str = "PC130.PV"
    overview_tags: tuple[str, ...] = (
        "PC130.PV",
        "PC130.MV",
        "FI101.PV",
        "LC130.PV",
        "LC130.MV",
        "TI130.PV",
    )

    @cached_property
    def section_model(self) -> FeedSectionModel:
        """The model the plants run on (``model`` or the normal one), shared by them all."""
        return self.model or FeedSectionModel()

    @property
    def signals(self) -> tuple[Signal, ...]:
        return FEED_SECTION_SIGNALS

    @property
    def scenarios(self) -> Mapping[str, ScenarioLike]:
        return SCENARIOS

    @property
    def controllers(self) -> tuple[ControllerInfo, ...]:
        return _controllers()

    @property
    def malfunction_hooks(self) -> tuple[MalfunctionHook, ...]:
        return tuple(
            MalfunctionHook(kind.value, _HOOK_TEXT[kind], _elements(kind), *MAGNITUDE_RANGES[kind])
            for kind in MalfunctionKind
        )

    def signal(self, tag: str) -> Signal:
        sig = SIGNALS_BY_TAG.get(tag)
        if sig is None:
            raise KeyError(f"unknown tag {tag!r}; valid tags: {', '.join(SIGNALS_BY_TAG)}")
        return sig

    def settable(self) -> tuple[Signal, ...]:
        return SETTABLE_SIGNALS

    def scenario(self, name: str) -> ScenarioLike:
        return get_scenario(name)  # ScenarioError listing the valid names

    def plant(
        self,
        n: int = 1,
        malfunctions: Sequence[Malfunction] | Sequence[Sequence[Malfunction]] = (),
    ) -> Plant:
        return Plant(n, malfunctions, model=self.section_model)


FEED_SECTION = FeedSectionDefinition()


def _conforms(
    definition: FeedSectionDefinition, plant: Plant
) -> tuple[PlantDefinition, RunningPlant[PlantSnapshot]]:
    """Static check (mypy): the feed section implements the plant protocols."""
    return definition, plant
