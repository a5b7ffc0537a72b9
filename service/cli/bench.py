"""``opsynth bench``: run a benchmark from ``benchmarks/`` and print its figures."""

from __future__ import annotations

import argparse
import importlib
import sys

from opsynth.service.cli.common import CliError, add_plant_option, plant_from, print_json
from opsynth.simulator.plants import DEFAULT_PLANT

BENCHMARKS = {
    "simulator": "opsynth.benchmarks.bench_simulator",
    "planner": "opsynth.benchmarks.bench_planner",
    "mal03": "opsynth.benchmarks.bench_mal03",
    "vec": "opsynth.benchmarks.bench_vec",
    "jobs": "opsynth.benchmarks.bench_jobs",
    "candidates": "opsynth.benchmarks.bench_candidates",
    "reuse": "opsynth.benchmarks.bench_reuse",
    "when": "opsynth.benchmarks.bench_when",
    "ablation": "opsynth.benchmarks.bench_ablation",
}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("bench", help="run a benchmark (JSON figures)")
    p.add_argument("name", choices=sorted(BENCHMARKS), help="what to measure")
    add_plant_option(p)
    p.add_argument(
        "--kb",
        default=None,
        help="bench planner only: vam-plant = diagnosis and planning per whole-plant scenario",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output (the default)")
    p.set_defaults(handler=run)


# the benchmarks that run on any plant (the others are the feed section's MAL03 experiment)
PLANT_BENCHMARKS = frozenset({"simulator"})
# the benchmarks that run on one other plant only (the whole-plant ablation needs vam-plant)
ONE_PLANT_BENCHMARKS = {"ablation": "vam-plant"}


def run(args: argparse.Namespace) -> int:
    plant = plant_from(args)
    module = importlib.import_module(BENCHMARKS[args.name])
    if args.kb is not None:
        if args.name != "planner" or args.kb != module.WHOLE_PLANT:
            raise CliError(f"--kb {args.kb!r}: only `bench planner --kb vam-plant` is defined")
        print_json(module.run_whole_plant())
        return 0
    if args.name in ONE_PLANT_BENCHMARKS:
        only = ONE_PLANT_BENCHMARKS[args.name]
        if plant.id != only:
            raise CliError(f"--plant {plant.id!r}: `bench {args.name}` runs on --plant {only} only")
        print(f"opsynth bench {args.name}: budget {module.budget()}", file=sys.stderr, flush=True)
        print_json(module.run(plant=plant))
        return 0
    if args.name in PLANT_BENCHMARKS:
        print_json(module.run(plant=plant))
        return 0
    if plant.id != DEFAULT_PLANT:
        raise CliError(f"--plant {args.plant!r}: `bench {args.name}` runs on {DEFAULT_PLANT} only")
    print_json(module.run())
    return 0
