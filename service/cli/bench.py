"""``opsynth bench``: run a benchmark from ``benchmarks/`` and print its figures."""

from __future__ import annotations

import argparse
import importlib

from opsynth.service.cli.common import print_json

BENCHMARKS = {
    "simulator": "opsynth.benchmarks.bench_simulator",
    "planner": "opsynth.benchmarks.bench_planner",
    "mal03": "opsynth.benchmarks.bench_mal03",
    "vec": "opsynth.benchmarks.bench_vec",
    "jobs": "opsynth.benchmarks.bench_jobs",
}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("bench", help="run a benchmark (JSON figures)")
    p.add_argument("name", choices=sorted(BENCHMARKS), help="what to measure")
    p.add_argument("--json", action="store_true", help="machine-readable output (the default)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(BENCHMARKS[args.name])
    print_json(module.run())
    return 0
