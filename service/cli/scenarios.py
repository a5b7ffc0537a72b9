"""``opsynth scenarios``: every scenario of a plant with its description, parameters and their
ranges."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from opsynth.service.cli.common import add_plant_option, format_table, plant_from, print_json

if TYPE_CHECKING:
    from opsynth.simulator.plants import PlantDefinition, ScenarioLike


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("scenarios", help="list the malfunction scenarios")
    add_plant_option(p)
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def as_json(scenario: ScenarioLike, plant: PlantDefinition) -> dict[str, Any]:
    """A scenario of ``plant`` as ``GET /scenarios`` gives it (``ScenarioPublic``; a test
    checks the two agree), built here so that listing scenarios does not import the service's
    models."""
    from opsynth.simulator.plants import scenario_objective

    target, why = scenario_objective(plant, scenario.name)
    return {
        "name": scenario.name,
        "title": scenario.title,
        "description": scenario.description,
        "params": [
            {
                "name": p.name,
                "min": p.lo,
                "max": p.hi,
                "default": p.default,
                "unit": p.unit,
                "description": p.description,
            }
            for p in scenario.params
        ],
        "target": target,
        "target_why": why,
    }


def run(args: argparse.Namespace) -> int:
    from opsynth.simulator.plants import scenario_objective

    plant = plant_from(args)
    scenarios = plant.scenarios
    if args.json:
        print_json([as_json(s, plant) for s in scenarios.values()])
        return 0
    for s in scenarios.values():
        print(f"{s.name}: {s.title}")
        print(f"  {s.description}")
        target, why = scenario_objective(plant, s.name)
        print(f"  holds {target}: {why}")
        rows = [
            [p.name, f"{p.lo:g}..{p.hi:g}", f"{p.default:g}", p.unit, p.description]
            for p in s.params
        ]
        table = format_table(["param", "range", "default", "unit", "meaning"], rows)
        print("\n".join("  " + line for line in table.splitlines()))
        print()
    return 0
