"""The FastAPI application: assembles the routers, the store and the job dispatcher."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.routing import APIRoute

from opsynth.service.api.errors import register_error_handlers
from opsynth.service.api.events import EventStreams
from opsynth.service.api.limits import BodyLimitMiddleware, BodyLimits
from opsynth.service.api.middleware import RequestContextMiddleware, TrustedHostMiddleware
from opsynth.service.api.planners import PlannerSlots
from opsynth.service.api.routes import (
    docs,
    health,
    knowledge_bases,
    metrics,
    procedures,
    scenarios,
    web,
)
from opsynth.service.jobs import Dispatcher, Liveness, Retention, make_backend
from opsynth.service.knowledge_bases import KnowledgeBaseRepository, UploadLimits
from opsynth.service.settings import Settings, get_settings
from opsynth.service.storage import Store

logger = logging.getLogger(__name__)


def operation_id(route: APIRoute) -> str:
    """An operation's OpenAPI id: its route's name (the endpoint function's name)."""
    return route.name


def create_app(settings: Settings | None = None, pipeline: str | None = None) -> FastAPI:
    """The app for ``settings``; ``pipeline`` (``module:function`` or ``file.py:function``,
    None for the real pipeline) is a seam for tests."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.resolved_database_url)
        backend = make_backend(
            settings.backend,
            settings.workers,
            settings.ray_address,
            start_method=settings.start_method,
        )
        dispatcher = Dispatcher(
            store,
            backend,
            settings.resolved_database_url,
            settings.artifacts_dir,
            pipeline,
            knowledge_dir=settings.knowledge_dir,
            liveness=Liveness.from_settings(settings),
            retention=Retention.from_settings(settings),
            cache_dir=settings.resolved_cache_dir,
        )
        app.state.settings = settings
        app.state.store = store
        app.state.knowledge_bases = knowledge_repository(settings)
        app.state.knowledge_bases.remove_stale_staging()
        app.state.dispatcher = dispatcher
        dispatcher.start()
        logger.info("opsynth service up: database %s", store.engine.url.render_as_string())
        try:
            yield
        finally:
            app.state.event_streams.close()  # a server that did not close them already
            dispatcher.stop()
            store.engine.dispose()

    app = FastAPI(
        title="opsynth",
        description="Operation procedures for chemical-plant malfunctions, with explanations.",
        version="0.1.0",
        lifespan=lifespan,
        # /docs is routes/docs.py: Swagger UI from packaged files, not from a CDN
        docs_url=None,
        redoc_url=None,
        generate_unique_id_function=operation_id,
    )
    # here, not in the lifespan: the server's stop (cli/serve.py) closes them before the
    # lifespan ends
    app.state.event_streams = EventStreams(settings.max_event_streams, settings.event_keepalive_s)
    app.state.planner_slots = PlannerSlots(settings.max_planner_processes)
    for module in (procedures, scenarios, knowledge_bases, health, metrics, web, docs):
        app.include_router(module.router)

    register_error_handlers(app)
    # the last added runs first: every request gets its id (and its access record), then the
    # host check, then the body limits
    app.add_middleware(
        BodyLimitMiddleware,
        limits=BodyLimits(
            body_bytes=settings.max_body_bytes,
            upload_bytes=settings.max_upload_body_bytes,
            json_depth=settings.max_json_depth,
        ),
    )
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=settings.allowed_hosts)
    app.add_middleware(RequestContextMiddleware)
    return app


def knowledge_repository(settings: Settings) -> KnowledgeBaseRepository:
    """The app's knowledge-base repository: the uploaded bases' folder and upload limits."""
    limits = UploadLimits(
        files=settings.max_upload_files,
        file_bytes=settings.max_upload_file_bytes,
        base_bytes=settings.max_upload_base_bytes,
        bases=settings.max_uploaded_bases,
    )
    return KnowledgeBaseRepository(settings.knowledge_dir, limits)
