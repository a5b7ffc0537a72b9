"""The plant interface every plant model implements, and the registry that finds plants by id.

A plant comes in two parts:

- :class:`PlantDefinition` says what the plant *is*: its id, title and description, its signal
  table (:class:`~opsynth.simulator.signals.Signal` rows: tag, unit, span, normal value, alarm
  and trip limits, settable range and rate limit), its malfunction scenarios and the default
  one, its controllers and their modes, the malfunction hooks its model offers, and the tag the
  seed-style reward judges. ``definition.plant(n, malfunctions)`` starts a running batch.
- :class:`RunningPlant` is ``n`` such plants stepped together on one clock: the state
  ``(n, n_states)``, ``advance(minutes)``, ``read(tags)``, ``set(tag, value, plants)``,
  ``set_mode``/``mode``, ``snapshot``/``restore``, ``alarms()``/``trips()``, the malfunctions
  of every row (``malfunctions``, ``set_malfunctions``) and the simulation time ``t``.

Both are ``typing.Protocol`` classes checkable with ``isinstance``; a plant implements them by
shape, not by inheritance. Nothing here knows a particular plant: the feed section
(``opsynth.simulator.feed_plant``) is one implementation, the whole VAM plant another.

Plants are found by id through the entry-point group ``opsynth.plants``: a package declares

.. code-block:: toml

    [project.entry-points."opsynth.plants"]
    my-plant = "my_package.plant:DEFINITION"

where the object is a :class:`PlantDefinition` (or a class or function that returns one when
called without arguments). :func:`available_plants` lists the ids, :func:`get_plant` loads one.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator.errors import SimulationError
from opsynth.simulator.scenarios import ParamSpec
from opsynth.simulator.signals import Signal

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Rows = Sequence[int] | NDArray[np.integer[Any]]

ENTRY_POINT_GROUP = "opsynth.plants"
DEFAULT_PLANT = "vam-feed-section"
# The plants opsynth itself ships, used when its own package metadata is not on the path
# (a source tree run without installing): the same targets as pyproject's entry points.
BUILTIN_PLANTS: Mapping[str, str] = {
    "vam-feed-section": "opsynth.simulator.feed_plant:FEED_SECTION",
}


class PlantError(SimulationError, LookupError):
    """An unknown plant id, or a plant package that does not load or is not a plant."""


# ----- the pieces of a definition ------------------------------------------------------------
@dataclass(frozen=True)
class LimitEvent:
    """An active alarm or a trip that fired: in which plant (row), on which tag, which limit
    (``alarm_lo``, ``alarm_hi``, ``trip_lo``, ``trip_hi``) at what value (the tag's display
    unit), since when (minutes of simulation time) and, for a trip, what it did."""

    plant: int
    tag: str
    limit: str
    value: float
    since_min: float
    action: str | None = None


@dataclass(frozen=True)
class ControllerInfo:
    """One controller an operator can switch: its id, the modes it has, its measurement (PV),
    its set value (SV, settable in AUTO) and its output (MV, settable in MAN), as tags of the
    signal table (``None`` where the controller has no such tag)."""

    id: str
    modes: tuple[str, ...]
    pv: str | None
    sv: str | None
    mv: str | None


@dataclass(frozen=True)
class MalfunctionHook:
    """A way the model can fail: the malfunction ``kind``, the ``elements`` it acts on (valves,
    transmitter tags; empty for a plant-wide factor), the range of its magnitude and its unit."""

    kind: str
    description: str
    elements: tuple[str, ...]
    magnitude_lo: float
    magnitude_hi: float
    unit: str


# ----- protocols -----------------------------------------------------------------------------
@runtime_checkable
class ScenarioLike(Protocol):
    """A named malfunction scenario with parameters and ranges. Every scenario has a
    ``start_min`` parameter: minutes after the onset at which the procedure starts."""

    @property
    def name(self) -> str: ...
    @property
    def title(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def params(self) -> tuple[ParamSpec, ...]: ...

    def resolve(self, values: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Every parameter with defaults filled in; raises ``ScenarioError`` naming bad ones."""
        ...

    def malfunctions(self, values: Mapping[str, Any] | None = None) -> tuple[Any, ...]:
        """The plant's malfunction objects for these parameters (onsets from t = 0)."""
        ...


