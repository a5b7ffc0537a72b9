"""Run a scenario on one plant, with the plant's PID alone or with a procedure, minute by minute."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from opsynth.simulator.feed_section import FeedSectionModel
from opsynth.simulator.plant import Plant
from opsynth.simulator.scenarios import get_scenario

SEED_NORMAL_MPAG = 0.784  # PC130.PV normal value (seed paper)
SEED_SCALE = 50.0  # the seed's reward scale a, 1/MPa

# A procedure seen from the simulator: called at each minute t (0 = procedure start) with
# the readings (display units); returns the tag values to set for the next minute.
Policy = Callable[[int, Mapping[str, float]], Mapping[str, float]]


def seed_reward(pv_mpag: Any, normal: float = SEED_NORMAL_MPAG, scale: float = SEED_SCALE) -> Any:
    """The seed paper's per-step reward, max(0, 1 − a·|s − σ|), with s in MPaG."""
    return np.maximum(0.0, 1.0 - scale * np.abs(np.asarray(pv_mpag) - normal))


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


def prepare(
    name: str, params: Mapping[str, Any] | None = None, model: FeedSectionModel | None = None
) -> tuple[Plant, dict[str, float], dict[str, list[float]]]:
    """A plant brought from the malfunction's onset to the procedure start under PID alone.

    Returns the plant, the resolved parameters and the per-minute history before the start.
    """
    scenario = get_scenario(name)
    values = scenario.resolve(params)
    plant = Plant(1, scenario.build(values), model=model)
    start = values["start_min"]
    history: dict[str, list[float]] = {"t_min": []}
    whole = int(start)
    for k in range(whole):
        _record(history, plant, float(k - start))
        plant.advance(1.0)
    rest = start - whole
    if rest > 0:
        _record(history, plant, float(whole - start))
        plant.advance(round(rest / plant.model.params.dt) * plant.model.params.dt)
    return plant, values, history


def _record(into: dict[str, list[float]], plant: Plant, t: float) -> None:
    into.setdefault("t_min", []).append(t)
    for tag, v in plant.read().items():
        into.setdefault(tag, []).append(float(v[0]))


def simulate(
    name: str,
    params: Mapping[str, Any] | None = None,
    minutes: int = 30,
    policy: Policy | None = None,
    model: FeedSectionModel | None = None,
) -> SimulationResult:
    """Run scenario ``name`` for ``minutes`` after the procedure start.

    Without ``policy`` the plant's PID runs alone with set points held at normal. With one,
    ``policy(t, readings)`` is asked once a minute for the values to set.
    """
    if minutes < 1:
        raise ValueError(f"minutes must be >= 1, got {minutes}")
    plant, values, history = prepare(name, params, model)
    series: dict[str, list[float]] = {}
    t_min: list[float] = []
    reward: list[float] = []
    for k in range(minutes + 1):
        readings = {tag: float(v[0]) for tag, v in plant.read().items()}
        t_min.append(float(k))
        for tag, v in readings.items():
            series.setdefault(tag, []).append(v)
        if k > 0:
            reward.append(float(seed_reward(readings["PC130.PV"])))
        if k == minutes:
            break
        if policy is not None:
            for tag, value in policy(k, readings).items():
                plant.set(tag, value)
        plant.advance(1.0)
    trip = plant.trip_time[0]
    return SimulationResult(
        scenario=ScenarioValues(name, values),
        t_min=t_min,
        signals=series,
        reward=RewardSeries(tuple(reward), float(sum(reward))),
        tripped=bool(plant.tripped[0]),
        trip_min=None if np.isnan(trip) else float(trip - values["start_min"]),
        history=history,
    )
