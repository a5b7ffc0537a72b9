"""GET /scenarios."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from opsynth.simulator import SCENARIOS

router = APIRouter(tags=["scenarios"])


@router.get("/scenarios", summary="Every scenario with its parameters and their ranges")
def list_scenarios() -> list[dict[str, Any]]:
    return [s.to_dict() for s in SCENARIOS.values()]