@runtime_checkable
class SnapshotLike(Protocol):
    """A read-only copy of a batch of plants at one instant (``t``, minutes; ``n`` rows)."""

    @property
    def t(self) -> float: ...
    @property
    def n(self) -> int: ...

    def take(self, rows: Rows) -> Any:
        """The snapshot of ``rows`` (repeats allowed), at the same time."""
        ...


SnapshotT = TypeVar("SnapshotT", bound=SnapshotLike)


@runtime_checkable
class RunningPlant(Protocol[SnapshotT]):
    """``n`` plants stepped together; readings and set values are in the signal table's display
    units and every per-plant array has shape (n,). ``plants`` selects rows (all if None)."""

    @property
    def n(self) -> int: ...
    @property
    def t(self) -> float:
        """Simulation time, minutes since the start of the run (never the wall clock)."""
        ...

    @property
    def dt(self) -> float:
        """The scan (integration step), minutes: ``advance`` takes multiples of it."""
        ...

    @property
    def state(self) -> FloatArray:
        """The state array, shape (n, n_states)."""
        ...

    @property
    def malfunctions(self) -> tuple[tuple[Any, ...], ...]:
        """Every row's malfunctions, onsets in the plant's time."""
        ...

    @property
    def tripped(self) -> BoolArray: ...
    @property
    def trip_time(self) -> FloatArray: ...

    def advance(self, minutes: float) -> None: ...
    def read(self, tags: Iterable[str] | None = None) -> dict[str, FloatArray]: ...
    def set(self, tag: str, value: ArrayLike, plants: ArrayLike | None = None) -> None: ...
    def mode(self, controller: str) -> NDArray[np.str_]: ...
    def set_mode(self, controller: str, mode: Any, plants: ArrayLike | None = None) -> None: ...
    def set_malfunctions(
        self, malfunctions: Sequence[Any] | Sequence[Sequence[Any]], plants: Rows | None = None
    ) -> None:
        """Replace the malfunctions of ``plants`` (one sequence for all or one per row)."""
        ...

    def snapshot(self, rows: Rows | None = None) -> SnapshotT: ...
    def restore(self, snapshot: SnapshotT, rows: Rows | None = None) -> None: ...
    def alarms(self) -> tuple[LimitEvent, ...]: ...
    def trips(self) -> tuple[LimitEvent, ...]: ...
    def clear_trips(self, rows: Rows | None = None) -> None: ...


