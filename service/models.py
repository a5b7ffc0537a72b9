"""Request and response models of the service (input ``XCreate``, output ``XPublic``).

Shared by the routes, the pipeline and the CLI; the response models hold the planner's, the
agent's and the pipeline's typed objects as they are (pydantic validates and serialises the
dataclasses), so ``/docs`` shows the whole contract.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from opsynth.agent.procedure import Kpis, Procedure
from opsynth.knowledge.model import (
    Controller,
    EquipmentState,
    Manipulable,
    Quantity,
    Reading,
    Rule,
    Section,
    Tag,
)
from opsynth.knowledge.model import Element as KbElement
from opsynth.knowledge.model import Malfunction as KbMalfunction
from opsynth.planner import Plan
from opsynth.planner.explanation import (
    Alternative,
    Diagnosis,
    Discriminator,
    Manipulation,
    ReasoningStep,
)
from opsynth.service.results import (
    Candidate,
    Evidence,
    Observed,
    Partial,
    PlanningFailure,
    Reused,
    SynthesisResult,
)
from opsynth.service.serialization import load
from opsynth.service.storage import ProcedureRecord, Status, UnreadableResultError
from opsynth.simulator import ScenarioError, get_scenario
from opsynth.simulator.plants import PlantDefinition
from opsynth.simulator.signals import FEED_SECTION_SIGNALS, SIGNALS_BY_TAG, SignalKind

logger = logging.getLogger(__name__)

MAX_NAME_CHARS = 100  # a tag, element or parameter name in a request
MAX_ITEMS = 200  # entries of a request's lists and mappings (observations, equipment, ranges)


class ScenarioRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(description="scenario name, see GET /scenarios", examples=["mal03"])
    params: dict[str, float] = Field(
        default_factory=dict,
        description="scenario parameters; missing ones take their defaults",
        examples=[{"magnitude": 1.2, "ramp_min": 0, "start_min": 0}],
    )

    @model_validator(mode="after")
    def _known_scenario_in_range(self) -> ScenarioRequest:
        try:
            get_scenario(self.name).resolve(self.params)
        except ScenarioError as exc:
            raise ValueError(str(exc)) from None
        return self


class ObjectiveRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    target: str = Field("PC130.PV", description="tag to hold at its normal value")
    normal: float | None = Field(None, description="target value; default the tag's normal")
    scale: float = Field(50.0, gt=0, le=1e6, description="a in max(0, 1 - a·|s - σ|), 1/unit")

    @field_validator("target")
    @classmethod
    def _known_measured_tag(cls, v: str) -> str:
        sig = SIGNALS_BY_TAG.get(v)
        if sig is None or sig.kind is not SignalKind.MEASUREMENT:
            measured = [s.tag for s in FEED_SECTION_SIGNALS if s.kind is SignalKind.MEASUREMENT]
            raise ValueError(f"unknown measured tag {v!r}; valid: {', '.join(measured)}")
        return v

    @model_validator(mode="after")
    def _normal_inside_the_span(self) -> ObjectiveRequest:
        sig = SIGNALS_BY_TAG[self.target]
        if self.normal is not None and not sig.lo <= self.normal <= sig.hi:
            raise ValueError(
                f"objective.normal {self.normal:g} is outside {self.target}'s span "
                f"{sig.lo:g}..{sig.hi:g} {sig.unit}"
            )
        return self


class TrainingRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    timesteps: int = Field(200_000, ge=64, le=5_000_000, description="PPO timestep budget")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    wall_time_s: float = Field(60.0, gt=0, le=24 * 3600, description="training wall-time budget")
    stop_at: float = Field(
        0.99, ge=0, le=1, description="stop when the policy reaches this fraction of the oracle"
    )
    candidates: int = Field(
        1, ge=1, le=4, description="train the planner's top-k plans and keep the best by KPIs"
    )
    reuse: bool = Field(True, description="answer from a stored policy when one covers this")
    ranges: dict[str, tuple[float, float]] | None = Field(
        None,
        max_length=MAX_ITEMS,
        description="train for this family of scenarios (parameters drawn per episode from "
        "these ranges) and store the policy, so later requests inside the ranges reuse it",
        examples=[{"magnitude": [0.9, 1.2], "ramp_min": [0, 30], "start_min": [0, 60]}],
    )

    @field_validator("ranges")
    @classmethod
    def _low_before_high(
        cls, v: dict[str, tuple[float, float]] | None
    ) -> dict[str, tuple[float, float]] | None:
        for name, (lo, hi) in (v or {}).items():
            if lo > hi:
                raise ValueError(f"training.ranges: {name} {lo:g}..{hi:g} must be [low, high]")
        return v


class ObservationRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    tag: str = Field(
        max_length=MAX_NAME_CHARS,
        description="an observable tag of the knowledge base",
        examples=["FI101.PV"],
    )
    reading: Reading = Field(description="up, down, normal, at-high-limit or at-low-limit")


class SynthesizeCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "scenario": {"name": "mal03", "params": {"magnitude": 1.2}},
                    "knowledge_base": "vam-feed",
                    "training": {"timesteps": 200000, "seed": 0},
                }
            ]
        },
    )

    scenario: ScenarioRequest
    knowledge_base: str = Field("vam-feed", max_length=63, description="knowledge base id")
    objective: ObjectiveRequest | None = None
    training: TrainingRequest = Field(default_factory=TrainingRequest)
    force_element: str | None = Field(
        None,
        max_length=MAX_NAME_CHARS,
        description="plan with this element forced in (what why-not with train asks); a "
        "manipulable element of the knowledge base",
    )
    observations: list[ObservationRequest] = Field(
        default_factory=list,
        max_length=MAX_ITEMS,
        description="the operator's own observations (field checks, a valve seen at its "
        "limit), over the simulator's qualified readings; a tag given twice with different "
        "readings is a 422 naming it",
        examples=[[{"tag": "PCV101.POS", "reading": "at-high-limit"}]],
    )
    equipment: dict[Annotated[str, Field(max_length=MAX_NAME_CHARS)], EquipmentState] = Field(
        default_factory=dict,
        max_length=MAX_ITEMS,
        description="equipment states now, over the knowledge base's (element -> in-service, "
        "out-of-service or locked)",
        examples=[{"PCV101": "out-of-service"}],
    )

    @field_validator("observations")
    @classmethod
    def _no_contradictions(cls, v: list[ObservationRequest]) -> list[ObservationRequest]:
        seen: dict[str, Reading] = {}
        for o in v:
            if o.tag in seen and seen[o.tag] is not o.reading:
                raise ValueError(
                    f"contradictory observations of {o.tag}: {seen[o.tag].value} and "
                    f"{o.reading.value}"
                )
            seen[o.tag] = o.reading
        return v

    @model_validator(mode="after")
    def _ranges_cover_the_request(self) -> SynthesizeCreate:
        ranges = self.training.ranges
        if not ranges:
            return self
        scenario = get_scenario(self.scenario.name)
        values = scenario.resolve(self.scenario.params)
        for name, (lo, hi) in ranges.items():
            try:
                scenario.resolve({name: lo})
                scenario.resolve({name: hi})
            except ScenarioError as exc:
                raise ValueError(f"training.ranges: {exc}") from None
            if not lo <= values[name] <= hi:
                raise ValueError(
                    f"training.ranges: {name} = {values[name]:g} of the request lies outside "
                    f"the range {lo:g}..{hi:g} the policy is to be trained for"
                )
        return self

    @field_validator("knowledge_base")
    @classmethod
    def _plain_name(cls, v: str) -> str:
        if not v or "/" in v or "\\" in v or v.startswith("."):
            raise ValueError("knowledge_base must be the id of a stored knowledge base")
        return v


class Accepted(BaseModel):
    id: str
    status: Status


class ProcedurePublic(BaseModel):
    """A procedure request and, once done, its plan, procedure, KPIs and candidates."""

    id: str
    status: Status
    request: dict[str, Any]
    plan: Plan | None = None
    procedure: Procedure | None = None
    kpis: dict[str, Kpis] | None = Field(
        None, description="proposed, pid and oracle: reward, iae, peak_deviation, settle_min, ..."
    )
    reused: Reused | None = Field(
        None, description="set when a stored family policy answered: which one, its ranges"
    )
    candidates: list[Candidate] | None = Field(
        None, description="with training.candidates > 1: each plan trained, its KPIs, the chosen"
    )
    error: str | None = None
    attempts: int
    created_at: datetime
    updated_at: datetime

    @classmethod
    def from_row(cls, row: ProcedureRecord) -> ProcedurePublic:
        try:
            result = stored_result(row)
        except UnreadableResultError as exc:  # kept as stored; this version cannot read it
            return cls(
                id=row.id,
                status=row.status,
                request=row.request,
                attempts=row.attempts,
                error=str(exc),
                created_at=row.created_at,
                updated_at=row.updated_at,
            )
        done = result if isinstance(result, SynthesisResult) else None
        return cls(
            id=row.id,
            status=row.status,
            request=row.request,
            plan=done.plan if done else None,
            procedure=done.procedure if done else None,
            kpis=done.kpis if done else None,
            reused=done.reused if done else None,
            candidates=list(done.candidates) if done and done.candidates else None,
            error=row.error,
            attempts=row.attempts,
            created_at=row.created_at,
            updated_at=row.updated_at,
        )


def stored_result(row: ProcedureRecord) -> SynthesisResult | Partial | None:
    """A row's stored result as the typed object it was made from: the whole result of a
    done procedure, what a failed one had found, or None."""
    data = row.result
    if not data:
        return None
    try:
        if row.status is Status.DONE:
            return load(SynthesisResult, data)
        return load(Partial, data)
    except ValidationError as exc:
        logger.warning("procedure %s: stored result unreadable: %s", row.id, exc)
        raise UnreadableResultError(
            f"procedure {row.id}: the stored result cannot be read by this version of "
            f"opsynth ({exc.error_count()} validation error(s)); it is kept as stored"
        ) from None


class ProcedureSummary(BaseModel):
    id: str
    status: Status
    scenario: dict[str, Any] | None
    error: str | None
    created_at: datetime
    reused: bool = False


class Health(BaseModel):
    """The service's state (GET /health, /health/ready)."""

    status: str = Field(description="ok, or not ready (with the problems)")
    database: str = Field(description="the database's dialect (sqlite, postgresql)")
    workers: int = Field(description="jobs run at once")
    active_jobs: int
    problems: list[str] = Field(default_factory=list, description="why it is not ready")


