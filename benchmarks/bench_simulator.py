"""Simulator speed: simulated minutes per second of a plant (default the feed section) with PID
running, under its default scenario at the default parameters (the feed section: MAL03 at 1.2).

Run: ``opsynth bench simulator [--plant ID] --json`` (or ``python -m benchmarks.bench_simulator``).
Figures are medians over ``repeats`` runs in this one process; numpy's element-wise kernels
run on one core.
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from opsynth.simulator import FeedSectionModel, Malfunction, MalfunctionKind
from opsynth.simulator.malfunctions import DisturbanceSet
from opsynth.simulator.plants import DEFAULT_PLANT, PlantDefinition, resolve_plant


def _plant_minutes_per_second(
    definition: PlantDefinition, n: int, minutes: int, repeats: int
) -> float:
    rates = []
    malfunctions = definition.scenario(definition.default_scenario).malfunctions()
    for _ in range(repeats):
        plant = definition.plant(n, malfunctions)
        t0 = time.perf_counter()
        for _ in range(minutes):
            plant.advance(1.0)
        rates.append(n * minutes / (time.perf_counter() - t0))
    return statistics.median(rates)


def _lsoda_minutes_per_second(minutes: int, repeats: int) -> float:
    model = FeedSectionModel()
    u = model.normal_inputs(1)
    dist = DisturbanceSet.broadcast([Malfunction(MalfunctionKind.SUPPLY_PRESSURE, 1.2)], 1)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return model.rhs(t, y.reshape(1, -1), u, dist).ravel()

    rates = []
    for _ in range(repeats):
        y = model.normal_state(1).ravel()
        t0 = time.perf_counter()
        for k in range(minutes):  # one solve_ivp call per simulated minute
            sol = solve_ivp(f, (k, k + 1), y, method="LSODA", rtol=1e-6, atol=1e-8)
            y = sol.y[:, -1]
        rates.append(minutes / (time.perf_counter() - t0))
    return statistics.median(rates)


def run(
    repeats: int = 5, minutes: int = 300, plant: PlantDefinition | str | None = None
) -> dict[str, Any]:
    definition = resolve_plant(plant)
    batched = {
        f"n={n}": _plant_minutes_per_second(
            definition, n, minutes if n < 256 else minutes // 5, repeats
        )
        for n in (1, 64, 1024)
    }
    if definition.id == DEFAULT_PLANT:  # the figures as they were before plants had ids
        model = FeedSectionModel()
        return {
            "benchmark": "simulator",
            "scheme": f"fixed-step DCS scan dt={model.params.dt} min: exact lags, Heun plant",
            "scenario": "mal03 magnitude=1.2 step, PID alone",
            "repeats": repeats,
            "sim_minutes_per_second": batched["n=1"],
            "plant_minutes_per_second": batched,
            "lsoda_reference_minutes_per_second": _lsoda_minutes_per_second(60, 3),
        }
    scenario = definition.scenario(definition.default_scenario)
    values = ", ".join(f"{k}={v:g}" for k, v in scenario.resolve().items())
    return {
        "benchmark": "simulator",
        "plant": definition.id,
        "scheme": f"fixed-step scan dt={definition.plant(1).dt} min",
        "scenario": f"{scenario.name} ({values}), PID alone",
        "repeats": repeats,
        "sim_minutes_per_second": batched["n=1"],
        "plant_minutes_per_second": batched,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
