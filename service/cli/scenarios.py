"""``opsynth scenarios``: every scenario of a plant with its description, parameters and their
ranges."""

from __future__ import annotations

import argparse

from opsynth.service.cli.common import add_plant_option, format_table, plant_from, print_json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("scenarios", help="list the malfunction scenarios")
    add_plant_option(p)
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenarios = plant_from(args).scenarios
    if args.json:
        from opsynth.service.models import ScenarioPublic

        print_json([ScenarioPublic.model_validate(s).model_dump() for s in scenarios.values()])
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
