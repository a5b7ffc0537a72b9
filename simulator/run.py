"""Run a scenario on one plant, with the plant's PID alone or with a procedure, minute by minute."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from opsynth.simulator.feed_section import FeedSectionModel
from opsynth.simulator.plants import PlantDefinition, RunningPlant, resolve_plant, scenario_target

SEED_NORMAL_MPAG = 0.784  # PC130.PV normal value (seed paper)
SEED_SCALE = 50.0  # the seed's reward scale a, 1/MPa
SEED_SPAN_MPA = 1.5  # span of the seed's PC130.PV (0-1.5 MPaG): a = 75 / span on it
_PER_MPA = {"MPaG": 1.0, "MPa": 1.0, "kPaG": 1e-3, "kPa": 1e-3}  # MPa per unit

# A procedure seen from the simulator: called at each minute t (0 = procedure start) with
# the readings (display units); returns the tag values to set for the next minute.
Policy = Callable[[int, Mapping[str, float]], Mapping[str, float]]


def seed_reward(pv_mpag: Any, normal: float = SEED_NORMAL_MPAG, scale: float = SEED_SCALE) -> Any:
    """The seed paper's per-step reward, max(0, 1 − a·|s − σ|), with s in MPaG."""
    return np.maximum(0.0, 1.0 - scale * np.abs(np.asarray(pv_mpag) - normal))


def reward_scale(plant: PlantDefinition | str | None = None, tag: str | None = None) -> float:
    """The seed reward's scale ``a`` (1/unit) for ``tag`` (default the plant's reward tag).

    A pressure gets the seed's 50 /MPa in its own unit (so PC130.PV is judged alike on every
    plant: the reward reaches 0 at 0.02 MPa off normal); any other tag the same fraction of its
    instrument span as on the seed's 0-1.5 MPaG loop, ``a = 75 / span``.
    """
    definition = resolve_plant(plant)
    sig = definition.signal(tag or definition.reward_tag)
    per_mpa = _PER_MPA.get(sig.unit)
    if per_mpa is not None:
        return SEED_SCALE * per_mpa
    span = sig.hi - sig.lo
    if not span > 0:
        raise ValueError(f"{sig.tag}: span {sig.lo:g}..{sig.hi:g} {sig.unit} is empty")
    return SEED_SCALE * SEED_SPAN_MPA / span


@dataclass(frozen=True)
class ScenarioValues:
    """A scenario by name with its resolved parameters."""

    name: str
    params: dict[str, float]


@dataclass(frozen=True)
class RewardSeries:
    """A reward after each minute and its sum."""

    per_step: tuple[float, ...]
    total: float


@dataclass(frozen=True)
class SimulationResult:
    """Per-minute readings of one run, t = 0 at the procedure start.

    ``signals[tag][k]`` is the reading at ``t_min[k]``; ``reward[k]`` is the seed reward at
    the end of minute k + 1 (after the k-th action), so a perfect run totals ``minutes``.
    """

    scenario: ScenarioValues
    t_min: list[float]
    signals: dict[str, list[float]]
    reward: RewardSeries
    tripped: bool
    trip_min: float | None
    history: dict[str, list[float]] = field(default_factory=dict)  # onset .. start, t < 0

    @property
    def total_reward(self) -> float:
        return self.reward.total


def _definition(
    plant: PlantDefinition | str | None, model: FeedSectionModel | None
) -> PlantDefinition:
    if model is None:
        return resolve_plant(plant)
    from opsynth.simulator.feed_plant import FeedSectionDefinition

    definition = FeedSectionDefinition(model=model)
    if plant is not None and resolve_plant(plant).id != definition.id:
        raise ValueError(f"model= is a feed-section model; plant {plant!r} takes none")
    return definition


def prepare(
    name: str,
    params: Mapping[str, Any] | None = None,
    model: FeedSectionModel | None = None,
    *,
    plant: PlantDefinition | str | None = None,
) -> tuple[RunningPlant[Any], dict[str, float], dict[str, list[float]]]:
    """A plant brought from the malfunction's onset to the procedure start under PID alone.

    ``plant`` is a plant id or definition (default the feed section); ``model`` a feed-section
    model with its own parameters. Returns the plant, the resolved parameters and the
    per-minute history before the start. Raises ``PlantError`` for an unknown plant id and
    ``ScenarioError`` for an unknown scenario or a parameter outside its range.
    """
    definition = _definition(plant, model)
    scenario = definition.scenario(name)
    values = scenario.resolve(params)
    running = definition.plant(1, scenario.malfunctions(values))
    start = values["start_min"]
    history: dict[str, list[float]] = {"t_min": []}
    whole = int(start)
    for k in range(whole):
        _record(history, running, float(k - start))
        running.advance(1.0)
    rest = start - whole
    if rest > 0:
        _record(history, running, float(whole - start))
        running.advance(round(rest / running.dt) * running.dt)
    return running, values, history


def _record(into: dict[str, list[float]], plant: RunningPlant[Any], t: float) -> None:
    into.setdefault("t_min", []).append(t)
    for tag, v in plant.read().items():
        into.setdefault(tag, []).append(float(v[0]))


def simulate(
    name: str,
    params: Mapping[str, Any] | None = None,
    minutes: int = 30,
    policy: Policy | None = None,
    model: FeedSectionModel | None = None,
    *,
    plant: PlantDefinition | str | None = None,
) -> SimulationResult:
    """Run scenario ``name`` of ``plant`` (default the feed section) for ``minutes`` after the
    procedure start.

    Without ``policy`` the plant's PID runs alone with set points held at normal. With one,
    ``policy(t, readings)`` is asked once a minute for the values to set. The reward is the
    seed's on the scenario's target (``scenario_target``: its own, else the plant's
    ``reward_tag``) around that tag's normal value, with the scale of :func:`reward_scale`
    (50 /MPa on a pressure).
    """
    if minutes < 1:
        raise ValueError(f"minutes must be >= 1, got {minutes}")
    definition = _definition(plant, model)
    reward_tag = scenario_target(definition, name)
    normal = definition.signal(reward_tag).normal
    scale = reward_scale(definition, reward_tag)
    running, values, history = prepare(name, params, plant=definition)
    series: dict[str, list[float]] = {}
    t_min: list[float] = []
    reward: list[float] = []
    for k in range(minutes + 1):
        readings = {tag: float(v[0]) for tag, v in running.read().items()}
        t_min.append(float(k))
        for tag, v in readings.items():
            series.setdefault(tag, []).append(v)
        if k > 0:
            reward.append(float(seed_reward(readings[reward_tag], normal, scale)))
        if k == minutes:
            break
        if policy is not None:
            for tag, value in policy(k, readings).items():
                running.set(tag, value)
        running.advance(1.0)
    trip = running.trip_time[0]
    return SimulationResult(
        scenario=ScenarioValues(name, values),
        t_min=t_min,
        signals=series,
        reward=RewardSeries(tuple(reward), float(sum(reward))),
        tripped=bool(running.tripped[0]),
        trip_min=None if np.isnan(trip) else float(trip - values["start_min"]),
        history=history,
    )
