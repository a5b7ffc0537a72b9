"""Request and response models of the service (input ``XCreate``, output ``XPublic``).

Shared by the routes, the pipeline and the CLI; the response models hold the planner's, the
agent's and the pipeline's typed objects as they are (pydantic validates and serialises the
dataclasses), so ``/docs`` shows the whole contract.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from datetime import datetime
from functools import lru_cache
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from opsynth.agent.procedure import Kpis, Procedure
from opsynth.knowledge import bundled_bases, paired_simulator, resolve_base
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
from opsynth.service.storage import (
    ProcedureRecord,
    Status,
    UnreadableResultError,
    comparisons_state,
)
from opsynth.simulator import ScenarioError
from opsynth.simulator.plants import (
    DEFAULT_PLANT,
    PlantDefinition,
    PlantError,
    ScenarioLike,
    available_plants,
    get_plant,
    scenario_objective,
    scenario_target,
)
from opsynth.simulator.signals import SignalKind

logger = logging.getLogger(__name__)

MAX_NAME_CHARS = 100  # a tag, element or parameter name in a request
MAX_ITEMS = 200  # entries of a request's lists and mappings (observations, equipment, ranges)


class ScenarioRequest(BaseModel):
    """A scenario of the request's plant (checked against it by :class:`SynthesizeCreate`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(description="scenario name, see GET /scenarios", examples=["mal03"])
    params: dict[str, float] = Field(
        default_factory=dict,
        description="scenario parameters; missing ones take their defaults",
        examples=[{"magnitude": 1.2, "ramp_min": 0, "start_min": 0}],
    )


class ObjectiveRequest(BaseModel):
    """What to hold; the tag is one of the request's plant (checked by
    :class:`SynthesizeCreate`)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    target: str | None = Field(
        None,
        description="measured tag to hold at its normal value; default the scenario's target "
        "where it names one (each whole-plant scenario does: GET /plants/vam-plant/scenarios), "
        "else the plant's reward tag (PC130.PV on both VAM plants)",
        examples=["PC130.PV"],
    )
    normal: float | None = Field(None, description="target value; default the tag's normal")
    scale: float | None = Field(
        None,
        gt=0,
        le=1e6,
        description="a in max(0, 1 - a·|s - σ|), 1/unit; default the seed's 50 on the feed "
        "section, on another plant 50 /MPa for a pressure and 75/span otherwise",
    )


class RequestPlantError(ValueError):
    """A request does not fit its plant: ``loc`` names the field (below ``body``), e.g.
    ``("scenario",)`` or ``("objective", "target")``."""

    def __init__(self, loc: tuple[str, ...], message: str) -> None:
        super().__init__(message)
        self.loc = loc
        self.message = message


@lru_cache(maxsize=64)
def _bundled_pairing(knowledge_base: str) -> str | None:
    """The ``paired_simulator`` of the bundled base ``knowledge_base`` (None if none is
    bundled under that name or it names none)."""
    if knowledge_base not in bundled_bases():
        return None
    return paired_simulator(resolve_base(knowledge_base))


def request_plant(plant: str | None, paired: str | None) -> str:
    """The plant a request runs on: its own ``plant``, else its knowledge base's
    ``paired_simulator``, else the feed section (``vam-feed-section``)."""
    return plant or paired or DEFAULT_PLANT


def check_pairing(plant: str | None, knowledge_base: str, paired: str | None) -> None:
    """A request's own ``plant`` must be the one its knowledge base is paired with (a base
    paired with none serves any plant); RequestPlantError at ``plant``."""
    if plant is not None and paired is not None and plant != paired:
        raise RequestPlantError(
            ("plant",),
            f"knowledge base {knowledge_base!r} is for plant {paired!r}, not {plant!r}; "
            f"leave plant out or choose a base paired with {plant!r}",
        )


def _plant_as_known(info: ValidationInfo) -> PlantDefinition | None:
    """The plant of the request being validated, where the request alone says it: its
    ``plant``, or the pairing of a bundled knowledge base (an uploaded base's pairing is known
    to the repository only: the route and the pipeline check those requests)."""
    plant = info.data.get("plant")
    kb = info.data.get("knowledge_base")
    if plant is None and "knowledge_base" not in info.data:
        return None  # the base itself failed its check
    if plant is None and kb is not None and kb not in bundled_bases():
        return None
    try:
        return get_plant(request_plant(plant, _bundled_pairing(kb) if kb else None))
    except PlantError:
        return None  # a bad plant field is its own error


def check_scenario(scenario: ScenarioRequest, plant: PlantDefinition) -> dict[str, float]:
    """The scenario's resolved parameters on ``plant``; RequestPlantError at ``scenario``."""
    try:
        return plant.scenario(scenario.name).resolve(scenario.params)
    except ScenarioError as exc:
        where = "" if plant.id == DEFAULT_PLANT else f" (plant {plant.id})"
        raise RequestPlantError(("scenario",), f"{exc}{where}") from None


