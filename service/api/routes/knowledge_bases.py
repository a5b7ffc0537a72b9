"""The /knowledge-bases resource: bundled and uploaded plant knowledge bases."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from opsynth.service.api.deps import KnowledgeBasesDep, TokenDep
from opsynth.service.api.errors import error_responses
from opsynth.service.knowledge_bases import KnowledgeBaseInfo
from opsynth.service.models import KnowledgeBaseCreate, KnowledgeBasePublic, KnowledgeBaseSummary

router = APIRouter(tags=["knowledge bases"])


def _summary(info: KnowledgeBaseInfo) -> KnowledgeBaseSummary:
    return KnowledgeBaseSummary(
        id=info.id, title=info.title, version=info.version, origin=info.origin, rules=info.rules
    )


@router.get("/knowledge-bases", response_model=list[KnowledgeBaseSummary])
def list_knowledge_bases(knowledge_bases: KnowledgeBasesDep) -> list[KnowledgeBaseSummary]:
    return [_summary(info) for info in knowledge_bases.list()]


@router.get(
    "/knowledge-bases/{kb_id}",
    response_model=KnowledgeBasePublic,
    summary="Elements, rules (with citations), documents",
    responses=error_responses(404, 422),
)
def get_knowledge_base(kb_id: str, knowledge_bases: KnowledgeBasesDep) -> KnowledgeBasePublic:
    # an unknown id and a stored base that no longer loads are both not there (404)
    return KnowledgeBasePublic.model_validate(knowledge_bases.load(kb_id))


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


@router.delete(
    "/knowledge-bases/{kb_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    dependencies=[TokenDep],
    summary="Delete an uploaded knowledge base (bundled ones cannot be deleted)",
    responses=error_responses(401, 404, 409, 422),
    response_class=Response,
)
def delete_knowledge_base(kb_id: str, knowledge_bases: KnowledgeBasesDep) -> Response:
    knowledge_bases.delete(kb_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
