"""Step 1, diagnosis by abduction: the fewest known malfunctions that explain the observations.

All optimal answer sets of ``diagnose.lp`` are enumerated; each is one diagnosis. Diagnoses
of equal cost are ranked by the malfunctions' priors. The rule chains come from the shown
``chain/8`` atoms, folded from each observation back to the malfunction's root.

For a base of at most ``SHARED_UP_TO`` malfunctions the program is ground once per base,
current modes and cause limit (``_DiagnosisPrograms``; larger bases ground it per request):
every observable quantity's observation in each direction, and every held reading's frozen
state, is an assumption, so a request only sets assumptions and solves. Every malfunction is
then a candidate, not only those within the horizon upstream of a deviation; the others cannot
explain anything and would only add a cause, so the optimal diagnoses are the same.
"""

from __future__ import annotations

import logging
import threading
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

from clingo import Symbol

from opsynth.knowledge.model import Direction, KnowledgeBase, Observability
from opsynth.planner.errors import Unsatisfiable
from opsynth.planner.explanation import (
    Cause,
    Diagnosis,
    DiagnosisCost,
    Discriminator,
    Explanation,
    Prediction,
    RuleStep,
)
from opsynth.planner.facts import atom, diagnosis_facts, graph_facts
from opsynth.planner.request import PlanRequest
from opsynth.planner.solving import GroundProgram, Model, value

logger = logging.getLogger(__name__)

DIAGNOSIS_ENCODINGS = ("influence.lp", "diagnose.lp")

ChainMap = dict[tuple[str, int], tuple[str, str, int, int]]  # (Q,P) -> (R, X, PX, depth)


@dataclass(frozen=True)
class DiagnosisResult:
    diagnoses: tuple[Diagnosis, ...]
    discriminators: tuple[Discriminator, ...]
    ground_s: float
    solve_s: float


def rule_step(
    kb: KnowledgeBase, rule_id: str, x: str, px: int, q: str, p: int, depth: int
) -> RuleStep:
    rule = kb.rules_by_id[rule_id]
    return RuleStep(
        rule=rule.id,
        text=rule.text,
        cause=kb.label(x),
        cause_direction=Direction.from_sign(px),
        effect=kb.label(q),
        effect_direction=Direction.from_sign(p),
        depth=depth,
        citations=rule.citations,
    )


def fold_chain(
    kb: KnowledgeBase, links: ChainMap, quantity: str, sign: int
) -> tuple[RuleStep, ...]:
    """Follow the shown links from (quantity, sign) back to the root; root-first order."""
    steps: list[RuleStep] = []
    key = (quantity, sign)
    seen: set[tuple[str, int]] = set()
    while key in links and key not in seen:
        seen.add(key)
        rule_id, x, px, depth = links[key]
        steps.append(rule_step(kb, rule_id, x, px, key[0], key[1], depth))
        key = (x, px)
    return tuple(reversed(steps))


def _cause(
    kb: KnowledgeBase,
    model: Model,
    malfunction: str,
    direction: int,
    observed: dict[str, int],
) -> Cause:
    # diagnose.lp types its shown terms (ids strings, signs and depths numbers): read them
    # directly, and only this cause's
    def mine(name: str, arity: int) -> list[tuple[Symbol, ...]]:
        return [
            a
            for a in model.atoms(name, arity)
            if a[0].string == malfunction and a[1].number == direction
        ]

    links: ChainMap = {
        (q.string, p.number): (r.string, x.string, px.number, n.number)
        for _m, _d, q, p, r, x, px, n in mine("chain", 8)
    }
    absent = {q.string for _m, _d, q in mine("absent", 3)}
    predicted = {q.string: p.number for _m, _d, q, p in mine("predicts", 4)}

    def explanations(name: str, use_observed: bool) -> tuple[Explanation, ...]:
        out = []
        for _m, _d, q in mine(name, 3):
            quantity = q.string
            sign = observed[quantity] if use_observed else predicted.get(quantity, 0)
            note = ""
            if name == "masked":
                note = "held at its set point by its controller; the deviation shows downstream"
            elif name == "contra":
                note = f"predicted {Direction.from_sign(sign).value}, observed " + (
                    Direction.from_sign(observed[quantity]).value
                )
                if quantity in absent:
                    note += (
                        " (a strong effect, close to the root, that did not show; "
                        "no controller output shows it being held)"
                    )
            elif name == "weak":
                note = "both directions reach this tag; the explanation is undetermined"
            chain = fold_chain(kb, links, quantity, sign)
            if not chain and not note:
                note = "the tag reads the malfunction's root quantity itself"
            out.append(Explanation(kb.label(quantity), Direction.from_sign(sign), chain, note))
        return tuple(sorted(out, key=lambda e: e.tag))

    mal = kb.malfunctions_by_id[malfunction]
    frozen = tuple(
        Explanation(
            kb.label(str(value(q))),
            Direction.from_sign(observed.get(str(value(q)), 0)),
            (),
            "the reading is frozen (flat while the plant moves): this malfunction holds it",
        )
        for m, q in model.atoms("held_reading", 2)
        if value(m) == malfunction
    )
    return Cause(
        malfunction=mal.id,
        title=mal.title,
        root=kb.label(mal.root.quantity),
        direction=Direction.from_sign(direction),
        prior=mal.prior,
        explains=tuple(sorted(explanations("explains", True) + frozen, key=lambda e: e.tag)),
        weakly_explains=explanations("weak", True),
        masked=explanations("masked", False),
        contradictions=explanations("contra", False),
        citations=mal.citations,
    )


