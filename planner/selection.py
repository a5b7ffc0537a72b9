"""Steps 2-4: select and order manipulations, explain them, and answer "why not X".

``plan`` diagnoses (``planner.diagnosis``), then solves ``plan.lp`` for the top-ranked
diagnosis: its malfunctions' broken rules and its predictions of unobserved goals are inputs.
The answer set's shown atoms are folded into the Plan; no explanation text is invented here
beyond rendering the shown reasons as sentences.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace

from clingo import Symbol

from opsynth.knowledge.model import Direction, KnowledgeBase, ManipulableKind
from opsynth.planner.diagnosis import ChainMap, DiagnosisResult, diagnose, fold_chain
from opsynth.planner.errors import InvalidRequestError, PlanningError, Unsatisfiable
from opsynth.planner.explanation import (
    Alternative,
    Diagnosis,
    GoalChain,
    GoalState,
    Manipulation,
    Plan,
    PlanCost,
    Reason,
    ReasoningStep,
    RoutedAround,
    RuleStep,
    SideEffect,
    WhyNot,
)
from opsynth.planner.facts import atom, graph_facts, plan_facts
from opsynth.planner.reasons import (
    ASSUMPTIONS_BY_CODE,
    BLOCKED_BY_CODE,
    BLOCKED_CONTEXT,
    REJECTION_REASONS,
    REJECTIONS_BY_CODE,
    Arg,
    Evidence,
    ReasonTemplate,
)
from opsynth.planner.request import PlanRequest
from opsynth.planner.restrictions import Restriction
from opsynth.planner.solving import GroundProgram, Model, value

logger = logging.getLogger(__name__)

PLAN_ENCODINGS = ("influence.lp", "plan.lp")
DELAY_NAMES = {0: "immediate", 1: "fast", 2: "slow"}
REASON_ORDER = tuple(r.code for r in REJECTION_REASONS)
COST_NAMES = ("adverse_effects", "manipulations", "preference", "path_length")


@dataclass(frozen=True)
class _Context:
    """What the selection step knows from the diagnosis."""

    request: PlanRequest
    diagnosis: DiagnosisResult
    goals: tuple[GoalState, ...]
    current: dict[str, int]  # quantity -> sign, for goals and protected quantities
    goal_quantities: tuple[str, ...]
    protected: tuple[str, ...]
    disabled: dict[str, str]  # rule id -> malfunction that breaks it
    restrictions: dict[str, Restriction]  # restriction id -> what cannot act
    one_sided: dict[str, int]  # quantity -> the direction it must not move
    forecast: tuple[str, ...] = ()  # goal quantities whose deviation is a forecast's, not read


def plan(request: PlanRequest) -> Plan:
    """Diagnose, select, order and explain; raises ``Unsatisfiable`` if no plan exists."""
    start = time.perf_counter()
    result = diagnose(request)
    context = _context(request, result)
    return _select(context, start)


def why_not(request: PlanRequest, element: str, baseline: Plan | None = None) -> WhyNot:
    """Re-solve with ``element`` forced into the plan and compare with the optimal plan.

    ``baseline`` is the optimal plan for ``request`` if already computed. Infeasibility is
    explained from an unsat core over the assumptions, in plant terms.
    """
    kb = request.kb
    manipulables = {m.id for m in kb.manipulables if m.kind is not ManipulableKind.MODE}
    if element not in manipulables:
        raise InvalidRequestError(
            "element",
            element,
            f"not a manipulable element (known: {', '.join(sorted(manipulables))})",
        )
    if baseline is None:
        try:
            baseline = plan(request)
        except Unsatisfiable:
            baseline = None
    if baseline is not None and element in baseline.elements:
        return WhyNot(element, True, f"{element} is already part of the plan", (), baseline)
    original: tuple[Reason, ...] = ()
    if baseline is not None:
        original = next(
            (a.rejected_because for a in baseline.alternatives if a.element == element), ()
        )
    forced = replace(request, forced=(element,))
    try:
        forced_plan = plan(forced)
    except Unsatisfiable as exc:
        reasons = tuple(r.text for r in original) + exc.core
        return WhyNot(
            element,
            False,
            f"no plan can use {element}: {exc.reason}",
            tuple(dict.fromkeys(reasons)),
        )
    difference: dict[str, int] = {}
    if baseline is not None:
        for name, new, old in zip(
            COST_NAMES, forced_plan.cost.levels(), baseline.cost.levels(), strict=True
        ):
            if new != old:
                difference[name] = new - old
    worse = ", ".join(f"{k.replace('_', ' ')} {v:+d}" for k, v in difference.items())
    steps = "; ".join(_step_text(m) for m in forced_plan.manipulations)
    summary = f"a plan with {element} exists ({steps})"
    summary += f" but it is worse: {worse}" if worse else " and it is as good as the chosen plan"
    return WhyNot(
        element,
        True,
        summary,
        tuple(r.text for r in original),
        forced_plan,
        difference,
    )


# --- context --------------------------------------------------------------------------------


def _context(request: PlanRequest, result: DiagnosisResult) -> _Context:
    kb = request.kb
    observed = request.observed()
    top: Diagnosis | None = result.diagnoses[0] if result.diagnoses else None
    predicted = dict(top.predictions) if top is not None else {}
    goal_quantities = tuple(kb.tag(t).quantity for t in request.goals)
    protected_tags = [t.tag for t in kb.tags if t.protected] + list(request.protect)
    protected = tuple(dict.fromkeys(kb.tag(t).quantity for t in protected_tags))
    current: dict[str, int] = {}
    forecast: list[str] = []
    states: dict[str, GoalState] = {}
    ahead = request.forecast_of()
    for tag in list(request.goals) + protected_tags:
        quantity = kb.tag(tag).quantity
        if observed.get(tag, Direction.NORMAL) is not Direction.NORMAL:
            direction, source = observed[tag], "observed"
        elif tag in ahead:  # reads normal (or is not read): the forecast's deviation to correct
            direction, source = ahead[tag], "forecast"
        elif tag in observed:
            direction, source = observed[tag], "observed"
        elif tag in predicted:
            direction, source = predicted[tag], "predicted"
        else:
            direction, source = Direction.NORMAL, "assumed normal"
        current[quantity] = direction.sign
        if source == "forecast":
            forecast.append(quantity)
        if tag in request.goals:
            states[tag] = GoalState(tag, direction, source)
    disabled: dict[str, str] = {}
    if top is not None:
        for cause in top.causes:
            for rule in kb.malfunctions_by_id[cause.malfunction].disables:
                disabled.setdefault(rule, cause.malfunction)
    return _Context(
        request=request,
        diagnosis=result,
        goals=tuple(states[t] for t in request.goals),
        current=current,
        goal_quantities=goal_quantities,
        protected=protected,
        disabled=disabled,
        restrictions={r.id: r for r in request.restrictions},
        one_sided={kb.tag(c.tag).quantity: c.must_not.sign for c in kb.constraints},
        forecast=tuple(forecast),
    )


def _assumptions(context: _Context) -> list[tuple[Symbol, bool]]:
    request = context.request
    out = [
        (atom("goal_on", q), True)
        for q in context.goal_quantities
        if context.current.get(q, 0) != 0
    ]
    out += [(atom("broken", r), True) for r in context.disabled]
    out += [(atom("excluded_on", e), True) for e in request.exclude]
    out += [(atom("hold_on", c), True) for c in request.hold_modes]
    out += [(atom("forced_on", e), True) for e in request.forced]
    out += [(atom("limit_on", r), True) for r in context.restrictions]
    out += [(atom("mode_at", c, m), True) for c, m in request.current_modes().items()]
    return out


def _program(context: _Context, modes_given: bool = False) -> GroundProgram:
    """The selection program; ``modes_given``: the current modes as facts (looking for a plan),
    else as assumptions (explaining why there is none)."""
    request = context.request
    kb = request.kb
    facts = graph_facts(kb) + plan_facts(
        kb,
        goals=context.goal_quantities,
        protect=context.protected,
        current=context.current,
        modes=request.current_modes(),
        disabled=context.disabled,
        excluded=request.exclude,
        held=request.hold_modes,
        forced=request.forced,
        horizon=kb.planner.max_path_length,
        max_steps=request.steps,
        restrictions=context.restrictions.values(),
        one_sided=context.one_sided,
        moved=_moved_setpoints(request),
        modes_given=modes_given,
    )
    return GroundProgram(
        PLAN_ENCODINGS, facts, options=["--opt-mode=opt"], stage="selection", levels=(5, 4, 3, 2)
    )


def _moved_setpoints(request: PlanRequest) -> dict[str, int]:
    """Set-point manipulables whose own tag is observed off normal (someone or something moved
    them: putting one back undoes the move), with the direction it reads."""
    observed = request.observed()
    return {
        m.id: observed[m.tag].sign
        for m in request.kb.manipulables
        if m.kind is ManipulableKind.SETPOINT
        and m.tag is not None
        and observed.get(m.tag, Direction.NORMAL).sign != 0
    }


# --- selection -----------------------------------------------------------------------------


def _select(context: _Context, start: float) -> Plan:
    request = context.request
    # the current modes as facts first: the grounder then fixes every controller's mode that
    # no plan can switch (a third less selection time on the whole plant); only a "no plan"
    # answer needs them as assumptions, to name a mode in the unsat core
    program = _program(context, modes_given=True)
    assumptions = _assumptions(context)
    outcome = program.solve(assumptions, request.timeout)
    if not outcome.satisfiable:
        raise _no_plan(context, _program(context), assumptions)
    model = outcome.models[-1]
    timings = {
        "diagnosis_ground": context.diagnosis.ground_s,
        "diagnosis_solve": context.diagnosis.solve_s,
        "selection_ground": program.ground_s,
        "selection_solve": outcome.solve_s,
        "total": time.perf_counter() - start,
    }
    return _fold_plan(context, model, timings)


Links = dict[tuple[str, int], ChainMap]  # (element, direction moved) -> its chain links


def _chains(model: Model) -> Links:
    links: Links = {}
    # chain/8's terms are typed by plan.lp (ids strings, signs and depths numbers): read them
    # directly, the most numerous shown atom (about a thousand on the whole plant)
    for e, dr, q, sg, r, x, sgx, n in model.atoms("chain", 8):
        links.setdefault((e.string, dr.number), {})[(q.string, sg.number)] = (
            r.string,
            x.string,
            sgx.number,
            n.number,
        )
    return links


def _oriented(chain: tuple[RuleStep, ...], direction: int) -> tuple[RuleStep, ...]:
    """A chain computed for "element up" turned into the chain for ``direction``."""
    if direction == 1:
        return chain
    return tuple(
        replace(
            s,
            cause_direction=s.cause_direction.opposite(),
            effect_direction=s.effect_direction.opposite(),
        )
        for s in chain
    )


def _fold_plan(context: _Context, model: Model, timings: dict[str, float]) -> Plan:
    kb = context.request.kb
    links = _chains(model)
    steps: list[tuple[int, Manipulation]] = []
    side: dict[str, list[tuple[str, int, int]]] = {}
    for e, q, p, k in model.atoms("side", 4):
        side.setdefault(str(value(e)), []).append((str(value(q)), int(value(p)), int(value(k))))
    adverse = {(str(value(e)), str(value(q))) for e, q in model.atoms("adverse", 2)}
    serves: dict[str, list[tuple[str, int]]] = {}
    for e, g, n in model.atoms("serves", 3):
        serves.setdefault(str(value(e)), []).append((str(value(g)), int(value(n))))
    for e, dr, t in model.atoms("act", 3):
        element, direction, step = str(value(e)), int(value(dr)), int(value(t))
        manip = kb.manipulables_by_id[element]
        chains = []
        for goal, _n in sorted(serves.get(element, [])):
            goal_sign = -context.current[goal]  # the manipulation moves the goal back
            relative = goal_sign * direction
            chain = _oriented(
                fold_chain(kb, links.get((element, direction), {}), goal, relative), direction
            )
            chains.append(GoalChain(kb.label(goal), Direction.from_sign(goal_sign), chain))
        because: list[RuleStep] = []
        for goal_chain in chains:
            because.extend(s for s in goal_chain.rules if s.rule not in {b.rule for b in because})
        effects = []
        for quantity, sign, delay in sorted(side.get(element, [])):
            chain = _oriented(
                fold_chain(kb, links.get((element, direction), {}), quantity, sign * direction),
                direction,
            )
            effects.append(
                SideEffect(
                    kb.label(quantity),
                    Direction.from_sign(sign),
                    DELAY_NAMES[delay],
                    (element, quantity) in adverse,
                    chain,
                )
            )
        steps.append(
            (
                step,
                Manipulation(
                    step=step,
                    element=element,
                    action="move",
                    direction=Direction.from_sign(direction),
                    mode=None,
                    because=tuple(because),
                    serves=tuple(chains),
                    side_effects=tuple(effects),
                    range=manip.range,
                    max_step=manip.max_step,
                    unit=manip.unit,
                    controller=manip.controller,
                ),
            )
        )
    enables = {
        (str(value(c)), str(value(mo)), int(value(t))): str(value(e))
        for c, mo, t, e in model.atoms("enables", 4)
    }
    for c, mo, t in model.atoms("switch", 3):
        controller, mode, step = str(value(c)), str(value(mo)), int(value(t))
        enabled = enables.get((controller, mode, step), "")
        target = kb.manipulables_by_id.get(enabled)
        switch = next(
            (
                m
                for m in kb.manipulables
                if m.kind is ManipulableKind.MODE and m.controller == controller
            ),
            None,
        )
        citations = (target.citations if target else ()) + (switch.citations if switch else ())
        precondition = RuleStep(
            rule=f"precondition:{enabled}",
            text=f"{enabled} can be moved only while {controller} is in {mode}",
            cause=switch.id if switch else controller,
            cause_direction=Direction.NORMAL,
            effect=enabled,
            effect_direction=Direction.NORMAL,
            depth=1,
            citations=citations,
        )
        steps.append(
            (
                step,
                Manipulation(
                    step=step,
                    element=switch.id if switch else controller,
                    action="switch_mode",
                    direction=None,
                    mode=mode,
                    because=(precondition,),
                    controller=controller,
                ),
            )
        )
    manipulations = tuple(m for _, m in sorted(steps, key=lambda s: s[0]))
    alternatives = _alternatives(context, model, links)
    routed = _routed(context, model, manipulations)
    status = "planned" if manipulations else "satisfied"
    return Plan(
        knowledge_base=kb.name,
        knowledge_base_version=kb.version,
        status=status,
        observations=dict(context.request.observations),
        goals=context.goals,
        diagnosis=context.diagnosis.diagnoses,
        discriminators=context.diagnosis.discriminators,
        manipulations=manipulations,
        alternatives=alternatives,
        reasoning=_reasoning(
            context,
            manipulations,
            alternatives,
            routed,
            tuple(sorted(str(value(e)) for (e,) in model.atoms("reverting", 1))),
        ),
        cost=PlanCost.of(model.cost),
        timings_s=timings,
        restrictions=routed,
    )


def _routed(
    context: _Context, model: Model, manipulations: tuple[Manipulation, ...]
) -> tuple[RoutedAround, ...]:
    """Every restriction of the request, with the elements it rules out (``routed/2``) and
    what the plan moves instead."""
    left_out: dict[str, list[str]] = {}
    for r, e in model.atoms("routed", 2):
        left_out.setdefault(str(value(r)), []).append(str(value(e)))
    moved = tuple(m.element for m in manipulations if m.action == "move")
    out = []
    for rid, restriction in context.restrictions.items():
        elements = tuple(sorted(left_out.get(rid, [])))
        text = restriction.text
        if elements:
            text += f"; therefore {', '.join(elements)} cannot serve"
            text += f", and {', '.join(moved)} is moved instead" if moved else ""
        out.append(RoutedAround(restriction, elements, moved if elements else (), text))
    return tuple(out)


# --- rejected alternatives ---------------------------------------------------------------------


def _rule_ref(kb: KnowledgeBase, rule_id: str) -> RuleStep:
    rule = kb.rules_by_id[rule_id]
    return RuleStep(
        rule=rule.id,
        text=rule.text,
        cause=kb.label(rule.cause.quantity),
        cause_direction=rule.cause.direction,
        effect=kb.label(rule.effect.quantity),
        effect_direction=rule.effect.direction,
        depth=0,
        citations=rule.citations,
    )


def _alternatives(context: _Context, model: Model, links: Links) -> tuple[Alternative, ...]:
    kb = context.request.kb
    blocked_by = _blocked_texts(context, model)
    options: dict[str, list[tuple[int, str, int]]] = {}
    for e, dr, g, n in model.atoms("option_shown", 4):
        options.setdefault(str(value(e)), []).append((int(value(dr)), str(value(g)), int(value(n))))
    reasons: dict[str, list[tuple[int, Reason]]] = {}
    for e, why in model.atoms("rejected", 2):
        element = str(value(e))
        reason = _reason(context, element, why, blocked_by, options, links)
        reasons.setdefault(element, []).append((REASON_ORDER.index(reason.code), reason))
    out = []
    for m in kb.manipulables:
        if m.kind is ManipulableKind.MODE or m.id not in reasons:
            continue
        ordered = tuple(
            dict.fromkeys(r for _, r in sorted(reasons[m.id], key=lambda x: (x[0], x[1].text)))
        )
        out.append(Alternative(m.id, ordered))
    return tuple(out)


def _fields(
    context: _Context,
    args: Iterable[tuple[tuple[str, Arg], str | int]],
    blocked_by: dict[str, list[str]] | None = None,
) -> dict[str, object]:
    """The template fields of reason arguments (see ``planner.reasons``)."""
    kb = context.request.kb
    out: dict[str, object] = {"horizon": kb.planner.max_path_length}
    for (name, kind), v in args:
        out[name] = v
        if kind is Arg.GOAL or kind is Arg.QUANTITY:
            out[name] = kb.label(str(v))
            d = Direction.from_sign(context.current.get(str(v), 0)).value
            if str(v) in context.forecast:
                d += ", forecast"
            out[f"{name}_now"] = f"{out[name]} ({d})"
        elif kind is Arg.SIGN:
            out[name] = Direction.from_sign(int(str(v))).value
        elif kind is Arg.RULE:
            rule = kb.rules_by_id[str(v)]
            out[name], out[f"{name}_text"] = rule.id, rule.text
            mal_id = context.disabled.get(rule.id)
            mal = kb.malfunctions_by_id[mal_id] if mal_id is not None else None
            out[f"{name}_malfunction"] = mal.id if mal else ""
            out[f"{name}_malfunction_title"] = mal.title if mal else ""
            if blocked_by is not None:
                out[f"{name}_blocked_by"] = "; ".join(blocked_by.get(rule.id, [])) or "inactive"
        elif kind is Arg.CONTROLLER:
            out[f"{name}_mode"] = context.request.current_modes().get(str(v), "?")
        elif kind is Arg.LIMIT:
            restriction = context.restrictions[str(v)]
            out[name], out[f"{name}_element"] = restriction.text, restriction.element
    return out


def _render(
    context: _Context,
    entry: ReasonTemplate | None,
    term: Symbol,
    extra: dict[str, object],
    blocked_by: dict[str, list[str]] | None = None,
) -> tuple[ReasonTemplate, dict[str, str | int], str]:
    """A shown reason term through its table entry: (entry, raw arguments, sentence)."""
    if entry is None or entry.arity != len(term.arguments):
        raise PlanningError(  # pragma: no cover - tests/planner/test_reasons.py keeps them paired
            f"no reason template for {term} (planner/reasons.py)"
        )
    raw = {name: value(a) for (name, _), a in zip(entry.args, term.arguments, strict=True)}
    fields = {**_fields(context, zip(entry.args, raw.values(), strict=True), blocked_by), **extra}
    return entry, raw, entry.template.format(**fields)


def _blocked_texts(context: _Context, model: Model) -> dict[str, list[str]]:
    """Rule id -> why it does not hold, from the shown ``why_blocked/2`` atoms."""
    out: dict[str, list[str]] = {}
    for r, why in model.atoms("why_blocked", 2):
        rule_id = str(value(r))
        rule_fields = _fields(context, [(BLOCKED_CONTEXT[0], rule_id)])
        out.setdefault(rule_id, []).append(
            _render(context, BLOCKED_BY_CODE.get(why.name), why, rule_fields)[2]
        )
    return out


def _reason(
    context: _Context,
    element: str,
    why: Symbol,
    blocked_by: dict[str, list[str]],
    options: dict[str, list[tuple[int, str, int]]],
    links: Links,
) -> Reason:
    kb = context.request.kb
    entry, raw, text = _render(
        context, REJECTIONS_BY_CODE.get(why.name), why, {"element": element}, blocked_by
    )
    chain: tuple[RuleStep, ...] = ()
    if entry.evidence is Evidence.RULE:
        chain = (_rule_ref(kb, str(raw["rule"])),)
    elif entry.evidence is Evidence.CHAIN_TO_GOAL:
        goal = str(raw["goal"])
        for dr, g, _n in options.get(element, []):
            if g == goal:
                relative = -context.current[goal] * dr
                chain = _oriented(fold_chain(kb, links.get((element, dr), {}), goal, relative), dr)
                break
    elif entry.evidence is Evidence.CHAIN_TO_QUANTITY:
        # the side effect belongs to the option direction whose chain reaches the quantity
        # moving that way (an element may serve one goal up and another down)
        quantity, p = str(raw["quantity"]), int(str(raw["direction"]))
        for dr in dict.fromkeys(dr for dr, _g, _n in options.get(element, [])):
            chain = _oriented(fold_chain(kb, links.get((element, dr), {}), quantity, p * dr), dr)
            if chain:
                break
    return Reason(entry.code, text, chain)


# --- no plan -----------------------------------------------------------------------------------


def _core_text(context: _Context, symbol: Symbol) -> str:
    """An assumption of an unsat core as a sentence (``planner.reasons.ASSUMPTIONS``); a
    restriction is named with the citations it rests on."""
    extra: dict[str, object] = {"element": ""}
    if symbol.name == "limit_on":
        extra["limit"] = context.restrictions[str(value(symbol.arguments[0]))].cited_text
    return _render(context, ASSUMPTIONS_BY_CODE.get(symbol.name), symbol, extra)[2]


def _no_plan(
    context: _Context, program: GroundProgram, assumptions: list[tuple[Symbol, bool]]
) -> Unsatisfiable:
    request = context.request
    core = program.minimal_core(assumptions, request.timeout)
    goals = [s for s in core if s.name == "goal_on"]
    others = [s for s in core if s.name != "goal_on"]
    goal_text = " and ".join(_core_text(context, s) for s in goals)
    other_text = "; ".join(_core_text(context, s) for s in others)
    if goals:
        reason = f"no manipulable element can {goal_text}"
        if other_text:
            reason += f" while {other_text}"
    else:
        reason = f"no plan satisfies: {other_text}"
    if request.steps and not others and goals:
        reason += (
            f" (within {request.steps} steps and {request.kb.planner.max_path_length}-rule chains)"
        )
    reason += _diagnosed(context)
    relaxed = [(s, v) for s, v in assumptions if s not in set(goals) and s.name != "forced_on"]
    alternatives: tuple[Alternative, ...] = ()
    relaxed_outcome = program.solve(relaxed, request.timeout)
    if relaxed_outcome.satisfiable:
        model = relaxed_outcome.models[-1]
        alternatives = _alternatives(context, model, _chains(model))
    return Unsatisfiable(
        "selection",
        reason,
        tuple(_core_text(context, s) for s in core),
        diagnosis=context.diagnosis.diagnoses,
        goals=context.goals,
        alternatives=alternatives,
    )


def _diagnosed(context: _Context) -> str:
    """The top diagnosis behind a "no plan" answer, with what the base cites for it (the
    deviations the goals show come from it; a base may say how the plant rides it out)."""
    diagnoses = context.diagnosis.diagnoses
    if not diagnoses or not diagnoses[0].causes:
        return ""
    parts = []
    for cause in diagnoses[0].causes:
        cites = "; ".join(f'{c.document} #{c.section}: "{c.excerpt}"' for c in cause.citations[:1])
        parts.append(f"{cause.malfunction} ({cause.title})" + (f" [{cites}]" if cites else ""))
    return "; diagnosed: " + " + ".join(parts)


# --- reasoning summary ---------------------------------------------------------------------------


def _step_text(m: Manipulation) -> str:
    if m.action == "switch_mode":
        return f"step {m.step}: switch {m.controller} to {m.mode}"
    direction = m.direction.value if m.direction else "?"
    return f"step {m.step}: move {m.element} {direction}"


def _reading_now(request: PlanRequest, tag: str) -> str:
    """How the diagnosis sees a forecast goal's tag: its reading, or that it is not read."""
    now = request.observed().get(tag)
    return f"{tag} as it reads ({now.value})" if now is not None else f"{tag} unobserved"


