"""GET /plants, and a plant's scenarios and signal table (GET /scenarios, GET /signals)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from opsynth.service.api.errors import error_responses
from opsynth.service.errors import InvalidInputError
from opsynth.service.models import PlantPublic, ScenarioPublic
from opsynth.simulator.plants import (
    DEFAULT_PLANT,
    PlantDefinition,
    PlantError,
    get_plant,
    plant_entries,
)
from opsynth.simulator.signals import Signal

router = APIRouter(tags=["scenarios"])

PlantQuery = Annotated[
    str,
    Query(description="plant model id, see GET /plants", examples=[DEFAULT_PLANT]),
]


def _plant(plant_id: str) -> PlantDefinition:
    try:
        return get_plant(plant_id)
    except PlantError as exc:
        raise InvalidInputError(("query", "plant"), str(exc)) from exc


@router.get("/plants", summary="Every plant model of this installation (loadable ones)")
def list_plants() -> list[PlantPublic]:
    out = []
    for entry in plant_entries():
        try:
            definition = get_plant(entry.id)
        except PlantError:  # a broken or doubly declared plug-in: `opsynth plants` says why
            continue
        out.append(PlantPublic.of(definition, entry.distribution))
    return out


@router.get(
    "/scenarios",
    summary="Every scenario of a plant with its parameters and their ranges",
    responses=error_responses(422),
)
def list_scenarios(plant: PlantQuery = DEFAULT_PLANT) -> list[ScenarioPublic]:
    definition = _plant(plant)
    return [ScenarioPublic.of(s, definition) for s in definition.scenarios.values()]


@router.get("/signals", summary="A plant's signal table", responses=error_responses(422))
def signals(plant: PlantQuery = DEFAULT_PLANT) -> list[Signal]:
    return list(_plant(plant).signals)
