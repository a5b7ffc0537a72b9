"""What cannot act: actuators at a limit and equipment out of service or locked, in plant terms.

A restriction comes from an observation (``PCV101.POS=at-high-limit``, or a numeric reading at
the end of an actuator's travel), from the knowledge base's ``equipment`` states, or from the
request's equipment states (which override the base's). Each one says which quantities cannot
move which way, which manipulables cannot be moved at all, and a sentence in plant terms with
the citations it rests on. ``plan.lp`` sees them as ``restriction(L)``, ``blocks(L,Q,D)``,
``unavailable(L,E)`` and ``state(L)`` facts under the assumption ``limit_on(L)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from opsynth.knowledge.model import (
    Citation,
    Direction,
    EquipmentState,
    KnowledgeBase,
    Reading,
)

LIMIT_NAMES = {Direction.UP: "high", Direction.DOWN: "low"}


@dataclass(frozen=True)
class Restriction:
    """One thing that cannot act, as the plan and its explanation name it.

    ``kind`` is "limit" (an actuator at its high or low limit: ``blocked`` is the one direction
    it cannot move) or "state" (equipment out of service or locked: both directions blocked,
    and ``manipulables`` cannot be moved). ``controller`` is the controller that therefore
    cannot act in ``blocked``; ``source`` says where the fact comes from ("observed",
    "knowledge base", "request").
    """

    id: str
    kind: str
    element: str
    text: str
    source: str
    state: str | None = None
    tag: str | None = None
    controller: str | None = None
    blocked: tuple[Direction, ...] = ()
    quantities: tuple[str, ...] = ()
    manipulables: tuple[str, ...] = ()
    citations: tuple[Citation, ...] = ()

    @property
    def cited_text(self) -> str:
        """``text`` followed by its citations (for an unsat core, which is plain sentences)."""
        if not self.citations:
            return self.text
        cites = "; ".join(f'{c.document} #{c.section}: "{c.excerpt}"' for c in self.citations)
        return f"{self.text} [{cites}]"


def _controller_of(kb: KnowledgeBase, tag: str) -> str | None:
    actuator = kb.actuator_of_tag.get(tag)
    if actuator is not None and actuator.controller is not None:
        return actuator.controller
    return next((c.id for c in kb.controllers if c.mv == tag), None)


def limit_restriction(kb: KnowledgeBase, tag: str, reading: Reading) -> Restriction | None:
    """The restriction an at-limit observation of ``tag`` states (None for other readings)."""
    blocked = reading.limit
    if blocked is None:
        return None
    actuator = kb.actuator_of_tag.get(tag)
    element = actuator.element if actuator is not None else tag.split(".")[0]
    quantity = actuator.quantity if actuator is not None else kb.tag(tag).quantity
    controller = _controller_of(kb, tag)
    limit = LIMIT_NAMES[blocked]
    text = f"{element} is at its {limit} limit ({tag} {reading.value}, observed)"
    if controller is not None:
        text += f", so {controller} cannot act further {blocked.value} through it"
    else:
        text += f", so it cannot move further {blocked.value}"
    return Restriction(
        id=f"limit:{tag}",
        kind="limit",
        element=element,
        text=text,
        source="observed",
        tag=tag,
        controller=controller,
        blocked=(blocked,),
        quantities=(quantity,),
        citations=actuator.citations if actuator is not None else (),
    )


def state_restriction(
    kb: KnowledgeBase,
    element: str,
    state: EquipmentState,
    source: str,
    citations: tuple[Citation, ...] = (),
    note: str = "",
) -> Restriction | None:
    """The restriction of ``element`` being out of service or locked (None when in service)."""
    if state is EquipmentState.IN_SERVICE:
        return None
    quantities = kb.element_quantities(element)
    controllers = sorted(
        {a.controller for a in kb.actuators if a.element == element and a.controller}
    )
    state_text = "out of service" if state is EquipmentState.OUT_OF_SERVICE else "locked"
    text = f"{element} is {state_text} ({source}{': ' + note if note else ''})"
    if controllers:
        text += f", so {', '.join(controllers)} cannot act through it in either direction"
    return Restriction(
        id=f"state:{element}",
        kind="state",
        element=element,
        text=text,
        source=source,
        state=state.value,
        controller=controllers[0] if controllers else None,
        blocked=(Direction.UP, Direction.DOWN),
        quantities=quantities,
        manipulables=kb.element_manipulables(element),
        citations=citations,
    )


def restrictions_of(
    kb: KnowledgeBase,
    readings: tuple[tuple[str, Reading], ...],
    equipment: tuple[tuple[str, EquipmentState], ...],
) -> tuple[Restriction, ...]:
    """Every restriction of a request: observed limits, then equipment states (the request's
    states override the base's)."""
    out: list[Restriction] = []
    for tag, reading in readings:
        found = limit_restriction(kb, tag, reading)
        if found is not None:
            out.append(found)
    requested = dict(equipment)
    for status in kb.equipment:
        if status.element in requested:
            continue
        found = state_restriction(
            kb, status.element, status.state, "knowledge base", status.citations, status.note
        )
        if found is not None:
            out.append(found)
    for element, state in equipment:
        found = state_restriction(kb, element, state, "request")
        if found is not None:
            out.append(found)
    return tuple(out)
