"""What the pipeline returns, as typed objects: the result of one synthesis and its parts.

Frozen dataclasses built from the planner's :class:`~opsynth.planner.Plan` and the agent's
:class:`~opsynth.agent.procedure.Procedure`; they travel typed through the pipeline, the
worker and the CLI and are serialised once (:mod:`opsynth.service.serialization`) where they
leave the process: the database, the API, ``--json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from pydantic import Field

from opsynth.agent.procedure import Kpis, Procedure
from opsynth.agent.runs import CurvePoint, TrainingResult
from opsynth.agent.spec import EnvSpec
from opsynth.knowledge.model import Direction
from opsynth.planner import Plan
from opsynth.planner.explanation import (
    Alternative,
    Diagnosis,
    Discriminator,
    Manipulation,
    PlanCost,
    ReasoningStep,
)


@dataclass(frozen=True)
class Forecast:
    """PID alone forecast from the plant as observed, which decided whether to act.

    The running plant is run on from ``at_min`` (minutes after the onset) for ``minutes``
    (the objective's horizon) under its own PID, set points at normal: ``pid_reward`` is the
    objective's reward over them, of ``maximum`` (one per minute), ``loss`` the difference.
    ``threshold`` is the fraction of ``maximum`` PID alone may lose with nothing done;
    ``peak_deviation`` (target's unit, signed) is the target's largest forecast deviation from
    normal, at ``peak_min`` after the onset, ``direction`` its side. ``act``: the loss is above
    the threshold, so the target was given to the planner as a goal forecast ``direction``
    although it was inside its band (``Observed.forecast_goals``; not as a reading). ``text``
    says it in one sentence."""

    at_min: float
    minutes: int
    target: str
    pid_reward: float
    maximum: float
    loss: float
    threshold: float
    peak_deviation: float
    peak_min: float
    direction: Direction
    act: bool
    text: str


@dataclass(frozen=True)
class Observed:
    """What the planner was given: the readings at ``at_min`` after the onset (display
    units) of the tags the knowledge base qualifies, and their qualification; ``forecast``
    when the objective's target was inside its band then (what PID alone would lose, which
    decided whether to act; None when the reading itself was outside the band); ``frozen``,
    the measurements that read frozen over the watch (flat while the plant moved)."""

    at_min: float
    readings: dict[str, float]
    qualified: dict[str, Direction]
    forecast: Forecast | None = None
    frozen: tuple[str, ...] = ()

    def forecast_goals(self) -> dict[str, Direction]:
        """The goal the forecast sets when it says act: the target (a tag the base qualifies,
        still reading normal) with the side PID alone is forecast to take it to; else none.
        For ``make_request(..., forecast=...)``: a deviation to correct, never an observation
        (the diagnosis reads ``qualified``, the readings, only)."""
        ahead = self.forecast
        if ahead is None or not ahead.act or ahead.target not in self.qualified:
            return {}
        return {ahead.target: ahead.direction}


@dataclass(frozen=True)
class PlanningFailure:
    """Why no plan exists: the stage, the reason and the unsat core in plant terms, with what
    the reasoning found before it failed."""

    stage: str
    reason: str
    core: tuple[str, ...]
    diagnosis: tuple[Diagnosis, ...] = ()
    alternatives: tuple[Alternative, ...] = ()


@dataclass(frozen=True)
class Partial:
    """What a failed request had found when it failed (stored as the failed row's result)."""

    observations: Observed | None = None
    planning: PlanningFailure | None = None


@dataclass(frozen=True)
class Reused:
    """The stored family policy that answered a request: which one, its ranges, who trained
    it."""

    policy_id: str
    ranges: dict[str, tuple[float, float]]
    trained_by: str


@dataclass(frozen=True)
class Candidate:
    """One candidate plan trained for a request, its KPIs and whether it was chosen."""

    rank: int
    elements: tuple[str, ...]
    plan_cost: PlanCost
    kpis: Kpis
    chosen: bool


@dataclass(frozen=True)
class StepEvidence:
    """The simulated target around one step: at the step and five minutes later, under the
    procedure and under PID alone (None past the end of a run); ``action`` and ``mode`` as the
    step has them (``value`` None for a mode switch)."""

    t_min: int
    element: str
    value: float | None
    proposed_at_step: float | None
    proposed_5_min_later: float | None
    pid_at_step: float | None
    pid_5_min_later: float | None
    action: str = "move"
    mode: str | None = None


@dataclass(frozen=True)
class Evidence:
    """The simulated evidence of a procedure on the objective's ``target``."""

    target: str
    steps: tuple[StepEvidence, ...]
    kpis: dict[str, Kpis]


@dataclass(frozen=True)
class ProcedureExplanation:
    """The planner's reasoning (its own objects, unchanged) with the simulated evidence."""

    observations: Observed
    diagnosis: tuple[Diagnosis, ...]
    discriminators: tuple[Discriminator, ...]
    reasoning: tuple[ReasoningStep, ...]
    manipulations: tuple[Manipulation, ...]
    alternatives: tuple[Alternative, ...]
    evidence: Evidence
    candidates: tuple[Candidate, ...] = ()


@dataclass(frozen=True)
class SynthesisResult:
    """Everything one request produced: the plan, the procedure with its KPIs, the
    explanation, the training run (None when a stored policy answered or nothing was to be
    done) and, with several candidates, each one's figures.

    ``comparisons`` is ``done`` when the oracle's run is beside the procedure; ``pending``
    when the answer came first (a stored policy's, a procedure to change nothing, a training
    that did not stop near the oracle) and the oracle follows as a later update of the same
    result (:func:`opsynth.service.pipeline.complete_comparisons`, on ``oracle_spec``, which
    is not part of the stored result); ``unavailable`` when it could not be computed (the
    procedure stands without it)."""

    plan: Plan
    procedure: Procedure
    explanation: ProcedureExplanation
    observations: Observed
    training: TrainingResult | None = None
    reused: Reused | None = None
    candidates: tuple[Candidate, ...] | None = None
    comparisons: str = "done"
    oracle_spec: Annotated[EnvSpec | None, Field(exclude=True)] = None

    @property
    def kpis(self) -> dict[str, Kpis]:
        return self.procedure.kpis


@dataclass(frozen=True)
class OracleProgress:
    """The oracle's reward for a candidate plan, sent before its training starts."""

    oracle_reward: float
    elements: tuple[str, ...]
    oracle_cached: bool = False  # replayed from the oracle cache: no optimisation ran


@dataclass(frozen=True)
class StageProgress:
    """A stage inside a status (``extracting``), with the policy reused, if any."""

    stage: str
    reused: str | None = None


# What the pipeline reports as progress (the events stream's "progress" data).
Progress = CurvePoint | OracleProgress | StageProgress


__all__ = [
    "Candidate",
    "Evidence",
    "Forecast",
    "Observed",
    "OracleProgress",
    "Partial",
    "PlanningFailure",
    "ProcedureExplanation",
    "Progress",
    "Reused",
    "StageProgress",
    "StepEvidence",
    "SynthesisResult",
]
