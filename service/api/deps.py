"""Dependencies shared by the routes, declared once as ``Annotated`` aliases."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from opsynth.service.api.events import EventStreams
from opsynth.service.api.planners import PlannerSlots
from opsynth.service.errors import UnauthorizedError
from opsynth.service.jobs import Dispatcher
from opsynth.service.knowledge_bases import KnowledgeBaseRepository
from opsynth.service.settings import Settings
from opsynth.service.storage import Store


def get_store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


def get_dispatcher(request: Request) -> Dispatcher:
    dispatcher: Dispatcher = request.app.state.dispatcher
    return dispatcher


def get_app_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_knowledge_bases(request: Request) -> KnowledgeBaseRepository:
    repository: KnowledgeBaseRepository = request.app.state.knowledge_bases
    return repository


def get_event_streams(request: Request) -> EventStreams:
    streams: EventStreams = request.app.state.event_streams
    return streams


def get_planner_slots(request: Request) -> PlannerSlots:
    slots: PlannerSlots = request.app.state.planner_slots
    return slots


StoreDep = Annotated[Store, Depends(get_store)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
KnowledgeBasesDep = Annotated[KnowledgeBaseRepository, Depends(get_knowledge_bases)]
EventStreamsDep = Annotated[EventStreams, Depends(get_event_streams)]
PlannerSlotsDep = Annotated[PlannerSlots, Depends(get_planner_slots)]

# Both are optional (auto_error=False): with no OPSYNTH_API_TOKEN set, nothing is needed, and
# the check below says which request lacked the token. OpenAPI shows both as security schemes.
bearer = HTTPBearer(
    auto_error=False,
    scheme_name="bearer",
    description="OPSYNTH_API_TOKEN as `Authorization: Bearer <token>` (writes only)",
)
api_token_header = APIKeyHeader(
    name="X-API-Token",
    auto_error=False,
    scheme_name="apiToken",
    description="OPSYNTH_API_TOKEN in the X-API-Token header (the same token, another header)",
)


def require_token(
    request: Request,
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
    x_api_token: Annotated[str | None, Depends(api_token_header)],
) -> None:
    """When OPSYNTH_API_TOKEN or OPSYNTH_API_TOKENS is set, writes need one of the tokens
    (``Authorization: Bearer`` or X-API-Token); raises :class:`UnauthorizedError` (401)
    otherwise. The matching token's name is kept as ``request.state.token_name``."""
    tokens = settings.tokens
    request.state.token_name = None
    if not tokens:
        return
    given = credentials.credentials if credentials is not None else x_api_token
    # every token is compared (in constant time each), so the time does not tell which matched
    matched = [
        name
        for name, token in sorted(tokens.items())
        if given and secrets.compare_digest(given.encode(), token.encode())
    ]
    if not matched:
        raise UnauthorizedError("this request needs the API token")
    request.state.token_name = matched[0]


TokenDep = Depends(require_token)