class Liveness(BaseModel):
    """GET /health/live: the server process serves requests."""

    status: str


class ScenarioParamPublic(BaseModel):
    """One scenario parameter: its range, default, unit and meaning."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    min: float = Field(validation_alias="lo")
    max: float = Field(validation_alias="hi")
    default: float
    unit: str
    description: str


class ScenarioPublic(BaseModel):
    """A malfunction scenario with its parameters (read from the simulator's registry)."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    title: str
    description: str
    params: list[ScenarioParamPublic]


class ControllerPublic(BaseModel):
    """A controller an operator can switch, with its PV, SV and MV tags."""

    model_config = ConfigDict(from_attributes=True)

    id: str
    modes: list[str]
    pv: str | None
    sv: str | None
    mv: str | None


class PlantPublic(BaseModel):
    """A plant model: what it is, its scenarios, controllers and settable elements (its
    scenarios and signal table in full: GET /scenarios?plant=ID, GET /signals?plant=ID)."""

    id: str = Field(examples=["vam-feed-section"])
    title: str
    description: str
    package: str | None = Field(description="the Python package that declares it")
    default_scenario: str
    scenarios: list[str]
    signals: int = Field(description="number of tags in its signal table")
    settable: list[str]
    controllers: list[ControllerPublic]
    reward_tag: str

    @classmethod
    def of(cls, plant: PlantDefinition, package: str | None) -> PlantPublic:
        return cls(
            id=plant.id,
            title=plant.title,
            description=plant.description,
            package=package,
            default_scenario=plant.default_scenario,
            scenarios=list(plant.scenarios),
            signals=len(plant.signals),
            settable=[s.tag for s in plant.settable()],
            controllers=[ControllerPublic.model_validate(c) for c in plant.controllers],
            reward_tag=plant.reward_tag,
        )


class ExplanationPublic(BaseModel):
    """Why the procedure is what it is: the observations, the diagnosis, the reasoning steps,
    the manipulations with their rule chains and citations, the rejected alternatives and the
    simulated evidence per step; for a failed request, what was found and why it failed."""

    id: str
    status: Status
    error: str | None = None
    observations: Observed | None = None
    diagnosis: list[Diagnosis] = Field(default_factory=list)
    discriminators: list[Discriminator] = Field(default_factory=list)
    reasoning: list[ReasoningStep] = Field(default_factory=list)
    manipulations: list[Manipulation] = Field(default_factory=list)
    alternatives: list[Alternative] = Field(default_factory=list)
    evidence: Evidence | None = None
    candidates: list[Candidate] = Field(default_factory=list)
    planning: PlanningFailure | None = None


class WhyNotCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"element": "LC130.SV"}, {"element": "PC130.MV", "train": True}]
        },
    )

    element: str = Field(
        max_length=MAX_NAME_CHARS, description="a manipulable element the plan did not choose"
    )
    train: bool = Field(False, description="also train and simulate the plan forced to use it")


