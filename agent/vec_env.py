"""An SB3 VecEnv over ONE batched plant: ``n_envs`` episodes advance in a single simulator call.

The simulator integrates a batch of plants for about the cost of one (numpy over rows), so
this is the throughput lever for training, not subprocesses. Semantics are those SB3 expects
of any VecEnv: when a slot's episode ends (trip → terminated, ``episode_minutes`` steps →
truncated) its ``info`` holds ``terminal_observation`` and ``TimeLimit.truncated``, and the
returned observation is already the first one of the slot's next episode.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from opsynth.agent.env import spaces_for
from opsynth.agent.episodes import EpisodeBatch, StartStates, warm_up
from opsynth.agent.spec import EnvSpec
from opsynth.simulator import FeedSectionModel

logger = logging.getLogger(__name__)


class BatchedProcedureVecEnv(VecEnv):
    """``n_envs`` slots of :class:`agent.env.ProcedureEnv`'s task over one batched plant.

    Scenario parameters are drawn per episode from ``spec.scenario`` with this VecEnv's own
    generator, seeded by ``seed`` (or by :meth:`seed`, applied at the next :meth:`reset`), so
    the same seed gives the same sequence of episodes and, for the same actions, the same
    transitions. A fixed scenario is warmed up once and its start state reused.
    """

    def __init__(
        self,
        spec: EnvSpec,
        n_envs: int = 64,
        seed: int | None = None,
        model: FeedSectionModel | None = None,
    ) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        self.task = spec
        self.model = model or FeedSectionModel()
        self.render_mode: str | None = None
        observation_space, action_space = spaces_for(spec)
        super().__init__(n_envs, observation_space, action_space)
        self._rng = np.random.default_rng(seed)
        self._batch = EpisodeBatch(spec, self.model)
        self._fixed: StartStates | None = None
        self._actions = np.zeros((n_envs, len(spec.elements)))
        self._returns = np.zeros(n_envs)
        self.episodes = 0

    # ----- start states -----------------------------------------------------------------
    def _starts(self, count: int) -> StartStates:
        scenario = self.task.scenario
        if not scenario.randomized:
            if self._fixed is None:
                self._fixed = warm_up(scenario.name, scenario.sample(self._rng, 1), self.model)
            return self._fixed.take(np.zeros(count, dtype=np.int64))
        return warm_up(scenario.name, scenario.sample(self._rng, count), self.model)

    # ----- VecEnv API -------------------------------------------------------------------
    def reset(self) -> NDArray[np.float32]:
        if self._seeds[0] is not None:
            self._rng = np.random.default_rng(self._seeds[0])
        self._reset_seeds()
        self._reset_options()
        self._batch.begin(self._starts(self.num_envs))
        self._returns[:] = 0.0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._batch.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        batch = self._batch
        batch.apply(self._actions)
        out = batch.advance()
        reward = out.reward.astype(np.float32)
        self._returns += out.reward
        terminated = out.terminated
        truncated = (batch.steps >= self.task.episode_minutes) & ~terminated
        done = terminated | truncated
        obs = batch.observe()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(done)
        if len(ended):
            for i in ended:
                infos[i] = {
                    "terminal_observation": obs[i].copy(),
                    "TimeLimit.truncated": bool(truncated[i]),
                    "tripped": bool(terminated[i]),
                    "params": dict(batch.params[i]),
                }
            self.episodes += len(ended)
            self._returns[ended] = 0.0
            if len(ended) == self.num_envs:
                batch.begin(self._starts(self.num_envs))
            else:
                batch.restart(ended, self._starts(len(ended)))
            obs = batch.observe()
        return obs, reward, done, infos

    def close(self) -> None:
        self._batch.plant = None

    def _indices(self, indices: int | Iterable[int] | None) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: int | Iterable[int] | None = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(
        self, attr_name: str, value: Any, indices: int | Iterable[int] | None = None
    ) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: int | Iterable[int] | None = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: int | Iterable[int] | None = None
    ) -> list[bool]:
        return [False] * len(self._indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
