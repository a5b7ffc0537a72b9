"""``opsynth simulate``: run a scenario with the plant's PID alone."""

from __future__ import annotations

import argparse

from opsynth.service.cli.common import (
    CliError,
    add_plant_option,
    format_table,
    parse_key_values,
    plant_from,
    print_json,
)
from opsynth.service.serialization import dump
from opsynth.simulator import ScenarioError, SimulationError, simulate


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("simulate", help="simulate a scenario under PID control alone")
    p.add_argument("--scenario", required=True, help="scenario name (see `opsynth scenarios`)")
    add_plant_option(p)
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="scenario parameter")
    p.add_argument("--minutes", type=int, default=30, help="minutes after the procedure start")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    params = parse_key_values(args.param, "--param")
    if args.minutes < 1 or args.minutes > 24 * 60:
        raise CliError(f"--minutes {args.minutes}: must be between 1 and 1440")
    plant = plant_from(args)
    try:
        result = simulate(args.scenario, params, minutes=args.minutes, plant=plant)
    except (ScenarioError, SimulationError) as exc:
        raise CliError(str(exc)) from exc
    if args.json:
        print_json(dump(result, exclude={"history"}))
        return 0
    values = ", ".join(f"{k}={v:g}" for k, v in result.scenario.params.items())
    print(f"scenario {result.scenario.name} ({values}); PID alone, set points at normal")
    shown = plant.overview_tags
    headers = ["t_min"] + [f"{t} [{plant.signal(t).unit}]" for t in shown] + ["reward"]
    rows = []
    for k, t in enumerate(result.t_min):
        r = f"{result.reward.per_step[k - 1]:.3f}" if k > 0 else ""
        rows.append([f"{t:g}"] + [f"{result.signals[tag][k]:.4g}" for tag in shown] + [r])
    print(format_table(headers, rows))
    print(f"cumulative seed reward: {result.total_reward:.2f} of {len(result.reward.per_step)}")
    if result.tripped:
        print(f"TRIP at t = {result.trip_min:.2f} min")
    return 0
