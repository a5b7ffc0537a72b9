"""GET /scenarios."""

from __future__ import annotations

from fastapi import APIRouter

from opsynth.service.models import ScenarioPublic
from opsynth.simulator import SCENARIOS

router = APIRouter(tags=["scenarios"])


@router.get("/scenarios", summary="Every scenario with its parameters and their ranges")
def list_scenarios() -> list[ScenarioPublic]:
    return [ScenarioPublic.model_validate(s) for s in SCENARIOS.values()]
