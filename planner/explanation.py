"""Plan and explanation objects: frozen dataclasses whose fields are their JSON form.

The service serialises them once, at its edge (pydantic ``TypeAdapter``); the field names
here are the API's names, so nothing is renamed on the way out. Every object is built by
folding the atoms the encodings show; nothing is written after the fact. A ``RuleStep`` is
one rule of a chain with its citations; chains run from the root
(a malfunction or a manipulated element) to the quantity being explained.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import astuple, dataclass, field

from opsynth.knowledge.model import Citation, Direction
from opsynth.planner.restrictions import Restriction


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


@dataclass(frozen=True)
class Explanation:
    """Why ``tag`` moves ``direction``: the rule chain from the root to it."""

    tag: str
    direction: Direction
    rules: tuple[RuleStep, ...]
    note: str = ""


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


@dataclass(frozen=True)
class Prediction:
    """Diagnosis ``rank`` predicts ``direction`` for a discriminating tag."""

    rank: int
    direction: Direction


@dataclass(frozen=True)
class Discriminator:
    """A tag (observable on the DCS or by a field check) that tells tied diagnoses apart."""

    tag: str
    observability: str
    predictions: tuple[Prediction, ...]


@dataclass(frozen=True, order=True)
class DiagnosisCost:
    """The diagnosis optimisation's cost, by priority: causes, contradictions, observations
    masked or weakly explained (lower is better; compared in that order)."""

    causes: int = 0
    contradictions: int = 0
    masked_or_weak: int = 0

    @classmethod
    def of(cls, cost: Sequence[int]) -> DiagnosisCost:
        """From clingo's cost vector (highest priority first; missing levels are 0)."""
        return cls(*[*cost, 0, 0, 0][:3])


@dataclass(frozen=True)
class Diagnosis:
    """One minimal set of causes (``malfunctions``), with its rank (1 = best) and cost;
    diagnoses with equal cost are ordered by the malfunctions' priors. ``predictions`` is the
    combined prediction per tag (tags on which the causes disagree are left out)."""

    rank: int
    malfunctions: tuple[str, ...]
    causes: tuple[Cause, ...]
    cost: DiagnosisCost
    predictions: dict[str, Direction] = field(default_factory=dict)


@dataclass(frozen=True)
class GoalChain:
    """How a manipulation reaches one goal."""

    goal: str
    moves_goal: Direction  # the direction the manipulation moves the goal
    rules: tuple[RuleStep, ...]


@dataclass(frozen=True)
class SideEffect:
    """An effect of a manipulation on a protected quantity; ``adverse`` if it disturbs it."""

    tag: str
    direction: Direction
    delay: str
    adverse: bool
    rules: tuple[RuleStep, ...]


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


@dataclass(frozen=True)
class Reason:
    """One reason a candidate was rejected: a stable ``code``, a sentence, supporting rules."""

    code: str
    text: str
    rules: tuple[RuleStep, ...] = ()


@dataclass(frozen=True)
class Alternative:
    """A manipulable element that is not in the plan, and why (contrastive "why not X")."""

    element: str
    rejected_because: tuple[Reason, ...]


@dataclass(frozen=True)
class RoutedAround:
    """A restriction (an actuator at a limit, equipment out of service or locked) and how the
    plan routes around it: the elements it rules out and what is moved instead."""

    restriction: Restriction
    left_out: tuple[str, ...]
    moved_instead: tuple[str, ...]
    text: str


@dataclass(frozen=True)
class GoalState:
    """A goal tag, its deviation now (for a ``forecast`` goal: the one forecast, the reading is
    still normal), and where that deviation is known from."""

    tag: str
    current: Direction
    # "observed", "forecast" (reads normal, forecast to leave normal: PlanRequest.forecast),
    # "predicted" (by the top diagnosis) or "assumed normal"
    source: str


@dataclass(frozen=True)
class ReasoningStep:
    """One of the four reasoning steps, summarised (the details are in the plan's fields)."""

    step: str  # diagnosis | selection | ordering | explanation
    summary: str


@dataclass(frozen=True, order=True)
class PlanCost:
    """The selection optimisation's cost, by priority (lower is better; compared in order)."""

    adverse_effects: int = 0
    manipulations: int = 0
    preference: int = 0
    path_length: int = 0

    @classmethod
    def of(cls, cost: Sequence[int]) -> PlanCost:
        """From clingo's cost vector (highest priority first; missing levels are 0)."""
        return cls(*[*cost, 0, 0, 0, 0][:4])

    def levels(self) -> tuple[int, ...]:
        return astuple(self)


@dataclass(frozen=True)
class Plan:
    """The planner's answer: diagnosis, ordered manipulations, rejected alternatives.

    ``status`` is "planned" (manipulations restore the goals) or "satisfied" (no goal
    deviates: nothing to do). ``timings_s`` are wall-clock seconds per stage.
    """

    knowledge_base: str
    knowledge_base_version: str
    status: str
    observations: dict[str, Direction]
    goals: tuple[GoalState, ...]
    diagnosis: tuple[Diagnosis, ...]
    discriminators: tuple[Discriminator, ...]
    manipulations: tuple[Manipulation, ...]
    alternatives: tuple[Alternative, ...]
    reasoning: tuple[ReasoningStep, ...]
    cost: PlanCost = field(default_factory=PlanCost)
    timings_s: dict[str, float] = field(default_factory=dict, compare=False)
    restrictions: tuple[RoutedAround, ...] = ()

    @property
    def elements(self) -> tuple[str, ...]:
        """The manipulated elements in step order (mode switches excluded)."""
        return tuple(m.element for m in self.manipulations if m.action == "move")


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