@runtime_checkable
class PlantDefinition(Protocol):
    """What a plant is, and how to start one running."""

    @property
    def id(self) -> str: ...
    @property
    def title(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def signals(self) -> tuple[Signal, ...]:
        """The signal table, in display order."""
        ...

    @property
    def scenarios(self) -> Mapping[str, ScenarioLike]: ...
    @property
    def default_scenario(self) -> str: ...
    @property
    def controllers(self) -> tuple[ControllerInfo, ...]: ...
    @property
    def malfunction_hooks(self) -> tuple[MalfunctionHook, ...]: ...
    @property
    def reward_tag(self) -> str:
        """The measurement the seed-style reward holds at its normal value."""
        ...

    @property
    def overview_tags(self) -> tuple[str, ...]:
        """The tags a short table of a run shows (``opsynth simulate``)."""
        ...

    def signal(self, tag: str) -> Signal:
        """The signal-table row of ``tag``; ``KeyError`` listing the valid tags."""
        ...

    def settable(self) -> tuple[Signal, ...]:
        """The elements an operator may set, each with ``set_lo``/``set_hi``/``max_step``."""
        ...

    def scenario(self, name: str) -> ScenarioLike:
        """The scenario ``name``; ``ScenarioError`` listing the valid names."""
        ...

    def plant(
        self, n: int = 1, malfunctions: Sequence[Any] | Sequence[Sequence[Any]] = ()
    ) -> RunningPlant[Any]:
        """``n`` plants at the normal operating point with these malfunctions (one sequence
        for all or one per plant), controllers in their normal modes."""
        ...


REWARD_TAG_WHY = "the plant's reward tag (the scenario names no target of its own)"


def scenario_objective(definition: PlantDefinition, scenario: str | None = None) -> tuple[str, str]:
    """(tag, why) of the measurement a procedure for ``scenario`` holds by default: the
    scenario's own ``target`` where it names one (every whole-plant scenario does,
    ``scenarios.json``'s ``objective``), else the plant's ``reward_tag``. ``ScenarioError``
    for an unknown name."""
    if scenario is not None:
        sc = definition.scenario(scenario)
        target = getattr(sc, "target", None)
        if target:
            return str(target), str(getattr(sc, "target_why", ""))
    return definition.reward_tag, REWARD_TAG_WHY


def scenario_target(definition: PlantDefinition, scenario: str | None = None) -> str:
    """The tag of :func:`scenario_objective`."""
    return scenario_objective(definition, scenario)[0]


# ----- the registry --------------------------------------------------------------------------
@dataclass(frozen=True)
class PlantEntry:
    """One plant id as the registry knows it before loading: where it comes from."""

    id: str
    target: str  # "module:attribute"
    distribution: str | None  # the package that declares it (None: built in)


_cache: dict[tuple[str, str], PlantDefinition] = {}
_scanned: tuple[tuple[str, ...], dict[str, list[PlantEntry]]] | None = None
_lock = threading.Lock()


def _entries() -> dict[str, list[PlantEntry]]:
    """The declared plants by id: the entry points of every distribution on ``sys.path``
    (scanned again whenever ``sys.path`` changes), then the built-in ones not declared."""
    global _scanned
    path = tuple(sys.path)
    scanned = _scanned
    if scanned is not None and scanned[0] == path:
        return scanned[1]
    found: dict[str, list[PlantEntry]] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else None
        entry = PlantEntry(ep.name, ep.value, dist)
        same = found.setdefault(ep.name, [])
        if all(e.target != entry.target for e in same):
            same.append(entry)
    for pid, target in BUILTIN_PLANTS.items():
        if pid not in found:
            found[pid] = [PlantEntry(pid, target, None)]
    _scanned = (path, found)
    return found


def plant_entries() -> tuple[PlantEntry, ...]:
    """Every declared plant, by id (an id declared twice appears twice)."""
    entries = _entries()
    return tuple(e for pid in sorted(entries) for e in entries[pid])


def available_plants() -> tuple[str, ...]:
    """The ids of every plant this installation knows (without loading them), sorted."""
    return tuple(sorted(_entries()))


def _load(entry: PlantEntry) -> PlantDefinition:
    where = f"plant {entry.id!r} ({entry.target}" + (
        f", package {entry.distribution})" if entry.distribution else ")"
    )
    try:
        obj: Any = metadata.EntryPoint(entry.id, entry.target, ENTRY_POINT_GROUP).load()
    except Exception as exc:  # a broken plug-in must not look like a missing one
        raise PlantError(f"{where} does not load: {type(exc).__name__}: {exc}") from exc
    if not isinstance(obj, PlantDefinition) and callable(obj):
        try:
            obj = obj()
        except Exception as exc:
            raise PlantError(f"{where} fails when called: {type(exc).__name__}: {exc}") from exc
    if not isinstance(obj, PlantDefinition):
        missing = [
            name
            for name in sorted(vars(PlantDefinition))
            if not name.startswith("_") and not hasattr(obj, name)
        ]
        raise PlantError(
            f"{where} is not a plant definition ({type(obj).__name__}); missing: "
            f"{', '.join(missing) or '?'}"
        )
    if obj.id != entry.id:
        raise PlantError(f"{where} defines a plant with the id {obj.id!r}")
    return obj


def get_plant(plant_id: str) -> PlantDefinition:
    """The plant registered as ``plant_id``.

    Raises :class:`PlantError` naming the known ids if there is none, and saying which package
    is at fault if it does not load, is not a :class:`PlantDefinition`, or is declared by two
    packages with different targets.
    """
    entries = _entries()
    found = entries.get(plant_id)
    if not found:
        known = ", ".join(sorted(entries)) or "none"
        raise PlantError(f"unknown plant {plant_id!r}; known plants: {known}")
    if len(found) > 1:
        who = "; ".join(f"{e.target} ({e.distribution or 'built in'})" for e in found)
        raise PlantError(f"plant {plant_id!r} is declared more than once: {who}")
    entry = found[0]
    key = (entry.id, entry.target)
    with _lock:
        plant = _cache.get(key)
        if plant is None:
            plant = _cache[key] = _load(entry)
    return plant


def resolve_plant(plant: PlantDefinition | str | None) -> PlantDefinition:
    """A definition from an id, a definition, or None (the default plant)."""
    if plant is None:
        return get_plant(DEFAULT_PLANT)
    if isinstance(plant, str):
        return get_plant(plant)
    return plant
