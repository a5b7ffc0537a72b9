"""Simulator speed: simulated minutes per second of a plant (default the feed section) with PID
running, under its default scenario at the default parameters (the feed section: MAL03 at 1.2).

Run: ``opsynth bench simulator [--plant ID] --json`` (or ``python -m benchmarks.bench_simulator
[--plant ID]``). Figures are medians over ``repeats`` runs in this one process; numpy's
element-wise kernels run on one core.

``vam-plant`` (the whole VAM plant, ``opsynth.simulator.vam``) is measured on its integration
scheme directly (:func:`vam_closed_loop`): W3's steady state closed loop, the 1-s loops as
continuous PI integrated with the plant (298 states), the analyser loops discrete, ROS2 at
h = 1 min with a finite-difference Jacobian (106 colours) refreshed every 10 steps and the
batch's stage matrices as one block-diagonal sparse LU; and against ``solve_ivp`` (BDF with
the Jacobian's sparsity) on one plant, with the discrete loops updated every minute. When the
running plant ``vam-plant`` loads (``opsynth plants``), its ``advance`` is measured too, alone
and with a set value written to every row every minute (as the agent does), per second of wall
time and per second of CPU time (``time.process_time``: on a machine shared with other jobs
the wall-time figures can be several times lower). ``python -m benchmarks.bench_simulator
--plant vam-plant --running-plant-only`` gives those figures alone (minutes instead of the
scheme table's quarter of an hour).
"""

from __future__ import annotations

import functools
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
    if plant == VAM_PLANT or getattr(plant, "id", None) == VAM_PLANT:
        return run_vam_plant(repeats=min(repeats, 3))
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


# ----------------------------------------------------------------------------- the whole plant
VAM_PLANT = "vam-plant"
_NX = 246


