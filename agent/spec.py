"""What a task is, as plain data: manipulated elements, objective, scenario space, env spec.

Everything here is a frozen dataclass; :mod:`opsynth.agent.config` turns them into JSON-safe
data and back (unknown fields are refused), so a spec can cross a process boundary or be
stored with a run.
The manipulated elements are the planner's choice, passed in as data (tag, range, maximum
change per step); this package never imports ``planner``.

Every object is for one plant (``plant``: an id of ``opsynth.simulator.plants``, default
the feed section ``vam-feed-section``) and is checked against that plant's signal table and
scenarios; an :class:`EnvSpec`'s parts must all be for the same plant, which is the spec's
``plant``. :meth:`EnvSpec.for_plant` fills in a plant's defaults (its reward tag, normal
values, the set value of the reward tag's loop, its overview tags).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.config import PlantId
from opsynth.agent.errors import SpecError
from opsynth.simulator import ScenarioError, SignalKind
from opsynth.simulator.plants import (
    DEFAULT_PLANT,
    PlantDefinition,
    PlantError,
    ScenarioLike,
    get_plant,
    scenario_target,
)
from opsynth.simulator.run import SEED_NORMAL_MPAG, SEED_SCALE, reward_scale
from opsynth.simulator.signals import SEED_ELEMENTS, SEED_OBSERVATIONS, Signal

FloatArray = NDArray[np.float64]

# The seed's alarm tags, kept on any plant that has them.
SEED_ALARM_TAGS: tuple[str, ...] = ("PC130.PV", "LC130.PV")


def plant_definition(plant: str) -> PlantDefinition:
    """The registered plant ``plant``; a SpecError lists the known ids if there is none."""
    try:
        return get_plant(plant)
    except PlantError as exc:
        raise SpecError(str(exc)) from exc


def _signal(plant: str, tag: str) -> Signal | None:
    try:
        return plant_definition(plant).signal(tag)
    except KeyError:
        return None


def _tags(plant: str) -> list[str]:
    return [s.tag for s in plant_definition(plant).signals]


def _settable_tags(plant: str) -> list[str]:
    return [s.tag for s in plant_definition(plant).settable()]


def _where(plant: str) -> str:
    """`` of plant X`` for any plant but the default (whose messages stay as they were)."""
    return "" if plant == DEFAULT_PLANT else f" of plant {plant}"


@dataclass(frozen=True)
class Element:
    """One manipulated element: a settable tag, the range the procedure may use, a rate limit.

    ``lo``/``hi`` and ``max_step`` are in the tag's display unit (``max_step`` per one-minute
    step), inside the settable range of ``plant``'s signal table. A controller output
    (``PC130.MV``, ``LC130.MV``) is manipulated with its controller in MAN; the env switches
    it (bumplessly) at the procedure start.
    """

    # read by opsynth.agent.config's validation: a stored spec with an unknown field is refused
    __pydantic_config__: ClassVar[dict[str, str]] = {"extra": "forbid"}

    tag: str
    lo: float
    hi: float
    max_step: float
    plant: PlantId = DEFAULT_PLANT

    def __post_init__(self) -> None:
        sig = _signal(self.plant, self.tag)
        if sig is None or not sig.settable:
            raise SpecError(
                f"element {self.tag!r} is not a settable tag{_where(self.plant)}; settable: "
                f"{', '.join(_settable_tags(self.plant))}"
            )
        assert sig.set_lo is not None and sig.set_hi is not None  # settable implies both
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo < self.hi):
            raise SpecError(f"element {self.tag}: need lo < hi, got {self.lo:g}..{self.hi:g}")
        if self.lo < sig.set_lo or self.hi > sig.set_hi:
            raise SpecError(
                f"element {self.tag}: range {self.lo:g}..{self.hi:g} {sig.unit} is outside the "
                f"settable range {sig.set_lo:g}..{sig.set_hi:g} {sig.unit}"
            )
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise SpecError(
                f"element {self.tag}: max_step must be > 0 {sig.unit} per step, "
                f"got {self.max_step:g}"
            )

    @classmethod
    def for_tag(
        cls,
        tag: str,
        lo: float | None = None,
        hi: float | None = None,
        max_step: float | None = None,
        plant: str = DEFAULT_PLANT,
    ) -> Element:
        """An element with ``plant``'s signal table's settable range and maximum change per
        minute (each replaced by the argument given)."""
        sig = _signal(plant, tag)
        if sig is None or not sig.settable or sig.max_step is None:
            raise SpecError(
                f"element {tag!r} is not a settable tag{_where(plant)}; settable: "
                f"{', '.join(_settable_tags(plant))}"
            )
        assert sig.set_lo is not None and sig.set_hi is not None
        return cls(
            tag,
            sig.set_lo if lo is None else lo,
            sig.set_hi if hi is None else hi,
            sig.max_step if max_step is None else max_step,
            plant,
        )

    @property
    def signal(self) -> Signal:
        """The element's row of its plant's signal table."""
        return plant_definition(self.plant).signal(self.tag)

    @property
    def unit(self) -> str:
        return self.signal.unit

    @property
    def manual_controller(self) -> str | None:
        """The controller to put in MAN for this element (None for set values, hand valves)."""
        sig = self.signal
        return sig.controller if sig.kind is SignalKind.OUTPUT else None


def default_elements(
    plant: str = DEFAULT_PLANT, scenario: str | None = None
) -> tuple[Element, ...]:
    """The seed's single element (PC130.SV) on the feed section; on another plant the set
    value of the loop that measures the scenario's target (``scenario_target``: its own, else
    the plant's reward tag; else the plant's first settable element)."""
    if plant == DEFAULT_PLANT:
        return tuple(Element.for_tag(t) for t in SEED_ELEMENTS)
    definition = plant_definition(plant)
    target = scenario_target(definition, scenario)
    settable = {s.tag for s in definition.settable()}
    for c in definition.controllers:
        if c.pv == target and c.sv in settable:
            return (Element.for_tag(c.sv, plant=plant),)
    return (Element.for_tag(definition.settable()[0].tag, plant=plant),)


def all_elements(manual_outputs: bool = False, plant: str = DEFAULT_PLANT) -> tuple[Element, ...]:
    """Every manipulable element of ``plant``'s signal table: the set values and hand valves,
    or with ``manual_outputs`` the controller outputs in MAN (which replace their loop's set
    value) and the hand valves."""
    replaced = SignalKind.SETPOINT if manual_outputs else SignalKind.OUTPUT
    return tuple(
        Element.for_tag(s.tag, plant=plant)
        for s in plant_definition(plant).settable()
        if s.kind is not replaced
    )


@dataclass(frozen=True)
class Objective:
    """What the procedure is for, as data.

    Per step the reward is ``max(0, 1 − scale·|s − normal|)`` on ``target`` (the seed's, with
    a = 50 /MPa on PC130.PV), minus ``alarm_weight`` times the alarm-approach degree: for each
    of ``alarm_tags`` the fraction of the way from ``alarm_onset`` of the normal-to-alarm
    distance to the alarm limit, clipped to [0, 1] (0 fine, 1 at the alarm), the worst tag
    counting. A trip ends the episode (``terminated``) and costs ``trip_penalty`` once.
    ``settle_band`` (target's unit) is the band the KPI ``settle_min`` uses. The tags are
    ``plant``'s; :meth:`for_plant` gives a plant's seed-style objective.
    """

    # read by opsynth.agent.config's validation: a stored spec with an unknown field is refused
    __pydantic_config__: ClassVar[dict[str, str]] = {"extra": "forbid"}

    target: str = "PC130.PV"
    normal: float = SEED_NORMAL_MPAG
    scale: float = SEED_SCALE
    alarm_weight: float = 0.0
    alarm_tags: tuple[str, ...] = ("PC130.PV", "LC130.PV")
    alarm_onset: float = 0.8
    trip_penalty: float = 0.0
    settle_band: float = 0.005
    plant: PlantId = DEFAULT_PLANT

    def __post_init__(self) -> None:
        for tag in (self.target, *self.alarm_tags):
            if _signal(self.plant, tag) is None:
                raise SpecError(
                    f"objective: unknown tag {tag!r}{_where(self.plant)}; valid tags: "
                    f"{', '.join(_tags(self.plant))}"
                )
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise SpecError(f"objective: scale must be > 0, got {self.scale:g}")
        if self.alarm_weight < 0 or self.trip_penalty < 0:
            raise SpecError("objective: alarm_weight and trip_penalty must be >= 0")
        if not 0.0 <= self.alarm_onset < 1.0:
            raise SpecError(f"objective: alarm_onset must be in [0, 1), got {self.alarm_onset:g}")
        if not self.settle_band > 0:
            raise SpecError(f"objective: settle_band must be > 0, got {self.settle_band:g}")

    @classmethod
    def for_plant(
        cls, plant: str = DEFAULT_PLANT, *, scenario: str | None = None, **fields: Any
    ) -> Objective:
        """The seed-style objective of ``plant``: the scenario's target (``scenario_target``:
        the scenario's own where it names one, else the plant's reward tag) at that tag's
        normal value, the scale of :func:`opsynth.simulator.run.reward_scale` (50 /MPa on a
        pressure), the seed's alarm tags it has (else the target); ``fields`` replace any of
        these. On the feed section this is ``Objective(**fields)``."""
        if plant == DEFAULT_PLANT:
            return cls(**fields)
        definition = plant_definition(plant)
        try:
            default = scenario_target(definition, scenario)
        except ScenarioError as exc:
            raise SpecError(f"objective: {exc}") from None
        target = fields.pop("target", default)
        sig = _signal(plant, target)
        if sig is None:
            raise SpecError(
                f"objective: unknown tag {target!r}{_where(plant)}; valid tags: "
                f"{', '.join(_tags(plant))}"
            )
        alarm = tuple(t for t in SEED_ALARM_TAGS if _signal(plant, t) is not None)
        base: dict[str, Any] = {
            "target": target,
            "normal": sig.normal,
            "scale": reward_scale(definition, target),
            "alarm_tags": alarm or (target,),
            "plant": plant,
        }
        return cls(**{**base, **fields})

    def tracking_reward(self, target_values: Any) -> FloatArray:
        """The seed-form reward ``max(0, 1 − a·|s − σ|)``, element-wise."""
        s = np.asarray(target_values, dtype=float)
        return np.maximum(0.0, 1.0 - self.scale * np.abs(s - self.normal))

    def alarm_approach(self, readings: Mapping[str, FloatArray]) -> FloatArray:
        """Worst alarm-approach degree over ``alarm_tags``, in [0, 1], shape (n,)."""
        worst: FloatArray | None = None
        definition = plant_definition(self.plant)
        for tag in self.alarm_tags:
            sig = definition.signal(tag)
            v = np.asarray(readings[tag], dtype=float)
            deg = np.zeros_like(v)
            for limit in (sig.alarm_lo, sig.alarm_hi):
                if limit is None or limit == sig.normal:
                    continue
                frac = (v - sig.normal) / (limit - sig.normal)  # 1 at the limit, on its side
                deg = np.maximum(deg, (frac - self.alarm_onset) / (1.0 - self.alarm_onset))
            deg = np.clip(deg, 0.0, 1.0)
            worst = deg if worst is None else np.maximum(worst, deg)
        if worst is None:
            return np.zeros_like(np.asarray(readings[self.target], dtype=float))
        return worst

    def step_reward(self, readings: Mapping[str, FloatArray], tripped: Any) -> FloatArray:
        """Reward of one step from the readings at its end; ``tripped`` marks new trips."""
        r = self.tracking_reward(readings[self.target])
        if self.alarm_weight > 0:
            r = r - self.alarm_weight * self.alarm_approach(readings)
        if self.trip_penalty > 0:
            r = r - self.trip_penalty * np.asarray(tripped, dtype=float)
        return r

    def tags(self) -> tuple[str, ...]:
        """Every tag the reward reads."""
        return tuple(dict.fromkeys((self.target, *self.alarm_tags)))


@dataclass(frozen=True)
class ScenarioSpace:
    """A scenario with some parameters fixed and others sampled uniformly per episode.

    ``params`` fixes values; ``ranges`` maps a parameter to ``(lo, hi)`` drawn uniformly
    (from the caller's RNG) for each episode; parameters in neither take the scenario default.
    ``name`` is a scenario of ``plant``.
    """

    # read by opsynth.agent.config's validation: a stored spec with an unknown field is refused
    __pydantic_config__: ClassVar[dict[str, str]] = {"extra": "forbid"}

    name: str = "mal03"
    params: Mapping[str, float] = field(default_factory=dict)
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    plant: PlantId = DEFAULT_PLANT

    def __post_init__(self) -> None:
        try:
            scenario = plant_definition(self.plant).scenario(self.name)
            scenario.resolve(self.params)
            for pname, (lo, hi) in self.ranges.items():
                if pname in self.params:
                    raise SpecError(
                        f"scenario {self.name}: parameter {pname!r} is both fixed and sampled"
                    )
                if not lo <= hi:
                    raise SpecError(
                        f"scenario {self.name}: range of {pname!r} needs lo <= hi, "
                        f"got {lo:g}..{hi:g}"
                    )
                scenario.resolve({pname: lo})
                scenario.resolve({pname: hi})
        except ScenarioError as exc:
            raise SpecError(str(exc)) from exc

    def definition(self) -> ScenarioLike:
        """The scenario itself, from the plant's registry."""
        return plant_definition(self.plant).scenario(self.name)

    @property
    def randomized(self) -> bool:
        return any(hi > lo for lo, hi in self.ranges.values())

    def fixed_values(self) -> dict[str, float]:
        """The parameters of a fixed space (ranges at their midpoint if any)."""
        mid = {k: 0.5 * (lo + hi) for k, (lo, hi) in self.ranges.items()}
        return self.definition().resolve({**self.params, **mid})

    def sample(self, rng: np.random.Generator, n: int) -> list[dict[str, float]]:
        """``n`` resolved parameter sets, one uniform draw per sampled parameter and episode."""
        scenario = self.definition()
        names = list(self.ranges)
        if not names:
            values = scenario.resolve(self.params)
            return [dict(values) for _ in range(n)]
        lo = np.array([self.ranges[k][0] for k in names])
        hi = np.array([self.ranges[k][1] for k in names])
        draws = rng.uniform(lo, hi, size=(n, len(names)))
        return [
            scenario.resolve({**self.params, **dict(zip(names, map(float, row), strict=True))})
            for row in draws
        ]


def default_observations(
    plant: str = DEFAULT_PLANT, elements: Sequence[Element] = ()
) -> tuple[str, ...]:
    """The seed's seven on the feed section; on another plant its overview tags, then the
    PV, SV and MV of each element's loop (each tag once)."""
    if plant == DEFAULT_PLANT:
        return SEED_OBSERVATIONS
    definition = plant_definition(plant)
    known = {s.tag for s in definition.signals}
    tags = list(definition.overview_tags)
    loops = {c.id: c for c in definition.controllers}
    for e in elements:
        c = loops.get(e.signal.controller or "")
        if c is not None:
            tags += [t for t in (c.pv, c.sv, c.mv) if t is not None]
    return tuple(t for t in dict.fromkeys(tags) if t in known)


@dataclass(frozen=True)
class EnvSpec:
    """Everything that defines an env: scenario space, elements, objective, observations.

    ``observations`` are tags of the signal table (default: the seed's seven);
    ``episode_minutes`` is the number of one-minute steps after the procedure start;
    ``time_feature`` appends the fraction of the episode elapsed to the observation. The
    spec's plant (:attr:`plant`) is its scenario's; the elements and the objective must be
    for the same plant (:meth:`for_plant` builds a spec with a plant's defaults).
    """

    # read by opsynth.agent.config's validation: a stored spec with an unknown field is refused
    __pydantic_config__: ClassVar[dict[str, str]] = {"extra": "forbid"}

    scenario: ScenarioSpace = field(default_factory=ScenarioSpace)
    elements: tuple[Element, ...] = field(default_factory=default_elements)
    objective: Objective = field(default_factory=Objective)
    observations: tuple[str, ...] = SEED_OBSERVATIONS
    episode_minutes: int = 30
    time_feature: bool = False

    def __post_init__(self) -> None:
        plant = self.plant
        if not self.elements:
            raise SpecError("env spec: at least one element to manipulate is needed")
        for part, its in [
            *((f"element {e.tag}", e.plant) for e in self.elements),
            ("objective", self.objective.plant),
        ]:
            if its != plant:
                raise SpecError(
                    f"env spec: the {part} is for plant {its} but the scenario "
                    f"{self.scenario.name!r} for plant {plant}; build the spec with "
                    f"EnvSpec.for_plant({plant!r}, ...)"
                )
        tags = [e.tag for e in self.elements]
        if len(set(tags)) != len(tags):
            raise SpecError(f"env spec: duplicate elements in {tags}")
        definition = plant_definition(plant)
        for e in self.elements:
            ctrl = e.manual_controller
            for sv in tags:
                sig = definition.signal(sv)
                if ctrl is not None and sig.kind is SignalKind.SETPOINT and sig.controller == ctrl:
                    raise SpecError(
                        f"env spec: {e.tag} (with {ctrl} in MAN) and {sv} cannot both be "
                        "manipulated; in MAN the set value has no effect"
                    )
        unknown = [t for t in self.observations if _signal(plant, t) is None]
        if unknown or not self.observations:
            raise SpecError(
                f"env spec: unknown observation tags {unknown}{_where(plant)}; valid: "
                f"{', '.join(_tags(plant))}"
            )
        if not 1 <= self.episode_minutes <= 24 * 60:
            raise SpecError(
                f"env spec: episode_minutes must be in 1..1440, got {self.episode_minutes}"
            )

    @property
    def plant(self) -> str:
        """The id of the plant the spec runs on (its scenario's)."""
        return self.scenario.plant

    def definition(self) -> PlantDefinition:
        """The plant the spec runs on, from the registry."""
        return plant_definition(self.plant)

    @classmethod
    def for_plant(
        cls,
        plant: str,
        scenario: str | None = None,
        params: Mapping[str, float] | None = None,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        elements: Sequence[Element | str] | None = None,
        objective: Objective | None = None,
        observations: Sequence[str] | None = None,
        episode_minutes: int = 30,
        time_feature: bool = False,
    ) -> EnvSpec:
        """A spec on ``plant`` with that plant's defaults for whatever is not given: its
        default scenario, :func:`default_elements` (an element given as a tag takes the signal
        table's range and rate limit), :meth:`Objective.for_plant` on the scenario's target,
        :func:`default_observations`."""
        definition = plant_definition(plant)
        name = scenario or definition.default_scenario
        els = tuple(
            Element.for_tag(e, plant=plant) if isinstance(e, str) else e
            for e in (elements if elements is not None else default_elements(plant, name))
        )
        space = ScenarioSpace(name, dict(params or {}), dict(ranges or {}), plant)
        return cls(
            space,
            els,
            objective if objective is not None else Objective.for_plant(plant, scenario=name),
            tuple(observations) if observations is not None else default_observations(plant, els),
            episode_minutes,
            time_feature,
        )

    def with_elements(self, elements: Sequence[Element]) -> EnvSpec:
        return EnvSpec(
            self.scenario,
            tuple(elements),
            self.objective,
            self.observations,
            self.episode_minutes,
            self.time_feature,
        )