def _predictions(kb: KnowledgeBase, model: Model) -> tuple[tuple[str, Direction], ...]:
    """The combined prediction of a diagnosis per tag (tags on which its causes disagree are left
    out)."""
    seen: dict[str, set[int]] = {}
    for _m, _d, q, p in model.atoms("predicts", 4):
        seen.setdefault(kb.label(str(value(q))), set()).add(int(value(p)))
    return tuple(
        sorted((tag, Direction.from_sign(next(iter(s)))) for tag, s in seen.items() if len(s) == 1)
    )


def _discriminators(
    kb: KnowledgeBase, diagnoses: Sequence[Diagnosis], observed_tags: set[str]
) -> tuple[Discriminator, ...]:
    if len(diagnoses) < 2:
        return ()
    out = []
    for tag in kb.tags:
        if tag.observability is Observability.HIDDEN or tag.tag in observed_tags:
            continue
        preds = tuple(
            Prediction(d.rank, d.predictions.get(tag.tag, Direction.NORMAL)) for d in diagnoses
        )
        if len({p.direction for p in preds}) > 1:
            out.append(Discriminator(tag.tag, tag.observability.value, preds))
    return tuple(out)


def diagnose(request: PlanRequest) -> DiagnosisResult:
    """All optimal diagnoses of the request's observations, ranked.

    Raises ``Unsatisfiable`` if no combination of at most ``max_causes`` known malfunctions
    explains the deviations, naming the observations that cannot be explained together.
    """
    kb = request.kb
    observed = {kb.tag(tag).quantity: d.sign for tag, d in request.observations}
    frozen = {kb.tag(t).quantity for t in request.frozen}
    program, lock, built, assumptions = _program(request, observed, frozen)
    with lock:
        outcome = program.solve(assumptions, request.timeout)
        if not outcome.satisfiable:
            raise _unexplained(request, program, assumptions)
    optimal = [m for m in outcome.models if m.optimal] or list(outcome.models[-1:])
    unique: dict[frozenset[tuple[str, int]], Model] = {}
    for model in optimal:
        key = frozenset((str(value(m)), int(value(d))) for m, d in model.atoms("cause", 2))
        unique.setdefault(key, model)

    def order(item: tuple[frozenset[tuple[str, int]], Model]) -> tuple[object, ...]:
        causes, model = item
        prior = sum(kb.malfunctions_by_id[m].prior for m, _ in causes)
        return (model.cost, prior, sorted(causes))

    diagnoses = []
    for rank, (causes, model) in enumerate(sorted(unique.items(), key=order), start=1):
        diagnoses.append(
            Diagnosis(
                rank=rank,
                malfunctions=tuple(m for m, _ in sorted(causes)),
                causes=tuple(_cause(kb, model, m, d, observed) for m, d in sorted(causes)),
                cost=DiagnosisCost.of(model.cost),
                predictions=dict(_predictions(kb, model)),
            )
        )
    observed_tags = {tag for tag, _ in request.observations}
    logger.debug(
        "diagnosis of %s: %d optimal diagnoses (ground %.3f s, solve %.3f s)",
        kb.name,
        len(diagnoses),
        program.ground_s,
        outcome.solve_s,
    )
    return DiagnosisResult(
        tuple(diagnoses),
        _discriminators(kb, diagnoses, observed_tags),
        program.ground_s if built else 0.0,
        outcome.solve_s,
    )


SHARED_UP_TO = 64
"""Bases with at most this many malfunctions ground the diagnosis once (every malfunction a
candidate); larger ones ground it per request, with the candidates within the horizon upstream
of a deviation (all 4,000 malfunctions of the generated 10,000-element base would take a
minute and gigabytes to ground)."""