class _ClosedLoopRhs:
    """f(X) of the plant with its continuous loops, X = [246 plant states | 52 loop states],
    for n plants; any multiple of n rows (stacked Jacobian colours) tiles the held inputs."""

    def __init__(self, cstate: Any, d: Any, aux: Any, t: float) -> None:
        self.cstate, self.d, self.aux, self.t = cstate, d, aux, t
        self.n = cstate.integral.shape[0]
        self._tiled: dict[int, tuple[Any, Any, Any]] = {1: (cstate, d, aux)}

    def inputs(self, k: int) -> tuple[Any, Any, Any]:
        from opsynth.simulator.vam import control, model

        if k not in self._tiled:
            cs, d, aux = self._tiled[1]

            def tile(a: Any) -> Any:
                return None if a is None else np.concatenate([a] * k, axis=0)

            self._tiled[k] = (
                control.ControllerState(*[tile(a) for a in cs]),
                model.Disturbances(*[tile(a) for a in vars(d).values()]),
                model.Aux(*[tile(a) for a in aux]),
            )
        return self._tiled[k]

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from opsynth.simulator.vam import control, model

        cs, d, aux = self.inputs(x.shape[0] // self.n)
        z = x[:, _NX:]
        r = model.rhs(x[:, :_NX], control.continuous_mv(z, cs), d, aux, self.t)
        dz = control.continuous_rhs(z, r.measurements, cs)
        return np.concatenate([r.dx, dz], axis=1), r.measurements

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(x)[0]


@functools.cache
def vam_pattern() -> Any:
    """The closed-loop Jacobian's structure (two probes at W3's steady state) and colouring."""
    from opsynth.simulator.vam import integrate

    x, d, aux, cs = _vam_start(1)
    f = _ClosedLoopRhs(cs, d, aux, 0.0)
    scale = np.maximum(np.abs(x[0]), 1e-3)
    sparsity = integrate.sparsity_from_samples(f, x, n_probes=2, scale=scale)
    return integrate.JacobianPattern.from_sparsity(sparsity)


SETPOINT_STEPS: dict[str, float] = {"TC140": 161.0, "TC205": 111.0, "AC200": 0.10}
"""The transient the accuracy figures use: reactor exit T +1.8 degC, column tray-5 T +1 degC,
column bottoms H2O 9.344 -> 10 % (as helper E's column comparison), at t = 0."""


def _vam_start(
    n: int, setpoints: dict[str, float] | None = None
) -> tuple[np.ndarray, Any, Any, Any]:
    from opsynth.simulator.vam import control, model, steady

    x = steady.states(n)
    u = steady.mvs(n)
    d = model.Disturbances.none(n)
    aux = model.initial_aux(x, u)
    r = model.rhs(x, u, d, aux)
    cs = control.init_state(n, r.measurements, u)
    for loop, value in (setpoints or {}).items():
        cs = control.set_setpoint(cs, loop, value)
    return np.concatenate([x, control.pack(cs)], axis=1), d, r.aux_next, cs


def vam_closed_loop(
    n: int,
    minutes: int,
    h: float = 1.0,
    jacobian_every: int = 10,
    setpoints: dict[str, float] | None = None,
    reuse_readings: bool = False,
) -> tuple[np.ndarray, float, int]:
    """Run n whole plants closed loop from W3's steady state for ``minutes``; returns the final
    [plant | loop] states (n, 298), the wall time of the run and the RHS calls (batch-sized).

    Per step of h from t: the plant's readings at t (one RHS), the discrete loops
    (``control.step(..., continuous=True)``), then one ROS2 step (two RHS; the Jacobian every
    ``jacobian_every`` steps, its non-zeros by coloured finite differences in stacked calls,
    then one block-diagonal SuperLU for the batch).

    ``reuse_readings``: between Jacobian refreshes the first stage takes the derivative of the
    readings' evaluation (the MVs before this step's discrete update: analyser outputs and
    loop 5's tracked set point enter from the second stage on), so two RHS per step, not
    three. Measured on the set-point transient: as accurate at h = 1 min (1.5e-4 of the MV
    ranges against 1.6e-4); 7e-4 at h = 2 min (4e-4 with three).
    """
    from opsynth.simulator.vam import control, integrate

    pattern = vam_pattern()
    x, d, aux, cs = _vam_start(n, setpoints)
    scale = np.maximum(np.abs(x), 1e-3)
    steps = round(minutes / h)
    stage = None
    calls = 0
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * h
        fx_readings, meas = _ClosedLoopRhs(cs, d, aux, t).evaluate(x)
        cs, _ = control.step(cs, meas, t, h, continuous=True)
        f = _ClosedLoopRhs(cs, d, aux, t)
        refresh = k % jacobian_every == 0
        if reuse_readings and not refresh:
            fx = fx_readings
            calls += 1
        else:
            fx = f(x)
            calls += 2
        if refresh:
            values = integrate.fd_jacobian_values(f, x, pattern, fx, scale=scale, stack=True)
            stage = integrate.sparse_stage_matrix(values, pattern, h)
            calls += pattern.n_groups
        assert stage is not None
        x = integrate.ros2_step(f, x, stage, fx, step=k + 1)
        calls += 1
        cs = control.unpack(cs, x[:, _NX:])
    return x, time.perf_counter() - t0, calls


def _vam_reference(
    minutes: int, setpoints: dict[str, float] | None = None, rtol: float = 1e-6
) -> tuple[np.ndarray, float, int]:
    """One plant with solve_ivp (BDF, the Jacobian's sparsity), the discrete loops every 1 min."""
    from opsynth.simulator.vam import control, integrate

    pattern = vam_pattern()
    x, d, aux, cs0 = _vam_start(1, setpoints)
    state = {"cs": cs0}

    def make_f(t: float, xk: np.ndarray) -> Any:
        xb = xk.reshape(1, -1)
        _, meas = _ClosedLoopRhs(state["cs"], d, aux, t).evaluate(xb)
        cs, _ = control.step(state["cs"], meas, t, 1.0, continuous=True)
        state["cs"] = cs
        return _ClosedLoopRhs(cs, d, aux, t)

    t0 = time.perf_counter()
    sol = integrate.reference_piecewise(
        make_f,
        x[0],
        np.arange(minutes + 1, dtype=np.float64),
        method="BDF",
        rtol=rtol,
        atol=rtol * 1e-2 * np.maximum(np.abs(x[0]), 1e-3),
        pattern=pattern,
    )
    return sol.x[-1], time.perf_counter() - t0, sol.n_rhs


VAM_SCHEMES: dict[str, tuple[float, int, bool]] = {
    "h=1 J/10": (1.0, 10, False),
    "h=1 J/10, 2 RHS": (1.0, 10, True),
    "h=2 J/15": (2.0, 15, False),
    "h=5 J/6": (5.0, 6, False),
}
"""Fixed-step schemes measured: step (min), Jacobian refresh (steps), readings reused as the
first stage (``vam_closed_loop``). The first is the one validated against W3s's 1-s run
(helper E: within 2e-3 of every MV range over 60 min) and the running plant's."""


def run_vam_plant(repeats: int = 3) -> dict[str, Any]:
    from opsynth.simulator.vam import control

    pattern = vam_pattern()
    sizes = (1, 64, 1024)
    table = control.default_loop_table()
    cs0 = _vam_start(1, SETPOINT_STEPS)[3]
    span = (table.u_hi - table.u_lo)[table.mv_loop]

    def mvs(x: np.ndarray) -> np.ndarray:
        return control.continuous_mv(x[:, _NX:], cs0, table)

    accuracy_minutes = 30
    ref_x, ref_wall, ref_calls = _vam_reference(accuracy_minutes, SETPOINT_STEPS)
    ref_mv = mvs(ref_x[None])
    moved = float(np.max(np.abs(ref_mv - mvs(_vam_start(1, SETPOINT_STEPS)[0])) / span))
    schemes: dict[str, Any] = {}
    for name, (h, every, reuse) in VAM_SCHEMES.items():
        rates: dict[str, float] = {}
        calls: dict[str, float] = {}
        for n in sizes:
            minutes = 10 if (n >= 1024 and h < 2) else 30
            runs = [
                vam_closed_loop(n, minutes, h, every, SETPOINT_STEPS, reuse) for _ in range(repeats)
            ]
            rates[f"n={n}"] = statistics.median(n * minutes / wall for _, wall, _ in runs)
            calls[f"n={n}"] = runs[0][2] / minutes
        x30, _, _ = vam_closed_loop(1, accuracy_minutes, h, every, SETPOINT_STEPS, reuse)
        rel = np.abs(x30[0, :_NX] - ref_x[:_NX]) / np.maximum(np.abs(ref_x[:_NX]), 1e-2)
        schemes[name] = {
            "step_min": h,
            "jacobian_every_steps": every,
            "readings_reused_as_first_stage": reuse,
            "plant_minutes_per_second": rates,
            "rhs_evaluations_per_simulated_minute": calls["n=1"],
            "max_mv_error_fraction_of_range_at_30_min": float(
                np.max(np.abs(mvs(x30) - ref_mv) / span)
            ),
            "max_state_error_relative_at_30_min": float(rel.max()),
        }
    headline = schemes[next(iter(VAM_SCHEMES))]
    ref_rates = []
    for _ in range(repeats):
        _, wall, _ = _vam_reference(10, SETPOINT_STEPS)
        ref_rates.append(10 / wall)
    out: dict[str, Any] = {
        "benchmark": "simulator",
        "plant": VAM_PLANT,
        "scheme": (
            f"ROS2 (W-method) {next(iter(VAM_SCHEMES))}: 246 plant + 52 continuous-loop "
            f"states, analyser loops discrete; FD Jacobian ({pattern.n_groups} colours, "
            f"{int(pattern.sparsity.sum())} non-zeros, stacked), block-diagonal SuperLU for "
            "the batch; per step one RHS for the readings and two for ROS2"
        ),
        "scenario": (
            "W3 steady state, closed loop, set points stepped at t = 0: "
            + ", ".join(f"{k} -> {v:g}" for k, v in SETPOINT_STEPS.items())
            + f" (MVs move up to {moved:.3f} of their range in 30 min)"
        ),
        "repeats": repeats,
        "sim_minutes_per_second": headline["plant_minutes_per_second"]["n=1"],
        "plant_minutes_per_second": headline["plant_minutes_per_second"],
        "schemes": schemes,
        "solve_ivp_reference": {
            "method": "BDF, rtol 1e-6, atol 1e-8 x state scale, jac_sparsity, one plant, the "
            "discrete loops every 1 min (integrate.reference_piecewise)",
            "plant_minutes_per_second_n1": statistics.median(ref_rates),
            "rhs_evaluations_per_simulated_minute": ref_calls / accuracy_minutes,
            "scaling": "one plant per solve_ivp call (no batching): n plants take n times "
            "as long, so plant-minutes/s stays at the n=1 figure",
            "wall_s_for_the_30_min_accuracy_run": ref_wall,
        },
    }
    out["running_plant"] = _vam_running_plant(repeats)
    return out


AGENT_TAG = "TC131.SV"
"""The set value the agent-like run writes every minute (its current value, every row)."""


def _agent_minutes_per_second(
    definition: PlantDefinition,
    n: int,
    minutes: int,
    repeats: int,
    clock: Any = time.perf_counter,
    agent: bool = True,
) -> float:
    """As ``_plant_minutes_per_second``, with a set value written to every row before each
    minute, as the agent's ``EpisodeBatch.set_values`` does (``agent=False``: without), timed
    by ``clock`` (``time.process_time``: CPU seconds, less disturbed by other jobs)."""
    rates = []
    malfunctions = definition.scenario(definition.default_scenario).malfunctions()
    for _ in range(repeats):
        plant = definition.plant(n, malfunctions)
        t0 = clock()
        for _ in range(minutes):
            if agent:
                plant.set(AGENT_TAG, plant.read([AGENT_TAG])[AGENT_TAG])
            plant.advance(1.0)
        rates.append(n * minutes / (clock() - t0))
    return statistics.median(rates)


def _vam_running_plant(repeats: int) -> dict[str, Any]:
    try:
        definition = resolve_plant(VAM_PLANT)
    except Exception as exc:  # not registered (yet) or does not load
        return {"available": False, "reason": str(exc)}
    sizes = ((1, 30), (64, 30), (1024, 10))
    rates = {
        f"n={n}": _plant_minutes_per_second(definition, n, mins, repeats) for n, mins in sizes
    }  # (its advance(1.0) per simulated minute: whatever scheme the plant uses)
    agent = {f"n={n}": _agent_minutes_per_second(definition, n, mins, repeats) for n, mins in sizes}
    cpu = time.process_time
    return {
        "available": True,
        "dt": definition.plant(1).dt,
        "plant_minutes_per_second": rates,
        "plant_minutes_per_second_set_value_written_every_minute": agent,
        "plant_minutes_per_cpu_second": {
            f"n={n}": _agent_minutes_per_second(definition, n, m, repeats, cpu, agent=False)
            for n, m in sizes
        },
        "plant_minutes_per_cpu_second_set_value_written_every_minute": {
            f"n={n}": _agent_minutes_per_second(definition, n, m, repeats, cpu) for n, m in sizes
        },
    }


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--plant", default=None, help="plant id (default the feed section)")
    parser.add_argument(
        "--running-plant-only",
        action="store_true",
        help="vam-plant: only the running plant's figures (minutes, not the scheme table)",
    )
    args = parser.parse_args()
    if args.running_plant_only:
        print(json.dumps(_vam_running_plant(3), indent=2))
    else:
        print(json.dumps(run(plant=args.plant), indent=2))