def _rules(chains: Iterable[RuleStep]) -> str:
    return ", ".join(dict.fromkeys(s.rule for s in chains))


def _reasoning(
    context: _Context,
    manipulations: tuple[Manipulation, ...],
    alternatives: tuple[Alternative, ...],
    routed: tuple[RoutedAround, ...] = (),
    reverting: tuple[str, ...] = (),
) -> tuple[ReasoningStep, ...]:
    diagnoses = context.diagnosis.diagnoses
    if diagnoses:
        best = diagnoses[0]
        names = " + ".join(f"{c.malfunction} ({c.direction.value})" for c in best.causes) or "none"
        used = _rules(s for c in best.causes for e in c.explains for s in e.rules)
        diag = f"{len(diagnoses)} optimal diagnosis(es); best: {names}"
        if used:
            diag += f", explaining the deviations through rules {used}"
    else:
        diag = "no deviation observed; no malfunction assumed"
    ahead = [g for g in context.goals if g.source == "forecast"]
    forecast = ", ".join(f"{g.tag} {g.current.value}" for g in ahead)
    if ahead:
        diag += (
            f"; the forecast ({forecast}) is a goal, not evidence: the diagnosis reads "
            + ", ".join(_reading_now(context.request, g.tag) for g in ahead)
        )
    moves = [m for m in manipulations if m.action == "move"]
    if moves:
        selected = "; ".join(
            f"{m.element} {m.direction.value if m.direction else ''} counteracts "
            + ", ".join(f"{g.goal}" for g in m.serves)
            for m in moves
        )
    else:
        selected = "every goal is already normal; no manipulation is needed"
    if ahead:
        selected = (
            f"acting on a forecast: PID alone is forecast to take {forecast} while the reading "
            f"is still normal; {selected}"
        )
    observed = context.request.observed()
    for element in reverting:
        tag = context.request.kb.manipulables_by_id[element].tag or element
        selected += (
            f"; {element} reads {observed[tag].value}: it was moved, and putting it back "
            "undoes the move (its side effects are not adverse, its cost is not counted)"
        )
    selected += f" ({len(alternatives)} alternatives rejected)"
    for r in routed:
        selected += f"; {r.text}"
    order = "; ".join(_step_text(m) for m in manipulations) or "no steps"
    cited = {(c.document, c.section) for m in manipulations for s in m.because for c in s.citations}
    explanation = (
        f"{sum(len(m.because) for m in manipulations)} rule(s) justify the steps, citing "
        f"{len(cited)} document section(s); every rejected element carries its reason"
    )
    return (
        ReasoningStep("diagnosis", diag),
        ReasoningStep("selection", selected),
        ReasoningStep("ordering", order),
        ReasoningStep("explanation", explanation),
    )
