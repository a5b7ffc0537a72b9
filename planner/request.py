"""What the planner is asked: observations, goals, restrictions; validated against the base."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from opsynth.knowledge.model import (
    Direction,
    EquipmentState,
    KnowledgeBase,
    ManipulableKind,
    Observability,
    Reading,
)
from opsynth.planner.errors import InvalidRequestError
from opsynth.planner.qualify import travel_limits
from opsynth.planner.restrictions import Restriction, restrictions_of

ObservationValue = Reading | Direction | str


@dataclass(frozen=True)
class PlanRequest:
    """A planning request.

    ``observations``: tag -> direction (up/down/normal); tags not listed are unobserved;
    ``readings`` the same as given (at-high-limit / at-low-limit kept). ``goals``: tags that
    must end normal; ``auto_goals``: whether, with no goal given, protected tags observed
    off-normal became the goals (``goals`` then lists them). ``equipment``: equipment states
    the request states (over the base's); ``restrictions``: every actuator limit and equipment
    state that holds (``planner.restrictions``). ``protect``: tags to leave undisturbed beside the
    base's protected tags. ``modes``: current controller modes (default: each controller's
    normal mode). ``exclude``: manipulables the operator will not use; ``hold_modes``:
    controllers whose mode must not change. ``max_steps``/``timeout_s``/``max_causes`` default
    to the base's planner settings. ``frozen``: observed tags whose reading is frozen (flat
    while the plant moves, ``planner.qualify.frozen_tags``): a malfunction that holds one
    (``holds``) must be part of the diagnosis. ``forecast``: goal tags with the direction a
    forecast (PID alone run on, ``service.pipeline.forecast``) says they will leave normal in,
    while their reading is still normal or missing: the goal's deviation to correct, never an
    observation (the diagnosis does not see it; ``observations`` keep the reading).
    """

    kb: KnowledgeBase
    observations: tuple[tuple[str, Direction], ...]
    goals: tuple[str, ...]
    protect: tuple[str, ...] = ()
    modes: tuple[tuple[str, str], ...] = ()
    exclude: tuple[str, ...] = ()
    hold_modes: tuple[str, ...] = ()
    max_steps: int | None = None
    max_causes: int | None = None
    timeout_s: float | None = None
    forced: tuple[str, ...] = field(default=(), compare=False)
    readings: tuple[tuple[str, Reading], ...] = ()
    equipment: tuple[tuple[str, EquipmentState], ...] = ()
    auto_goals: bool = True
    restrictions: tuple[Restriction, ...] = ()
    frozen: tuple[str, ...] = ()
    forecast: tuple[tuple[str, Direction], ...] = ()

    @property
    def timeout(self) -> float:
        return self.timeout_s if self.timeout_s is not None else self.kb.planner.timeout_s

    @property
    def steps(self) -> int:
        return self.max_steps if self.max_steps is not None else self.kb.planner.max_steps

    @property
    def causes_limit(self) -> int:
        return self.max_causes if self.max_causes is not None else self.kb.planner.max_causes

    def current_modes(self) -> dict[str, str]:
        modes = {c.id: c.normal_mode for c in self.kb.controllers}
        modes.update(dict(self.modes))
        return modes

    def observed(self) -> dict[str, Direction]:
        return dict(self.observations)

    def forecast_of(self) -> dict[str, Direction]:
        """Goal tag -> the direction it is forecast to leave normal in (not observed)."""
        return dict(self.forecast)


def _direction(value: ObservationValue, field_name: str, tag: str) -> Direction:
    if isinstance(value, Direction):
        return value
    try:
        return Direction(str(value).strip().lower())
    except ValueError:
        raise InvalidRequestError(
            field_name, f"{tag}={value}", "direction must be up, down or normal"
        ) from None


def _reading(value: ObservationValue, tag: str) -> Reading:
    text = str(value.value if isinstance(value, Direction) else value).strip().lower()
    text = {"high-limit": "at-high-limit", "low-limit": "at-low-limit"}.get(text, text)
    try:
        return Reading(text)
    except ValueError:
        raise InvalidRequestError(
            "observations",
            f"{tag}={value}",
            "direction must be up, down or normal (or at-high-limit / at-low-limit: an "
            "actuator at the end of its travel)",
        ) from None


def _deviation(kb: KnowledgeBase, tag: str, reading: Reading) -> Direction:
    """The deviation a reading shows: at a limit is up / down, unless the tag's normal value
    is at that limit already (a bypass valve normally shut)."""
    limits = travel_limits(kb, tag)
    if reading.limit is None or limits is None:
        return reading.direction
    lo, hi, tol = limits
    normal = kb.tags_by_name[tag].normal
    at_normal = normal >= hi - tol if reading.limit is Direction.UP else normal <= lo + tol
    return Direction.NORMAL if at_normal else reading.direction


def _pairs(
    observations: Mapping[str, ObservationValue] | Iterable[tuple[str, ObservationValue]],
) -> list[tuple[str, ObservationValue]]:
    if isinstance(observations, Mapping):
        return list(observations.items())
    return list(observations)


def make_request(
    kb: KnowledgeBase,
    observations: Mapping[str, ObservationValue] | Iterable[tuple[str, ObservationValue]],
    goals: Iterable[str] | Mapping[str, Direction | str],
    *,
    protect: Iterable[str] = (),
    modes: Mapping[str, str] | None = None,
    exclude: Iterable[str] = (),
    hold_modes: Iterable[str] = (),
    max_steps: int | None = None,
    max_causes: int | None = None,
    timeout_s: float | None = None,
    equipment: Mapping[str, EquipmentState | str] | None = None,
    auto_goals: bool = True,
    frozen: Iterable[str] = (),
    forecast: Mapping[str, Direction | str] | Iterable[tuple[str, Direction | str]] = (),
) -> PlanRequest:
    """Validate and build a request; bad input raises ``InvalidRequestError`` naming the field.

    ``observations`` is a mapping or a sequence of (tag, reading) pairs; the same tag observed
    twice with different readings is an error naming it. ``goals`` may be a list of tags or a
    mapping tag -> "normal" (the only goal direction). ``equipment``: element -> in-service /
    out-of-service / locked. With no goal given and ``auto_goals``, every protected tag (of the
    base or ``protect``) observed off-normal is a goal. ``frozen``: tags whose reading is frozen
    (each must be observed too). ``forecast``: tag -> up / down, a goal whose reading is still
    normal (or not given) but is forecast to leave normal that way: the tag is a goal, its
    deviation to correct is the forecast's, and it is not an observation (the diagnosis sees
    the reading, if any, not the forecast); a forecast against an off-normal reading of the
    same tag is an error naming it.
    """
    readings: dict[str, Reading] = {}
    for tag, raw in _pairs(observations):
        if tag not in kb.tags_by_name:
            raise InvalidRequestError("observations", tag, _unknown(kb, tag))
        if kb.tags_by_name[tag].observability is Observability.HIDDEN:
            raise InvalidRequestError(
                "observations", tag, "this tag is not measured (hidden); it cannot be observed"
            )
        reading = _reading(raw, tag)
        if tag in readings and readings[tag] is not reading:
            raise InvalidRequestError(
                "observations",
                tag,
                f"contradictory observations of {tag}: {readings[tag].value} and {reading.value}",
            )
        readings[tag] = reading
    obs = [(tag, _deviation(kb, tag, r)) for tag, r in readings.items()]
    goal_tags: list[str] = []
    goal_items = goals.items() if isinstance(goals, Mapping) else ((g, "normal") for g in goals)
    for tag, raw in goal_items:
        if tag not in kb.tags_by_name:
            raise InvalidRequestError("goals", tag, _unknown(kb, tag))
        if _direction(raw, "goals", tag) is not Direction.NORMAL:
            raise InvalidRequestError("goals", f"{tag}={raw}", "a goal must be normal")
        goal_tags.append(tag)
    for tag in protect:
        if tag not in kb.tags_by_name:
            raise InvalidRequestError("protect", tag, _unknown(kb, tag))
    mode_items: list[tuple[str, str]] = []
    for controller, mode in (modes or {}).items():
        ctrl = kb.controllers_by_id.get(controller)
        if ctrl is None:
            known = ", ".join(kb.controllers_by_id) or "none"
            raise InvalidRequestError("modes", controller, f"unknown controller (known: {known})")
        if mode not in ctrl.modes:
            raise InvalidRequestError(
                "modes", f"{controller}={mode}", f"mode must be one of {', '.join(ctrl.modes)}"
            )
        mode_items.append((controller, mode))
    value_manipulables = {m.id for m in kb.manipulables if m.kind is not ManipulableKind.MODE}
    for element in exclude:
        if element not in value_manipulables:
            raise InvalidRequestError(
                "exclude",
                element,
                f"not a manipulable element (known: {', '.join(sorted(value_manipulables))})",
            )
    for controller in hold_modes:
        if controller not in kb.controllers_by_id:
            raise InvalidRequestError("hold_modes", controller, "unknown controller")
    states: list[tuple[str, EquipmentState]] = []
    for element, raw_state in (equipment or {}).items():
        if element not in kb.elements_by_id:
            known = ", ".join(kb.elements_by_id) or "none"
            raise InvalidRequestError("equipment", element, f"unknown element (known: {known})")
        try:
            states.append((element, EquipmentState(str(raw_state).strip().lower())))
        except ValueError:
            raise InvalidRequestError(
                "equipment",
                f"{element}={raw_state}",
                "state must be in-service, out-of-service or locked",
            ) from None
    for tag in frozen:
        if tag not in readings:
            raise InvalidRequestError(
                "frozen", tag, "a frozen reading must be among the observations"
            )
    observed_now = dict(obs)
    ahead: dict[str, Direction] = {}
    for tag, raw in _pairs(forecast):
        if tag not in kb.tags_by_name:
            raise InvalidRequestError("forecast", tag, _unknown(kb, tag))
        direction = _direction(raw, "forecast", tag)
        if direction is Direction.NORMAL:
            raise InvalidRequestError(
                "forecast", f"{tag}={raw}", "a forecast goal must be up or down (off normal)"
            )
        if ahead.get(tag, direction) is not direction:
            raise InvalidRequestError(
                "forecast",
                tag,
                f"contradictory forecasts of {tag}: {ahead[tag].value} and {direction.value}",
            )
        now = observed_now.get(tag, Direction.NORMAL)
        if now not in (Direction.NORMAL, direction):
            raise InvalidRequestError(
                "forecast",
                f"{tag}={direction.value}",
                f"{tag} reads {now.value}: a forecast is for a goal still reading normal",
            )
        ahead[tag] = direction
    given_goals = bool(goal_tags) or bool(ahead)
    goal_tags.extend(ahead)
    if not given_goals and auto_goals:
        protected = [t.tag for t in kb.tags if t.protected] + list(protect)
        forbidden = {c.tag: c.must_not for c in kb.constraints}
        for tag, direction in obs:
            if direction is Direction.NORMAL:
                continue
            if tag in protected or forbidden.get(tag) is direction:
                goal_tags.append(tag)
    reading_items = tuple(readings.items())
    state_items = tuple(states)
    return PlanRequest(
        kb=kb,
        observations=tuple(obs),
        goals=tuple(dict.fromkeys(goal_tags)),
        protect=tuple(protect),
        modes=tuple(mode_items),
        exclude=tuple(exclude),
        hold_modes=tuple(hold_modes),
        max_steps=max_steps,
        max_causes=max_causes,
        timeout_s=timeout_s,
        readings=reading_items,
        equipment=state_items,
        auto_goals=auto_goals,
        restrictions=restrictions_of(kb, reading_items, state_items),
        frozen=tuple(dict.fromkeys(frozen)),
        forecast=tuple(ahead.items()),
    )


def _unknown(kb: KnowledgeBase, tag: str) -> str:
    close = [t for t in kb.tags_by_name if t.split(".")[0] == tag.split(".")[0]]
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return f"unknown tag in knowledge base {kb.name!r}{hint}"
