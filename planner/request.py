"""What the planner is asked: observations, goals, restrictions; validated against the base."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from opsynth.knowledge.model import Direction, KnowledgeBase, ManipulableKind, Observability
from opsynth.planner.errors import InvalidRequestError


@dataclass(frozen=True)
class PlanRequest:
    """A planning request.

    ``observations``: tag -> direction (up/down/normal); tags not listed are unobserved.
    ``goals``: tags that must end normal. ``protect``: tags to leave undisturbed beside the
    base's protected tags. ``modes``: current controller modes (default: each controller's
    normal mode). ``exclude``: manipulables the operator will not use; ``hold_modes``:
    controllers whose mode must not change. ``max_steps``/``timeout_s``/``max_causes`` default
    to the base's planner settings.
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


def _direction(value: Direction | str, field_name: str, tag: str) -> Direction:
    if isinstance(value, Direction):
        return value
    try:
        return Direction(str(value).strip().lower())
    except ValueError:
        raise InvalidRequestError(
            field_name, f"{tag}={value}", "direction must be up, down or normal"
        ) from None


def make_request(
    kb: KnowledgeBase,
    observations: Mapping[str, Direction | str],
    goals: Iterable[str] | Mapping[str, Direction | str],
    *,
    protect: Iterable[str] = (),
    modes: Mapping[str, str] | None = None,
    exclude: Iterable[str] = (),
    hold_modes: Iterable[str] = (),
    max_steps: int | None = None,
    max_causes: int | None = None,
    timeout_s: float | None = None,
) -> PlanRequest:
    """Validate and build a request; bad input raises ``InvalidRequestError`` naming the field.

    ``goals`` may be a list of tags or a mapping tag -> "normal" (the only goal direction).
    """
    obs: list[tuple[str, Direction]] = []
    for tag, raw in observations.items():
        if tag not in kb.tags_by_name:
            raise InvalidRequestError("observations", tag, _unknown(kb, tag))
        if kb.tags_by_name[tag].observability is Observability.HIDDEN:
            raise InvalidRequestError(
                "observations", tag, "this tag is not measured (hidden); it cannot be observed"
            )
        obs.append((tag, _direction(raw, "observations", tag)))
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
    )


def _unknown(kb: KnowledgeBase, tag: str) -> str:
    close = [t for t in kb.tags_by_name if t.split(".")[0] == tag.split(".")[0]]
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return f"unknown tag in knowledge base {kb.name!r}{hint}"
