"""``opsynth plants``: every plant model this installation has (entry-point group
``opsynth.plants``), with its scenarios, signals and controllers."""

from __future__ import annotations

import argparse
from typing import Any

from opsynth.service.cli.common import format_table, print_json
from opsynth.simulator.plants import PlantError, get_plant, plant_entries


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("plants", help="list the plant models (simulators)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def describe() -> list[dict[str, Any]]:
    """One entry per declared plant; a plant that does not load has ``error`` instead."""
    out: list[dict[str, Any]] = []
    for entry in plant_entries():
        row: dict[str, Any] = {
            "id": entry.id,
            "target": entry.target,
            "package": entry.distribution,
        }
        try:
            d = get_plant(entry.id)
        except PlantError as exc:
            out.append({**row, "error": str(exc)})
            continue
        row.update(
            title=d.title,
            description=d.description,
            default_scenario=d.default_scenario,
            scenarios=list(d.scenarios),
            signals=len(d.signals),
            settable=[s.tag for s in d.settable()],
            controllers=[c.id for c in d.controllers],
            reward_tag=d.reward_tag,
        )
        out.append(row)
    return out


def _controllers(ids: list[str], shown: int = 4) -> str:
    """The controllers for the table: all of a few, else the count and the first ones
    (``--json`` lists them all)."""
    if len(ids) <= shown:
        return ", ".join(ids)
    return f"{len(ids)}: {', '.join(ids[:shown])}, ..."


def run(args: argparse.Namespace) -> int:
    plants = describe()
    if args.json:
        print_json(plants)
        return 0
    rows = [
        [
            p["id"],
            p.get("title", f"(does not load: {p.get('error')})"),
            len(p.get("scenarios", ())),
            p.get("signals", ""),
            _controllers(p.get("controllers", [])),
            p["package"] or "built in",
        ]
        for p in plants
    ]
    headers = ["id", "title", "scenarios", "signals", "controllers", "package"]
    print(format_table(headers, rows))
    return 0
