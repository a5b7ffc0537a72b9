"""PPO training jobs: a plain function of a serialisable spec, writing a self-contained run folder.

``train(spec)`` needs nothing but the spec (a frozen dataclass, JSON through agent.config),
so a process pool or Ray can run it unchanged and gets a JSON-safe :class:`TrainingResult`
back. The run folder holds:

* ``model.zip`` — the PPO model at its best deterministic evaluation,
* ``vecnormalize.pkl`` — the VecNormalize statistics that go with it,
* ``config.json`` — the training spec, the resolved hyperparameters and the result,
* ``curve.csv`` — the training curve (timesteps, elapsed_s, episode_reward_mean, eval_reward),
* ``sb3/`` — SB3's own logger output (so nothing lands in the temp dir).

With ``tensorboard_log`` set, SB3's logger also writes TensorBoard event files into
``<tensorboard_log>/<run folder name>/`` (``tensorboard --logdir <tensorboard_log>``); that
needs the ``tensorboard`` package (``pip install tensorboard``, in the ``dev`` extra).

:func:`load_run` reloads a folder as a :class:`TrainedPolicy` with VecNormalize in
``training=False`` mode.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common import logger as sb3_logger
from stable_baselines3.common.logger import Logger, make_output_format
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from opsynth.agent.callbacks import ProgressFn, TrainingMonitor, snapshot
from opsynth.agent.config import dump, load
from opsynth.agent.episodes import StartStates, warm_up
from opsynth.agent.errors import RunError, SpecError
from opsynth.agent.hyperparameters import DEFAULT_KEY, PPOHyperparams, load_hyperparams
from opsynth.agent.rollout import run_policy
from opsynth.agent.runs import CurvePoint, TrainingResult
from opsynth.agent.spec import EnvSpec
from opsynth.agent.vec_env import BatchedProcedureVecEnv

logger = logging.getLogger(__name__)

MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
CONFIG_FILE = "config.json"
CURVE_FILE = "curve.csv"


@dataclass(frozen=True)
class TrainingSpec:
    """Everything a training job needs, as data.

    ``hyperparams`` names the section of the YAML file (``hyperparams_file``, default the
    packaged ``agent/hyperparams/ppo.yml``); ``overrides`` are merged into it (same layout).
    Budgets: ``timesteps`` (env steps) and ``wall_time_s``; ``reward_threshold`` stops early
    when the deterministic evaluation (mean cumulative reward over ``eval_episodes`` scenarios
    drawn with ``eval_seed``; one for a fixed scenario) reaches it. ``tensorboard_log``
    (a folder, None for none) is SB3's ``PPO(tensorboard_log=...)``: the run's TensorBoard
    events go to ``<tensorboard_log>/<run folder name>/``.
    """

    env: EnvSpec
    run_dir: str
    timesteps: int = 200_000
    seed: int = 0
    hyperparams: str = DEFAULT_KEY
    hyperparams_file: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    reward_threshold: float | None = None
    wall_time_s: float | None = None
    eval_every: int = 1
    eval_episodes: int = 16
    eval_seed: int = 1_000_003
    torch_threads: int = 1
    tensorboard_log: str | None = None

    def __post_init__(self) -> None:
        if self.timesteps < 1:
            raise SpecError(f"training: timesteps must be >= 1, got {self.timesteps}")
        if self.wall_time_s is not None and not self.wall_time_s > 0:
            raise SpecError(f"training: wall_time_s must be > 0, got {self.wall_time_s}")
        if self.eval_episodes < 1 or self.eval_every < 1 or self.torch_threads < 1:
            raise SpecError("training: eval_episodes, eval_every and torch_threads must be >= 1")
        if self.tensorboard_log is not None and not str(self.tensorboard_log).strip():
            raise SpecError("training: tensorboard_log must be a folder path or null, got ''")


class TrainedPolicy:
    """A PPO model with its VecNormalize statistics (frozen): observations -> actions."""

    def __init__(self, model: PPO, vecnormalize: VecNormalize | None, spec: EnvSpec) -> None:
        self.model = model
        self.vecnormalize = vecnormalize
        self.spec = spec

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Deterministic actions (m, k) for raw observations (m, d)."""
        x = obs if self.vecnormalize is None else self.vecnormalize.normalize_obs(obs)
        actions, _ = self.model.predict(np.asarray(x, dtype=np.float32), deterministic=True)
        return np.asarray(actions, dtype=np.float32)

    def evaluate(self, starts: StartStates) -> NDArray[np.float64]:
        """Cumulative reward of the deterministic policy on each start state."""
        return run_policy(self.spec, starts, self.act).total_reward


