"""The FastAPI application: assembles the routers, the store and the job dispatcher."""

from __future__ import annotations

import logging
import math
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from opsynth.service.api.routes import docs, health, knowledge_bases, procedures, scenarios, web
from opsynth.service.jobs import DEFAULT_PIPELINE, Dispatcher, make_backend
from opsynth.service.settings import Settings, get_settings
from opsynth.service.storage import ProcedureNotFoundError, StorageError, Store

logger = logging.getLogger(__name__)


def _json_safe(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats and unknown objects as strings."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else str(obj)
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if obj is None or isinstance(obj, str | int | bool):
        return obj
    return str(obj)


def create_app(
    settings: Settings | None = None,
    pipeline: str = DEFAULT_PIPELINE,
    start_method: str = "spawn",
) -> FastAPI:
    """The app for ``settings``; ``pipeline`` and ``start_method`` are seams for tests."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.resolved_database_url)
        backend = make_backend(
            settings.backend, settings.workers, settings.ray_address, start_method=start_method
        )
        dispatcher = Dispatcher(
            store,
            backend,
            settings.resolved_database_url,
            settings.artifacts_dir,
            pipeline,
            knowledge_dir=settings.knowledge_dir,
        )
        app.state.settings = settings
        app.state.store = store
        app.state.dispatcher = dispatcher
        dispatcher.start()
        logger.info("opsynth service up: database %s", store.engine.url.render_as_string())
        try:
            yield
        finally:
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
    )
    for module in (procedures, scenarios, knowledge_bases, health, web, docs):
        app.include_router(module.router)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # the errors echo the input, which may hold NaN or infinity: make them JSON-safe
        return JSONResponse(status_code=422, content={"detail": _json_safe(exc.errors())})

    @app.exception_handler(ProcedureNotFoundError)
    async def _not_found(_request: Request, exc: ProcedureNotFoundError) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(exc)})

    @app.exception_handler(StorageError)
    async def _storage(_request: Request, exc: StorageError) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(exc)})

    return app
