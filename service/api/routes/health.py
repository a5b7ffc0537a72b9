"""GET /health."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from opsynth.service.api.deps import DispatcherDep, SettingsDep, StoreDep
from opsynth.service.models import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(store: StoreDep, dispatcher: DispatcherDep, settings: SettingsDep) -> Health:
    with store.engine.connect() as conn:
        conn.execute(text("SELECT 1"))
    return Health(
        status="ok",
        database=store.engine.dialect.name,
        workers=settings.workers,
        active_jobs=len(dispatcher.backend.active()),
    )
