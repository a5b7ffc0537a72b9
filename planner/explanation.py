"""Plan and explanation objects (frozen dataclasses) with their JSON form (``to_dict``).

Every object here is built by folding the atoms the encodings show; nothing is written after
the fact. A ``RuleStep`` is one rule of a chain with its citations; chains run from the root
(a malfunction or a manipulated element) to the quantity being explained.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from opsynth.knowledge.model import Citation, Direction


def citation_dict(c: Citation) -> dict[str, Any]:
    return {
        "document": c.document,
        "section": c.section,
        "section_title": c.section_title,
        "excerpt": c.excerpt,
        "line": c.line,
    }


@dataclass(frozen=True)
class RuleStep:
    """Rule ``rule`` carried ``cause`` (moving ``cause_direction``) to ``effect``.

    ``cause``/``effect`` are tags where the quantity has one, else quantity ids; ``depth`` is
    the position in the chain (1 = the rule next to the root).
    """

    rule: str
    text: str
    cause: str
    cause_direction: Direction
    effect: str
    effect_direction: Direction
    depth: int
    citations: tuple[Citation, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "rule": self.rule,
            "text": self.text,
            "cause": self.cause,
            "cause_direction": self.cause_direction.value,
            "effect": self.effect,
            "effect_direction": self.effect_direction.value,
            "depth": self.depth,
            "citations": [citation_dict(c) for c in self.citations],
        }


@dataclass(frozen=True)
class Explanation:
    """Why ``tag`` moves ``direction``: the rule chain from the root to it."""

    tag: str
    direction: Direction
    chain: tuple[RuleStep, ...]
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "tag": self.tag,
            "direction": self.direction.value,
            "rules": [r.to_dict() for r in self.chain],
        }
        if self.note:
            out["note"] = self.note
        return out


@dataclass(frozen=True)
class Cause:
    """One diagnosed malfunction: what it explains and what it predicts differently."""

    malfunction: str
    title: str
    root: str
    direction: Direction
    prior: int
    explains: tuple[Explanation, ...]
    weakly_explains: tuple[Explanation, ...] = ()
    masked: tuple[Explanation, ...] = ()
    contradictions: tuple[Explanation, ...] = ()
    citations: tuple[Citation, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "malfunction": self.malfunction,
            "title": self.title,
            "root": self.root,
            "direction": self.direction.value,
            "prior": self.prior,
            "explains": [e.to_dict() for e in self.explains],
            "weakly_explains": [e.to_dict() for e in self.weakly_explains],
            "masked": [e.to_dict() for e in self.masked],
            "contradictions": [e.to_dict() for e in self.contradictions],
            "citations": [citation_dict(c) for c in self.citations],
        }


@dataclass(frozen=True)
class Discriminator:
    """A tag (observable on the DCS or by a field check) that tells tied diagnoses apart."""

    tag: str
    observability: str
    predictions: tuple[tuple[int, Direction], ...]  # (diagnosis rank, predicted direction)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tag": self.tag,
            "observability": self.observability,
            "predictions": [{"rank": r, "direction": d.value} for r, d in self.predictions],
        }


@dataclass(frozen=True)
class Diagnosis:
    """One minimal set of causes, with its rank (1 = best) and optimisation cost.

    ``cost`` is (number of causes, contradictions, masked or weakly explained observations);
    diagnoses with equal cost are ordered by the malfunctions' priors.
    """

    rank: int
    causes: tuple[Cause, ...]
    cost: tuple[int, ...]
    predictions: tuple[tuple[str, Direction], ...] = ()

    @property
    def malfunctions(self) -> tuple[str, ...]:
        return tuple(c.malfunction for c in self.causes)

    def to_dict(self) -> dict[str, Any]:
        return {
            "rank": self.rank,
            "malfunctions": list(self.malfunctions),
            "causes": [c.to_dict() for c in self.causes],
            "cost": {
                "causes": self.cost[0] if len(self.cost) > 0 else 0,
                "contradictions": self.cost[1] if len(self.cost) > 1 else 0,
                "masked_or_weak": self.cost[2] if len(self.cost) > 2 else 0,
            },
            "predictions": {tag: d.value for tag, d in self.predictions},
        }


@dataclass(frozen=True)
class GoalChain:
    """How a manipulation reaches one goal."""

    goal: str
    goal_direction: Direction  # the direction the manipulation moves the goal
    chain: tuple[RuleStep, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "goal": self.goal,
            "moves_goal": self.goal_direction.value,
            "rules": [r.to_dict() for r in self.chain],
        }


@dataclass(frozen=True)
class SideEffect:
    """An effect of a manipulation on a protected quantity; ``adverse`` if it disturbs it."""

    tag: str
    direction: Direction
    delay: str
    adverse: bool
    chain: tuple[RuleStep, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "tag": self.tag,
            "direction": self.direction.value,
            "delay": self.delay,
            "adverse": self.adverse,
            "rules": [r.to_dict() for r in self.chain],
        }


@dataclass(frozen=True)
class Manipulation:
    """One step of the procedure.

    ``action`` is "move" (``direction`` up/down within ``range``, at most ``max_step`` per
    step, in ``unit``) or "switch_mode" (to ``mode``). ``because`` is the rule chain that
    justifies it (for a switch: the precondition it establishes, with its citations).
    """

    step: int
    element: str
    action: str
    direction: Direction | None
    mode: str | None
    because: tuple[RuleStep, ...]
    serves: tuple[GoalChain, ...] = ()
    side_effects: tuple[SideEffect, ...] = ()
    range: tuple[float, float] | None = None
    max_step: float | None = None
    unit: str | None = None
    controller: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "element": self.element,
            "action": self.action,
            "direction": self.direction.value if self.direction else None,
            "mode": self.mode,
            "controller": self.controller,
            "range": list(self.range) if self.range else None,
            "max_step": self.max_step,
            "unit": self.unit,
            "because": [r.to_dict() for r in self.because],
            "serves": [g.to_dict() for g in self.serves],
            "side_effects": [s.to_dict() for s in self.side_effects],
        }


@dataclass(frozen=True)
class Reason:
    """One reason a candidate was rejected: a stable ``code``, a sentence, supporting rules."""

    code: str
    text: str
    rules: tuple[RuleStep, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"code": self.code, "text": self.text, "rules": [r.to_dict() for r in self.rules]}


@dataclass(frozen=True)
class Alternative:
    """A manipulable element that is not in the plan, and why (contrastive "why not X")."""

    element: str
    rejected_because: tuple[Reason, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "element": self.element,
            "rejected_because": [r.to_dict() for r in self.rejected_because],
        }


@dataclass(frozen=True)
class GoalState:
    """A goal tag, its deviation now, and where that deviation is known from."""

    tag: str
    current: Direction
    source: str  # "observed", "predicted" (by the top diagnosis) or "assumed normal"

    def to_dict(self) -> dict[str, Any]:
        return {"tag": self.tag, "current": self.current.value, "source": self.source}


@dataclass(frozen=True)
class ReasoningStep:
    """One of the four reasoning steps, summarised (the details are in the plan's fields)."""

    name: str
    summary: str

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.name, "summary": self.summary}