class WhyNotTraining(BaseModel):
    """Whether a why-not asked to train started a new procedure, and where it is."""

    started: bool
    reason: str | None = None
    procedure_id: str | None = None
    location: str | None = None


class WhyNotPublic(BaseModel):
    """The contrastive answer for one element: feasible or not, why, and the plan forced to
    use it compared with the chosen one."""

    id: str
    element: str
    feasible: bool
    summary: str
    reasons: list[str]
    cost_difference: dict[str, int]
    forced_plan: Plan | None = None
    training: WhyNotTraining | None = None


class KnowledgeBaseSummary(BaseModel):
    id: str
    title: str
    version: str
    origin: str = Field(description="bundled | uploaded")
    rules: int


class KnowledgeBaseCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "id": "tank-demo",
                    "files": {"base.yaml": "format_version: 1\n...", "docs/manual.md": "# ..."},
                }
            ]
        },
    )

    id: str = Field(max_length=63, description="lower-case id: 1 to 63 letters, digits, - and _")
    files: dict[str, str] = Field(
        description="the base's files by relative path: base.yaml and its Markdown documents"
    )


class DocumentPublic(BaseModel):
    """A reference document of a knowledge base, its sections in order."""

    model_config = ConfigDict(from_attributes=True)

    id: str
    title: str
    sections: list[Section]

    @field_validator("sections", mode="before")
    @classmethod
    def _in_order(cls, v: object) -> object:
        return list(v.values()) if isinstance(v, Mapping) else v


class KnowledgeBasePublic(BaseModel):
    """A knowledge base as the planner reads it: elements, quantities, tags, controllers,
    manipulables, rules (each with its citations), malfunctions and the documents."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    title: str
    version: str
    description: str
    paired_simulator: str | None
    elements: list[KbElement]
    quantities: list[Quantity]
    tags: list[Tag]
    controllers: list[Controller]
    manipulables: list[Manipulable]
    rules: list[Rule]
    malfunctions: list[KbMalfunction]
    documents: list[DocumentPublic]
