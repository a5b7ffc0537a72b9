"""What a training run produced, as plain data (no torch, no SB3): its curve and its result."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CurvePoint:
    """One point of the training curve, after a rollout."""

    timesteps: int
    elapsed_s: float
    episode_reward_mean: float | None  # mean return of the training episodes that ended
    eval_reward: float | None  # deterministic evaluation, if run at this point
    episodes: int


@dataclass(frozen=True)
class TrainingResult:
    """What a training job returns: where the run is and how it went (JSON-safe)."""

    run_dir: str
    model_path: str
    vecnormalize_path: str
    config_path: str
    curve_path: str
    timesteps: int
    elapsed_s: float
    stopped: str  # "timesteps" | "wall_time" | "reward_threshold"
    best_eval_reward: float | None
    best_timesteps: int | None
    steps_per_second: float
    curve: tuple[CurvePoint, ...]
