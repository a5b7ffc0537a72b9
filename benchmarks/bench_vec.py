"""Vector env speed: env steps per second of ``gym.make_vec`` per registered id and mode.

Run: ``opsynth bench vec --json`` (or ``python -m opsynth.benchmarks.bench_vec``). For each
registered id, ``num_envs`` (64) sub-envs with seeded uniform random actions, measured as
medians over ``repeats`` runs in this one process (construction and the first reset are not
timed):

* ``vector_entry_point`` — :class:`agent.env.ProcedureVectorEnv`, one batched plant, over
  ``vector_steps`` steps (62: two episode ends, so autoreset warm-ups are included);
* ``sync`` — gymnasium's ``SyncVectorEnv`` of single envs, over ``sync_steps`` steps (8: no
  episode ends, which favours sync, so the speed-up is a lower bound);
* ``sb3_adapter`` — :class:`agent.vec_env.BatchedProcedureVecEnv`, the training path (the
  same vector env in same-step autoreset behind SB3's VecEnv), over ``vector_steps`` steps.

``speedup`` is vector_entry_point / sync; the issue asks for at least 10.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from opsynth.agent import ENV_IDS, spec_for
from opsynth.agent.vec_env import BatchedProcedureVecEnv


def _rate(make: Callable[[], Any], gym_api: bool, num_envs: int, steps: int) -> float:
    env = make()
    rng = np.random.default_rng(0)
    if gym_api:
        env.reset(seed=0)
    else:
        env.reset()
    actions = rng.uniform(-1.0, 1.0, (steps, num_envs, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    elapsed = time.perf_counter() - t0
    env.close()
    return num_envs * steps / elapsed


def run(
    num_envs: int = 64, repeats: int = 3, vector_steps: int = 62, sync_steps: int = 8
) -> dict[str, Any]:
    results: dict[str, Any] = {}
    for env_id in ENV_IDS:

        def make_vec(mode: str, env_id: str = env_id) -> Any:
            return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)

        def make_sb3(env_id: str = env_id) -> Any:
            return BatchedProcedureVecEnv(spec_for(env_id), num_envs, seed=0)

        rates = {
            "vector_entry_point": [
                _rate(lambda: make_vec("vector_entry_point"), True, num_envs, vector_steps)
                for _ in range(repeats)
            ],
            "sync": [
                _rate(lambda: make_vec("sync"), True, num_envs, sync_steps) for _ in range(repeats)
            ],
            "sb3_adapter": [_rate(make_sb3, False, num_envs, vector_steps) for _ in range(repeats)],
        }
        medians = {k: statistics.median(v) for k, v in rates.items()}
        results[env_id] = {
            "steps_per_second": medians,
            "runs": rates,
            "speedup": medians["vector_entry_point"] / medians["sync"],
        }
    return {
        "benchmark": "vec",
        "num_envs": num_envs,
        "repeats": repeats,
        "steps": {
            "vector_entry_point": vector_steps,
            "sync": sync_steps,
            "sb3_adapter": vector_steps,
        },
        "actions": "uniform random in [-1, 1], seed 0",
        "ids": results,
        "min_speedup": min(r["speedup"] for r in results.values()),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
