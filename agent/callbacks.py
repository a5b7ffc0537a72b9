"""The SB3 callback of a training job: progress to subscribers, evaluation, budgets, early stop."""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from opsynth.agent.runs import CurvePoint

logger = logging.getLogger(__name__)

# A progress subscriber receives {"timesteps", "episode_reward_mean", "elapsed_s",
# "eval_reward", "episodes"} after every rollout.
ProgressFn = Callable[["CurvePoint"], None]


class TrainingMonitor(BaseCallback):
    """Progress, evaluation, a wall-time budget and early stopping at a reward threshold.

    After each rollout: the mean return of the training episodes that ended in it, and every
    ``eval_every`` rollouts ``evaluate()`` (a deterministic evaluation, higher is better);
    a new best evaluation calls ``on_best()`` (e.g. to snapshot the policy). Subscribers get
    each point. Training stops when the evaluation (or, without one, the training mean)
    reaches ``reward_threshold``, or when ``wall_time_s`` of wall time has passed; the
    timestep budget is ``learn(total_timesteps=...)``'s.
    """

    def __init__(
        self,
        subscribers: list[ProgressFn] | None = None,
        evaluate: Callable[[], float] | None = None,
        eval_every: int = 1,
        reward_threshold: float | None = None,
        wall_time_s: float | None = None,
        on_best: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(verbose=0)
        self.subscribers = list(subscribers or [])
        self.evaluate = evaluate
        self.eval_every = max(1, eval_every)
        self.reward_threshold = reward_threshold
        self.wall_time_s = wall_time_s
        self.on_best = on_best
        self.curve: list[CurvePoint] = []
        self.best_eval: float | None = None
        self.best_timesteps: int | None = None
        self.stopped = "timesteps"
        self.episodes = 0
        self._returns: list[float] = []
        self._rollouts = 0
        self._stop = False
        self._t0 = 0.0

    def subscribe(self, fn: ProgressFn) -> None:
        self.subscribers.append(fn)

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self._t0

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            ep = info.get("episode")
            if ep is not None:
                self._returns.append(float(ep["r"]))
        if self._stop:
            return False
        if self.wall_time_s is not None and self.elapsed_s >= self.wall_time_s:
            self.stopped = "wall_time"
            return False
        return True

    def _on_rollout_end(self) -> None:
        self._rollouts += 1
        self.episodes += len(self._returns)
        mean = float(np.mean(self._returns)) if self._returns else None
        self._returns = []
        eval_reward = None
        if self.evaluate is not None and self._rollouts % self.eval_every == 0:
            eval_reward = float(self.evaluate())
            if self.best_eval is None or eval_reward > self.best_eval:
                self.best_eval = eval_reward
                self.best_timesteps = int(self.num_timesteps)
                if self.on_best is not None:
                    self.on_best()
        point = CurvePoint(
            int(self.num_timesteps), self.elapsed_s, mean, eval_reward, self.episodes
        )
        self.curve.append(point)
        for fn in self.subscribers:
            fn(point)
        metric = eval_reward if self.evaluate is not None else mean
        threshold = self.reward_threshold
        if threshold is not None and metric is not None and metric >= threshold:
            logger.info(
                "reward %.3f reached the threshold %.3f at %d timesteps",
                metric,
                threshold,
                self.num_timesteps,
            )
            self.stopped = "reward_threshold"
            self._stop = True


def snapshot(obj: Any) -> Any:
    """A deep copy (policy state dicts, running statistics) for restoring the best point."""
    return copy.deepcopy(obj)