def eval_starts(spec: EnvSpec, episodes: int, seed: int) -> StartStates:
    """The evaluation scenarios of a spec: the fixed one, or ``episodes`` drawn with ``seed``."""
    count = episodes if spec.scenario.randomized else 1
    params = spec.scenario.sample(np.random.default_rng(seed), count)
    return warm_up(spec.scenario.name, params, spec.plant)


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _write_curve(path: Path, curve: list[CurvePoint]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["timesteps", "elapsed_s", "episode_reward_mean", "eval_reward", "episodes"])
        for p in curve:
            w.writerow(
                [
                    p.timesteps,
                    f"{p.elapsed_s:.3f}",
                    "" if p.episode_reward_mean is None else f"{p.episode_reward_mean:.6f}",
                    "" if p.eval_reward is None else f"{p.eval_reward:.6f}",
                    p.episodes,
                ]
            )


def tensorboard_dir(spec: TrainingSpec, run_dir: Path) -> Path | None:
    """Where the run's TensorBoard events go (None without ``tensorboard_log``); raises
    SpecError naming the fix if the tensorboard package is missing."""
    if spec.tensorboard_log is None:
        return None
    if sb3_logger.SummaryWriter is None:
        raise SpecError(
            f"training: tensorboard_log={spec.tensorboard_log!r} needs the tensorboard package, "
            "which is not installed: pip install tensorboard (it is in opsynth's dev extra), "
            "or set tensorboard_log to null"
        )
    return Path(spec.tensorboard_log) / run_dir.name


def build_logger(spec: TrainingSpec, run_dir: Path) -> Logger:
    """SB3's logger: CSV into ``run_dir/sb3``, plus TensorBoard with ``tensorboard_log``."""
    folder = str(run_dir / "sb3")
    formats = [make_output_format("csv", folder)]
    tb = tensorboard_dir(spec, run_dir)
    if tb is not None:
        formats.append(make_output_format("tensorboard", str(tb)))
    return Logger(folder, formats)


def build_model(spec: TrainingSpec, hp: PPOHyperparams, run_dir: Path) -> tuple[PPO, VecNormalize]:
    """The VecEnv stack (batched env → VecMonitor → VecNormalize) and a seeded PPO on it."""
    sb3_log = build_logger(spec, run_dir)  # first: a missing tensorboard fails before any work
    venv = BatchedProcedureVecEnv(spec.env, hp.n_envs, seed=spec.seed)
    vecnorm = VecNormalize(
        VecMonitor(venv),
        norm_obs=hp.norm_obs,
        norm_reward=hp.norm_reward,
        clip_obs=hp.clip_obs,
        gamma=hp.gamma,
    )
    model = PPO(
        env=vecnorm,
        seed=spec.seed,
        verbose=0,
        device="cpu",
        tensorboard_log=spec.tensorboard_log,
        **hp.ppo_kwargs(),
    )
    model.set_logger(sb3_log)  # a custom logger: SB3 keeps it in learn()
    return model, vecnorm


