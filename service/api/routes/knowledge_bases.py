"""The /knowledge-bases resource: bundled and uploaded plant knowledge bases."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from enum import Enum
from typing import Any

from fastapi import APIRouter, Response, status
from pydantic import BaseModel, ConfigDict, Field

from opsynth.knowledge import KnowledgeBase
from opsynth.service.api.deps import KnowledgeBasesDep, TokenDep
from opsynth.service.api.errors import error_responses
from opsynth.service.knowledge_bases import KnowledgeBaseInfo

router = APIRouter(tags=["knowledge bases"])


def jsonable(obj: Any) -> Any:
    """Frozen dataclasses, enums, tuples and mappings as JSON-safe data."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Enum):
        return obj.value
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [jsonable(v) for v in obj]
    return obj


def kb_public(kb: KnowledgeBase) -> dict[str, Any]:
    docs = [
        {
            "id": d.id,
            "title": d.title,
            "sections": [
                {"anchor": s.anchor, "title": s.title, "level": s.level, "text": s.text}
                for s in d.sections.values()
            ],
        }
        for d in kb.documents
    ]
    body = {
        k: jsonable(getattr(kb, k))
        for k in (
            "name",
            "title",
            "version",
            "description",
            "paired_simulator",
            "elements",
            "quantities",
            "tags",
            "controllers",
            "manipulables",
            "rules",
            "malfunctions",
        )
    }
    body["documents"] = docs
    return body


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

    id: str = Field(description="lower-case id: letters, digits, - and _")
    files: dict[str, str] = Field(
        description="the base's files by relative path: base.yaml and its Markdown documents"
    )


def _summary(info: KnowledgeBaseInfo) -> KnowledgeBaseSummary:
    return KnowledgeBaseSummary(
        id=info.id, title=info.title, version=info.version, origin=info.origin, rules=info.rules
    )


@router.get("/knowledge-bases", response_model=list[KnowledgeBaseSummary])
def list_knowledge_bases(knowledge_bases: KnowledgeBasesDep) -> list[KnowledgeBaseSummary]:
    return [_summary(info) for info in knowledge_bases.list()]


@router.get(
    "/knowledge-bases/{kb_id}",
    summary="Elements, rules (with citations), documents",
    responses=error_responses(404, 422),
)
def get_knowledge_base(kb_id: str, knowledge_bases: KnowledgeBasesDep) -> dict[str, Any]:
    # an unknown id and a stored base that no longer loads are both not there (404)
    return kb_public(knowledge_bases.load(kb_id))


@router.post(
    "/knowledge-bases",
    status_code=status.HTTP_201_CREATED,
    dependencies=[TokenDep],
    summary="Upload a knowledge base; lint problems come back as 422 with file, line, message",
    responses=error_responses(401, 409, 413, 422),
    response_model=None,
)
def upload_knowledge_base(
    body: KnowledgeBaseCreate, knowledge_bases: KnowledgeBasesDep, response: Response
) -> KnowledgeBaseSummary:
    info = knowledge_bases.upload(body.id, body.files)
    response.headers["Location"] = f"/knowledge-bases/{info.id}"
    return _summary(info)
