"""MAL03, the seed's experiments: PPO against PID alone and the open-loop oracle.

Run: ``opsynth bench mal03 --json`` (or ``python -m benchmarks.bench_mal03 [--seeds 5 ...]``).

Sections (all budgets are parameters of :func:`run`):

* ``step`` — step to 1.2 at the procedure start: PPO (best deterministic evaluation of each
  seed's run), PID and oracle cumulative reward over ``seeds`` seeds (median and MAD), and
  the wall time / timesteps at which the evaluation first reached 0.9 and 0.95 of the oracle.
* ``procedure`` — one whole synthesis as `opsynth synthesize` does it (oracle, PPO with early
  stop at ``stop_at`` of the oracle, deterministic rollout, procedure): wall seconds.
* ``randomized`` — PPO trained on the randomized ramp (magnitude 0.9-1.2, ramp 0-30 min,
  start 0-60 min), evaluated on a fixed seeded set of ``test_scenarios`` scenarios it never
  saw: PPO mean over oracle mean (and PID).
* ``ablation`` — the planner's single element (PC130.SV) against every manipulable element of
  the section (PC130.SV, LC130.SV, HV130.MV; and the outputs in MAN: PC130.MV, LC130.MV,
  HV130.MV) at equal budgets, with each variant's oracle.
* ``throughput`` — env steps/s of the batched VecEnv alone (random actions) and env + PPO
  steps/s in training (torch on one thread).
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from opsynth.agent import (
    MAL03_RAMP_ID,
    MAL03_STEP_ID,
    EnvSpec,
    all_elements,
    default_elements,
    spec_for,
)
from opsynth.agent.baselines import oracle, pid_baseline
from opsynth.agent.episodes import warm_up
from opsynth.agent.procedure import synthesize_procedure
from opsynth.agent.training import TrainingResult, TrainingSpec, load_run, train
from opsynth.agent.vec_env import BatchedProcedureVecEnv

logger = logging.getLogger(__name__)

TEST_SEED = 20_240_101  # the unseen randomized test set
SECTIONS = ("step", "procedure", "randomized", "ablation", "throughput")


def _median_mad(xs: Sequence[float]) -> dict[str, float]:
    med = statistics.median(xs)
    return {"median": med, "mad": statistics.median(abs(x - med) for x in xs), "n": len(xs)}


def _reach(result: TrainingResult, target: float) -> dict[str, float | int | None]:
    for p in result.curve:
        if p.eval_reward is not None and p.eval_reward >= target:
            return {"timesteps": p.timesteps, "wall_s": round(p.elapsed_s, 3)}
    return {"timesteps": None, "wall_s": None}


def _train(spec: EnvSpec, root: Path, name: str, seed: int, timesteps: int, key: str, **kw: Any):
    return train(
        TrainingSpec(
            spec,
            str(root / f"{name}-{seed}"),
            timesteps=timesteps,
            seed=seed,
            hyperparams=key,
            **kw,
        )
    )


def bench_step(root: Path, seeds: int, timesteps: int) -> dict[str, Any]:
    spec = spec_for(MAL03_STEP_ID)
    starts = warm_up("mal03", [spec.scenario.fixed_values()])
    t0 = time.perf_counter()
    orc = oracle(spec, starts)
    oracle_s = time.perf_counter() - t0
    best = float(orc.total_reward[0])
    pid = float(pid_baseline(spec, starts).total_reward[0])
    runs = [_train(spec, root, "step", s, timesteps, MAL03_STEP_ID) for s in range(seeds)]
    ppo = [float(r.best_eval_reward or 0.0) for r in runs]
    reach = {f"{frac:g}": [_reach(r, frac * best) for r in runs] for frac in (0.9, 0.95, 0.99)}

    def med(frac: str, key: str) -> float | None:
        xs = [float(v) for x in reach[frac] if (v := x[key]) is not None]
        return statistics.median(xs) if len(xs) == len(runs) else None

    return {
        "timesteps_budget": timesteps,
        "seeds": seeds,
        "ppo": _median_mad(ppo) | {"per_seed": ppo},
        "pid": _median_mad([pid] * seeds),
        "oracle": _median_mad([best] * seeds) | {"wall_s": round(oracle_s, 3)},
        "ppo_over_oracle": statistics.median(ppo) / best,
        "reach": {
            frac: {
                "median_timesteps": med(frac, "timesteps"),
                "median_wall_s": med(frac, "wall_s"),
                "per_seed": rows,
            }
            for frac, rows in reach.items()
        },
        "train_wall_s": [round(r.elapsed_s, 2) for r in runs],
        "train_steps_per_s": _median_mad([r.steps_per_second for r in runs]),
    }


def bench_procedure(root: Path, timesteps: int, stop_at: float, wall_time_s: float) -> dict:
    t0 = time.perf_counter()
    spec = spec_for(MAL03_STEP_ID)
    params = spec.scenario.fixed_values()
    starts = warm_up("mal03", [params])
    orc = oracle(spec, starts)
    t_oracle = time.perf_counter() - t0
    result = _train(
        spec,
        root,
        "procedure",
        0,
        timesteps,
        MAL03_STEP_ID,
        reward_threshold=stop_at * float(orc.total_reward[0]),
        wall_time_s=wall_time_s,
    )
    t_train = time.perf_counter() - t0
    proc = synthesize_procedure(spec, params, load_run(result.run_dir).act, oracle_result=orc)
    total = time.perf_counter() - t0
    return {
        "stop_at_fraction_of_oracle": stop_at,
        "wall_s": round(total, 2),
        "oracle_s": round(t_oracle, 2),
        "training_s": round(t_train - t_oracle, 2),
        "training_timesteps": result.timesteps,
        "stopped": result.stopped,
        "steps": len(proc.steps),
        "reward": {k: round(v.reward, 3) for k, v in proc.kpis.items()},
        "settle_min": {k: v.settle_min for k, v in proc.kpis.items()},
    }


def bench_randomized(root: Path, timesteps: int, test_scenarios: int, seed: int) -> dict:
    spec = spec_for(MAL03_RAMP_ID)
    params = spec.scenario.sample(np.random.default_rng(TEST_SEED), test_scenarios)
    starts = warm_up("mal03", params)
    result = _train(spec, root, "ramp", seed, timesteps, MAL03_RAMP_ID)
    ppo = load_run(result.run_dir).evaluate(starts)
    t0 = time.perf_counter()
    orc = oracle(spec, starts)
    oracle_s = time.perf_counter() - t0
    pid = pid_baseline(spec, starts).total_reward
    best = orc.total_reward
    return {
        "timesteps": result.timesteps,
        "train_wall_s": round(result.elapsed_s, 2),
        "test_scenarios": test_scenarios,
        "test_seed": TEST_SEED,
        "ppo_mean": float(ppo.mean()),
        "oracle_mean": float(best.mean()),
        "pid_mean": float(pid.mean()),
        "ppo_over_oracle": float(ppo.mean() / best.mean()),
        "ppo_over_oracle_per_scenario_median": float(np.median(ppo / np.maximum(best, 1e-9))),
        "ppo_beats_oracle_on": int((ppo > best + 1e-6).sum()),
        "oracle_wall_s": round(oracle_s, 2),
        "oracle_batched_simulations": orc.evaluations,
    }


def bench_ablation(root: Path, seeds: int, timesteps: int) -> dict[str, Any]:
    base = spec_for(MAL03_STEP_ID)
    variants = {
        "single PC130.SV (planner)": default_elements(),
        "all set values + HV130.MV": all_elements(),
        "outputs in MAN + HV130.MV": all_elements(manual_outputs=True),
    }
    starts = warm_up("mal03", [base.scenario.fixed_values()])
    out: dict[str, Any] = {"timesteps_budget": timesteps, "seeds": seeds, "variants": {}}
    for i, (name, elements) in enumerate(variants.items()):
        spec = base.with_elements(elements)
        runs = [
            _train(spec, root, f"ablation{i}", s, timesteps, MAL03_STEP_ID) for s in range(seeds)
        ]
        ppo = [float(r.best_eval_reward or 0.0) for r in runs]
        best = float(oracle(spec, starts).total_reward[0])
        reach = {}
        for frac in (0.95, 0.99):
            hits = [_reach(r, frac * best)["timesteps"] for r in runs]
            reach[f"{frac:g}"] = {
                "per_seed_timesteps": hits,
                "median_timesteps": statistics.median(h for h in hits if h is not None)
                if all(h is not None for h in hits)
                else None,
            }
        out["variants"][name] = {
            "elements": [e.tag for e in elements],
            "ppo": _median_mad(ppo) | {"per_seed": ppo},
            "oracle": best,
            "ppo_over_oracle": statistics.median(ppo) / best,
            "reach_fraction_of_own_oracle": reach,
        }
    return out


def bench_throughput(root: Path, n_envs: Sequence[int] = (64, 128, 256)) -> dict[str, Any]:
    env: dict[str, float] = {}
    for spec_id in (MAL03_STEP_ID, MAL03_RAMP_ID):
        for n in n_envs:
            venv = BatchedProcedureVecEnv(spec_for(spec_id), n, seed=0)
            venv.reset()
            rng = np.random.default_rng(0)
            steps = 120
            acts = rng.uniform(-1, 1, (steps, n, 1))
            t0 = time.perf_counter()
            for k in range(steps):
                venv.step(acts[k])
            env[f"{spec_id} n_envs={n}"] = n * steps / (time.perf_counter() - t0)
    spec = spec_for(MAL03_STEP_ID)
    timesteps = 192_000
    # PPO without the per-rollout evaluation: evaluate once every 1000 rollouts
    plain = _train(spec, root, "throughput", 0, timesteps, MAL03_STEP_ID, eval_every=1000)
    return {
        "env_steps_per_s": env,
        "env_plus_ppo_steps_per_s": plain.steps_per_second,
        "env_plus_ppo_timesteps": plain.timesteps,
        "torch_threads": 1,
    }


def run(
    seeds: int = 5,
    timesteps: int = 200_000,
    ramp_timesteps: int = 1_500_000,
    ablation_timesteps: int = 200_000,
    ablation_seeds: int = 3,
    test_scenarios: int = 100,
    stop_at: float = 0.99,
    sections: Sequence[str] = SECTIONS,
) -> dict[str, Any]:
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        raise ValueError(f"unknown sections {unknown}; valid: {', '.join(SECTIONS)}")
    torch.set_num_threads(1)
    out: dict[str, Any] = {
        "benchmark": "mal03",
        "budgets": {
            "seeds": seeds,
            "timesteps": timesteps,
            "ramp_timesteps": ramp_timesteps,
            "ablation_timesteps": ablation_timesteps,
            "ablation_seeds": ablation_seeds,
            "test_scenarios": test_scenarios,
        },
    }
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="opsynth-bench-") as tmp:
        root = Path(tmp)
        if "step" in sections:
            out["step"] = bench_step(root, seeds, timesteps)
        if "procedure" in sections:
            out["procedure"] = bench_procedure(root, timesteps, stop_at, 55.0)
        if "randomized" in sections:
            out["randomized"] = bench_randomized(root, ramp_timesteps, test_scenarios, 0)
        if "ablation" in sections:
            out["ablation"] = bench_ablation(root, ablation_seeds, ablation_timesteps)
        if "throughput" in sections:
            out["throughput"] = bench_throughput(root)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--ramp-timesteps", type=int, default=1_500_000)
    p.add_argument("--ablation-timesteps", type=int, default=200_000)
    p.add_argument("--ablation-seeds", type=int, default=3)
    p.add_argument("--test-scenarios", type=int, default=100)
    p.add_argument("--section", action="append", choices=SECTIONS, help="default: all")
    a = p.parse_args(argv)
    print(
        json.dumps(
            run(
                a.seeds,
                a.timesteps,
                a.ramp_timesteps,
                a.ablation_timesteps,
                a.ablation_seeds,
                a.test_scenarios,
                sections=a.section or SECTIONS,
            ),
            indent=2,
            allow_nan=False,
        )
    )


if __name__ == "__main__":
    main()