def train(spec: TrainingSpec, progress: ProgressFn | None = None) -> TrainingResult:
    """Run one training job to its budget or threshold; write and describe the run folder.

    ``progress`` (optional, not part of the spec) is called after every rollout with
    ``{"timesteps", "episode_reward_mean", "elapsed_s", "eval_reward", "episodes"}``.
    """
    hp = load_hyperparams(spec.hyperparams, spec.hyperparams_file, spec.overrides)
    run_dir = Path(spec.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(spec.torch_threads)
    t0 = time.perf_counter()
    try:
        model, vecnorm = build_model(spec, hp, run_dir)
        policy = TrainedPolicy(model, vecnorm, spec.env)
        starts = eval_starts(spec.env, spec.eval_episodes, spec.eval_seed)
        best: dict[str, Any] = {}

        def evaluate() -> float:
            return float(policy.evaluate(starts).mean())

        def keep_best() -> None:
            best["policy"] = snapshot(model.policy.state_dict())
            best["obs_rms"] = snapshot(vecnorm.obs_rms)

        monitor = TrainingMonitor(
            [progress] if progress is not None else [],
            evaluate=evaluate,
            eval_every=spec.eval_every,
            reward_threshold=spec.reward_threshold,
            wall_time_s=spec.wall_time_s,
            on_best=keep_best,
        )
        logger.info(
            "training seed=%d for %d timesteps in %s (%d envs)",
            spec.seed,
            spec.timesteps,
            run_dir,
            hp.n_envs,
        )
        model.learn(total_timesteps=spec.timesteps, callback=monitor, progress_bar=False)
        final = evaluate()
        if monitor.best_eval is None or final >= monitor.best_eval:
            monitor.best_eval, monitor.best_timesteps = final, int(model.num_timesteps)
        elif best:
            model.policy.load_state_dict(best["policy"])
            vecnorm.obs_rms = best["obs_rms"]
        elapsed = time.perf_counter() - t0
        model.save(run_dir / MODEL_FILE)
        vecnorm.save(str(run_dir / VECNORM_FILE))
        _write_curve(run_dir / CURVE_FILE, monitor.curve)
        timesteps = int(model.num_timesteps)
        result = TrainingResult(
            run_dir=str(run_dir),
            model_path=str(run_dir / MODEL_FILE),
            vecnormalize_path=str(run_dir / VECNORM_FILE),
            config_path=str(run_dir / CONFIG_FILE),
            curve_path=str(run_dir / CURVE_FILE),
            timesteps=timesteps,
            elapsed_s=elapsed,
            stopped=monitor.stopped,
            best_eval_reward=_finite(monitor.best_eval),
            best_timesteps=monitor.best_timesteps,
            steps_per_second=timesteps / elapsed if elapsed > 0 else 0.0,
            curve=tuple(monitor.curve),
        )
        config = {
            "training": dump(spec),
            "hyperparams": dump(hp),
            "result": {k: v for k, v in dump(result).items() if k != "curve"},
        }
        (run_dir / CONFIG_FILE).write_text(json.dumps(config, indent=2, allow_nan=False))
        model.logger.close()  # flushes the CSV and TensorBoard files
        vecnorm.close()
    finally:
        torch.set_num_threads(threads)
    logger.info(
        "run %s: %d timesteps in %.1f s, stopped by %s, best eval reward %s",
        run_dir,
        timesteps,
        elapsed,
        result.stopped,
        result.best_eval_reward,
    )
    return result


def load_run(run_dir: str | Path) -> TrainedPolicy:
    """Reload a run folder: the model, its VecNormalize statistics (``training=False``,
    rewards unnormalised) and the env spec it was trained on."""
    root = Path(run_dir)
    for name in (MODEL_FILE, VECNORM_FILE, CONFIG_FILE):
        if not (root / name).is_file():
            raise RunError(f"run folder {root}: missing {name}")
    config = json.loads((root / CONFIG_FILE).read_text())
    spec = load(TrainingSpec, config["training"], f"run folder {root}: training spec")
    venv = BatchedProcedureVecEnv(spec.env, 1)
    vecnorm = VecNormalize.load(str(root / VECNORM_FILE), VecMonitor(venv))
    vecnorm.training = False
    vecnorm.norm_reward = False
    model = PPO.load(root / MODEL_FILE, device="cpu", custom_objects=_no_init(config))
    return TrainedPolicy(model, vecnorm, spec.env)


def _no_init(config: dict[str, Any]) -> dict[str, Any] | None:
    """The policy's architecture as trained, without SB3's orthogonal initialisation (about
    half a second of a reload, thrown away when the weights are loaded), from the run's
    resolved hyperparameters; None (SB3's own, initialised) if the config has none readable."""
    try:
        hp = load(PPOHyperparams, config["hyperparams"], "hyperparams")
    except (KeyError, SpecError):
        return None
    return {"policy_kwargs": {**hp.ppo_kwargs()["policy_kwargs"], "ortho_init": False}}