def _program(
    request: PlanRequest, observed: dict[str, int], frozen: set[str]
) -> tuple[GroundProgram, threading.Lock, bool, list[tuple[Symbol, bool]]]:
    """(program, its lock, whether this call ground it, the assumptions of the request)."""
    kb = request.kb
    if len(kb.malfunctions) <= SHARED_UP_TO:
        shared, lock, built = _PROGRAMS.get(kb, request.current_modes(), request.causes_limit)
        assumptions = [
            (atom("obs_on", q, d), observed.get(q) == d)
            for q in shared.observable
            for d in (-1, 0, 1)
        ]
        assumptions += [(atom("frozen_on", q), q in frozen) for q in shared.holdable]
        return shared, lock, built, assumptions
    facts = graph_facts(kb) + diagnosis_facts(
        kb,
        observed,
        request.current_modes(),
        kb.planner.max_path_length,
        request.causes_limit,
        frozen=sorted(frozen),
    )
    program = _diagnosis_program(GroundProgram, facts)
    assumptions = [(atom("obs_on", q, s), True) for q, s in observed.items()]
    assumptions += [(atom("frozen_on", q), True) for q in sorted(frozen)]
    return program, threading.Lock(), True, assumptions


_P = TypeVar("_P", bound=GroundProgram)


def _diagnosis_program(cls: type[_P], facts: list[Symbol]) -> _P:
    """``diagnose.lp`` ground on ``facts`` as ``cls``: all optimal answers, three levels."""
    return cls(
        DIAGNOSIS_ENCODINGS,
        facts,
        options=["--opt-mode=optN", "0"],
        stage="diagnosis",
        levels=(3, 2, 1),
    )


class _DiagnosisProgram(GroundProgram):
    """``diagnose.lp`` ground for one base, mode setting and cause limit, with the observable
    quantities (``obs_on`` in each direction) and the held readings (``frozen_on``) it takes
    as assumptions."""

    observable: tuple[str, ...]
    holdable: tuple[str, ...]


class _DiagnosisPrograms:
    """The ground diagnosis programs of each loaded base (dropped with it; a base is frozen, so
    they cannot go stale), one per mode setting and cause limit, the latest ``per_base`` kept.
    A program is used by one call at a time (its lock)."""

    def __init__(self, per_base: int = 8) -> None:
        self.per_base = per_base
        self._programs: dict[
            int, dict[tuple[object, ...], tuple[_DiagnosisProgram, threading.Lock]]
        ] = {}
        self._lock = threading.Lock()

    def get(
        self, kb: KnowledgeBase, modes: dict[str, str], max_causes: int
    ) -> tuple[_DiagnosisProgram, threading.Lock, bool]:
        """(program, its lock, whether it was ground by this call)."""
        key: tuple[object, ...] = (tuple(sorted(modes.items())), max_causes)
        with self._lock:
            programs = self._programs.get(id(kb))
            if programs is None:
                programs = self._programs[id(kb)] = {}
                weakref.finalize(kb, self._programs.pop, id(kb), None)
            found = programs.get(key)
        if found is not None:
            return found[0], found[1], False
        program = _ground(kb, modes, max_causes)
        entry = (program, threading.Lock())
        with self._lock:
            programs[key] = entry
            while len(programs) > self.per_base:
                programs.pop(next(iter(programs)))
        return program, entry[1], True


def _ground(kb: KnowledgeBase, modes: dict[str, str], max_causes: int) -> _DiagnosisProgram:
    observable = tuple(
        dict.fromkeys(t.quantity for t in kb.tags if t.observability is not Observability.HIDDEN)
    )
    holdable = tuple(dict.fromkeys(kb.tag(t).quantity for m in kb.malfunctions for t in m.holds))
    facts = graph_facts(kb) + diagnosis_facts(
        kb, {}, modes, kb.planner.max_path_length, max_causes, frozen=holdable
    )
    facts += [atom("obs", q, d) for q in observable for d in (-1, 0, 1)]
    program = _diagnosis_program(_DiagnosisProgram, facts)
    program.observable, program.holdable = observable, holdable
    # reused by later calls: each solve draws on the deadline of its own call, never on the
    # one this grounding ran under
    program.deadline = None
    return program


_PROGRAMS = _DiagnosisPrograms()


def _unexplained(
    request: PlanRequest, program: GroundProgram, assumptions: list[tuple[Symbol, bool]]
) -> Unsatisfiable:
    kb = request.kb
    core = program.minimal_core(assumptions, request.timeout)
    parts = []
    for symbol in core:
        quantity = str(value(symbol.arguments[0]))
        if symbol.name == "frozen_on":
            parts.append(f"{kb.label(quantity)} frozen")
            continue
        sign = int(value(symbol.arguments[1]))
        parts.append(f"{kb.label(quantity)} {Direction.from_sign(sign).value}")
    limit = request.causes_limit
    reason = (
        f"no combination of at most {limit} known malfunction(s) of {kb.name} explains "
        f"the observations {', '.join(parts)} together"
    )
    return Unsatisfiable("diagnosis", reason, tuple(f"observed {p}" for p in parts))
