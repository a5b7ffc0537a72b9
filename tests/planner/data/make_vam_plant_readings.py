"""Regenerate ``vam_plant_readings.json``: each whole-plant scenario's readings at the minute
the operator looks and the measurements frozen then
(``opsynth.benchmarks.bench_planner.scenario_readings``), for the tests.

Run from the repository: ``python tests/planner/data/make_vam_plant_readings.py`` (about a
minute: 19 scenarios of 30 plant minutes each).
"""

from __future__ import annotations

import json
from pathlib import Path

from opsynth.benchmarks.bench_planner import WHOLE_PLANT, scenario_readings, simulate_whole_plant
from opsynth.knowledge import load_knowledge_base
from opsynth.simulator.plants import resolve_plant
from opsynth.simulator.vam.signals import SIGNALS_BY_TAG

PATH = Path(__file__).with_name("vam_plant_readings.json")


def main() -> None:
    kb = load_knowledge_base(WHOLE_PLANT, known_tags=SIGNALS_BY_TAG)
    out = {}
    normal = simulate_whole_plant("normal")
    for name in sorted(n for n in resolve_plant(WHOLE_PLANT).scenarios if n != "normal"):
        look, readings, frozen = scenario_readings(name, kb, normal)
        out[name] = {"look_min": look, "readings": readings, "frozen": list(frozen)}
    PATH.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
