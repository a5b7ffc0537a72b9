"""GET /health, /health/live and /health/ready.

``/health/live`` answers as long as the server process serves requests (a liveness probe:
restart the server when it fails). ``/health/ready`` and ``/health`` also check that the
database answers and that the dispatcher, which hands queued jobs to the workers, is running;
when either is not, they answer 503 with the reasons (a readiness probe: send no traffic).
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import text
from sqlalchemy.exc import SQLAlchemyError

from opsynth.service.api.deps import DispatcherDep, SettingsDep, StoreDep
from opsynth.service.jobs import Dispatcher
from opsynth.service.models import Health, Liveness
from opsynth.service.storage import Store

router = APIRouter(tags=["health"])
logger = logging.getLogger(__name__)

NOT_READY: dict[int | str, dict[str, Any]] = {
    503: {"model": Health, "description": "the database or the workers are not usable"}
}


def _problems(store: Store, dispatcher: Dispatcher) -> list[str]:
    problems = []
    try:
        with store.engine.connect() as conn:
            conn.execute(text("SELECT 1"))
    except SQLAlchemyError as exc:
        logger.warning("health: the database does not answer: %s", type(exc).__name__)
        problems.append(f"database: {type(exc).__name__} (see the server log)")
    if not dispatcher.running:
        problems.append("workers: the job dispatcher is not running")
    return problems


def _health(store: Store, dispatcher: Dispatcher, workers: int) -> JSONResponse | Health:
    problems = _problems(store, dispatcher)
    body = Health(
        status="not ready" if problems else "ok",
        database=store.engine.dialect.name,
        workers=workers,
        active_jobs=len(dispatcher.backend.active()),
        problems=problems,
    )
    if problems:
        return JSONResponse(body.model_dump(), status_code=503)
    return body


@router.get("/health", response_model=Health, responses=NOT_READY)
def health(
    store: StoreDep, dispatcher: DispatcherDep, settings: SettingsDep
) -> JSONResponse | Health:
    """The service's state: database, workers, running jobs (503 when not usable)."""
    return _health(store, dispatcher, settings.workers)


@router.get("/health/ready", response_model=Health, responses=NOT_READY)
def readiness(
    store: StoreDep, dispatcher: DispatcherDep, settings: SettingsDep
) -> JSONResponse | Health:
    """Readiness: 200 when the database answers and the dispatcher runs, else 503."""
    return _health(store, dispatcher, settings.workers)


@router.get("/health/live", response_model=Liveness)
def liveness() -> Liveness:
    """Liveness: 200 while the server process serves requests (checks nothing else)."""
    return Liveness(status="live")
