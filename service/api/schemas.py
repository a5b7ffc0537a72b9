"""Request and response schemas of the REST API (input ``XCreate``, output ``XPublic``)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from opsynth.simulator import ScenarioError, get_scenario
from opsynth.simulator.signals import FEED_SECTION_SIGNALS, SIGNALS_BY_TAG, SignalKind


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
        description="train for this family of scenarios (parameters drawn per episode from "
        "these ranges) and store the policy, so later requests inside the ranges reuse it",
        examples=[{"magnitude": [0.9, 1.2], "ramp_min": [0, 30], "start_min": [0, 60]}],
    )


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
    knowledge_base: str = Field("vam-feed", description="knowledge base id")
    objective: ObjectiveRequest | None = None
    training: TrainingRequest = Field(default_factory=TrainingRequest)
    force_element: str | None = Field(
        None, description="plan with this element forced in (what why-not with train asks)"
    )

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
    status: str


class ProcedurePublic(BaseModel):
    id: str
    status: str = Field(description="queued | planning | training | done | failed | cancelled")
    request: dict[str, Any]
    plan: dict[str, Any] | None = None
    procedure: dict[str, Any] | None = None
    kpis: dict[str, Any] | None = None
    reused: dict[str, Any] | None = Field(
        None, description="set when a stored family policy answered: which one, its ranges"
    )
    candidates: list[dict[str, Any]] | None = Field(
        None, description="with training.candidates > 1: each plan trained, its KPIs, the chosen"
    )
    error: str | None = None
    attempts: int
    created_at: str
    updated_at: str

    @classmethod
    def from_row(cls, row: dict[str, Any]) -> ProcedurePublic:
        result = row.get("result") or {}
        return cls(
            id=row["id"],
            status=row["status"],
            request=row["request"],
            plan=result.get("plan"),
            procedure=result.get("procedure"),
            kpis=result.get("kpis"),
            reused=result.get("reused"),
            candidates=result.get("candidates"),
            error=row["error"],
            attempts=row["attempts"],
            created_at=row["created_at"],
            updated_at=row["updated_at"],
        )


class ProcedureSummary(BaseModel):
    id: str
    status: str
    scenario: dict[str, Any] | None
    error: str | None
    created_at: str
    reused: bool = False


class Health(BaseModel):
    status: str
    database: str
    workers: int
    active_jobs: int
