"""Facts for the ASP encodings, built from typed values (never from program text).

Every predicate the encodings read is built here by a small typed function, so the
Python-ASP boundary is one module. Identifiers are passed as clingo strings, directions and
signs as integers (+1 up, -1 down, 0 normal), delay classes as 0/1/2.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from functools import lru_cache

from clingo import Function, Number, String, Symbol

from opsynth.knowledge.model import KnowledgeBase, ManipulableKind
from opsynth.planner.restrictions import Restriction

Term = str | int


@lru_cache(maxsize=1 << 16)
def _term(value: Term) -> Symbol:
    # identifiers recur in many facts; a clingo symbol is immutable, so one per value serves all
    return String(value) if isinstance(value, str) else Number(value)


def atom(name: str, *args: Term) -> Symbol:
    """``name(args...)`` with strings as clingo strings and ints as numbers."""
    return Function(name, [_term(a) for a in args])


class _PerBase:
    """Facts that depend on the knowledge base alone, built once per loaded base object and
    dropped with it (a base is frozen, so its facts cannot go stale)."""

    def __init__(self) -> None:
        self._facts: dict[int, tuple[Symbol, ...]] = {}

    def get(self, kb: KnowledgeBase) -> tuple[Symbol, ...]:
        key = id(kb)
        if key not in self._facts:
            self._facts[key] = tuple(_graph_facts(kb))
            weakref.finalize(kb, self._facts.pop, key, None)
        return self._facts[key]


_GRAPH = _PerBase()


def graph_facts(kb: KnowledgeBase) -> list[Symbol]:
    """The causal graph: arc/4, delay/2, cond/3 and the controllers (built once per base)."""
    return list(_GRAPH.get(kb))


def _graph_facts(kb: KnowledgeBase) -> list[Symbol]:
    out: list[Symbol] = []
    for q in kb.quantities:
        out.append(atom("quantity", q.id))
    for t in kb.tags:
        out.append(atom("tagged", t.quantity))
    for r in kb.rules:
        out.append(atom("arc", r.id, r.cause.quantity, r.effect.quantity, r.sign))
        out.append(atom("delay", r.id, r.delay.rank))
        for cond in r.conditions:
            out.append(atom("cond", r.id, cond.controller, cond.mode))
    for c in kb.controllers:
        out.append(atom("controller", c.id))
        out.append(atom("pv", c.id, kb.tag(c.pv).quantity))
        out.append(atom("mv", c.id, kb.tag(c.mv).quantity))
        out.append(atom("control_mode", c.id, c.normal_mode))
        for mode in c.modes:
            out.append(atom("mode_opt", c.id, mode))
    return out


def diagnosis_facts(
    kb: KnowledgeBase,
    observations: Mapping[str, int],
    modes: Mapping[str, str],
    horizon: int,
    max_causes: int,
    evident_depth: int = 3,
    frozen: Iterable[str] = (),
) -> list[Symbol]:
    """Candidate malfunctions, observations (by quantity) and current modes.

    ``frozen``: quantities whose reading is observed frozen (``holds/2`` says which malfunctions
    hold which readings).

    ``evident_depth``: an immediate or fast effect within this many rules of a cause's root is
    expected to show; if it reads normal (and no controller's output shows it being held), it
    counts against the cause."""
    out = [
        atom("horizon", horizon),
        atom("max_causes", max_causes),
        atom("evident_depth", evident_depth),
    ]
    for m in kb.malfunctions:
        for direction in m.directions():
            out.append(atom("malfunction", m.id, m.root.quantity, direction.sign))
        for rule in m.disables:
            out.append(atom("disables", m.id, rule))
        for tag in m.holds:
            out.append(atom("holds", m.id, kb.tag(tag).quantity))
    for quantity, sign in observations.items():
        out.append(atom("obs", quantity, sign))
    out.extend(atom("frozen", q) for q in frozen)
    for controller, mode in modes.items():
        out.append(atom("mode", controller, mode))
    return out


def plan_facts(
    kb: KnowledgeBase,
    *,
    goals: Iterable[str],
    protect: Iterable[str],
    current: Mapping[str, int],
    modes: Mapping[str, str],
    disabled: Iterable[str],
    excluded: Iterable[str],
    held: Iterable[str],
    forced: Iterable[str],
    horizon: int,
    max_steps: int,
    restrictions: Iterable[Restriction] = (),
    one_sided: Mapping[str, int] | None = None,
    moved: Mapping[str, int] | None = None,
    modes_given: bool = False,
) -> list[Symbol]:
    """Manipulables, goals and protected quantities (by quantity), restrictions, bounds.

    ``restrictions``: actuator limits and equipment states (``planner.restrictions``);
    ``one_sided``: quantity -> the direction (+1/-1) it must not move; ``moved``: set-point
    manipulable -> the direction (+1/-1) its own tag reads off normal; ``modes_given``: the
    current modes are facts, not assumptions (cheaper; an unsat core cannot name them then).
    """
    out = [atom("horizon", horizon), atom("max_steps", max_steps)]
    for m in kb.manipulables:
        if m.kind is ManipulableKind.MODE:
            if m.controller is not None:
                out.append(atom("switch_cost", m.controller, m.cost))
            continue
        if m.quantity is None:
            continue
        out.append(atom("manip", m.id, m.quantity))
        out.append(atom("cost", m.id, m.cost))
        if m.controller is not None and m.requires_mode is not None:
            out.append(atom("requires", m.id, m.controller, m.requires_mode))
    for controller, mode in modes.items():
        out.append(atom("mode_init", controller, mode))
    out.extend(atom("goal", q) for q in goals)
    out.extend(atom("protect", q) for q in protect)
    out.extend(atom("cur", q, sign) for q, sign in current.items())
    out.extend(atom("disabled", r) for r in disabled)
    out.extend(atom("excluded", e) for e in excluded)
    out.extend(atom("hold", c) for c in held)
    out.extend(atom("forced", e) for e in forced)
    for r in restrictions:
        out.append(atom("restriction", r.id))
        if r.kind == "state":
            out.append(atom("state", r.id))
        for q in r.quantities:
            out.extend(atom("blocks", r.id, q, d.sign) for d in r.blocked)
        out.extend(atom("unavailable", r.id, e) for e in r.manipulables)
    out.extend(atom("one_sided", q, d) for q, d in (one_sided or {}).items())
    out.extend(atom("moved", e, d) for e, d in (moved or {}).items())
    if modes_given:
        out.append(atom("modes_given"))
    return out
