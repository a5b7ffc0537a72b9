"""``opsynth scenarios``: every scenario of a plant with its description, parameters and their
ranges."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from opsynth.service.cli.common import add_plant_option, format_table, plant_from, print_json

if TYPE_CHECKING:
    from opsynth.simulator.plants import ScenarioLike


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("scenarios", help="list the malfunction scenarios")
    add_plant_option(p)
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def as_json(scenario: ScenarioLike) -> dict[str, Any]:
    """A scenario as ``GET /scenarios`` gives it (``ScenarioPublic``; a test checks the two
    agree), built here so that listing scenarios does not import the service's models."""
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
    }


def run(args: argparse.Namespace) -> int:
    scenarios = plant_from(args).scenarios
    if args.json:
        print_json([as_json(s) for s in scenarios.values()])
        return 0
    for s in scenarios.values():
        print(f"{s.name}: {s.title}")
        print(f"  {s.description}")
        rows = [
            [p.name, f"{p.lo:g}..{p.hi:g}", f"{p.default:g}", p.unit, p.description]
            for p in s.params
        ]
        table = format_table(["param", "range", "default", "unit", "meaning"], rows)
        print("\n".join("  " + line for line in table.splitlines()))
        print()
    return 0
