"""Dynamic simulator of the VAM raw-material feed section (vaporizer V130, PC130, LC130)."""

from opsynth.simulator.errors import IntegrationError, ScenarioError, SetpointError, SimulationError
from opsynth.simulator.feed_section import FeedSectionModel, FeedSectionParams
from opsynth.simulator.malfunctions import Malfunction, MalfunctionKind
from opsynth.simulator.plant import Mode, Plant, PlantSnapshot
from opsynth.simulator.plants import (
    PlantDefinition,
    PlantError,
    RunningPlant,
    available_plants,
    get_plant,
)
from opsynth.simulator.run import SimulationResult, prepare, seed_reward, simulate
from opsynth.simulator.scenarios import SCENARIOS, Scenario, get_scenario
from opsynth.simulator.signals import FEED_SECTION_SIGNALS, SIGNALS_BY_TAG, Signal, SignalKind

__all__ = [
    "FEED_SECTION_SIGNALS",
    "SCENARIOS",
    "SIGNALS_BY_TAG",
    "FeedSectionModel",
    "FeedSectionParams",
    "IntegrationError",
    "Malfunction",
    "MalfunctionKind",
    "Mode",
    "Plant",
    "PlantDefinition",
    "PlantError",
    "PlantSnapshot",
    "RunningPlant",
    "Scenario",
    "ScenarioError",
    "SetpointError",
    "Signal",
    "SignalKind",
    "SimulationError",
    "SimulationResult",
    "available_plants",
    "get_plant",
    "get_scenario",
    "prepare",
    "seed_reward",
    "simulate",
]
