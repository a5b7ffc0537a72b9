"""GET /metrics: Prometheus text format (the metrics are listed in opsynth.service.metrics)."""

from __future__ import annotations

from fastapi import APIRouter, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest

from opsynth.service.api.deps import DispatcherDep, StoreDep
from opsynth.service.metrics import StoreCollector

router = APIRouter(tags=["health"])


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text"}},
)
def metrics(store: StoreDep, dispatcher: DispatcherDep) -> Response:
    """Queue depth, running jobs, stage and job durations, failures by reason."""
    registry = CollectorRegistry(auto_describe=False)
    registry.register(
        StoreCollector(store, len(dispatcher.backend.active()), dispatcher.backend.capacity)
    )
    return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
