"""Many episodes over one batched running plant: start states, actions, one step.

The plant is any :class:`~opsynth.simulator.plants.PlantDefinition` (the spec's ``plant``,
found by id; or a definition given, e.g. the feed section on a model of its own); everything
here goes through the plant interface (``plant(n)``, ``advance``, ``read``, ``set``,
``set_mode``, ``snapshot``/``restore``, ``set_malfunctions``, the trip record). The simulator
steps ``n`` independent plants on one clock. An episode begins at its procedure start,
``start_min`` after the malfunction's onset, and the plant's PID runs alone until then.
:func:`warm_up` brings a batch of plants to their procedure starts at once by shifting each
plant's onset (onset = T − start_min, so every plant starts at the same batch time T) and
captures them with ``snapshot`` as :class:`StartStates`. The model is time-invariant apart
from the malfunctions, so ``restore`` can place a start state into any row of a running plant
(shifting its onsets to the plant's time); :class:`EpisodeBatch` uses that to restart single
slots (after a trip) while the others run on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.errors import SpecError
from opsynth.agent.spec import EnvSpec, plant_definition
from opsynth.simulator.plants import DEFAULT_PLANT, PlantDefinition, RunningPlant, SnapshotLike

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


MANUAL = "MAN"  # the mode an element's controller is put in (every plant's modes have it)


def _shift(malfunctions: Sequence[Any], by: float) -> tuple[Any, ...]:
    """The malfunctions (dataclasses with ``onset_min``) with their onsets ``by`` minutes
    later."""
    return tuple(replace(m, onset_min=m.onset_min + by) for m in malfunctions)


def resolve_definition(
    plant: PlantDefinition | str | None, expected: str | None = None
) -> PlantDefinition:
    """The plant to run: a definition as given, an id from the registry, or None for
    ``expected`` (default the feed section); a definition with another id than ``expected``
    is refused."""
    if plant is None or isinstance(plant, str):
        return plant_definition(plant or expected or DEFAULT_PLANT)
    if expected is not None and plant.id != expected:
        raise SpecError(f"the spec is for plant {expected}, the plant given is {plant.id}")
    return plant


@dataclass(frozen=True)
class StartStates:
    """``m`` plants at their procedure start.

    ``snapshot`` holds the plants (states, inputs, malfunctions with onsets in the snapshot's
    time); ``params[i]`` are plant i's resolved scenario parameters; ``plant`` is the id of
    the plant they are of.
    """

    scenario: str
    params: tuple[Mapping[str, float], ...]
    snapshot: SnapshotLike
    plant: str = DEFAULT_PLANT

    @property
    def m(self) -> int:
        return len(self.params)

    def take(self, rows: Sequence[int] | IntArray) -> StartStates:
        """The start states ``rows`` (repeats allowed), e.g. one scenario replicated."""
        idx = np.asarray(rows, dtype=np.int64)
        return StartStates(
            self.scenario, tuple(self.params[i] for i in idx), self.snapshot.take(idx), self.plant
        )


def warm_up(
    scenario: str,
    params: Sequence[Mapping[str, float]],
    plant: PlantDefinition | str | None = None,
) -> StartStates:
    """Run each plant from its malfunction's onset to its procedure start under PID alone.

    ``scenario`` is a scenario of ``plant`` (an id or a definition; default the feed
    section); ``params`` are resolved scenario parameters, one mapping per plant
    (``start_min`` in minutes, 0 if the scenario has none). All plants are integrated in one
    batch; the horizon is rounded up to the plant's scan.
    """
    definition = resolve_definition(plant)
    sc = definition.scenario(scenario)
    if not params:
        raise ValueError("warm_up needs at least one parameter set")
    starts = [float(p.get("start_min", 0.0)) for p in params]
    built = [sc.malfunctions(p) for p in params]
    running = definition.plant(len(params), built)
    dt = running.dt  # the plant's scan: known once it runs
    horizon = math.ceil(max(starts) / dt - 1e-9) * dt
    if horizon > 0:  # onsets at horizon - start_min, so every plant starts at the horizon
        running.set_malfunctions(
            [list(_shift(b, horizon - s)) for b, s in zip(built, starts, strict=True)]
        )
        running.advance(horizon)
    return StartStates(scenario, tuple(dict(p) for p in params), running.snapshot(), definition.id)


@dataclass(frozen=True)
class StepOutcome:
    """What one minute of every slot produced (arrays over the slots)."""

    readings: dict[str, FloatArray]  # every tag at the end of the minute, display units
    reward: FloatArray  # (n,)
    terminated: BoolArray  # (n,) tripped (now or earlier in this episode)
    new_trip: BoolArray  # (n,) tripped during this minute


class EpisodeBatch:
    """``n`` episode slots of one :class:`EnvSpec` over a single batched plant.

    A slot runs one episode at a time: :meth:`begin` starts every slot, :meth:`restart`
    replaces some slots with fresh start states while the rest run on; :meth:`apply` maps
    actions in [-1, 1]^k to element values (range, then rate limit) and sets them;
    :meth:`advance` runs one simulated minute and scores it with the objective.
    """

    def __init__(self, spec: EnvSpec, plant: PlantDefinition | str | None = None) -> None:
        self.spec = spec
        self.definition = resolve_definition(plant, spec.plant)
        el = spec.elements
        self.lo = np.array([e.lo for e in el])
        self.hi = np.array([e.hi for e in el])
        self.max_step = np.array([e.max_step for e in el])
        obs_sigs = [self.definition.signal(t) for t in spec.observations]
        self.obs_center = np.array([s.normal for s in obs_sigs])
        self.obs_half_span = np.array([0.5 * (s.hi - s.lo) for s in obs_sigs])
        self.obs_low = (np.array([s.lo for s in obs_sigs]) - self.obs_center) / self.obs_half_span
        self.obs_high = (np.array([s.hi for s in obs_sigs]) - self.obs_center) / self.obs_half_span
        if spec.time_feature:
            self.obs_low = np.append(self.obs_low, 0.0)
            self.obs_high = np.append(self.obs_high, 1.0)
        self.plant: RunningPlant[Any] | None = None
        self.manipulate = True
        self.values = np.zeros((0, len(el)))
        self.steps = np.zeros(0, dtype=np.int64)
        self.params: list[Mapping[str, float]] = []
        self._readings: dict[str, FloatArray] = {}

    @property
    def n(self) -> int:
        return len(self.params)

    def _plant(self) -> RunningPlant[Any]:
        if self.plant is None:
            raise RuntimeError("EpisodeBatch: call begin() before stepping")
        return self.plant

    # ----- episodes -------------------------------------------------------------------
    def begin(self, starts: StartStates, manipulate: bool = True) -> None:
        """Start one episode per start state (slot i from ``starts`` row i).

        ``manipulate=False`` leaves the plant to its PID (no mode switch; :meth:`apply` is
        then not to be called): the PID-alone baseline.
        """
        if starts.plant != self.definition.id:
            raise SpecError(
                f"start states of plant {starts.plant} for an episode batch of plant "
                f"{self.definition.id}"
            )
        self.manipulate = manipulate
        self.params = list(starts.params)
        self.steps = np.zeros(starts.m, dtype=np.int64)
        plant = self.definition.plant(starts.m)
        plant.restore(starts.snapshot)
        plant.clear_trips()  # a trip during the warm-up is not this episode's
        self.plant = plant
        self._start_slots(np.arange(starts.m))

    def restart(self, slots: Sequence[int] | IntArray, starts: StartStates) -> None:
        """Replace the episodes in ``slots`` by fresh ones from ``starts`` (same order)."""
        idx = np.asarray(slots, dtype=np.int64)
        if len(idx) != starts.m:
            raise ValueError(f"{len(idx)} slots but {starts.m} start states")
        if len(idx) == 0:
            return
        plant = self._plant()
        plant.restore(starts.snapshot, rows=idx)
        plant.clear_trips(idx)
        for j, i in enumerate(idx):
            self.params[i] = starts.params[j]
        self.steps[idx] = 0
        self._start_slots(idx)

    def _start_slots(self, idx: IntArray) -> None:
        plant = self._plant()
        if self.manipulate:
            for e in self.spec.elements:
                ctrl = e.manual_controller
                if ctrl is not None:
                    plant.set_mode(ctrl, MANUAL, plants=idx)
        self._readings = plant.read()
        current = np.stack([self._readings[e.tag] for e in self.spec.elements], axis=1)
        if self.values.shape != current.shape:
            self.values = current.copy()
        else:
            self.values[idx] = current[idx]

    # ----- actions ----------------------------------------------------------------------
    def action_values(self, actions: FloatArray) -> FloatArray:
        """Element values (n, k) for actions in [-1, 1]^k: the range maps linearly, then the
        rate limit (``max_step`` per step from the current value) and the range clip apply."""
        a = np.clip(np.asarray(actions, dtype=float).reshape(self.n, -1), -1.0, 1.0)
        target = self.lo + 0.5 * (a + 1.0) * (self.hi - self.lo)
        return self.limit(target)

    def limit(self, target: FloatArray) -> FloatArray:
        """``target`` values (n, k) bounded by the rate limit, then by the range."""
        v = np.clip(target, self.values - self.max_step, self.values + self.max_step)
        return np.clip(v, self.lo, self.hi)

    def apply(self, actions: FloatArray) -> FloatArray:
        """Set the element values the actions ask for; returns them, shape (n, k)."""
        return self.set_values(self.action_values(actions))

    def set_values(self, target: FloatArray) -> FloatArray:
        """Set element values (n, k), bounded by rate limit and range; returns what was set."""
        if not self.manipulate:
            raise RuntimeError("EpisodeBatch: begun with manipulate=False (PID alone)")
        plant = self._plant()
        v = self.limit(np.asarray(target, dtype=float).reshape(self.n, -1))
        for j, e in enumerate(self.spec.elements):
            plant.set(e.tag, v[:, j])
        self.values = v
        return v

    # ----- time -------------------------------------------------------------------------
    def advance(self) -> StepOutcome:
        """One simulated minute for every slot, scored by the spec's objective."""
        plant = self._plant()
        before = plant.tripped.copy()
        plant.advance(1.0)
        self.steps += 1
        self._readings = plant.read()
        new_trip = plant.tripped & ~before
        reward = self.spec.objective.step_reward(self._readings, new_trip)
        return StepOutcome(self._readings, reward, plant.tripped.copy(), new_trip)

    @property
    def tripped(self) -> BoolArray:
        """Slots whose plant tripped in the current episode, shape (n,)."""
        return self._plant().tripped.copy()

    # ----- observations -----------------------------------------------------------------
    @property
    def readings(self) -> dict[str, FloatArray]:
        """Every tag at the current minute, display units, arrays (n,)."""
        return self._readings

    def observe(self) -> NDArray[np.float32]:
        """Observations (n, d): each tag as (value − normal) / (half its span), bounded to the
        instrument span; with ``time_feature``, the fraction of the episode elapsed last."""
        raw = np.stack([self._readings[t] for t in self.spec.observations], axis=1)
        obs = (raw - self.obs_center) / self.obs_half_span
        if self.spec.time_feature:
            frac = np.minimum(self.steps / self.spec.episode_minutes, 1.0)
            obs = np.concatenate([obs, frac[:, None]], axis=1)
        return np.clip(obs, self.obs_low, self.obs_high).astype(np.float32)