@dataclass(frozen=True)
class Plan:
    """The planner's answer: diagnosis, ordered manipulations, rejected alternatives.

    ``status`` is "planned" (manipulations restore the goals) or "satisfied" (no goal
    deviates: nothing to do). ``timings`` are wall-clock seconds per stage.
    """

    knowledge_base: str
    knowledge_base_version: str
    status: str
    observations: tuple[tuple[str, Direction], ...]
    goals: tuple[GoalState, ...]
    diagnosis: tuple[Diagnosis, ...]
    discriminators: tuple[Discriminator, ...]
    manipulations: tuple[Manipulation, ...]
    alternatives: tuple[Alternative, ...]
    reasoning: tuple[ReasoningStep, ...]
    cost: tuple[int, ...] = ()
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def elements(self) -> tuple[str, ...]:
        """The manipulated elements in step order (mode switches excluded)."""
        return tuple(m.element for m in self.manipulations if m.action == "move")

    def to_dict(self) -> dict[str, Any]:
        return {
            "knowledge_base": self.knowledge_base,
            "knowledge_base_version": self.knowledge_base_version,
            "status": self.status,
            "observations": {tag: d.value for tag, d in self.observations},
            "goals": [g.to_dict() for g in self.goals],
            "diagnosis": [d.to_dict() for d in self.diagnosis],
            "discriminators": [d.to_dict() for d in self.discriminators],
            "manipulations": [m.to_dict() for m in self.manipulations],
            "alternatives": [a.to_dict() for a in self.alternatives],
            "reasoning": [r.to_dict() for r in self.reasoning],
            "cost": {
                "adverse_effects": self.cost[0] if len(self.cost) > 0 else 0,
                "manipulations": self.cost[1] if len(self.cost) > 1 else 0,
                "preference": self.cost[2] if len(self.cost) > 2 else 0,
                "path_length": self.cost[3] if len(self.cost) > 3 else 0,
            },
            "timings_s": dict(self.timings),
        }


@dataclass(frozen=True)
class WhyNot:
    """The contrastive answer for one element: the plan with it forced, compared.

    ``feasible`` False means no plan uses the element; ``reasons`` then say why (from an unsat
    core and the rejection reasons of the original plan).
    """

    element: str
    feasible: bool
    summary: str
    reasons: tuple[str, ...]
    forced_plan: Plan | None = None
    cost_difference: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "element": self.element,
            "feasible": self.feasible,
            "summary": self.summary,
            "reasons": list(self.reasons),
            "cost_difference": dict(self.cost_difference),
            "forced_plan": self.forced_plan.to_dict() if self.forced_plan else None,
        }
