"""When-to-act benchmark: the objective under the old "nothing to do" decision and the new one.

``scenarios`` MAL03 cases on the feed section, drawn with ``seed`` (magnitude uniform in
0.97-1.03 of the normal supply pressure, ramp 0-30 min, start 0), are observed as the
pipeline observes them (``service.pipeline.observe``). The old decision is the band's alone:
a target still inside its band at the end of the watch is "normal". The new one qualifies
such a target by the forecast of PID alone over the objective's horizon (act when it loses
more than ``act_threshold`` of the maximum). Each decision's qualification goes to the
planner (in this process); a plan that moves nothing is "nothing to do" and scores PID alone
over the episode; a plan that moves elements is "act" and scores the ORACLE's values on
those elements (no PPO is trained here: the oracle, which knows the disturbance and
optimises the values directly, stands for the best procedure; a trained policy reaches
about 0.99 of it on MAL03). Reported: both totals, the decisions that changed, the oracle's
reward where nothing is still done (what a procedure would still recover there) and the
CPU seconds of the observation with its forecast. Prints JSON; ``opsynth bench when`` calls
``run()``.
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

import numpy as np

from opsynth.agent.baselines import oracle, run_pid
from opsynth.agent.episodes import StartStates, warm_up
from opsynth.agent.spec import EnvSpec, Objective, default_elements
from opsynth.knowledge import Direction, KnowledgeBase
from opsynth.planner import make_request, plan
from opsynth.service.pipeline import ACT_THRESHOLD, element_for, load_base, observe
from opsynth.simulator.plants import DEFAULT_PLANT, get_plant

SCENARIO = "mal03"
MAGNITUDE = (0.97, 1.03)
RAMP_MIN = (0.0, 30.0)


class _Case:
    """One scenario's decisions scored: PID alone for nothing to do, the oracle on the plan's
    elements for act (each set of elements optimised once)."""

    def __init__(
        self,
        kb: KnowledgeBase,
        values: dict[str, float],
        starts: StartStates,
        objective: Objective,
        pid: float,
    ) -> None:
        self.kb, self.values, self.starts, self.objective, self.pid = (
            kb,
            values,
            starts,
            objective,
            pid,
        )
        self.oracles: dict[tuple[str, ...], float] = {}

    def score(
        self, qualified: dict[str, Direction], forecast: dict[str, Direction]
    ) -> tuple[str, tuple[str, ...], float]:
        target = self.objective.target
        the_plan = plan(make_request(self.kb, list(qualified.items()), [target], forecast=forecast))
        moves = [m for m in the_plan.manipulations if m.action == "move"]
        elements = tuple(element_for(m, DEFAULT_PLANT) for m in moves)
        tags = tuple(e.tag for e in elements)
        if not elements:
            return "nothing to do", (), self.pid
        if tags not in self.oracles:
            env = EnvSpec.for_plant(
                DEFAULT_PLANT, SCENARIO, self.values, elements=elements, objective=self.objective
            )
            self.oracles[tags] = float(oracle(env, self.starts).total_reward[0])
        return "act", tags, self.oracles[tags]


def run(scenarios: int = 20, seed: int = 0, act_threshold: float = ACT_THRESHOLD) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    kb = load_base("vam-feed")
    plant = get_plant(DEFAULT_PLANT)
    objective = Objective()  # the feed section's seed objective on PC130.PV
    target = objective.target
    rows: list[dict[str, Any]] = []
    observe_cpu: list[float] = []
    for _ in range(scenarios):
        params = {
            "magnitude": round(float(rng.uniform(*MAGNITUDE)), 4),
            "ramp_min": round(float(rng.uniform(*RAMP_MIN)), 1),
            "start_min": 0.0,
        }
        values = plant.scenario(SCENARIO).resolve(params)
        cpu = time.process_time()
        seen = observe(
            SCENARIO, values, kb, target, plant, objective=objective, act_threshold=act_threshold
        )
        observe_cpu.append(time.process_time() - cpu)
        # the band alone: the readings; the new decision adds the forecast's goal, if any
        qualified = dict(seen.qualified)
        starts = warm_up(SCENARIO, [values], plant.id)
        hold = EnvSpec.for_plant(plant.id, SCENARIO, values, objective=objective)
        pid = float(run_pid(hold, starts).total_reward[0])

        case = _Case(kb, values, starts, objective, pid)
        old_decision, _, old_total = case.score(qualified, {})
        new_decision, tags, new_total = case.score(qualified, seen.forecast_goals())
        row: dict[str, Any] = {
            "params": params,
            "observed_at_min": seen.at_min,
            "reading": round(seen.readings[target], 4),
            "old": old_decision,
            "new": new_decision,
            "elements": list(tags),
            "pid": round(pid, 3),
            "old_total": round(old_total, 3),
            "new_total": round(new_total, 3),
        }
        if seen.forecast is not None:
            row["forecast"] = {
                "pid_reward": round(seen.forecast.pid_reward, 3),
                "loss": round(seen.forecast.loss, 3),
                "direction": seen.forecast.direction.value,
                "peak_deviation": round(seen.forecast.peak_deviation, 5),
            }
        if new_decision == "nothing to do":
            # what a procedure on the base's default element would still recover here
            default = EnvSpec.for_plant(
                plant.id, SCENARIO, values, elements=default_elements(plant.id), objective=objective
            )
            row["oracle_if_acted"] = round(float(oracle(default, starts).total_reward[0]), 3)
        rows.append(row)
    holds = [r for r in rows if r["new"] == "nothing to do"]
    return {
        "scenarios": scenarios,
        "seed": seed,
        "magnitude": list(MAGNITUDE),
        "ramp_min": list(RAMP_MIN),
        "act_threshold": act_threshold,
        "procedure_for_act": "the oracle's values on the plan's elements (no PPO trained)",
        "old_total": round(sum(r["old_total"] for r in rows), 2),
        "new_total": round(sum(r["new_total"] for r in rows), 2),
        "pid_total": round(sum(r["pid"] for r in rows), 2),
        "maximum": 30.0 * scenarios,
        "decisions_changed": sum(r["old"] != r["new"] for r in rows),
        "old_nothing_to_do": sum(r["old"] == "nothing to do" for r in rows),
        "new_nothing_to_do": len(holds),
        "left_by_nothing_to_do": round(sum(r["oracle_if_acted"] - r["pid"] for r in holds), 3),
        "observe_cpu_s_median": round(statistics.median(observe_cpu), 3),
        "rows": rows,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