def check_objective(
    objective: ObjectiveRequest, plant: PlantDefinition, scenario: str | None = None
) -> None:
    """The objective's target (default the scenario's, ``scenario_target``) is a measured tag
    of ``plant`` and its normal inside the span; RequestPlantError at ``objective.target`` or
    ``objective``."""
    try:
        default = scenario_target(plant, scenario)
    except ScenarioError:  # an unknown scenario is the scenario field's own error
        default = plant.reward_tag
    target = objective.target or default
    measured = [s.tag for s in plant.signals if s.kind is SignalKind.MEASUREMENT]
    try:
        sig = plant.signal(target)
    except KeyError:
        sig = None
    if sig is None or sig.kind is not SignalKind.MEASUREMENT:
        where = "" if plant.id == DEFAULT_PLANT else f" of plant {plant.id}"
        raise RequestPlantError(
            ("objective", "target"),
            f"unknown measured tag {target!r}{where}; valid: {', '.join(measured)}",
        )
    if objective.normal is not None and not sig.lo <= objective.normal <= sig.hi:
        raise RequestPlantError(
            ("objective",),
            f"objective.normal {objective.normal:g} is outside {target}'s span "
            f"{sig.lo:g}..{sig.hi:g} {sig.unit}",
        )


def check_ranges(req: SynthesizeCreate, plant: PlantDefinition) -> None:
    """``training.ranges`` are parameters of the scenario on ``plant`` and cover the
    request's own values; RequestPlantError at the request (a check across fields)."""
    ranges = req.training.ranges
    if not ranges:
        return
    values = check_scenario(req.scenario, plant)
    scenario = plant.scenario(req.scenario.name)
    for name, (lo, hi) in ranges.items():
        try:
            scenario.resolve({name: lo})
            scenario.resolve({name: hi})
        except ScenarioError as exc:
            raise RequestPlantError((), f"training.ranges: {exc}") from None
        if not lo <= values[name] <= hi:
            raise RequestPlantError(
                (),
                f"training.ranges: {name} = {values[name]:g} of the request lies outside "
                f"the range {lo:g}..{hi:g} the policy is to be trained for",
            )


def check_request(req: SynthesizeCreate, plant: PlantDefinition) -> None:
    """Every check of ``req`` against its plant (the scenario and its parameters, the
    objective's tag and normal, the training ranges): the route and the pipeline call it once
    the plant is known; RequestPlantError names the first field that does not fit."""
    check_scenario(req.scenario, plant)
    if req.objective is not None:
        check_objective(req.objective, plant, req.scenario.name)
    check_ranges(req, plant)


class TrainingRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    timesteps: int = Field(200_000, ge=64, le=5_000_000, description="PPO timestep budget")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    wall_time_s: float = Field(60.0, gt=0, le=24 * 3600, description="training wall-time budget")
    stop_at: float | None = Field(
        None,
        ge=0,
        le=1,
        description="stop when the policy reaches this fraction of the oracle, which then runs "
        "before training; 0: no such stop, the oracle follows the answer as its comparisons. "
        "Default: 0.99 on the feed section (vam-feed), 0 on the whole plant (its oracle takes "
        "minutes)",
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

    plant: str | None = Field(
        None,
        max_length=63,
        description="plant id (GET /plants); default the knowledge base's paired simulator, "
        "else vam-feed-section",
        examples=["vam-feed-section"],
    )
    knowledge_base: str = Field("vam-feed", max_length=63, description="knowledge base id")
    scenario: ScenarioRequest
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
    variant: Literal["short", "middle", "full"] | None = Field(
        None,
        description="the variant whose steps are the procedure's (procedure.steps, "
        "kpis.proposed): short (fewest operator actions within 95 % of the best reward), "
        "middle (within 99 %) or full; default the setting OPSYNTH_DEFAULT_VARIANT (full)",
    )
    act_threshold: float | None = Field(
        None,
        ge=0,
        le=1,
        description="when the objective's target is still inside its band at the observation, "
        "act (plan and synthesize a procedure) if PID alone is forecast to lose more than this "
        "fraction of the objective's maximum over its horizon, else nothing to do; default the "
        "setting OPSYNTH_ACT_THRESHOLD (0.02)",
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

    @field_validator("plant")
    @classmethod
    def _known_plant(cls, v: str | None) -> str | None:
        if v is not None and v not in available_plants():
            raise ValueError(f"unknown plant {v!r}; known plants: {', '.join(available_plants())}")
        return v

    @field_validator("scenario")
    @classmethod
    def _known_scenario_in_range(cls, v: ScenarioRequest, info: ValidationInfo) -> ScenarioRequest:
        plant = _plant_as_known(info)
        if plant is not None:
            check_scenario(v, plant)  # a RequestPlantError is a ValueError: 422 at scenario
        return v

    @field_validator("objective")
    @classmethod
    def _measured_tag_of_the_plant(
        cls, v: ObjectiveRequest | None, info: ValidationInfo
    ) -> ObjectiveRequest | None:
        plant = _plant_as_known(info)
        if v is None or plant is None:
            return v
        try:
            scenario = info.data.get("scenario")
            check_objective(v, plant, scenario.name if scenario is not None else None)
        except RequestPlantError as exc:
            if exc.loc == ("objective",):
                raise ValueError(exc.message) from None
            # the problem is the target field itself: 422 at objective.target
            error = PydanticCustomError("value_error", "{message}", {"message": exc.message})
            raise ValidationError.from_exception_data(
                "ObjectiveRequest",
                [InitErrorDetails(type=error, loc=exc.loc[1:], input=v.target)],
            ) from None
        return v

    @model_validator(mode="after")
    def _ranges_cover_the_request(self) -> SynthesizeCreate:
        if not self.training.ranges:
            return self
        pairing = _bundled_pairing(self.knowledge_base)
        if self.plant is None and self.knowledge_base not in bundled_bases():
            return self  # an uploaded base: the route and the pipeline check it
        try:
            check_ranges(self, get_plant(request_plant(self.plant, pairing)))
        except (ScenarioError, PlantError):
            return self  # the scenario's or the base's own check says why
        except RequestPlantError as exc:
            if exc.loc == ("scenario",):
                return self
            raise ValueError(exc.message) from None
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


class LeasePublic(BaseModel):
    """A running procedure's claim (docs/service.md, "Liveness"): which server runs it, until
    when without a heartbeat, and its worker's last heartbeat."""

    owner: str | None = Field(None, description="the server that claimed it (host:pid:tag)")
    expires_at: datetime | None = Field(
        None, description="when the claim lapses without a heartbeat (UTC); then it is requeued"
    )
    heartbeat_at: datetime | None = Field(None, description="its worker's last heartbeat (UTC)")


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
    comparisons: str | None = Field(
        None,
        description="once done: `done` (kpis has the oracle), `pending` (a stored policy "
        "answered; the oracle follows as an update of this result and a `comparisons` event) "
        "or `unavailable` (its worker stopped first: the procedure stands without it)",
    )
    error: str | None = None
    attempts: int = Field(
        description="times it was claimed by a worker (a worker or server death requeues it, up "
        "to OPSYNTH_MAX_ATTEMPTS)"
    )
    lease: LeasePublic | None = Field(
        None, description="while planning or training: the current attempt's claim"
    )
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
                lease=lease_of(row),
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
            comparisons=comparisons_state(row) if done else None,
            error=row.error,
            attempts=row.attempts,
            lease=lease_of(row),
            created_at=row.created_at,
            updated_at=row.updated_at,
        )


def lease_of(row: ProcedureRecord) -> LeasePublic | None:
    """The claim of a running (planning or training) row; None for any other."""
    if row.status not in (Status.PLANNING, Status.TRAINING):
        return None
    return LeasePublic(
        owner=row.owner, expires_at=row.lease_expires_at, heartbeat_at=row.heartbeat_at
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
    target: str = Field(
        description="the measurement a procedure for this scenario holds by default (a "
        "request's objective.target replaces it): the scenario's own, else the plant's reward tag",
        examples=["PC130.PV"],
    )
    target_why: str = Field(description="why that measurement")

    @classmethod
    def of(cls, scenario: ScenarioLike, plant: PlantDefinition) -> ScenarioPublic:
        """``scenario`` of ``plant`` with its default objective (``scenario_objective``)."""
        target, why = scenario_objective(plant, scenario.name)
        return cls(
            name=scenario.name,
            title=scenario.title,
            description=scenario.description,
            params=[ScenarioParamPublic.model_validate(p) for p in scenario.params],
            target=target,
            target_why=why,
        )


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
