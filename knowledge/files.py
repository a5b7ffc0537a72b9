"""The knowledge-base file format (YAML), as pydantic models; the JSON Schema derives from them.

These models are the loader's edge only: ``knowledge.loader`` validates a file with them and
converts the result to the frozen dataclasses of ``knowledge.model``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

SCHEMA_PATH = Path(__file__).parent / "schema" / "knowledge-base.schema.json"

Identifier = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.:-]+$")]
DirectionName = Literal["up", "down"]
ObservedDirection = Literal["up", "down", "normal"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class CitationFile(_Strict):
    """A passage that states the knowledge: document id, section anchor, exact sentence."""

    document: Identifier
    section: Identifier
    excerpt: str = Field(min_length=1)


class DocumentFile(_Strict):
    """A Markdown reference document shipped with the base (path relative to the base file)."""

    id: Identifier
    title: str
    path: str


class ElementFile(_Strict):
    id: Identifier
    kind: Literal[
        "vessel", "valve", "controller", "sensor", "feed", "pump", "heater", "line", "unit"
    ]
    description: str = ""
    tags: list[str] = Field(default_factory=list)


class ControllerFile(_Strict):
    """A feedback controller: PV, SV, MV tags, action, modes."""

    id: Identifier
    pv: str
    sv: str
    mv: str
    action: Literal["reverse", "direct"] = "reverse"
    modes: list[str] = Field(default_factory=lambda: ["AUTO", "MAN"])
    normal_mode: str = "AUTO"
    citations: list[CitationFile] = Field(default_factory=list)


class QuantityFile(_Strict):
    id: Identifier
    description: str = ""
    element: Identifier | None = None
    unit: str | None = None


class TagFile(_Strict):
    """A tag, the quantity it reads, its normal value, tolerance band and limits."""

    tag: str
    quantity: Identifier
    description: str = ""
    unit: str
    normal: float
    band: float = Field(gt=0, description="half-width of the normal band, in the tag's unit")
    span: tuple[float, float]
    observability: Literal["dcs", "field", "hidden"] = "dcs"
    protected: bool = False
    alarm_lo: float | None = None
    alarm_hi: float | None = None
    trip_lo: float | None = None
    trip_hi: float | None = None


class ManipulableFile(_Strict):
    """Something an operator may change; ranges and max_step in the tag's unit."""

    id: Identifier
    kind: Literal["setpoint", "output", "manual", "mode"]
    description: str = ""
    tag: str | None = None
    controller: Identifier | None = None
    range: tuple[float, float] | None = None
    max_step: float | None = Field(default=None, gt=0)
    unit: str | None = None
    requires_mode: str | None = None
    cost: int = Field(default=1, ge=0)
    citations: list[CitationFile] = Field(default_factory=list)


class EffectFile(_Strict):
    quantity: Identifier
    direction: DirectionName


class ConditionFile(_Strict):
    controller: Identifier
    mode: str


class RuleFile(_Strict):
    """IF ``if`` THEN ``then`` (and symmetrically for the opposite direction) WHEN ``when``."""

    id: Identifier
    text: str = Field(min_length=1)
    if_: EffectFile = Field(alias="if")
    then: EffectFile
    when: list[ConditionFile] = Field(default_factory=list)
    delay: Literal["immediate", "fast", "slow"] = "fast"
    citations: list[CitationFile] = Field(default_factory=list)


class SymptomFile(_Strict):
    tag: str
    direction: ObservedDirection


class MalfunctionFile(_Strict):
    id: Identifier
    title: str
    description: str = ""
    root: EffectFile
    both_directions: bool = False
    prior: int = Field(default=1, ge=0)
    disables: list[Identifier] = Field(default_factory=list)
    symptoms: list[SymptomFile] = Field(default_factory=list)
    holds: list[str] = Field(
        default_factory=list,
        description="tags whose reading the malfunction holds at its last value (a held "
        "analyser, a frozen transmitter): a reading seen frozen is its symptom",
    )
    citations: list[CitationFile] = Field(default_factory=list)


class ActuatorFile(_Strict):
    """Format 2: an actuator (a valve's travel) and its limits.

    ``quantity`` is what the actuator moves (the valve position); ``tag`` the tag whose reading
    tells where it is (a position or the controller output driving it); ``limits`` its travel
    in that tag's unit (default: the tag's span); ``controller`` the controller that drives it.
    A reading within ``tolerance`` (a fraction of the travel) of a limit qualifies as
    at-high-limit / at-low-limit.
    """

    element: Identifier
    quantity: Identifier
    tag: str | None = None
    controller: Identifier | None = None
    limits: tuple[float, float] | None = None
    tolerance: float = Field(default=0.005, ge=0, lt=0.5)
    citations: list[CitationFile] = Field(default_factory=list)


EquipmentStateName = Literal["in-service", "out-of-service", "locked"]


class EquipmentStateFile(_Strict):
    """Format 2: the state of a piece of equipment as the documents record it."""

    element: Identifier
    state: EquipmentStateName
    note: str = ""
    citations: list[CitationFile] = Field(default_factory=list)


class ConstraintFile(_Strict):
    """Format 2: a one-sided constraint: ``tag`` must not move ``must_not`` (up or down)."""

    tag: str
    must_not: DirectionName
    citations: list[CitationFile] = Field(default_factory=list)


class PlannerFile(_Strict):
    max_path_length: int = Field(default=12, ge=1, le=200)
    max_steps: int = Field(default=4, ge=1, le=50)
    max_causes: int = Field(default=2, ge=1, le=10)
    timeout_s: float = Field(default=10.0, gt=0)


class KnowledgeBaseFile(_Strict):
    """A knowledge base for one plant section (``base.yaml``)."""

    format_version: Literal[1, 2] = Field(
        description="1: the original format; 2 adds actuators, equipment and constraints"
    )
    name: Identifier
    title: str
    version: str
    description: str = ""
    paired_simulator: str | None = None
    planner: PlannerFile = Field(default_factory=PlannerFile)
    documents: list[DocumentFile]
    elements: list[ElementFile] = Field(default_factory=list)
    controllers: list[ControllerFile] = Field(default_factory=list)
    quantities: list[QuantityFile]
    tags: list[TagFile] = Field(default_factory=list)
    manipulables: list[ManipulableFile] = Field(default_factory=list)
    rules: list[RuleFile]
    malfunctions: list[MalfunctionFile] = Field(default_factory=list)
    actuators: list[ActuatorFile] = Field(default_factory=list)
    equipment: list[EquipmentStateFile] = Field(default_factory=list)
    constraints: list[ConstraintFile] = Field(default_factory=list)


V2_SECTIONS = ("actuators", "equipment", "constraints")


def json_schema() -> dict[str, object]:
    """The JSON Schema of the knowledge-base file, as committed in ``schema/``."""
    schema = KnowledgeBaseFile.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = "https://opsynth.invalid/schema/knowledge-base.schema.json"
    return schema


def schema_text() -> str:
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"


def write_schema(path: Path = SCHEMA_PATH) -> Path:
    """Regenerate the committed schema file (see docs/knowledge-and-planner.md)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(schema_text(), encoding="utf-8")
    return path
