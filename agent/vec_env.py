"""stable-baselines3's VecEnv over a gymnasium VectorEnv, and the batched procedure env as one.

SB3 has its own ``VecEnv`` type. :class:`SB3VecEnv` adapts any gymnasium ``VectorEnv`` that
autoresets in the same step (``metadata["autoreset_mode"] is AutoresetMode.SAME_STEP``) to it:
``done = terminated | truncated``, and an ending sub-env's info holds SB3's
``terminal_observation`` and ``TimeLimit.truncated`` beside the ended episode's last info.

:class:`BatchedProcedureVecEnv` is that adapter over :class:`agent.env.ProcedureVectorEnv`, the
``n_envs`` episodes advancing in one simulator call (the simulator integrates a batch of plants
for about the cost of one, so this is the throughput lever for training, not subprocesses).
There is one implementation of the batched episodes: the gymnasium vector env.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from opsynth.agent.env import ProcedureVectorEnv
from opsynth.agent.episodes import EpisodeBatch
from opsynth.agent.errors import SpecError
from opsynth.agent.spec import EnvSpec
from opsynth.simulator.plants import PlantDefinition

logger = logging.getLogger(__name__)


def unbatch_infos(info: Mapping[str, Any], indices: Sequence[int]) -> list[dict[str, Any]]:
    """Sub-envs ``indices``' entries of a gymnasium vector info (keys whose ``_key`` mask is
    set), one dict each, with numpy scalars as Python numbers."""
    out: list[dict[str, Any]] = [{} for _ in indices]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get(f"_{key}")
        if isinstance(value, Mapping):
            items: Sequence[Any] = unbatch_infos(value, indices)
            picked: Sequence[int] = range(len(indices))
        else:
            arr = np.asarray(value)
            items = list(arr) if arr.dtype == object else arr.tolist()
            picked = indices
        for d, i, j in zip(out, indices, picked, strict=True):
            if mask is None or mask[i]:
                d[key] = items[j]
    return out


class SB3VecEnv(VecEnv):
    """A gymnasium ``VectorEnv`` (same-step autoreset) as stable-baselines3's ``VecEnv``.

    ``seed(s)`` (SB3's) seeds sub-env i with s + i at the next ``reset``, as gymnasium's
    ``reset(seed=s)`` does. Per-step info keys are not copied into SB3's per-env dicts (SB3
    reads the episode-end ones); they stay available as ``self.last_info``.
    """

    def __init__(self, vector_env: gym.vector.VectorEnv) -> None:
        mode = vector_env.metadata.get("autoreset_mode")
        if mode is not AutoresetMode.SAME_STEP:
            raise SpecError(
                f"SB3VecEnv: the vector env's autoreset_mode is {mode}; stable-baselines3 needs "
                "AutoresetMode.SAME_STEP: gym.make_vec(id, n, vectorization_mode="
                '"vector_entry_point", autoreset_mode=AutoresetMode.SAME_STEP) (sync/async: '
                'vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})'
            )
        self.vector_env = vector_env
        self.render_mode: str | None = None
        self.last_info: dict[str, Any] = {}
        super().__init__(
            vector_env.num_envs,
            vector_env.single_observation_space,
            vector_env.single_action_space,
        )
        self._actions: np.ndarray = np.zeros(vector_env.action_space.shape or (0,))

    # ----- VecEnv API -------------------------------------------------------------------
    def reset(self) -> Any:
        # a list of per-sub-env seeds, as gymnasium's own vector envs accept (its base
        # class annotates int only)
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] or None
        self._reset_seeds()
        self._reset_options()
        obs, info = self.vector_env.reset(seed=seeds, options=options)  # type: ignore[arg-type]
        self.last_info = info
        self.reset_infos = unbatch_infos(info, range(self.num_envs))
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self.vector_env.step(self._actions)
        self.last_info = info
        done = np.logical_or(terminated, truncated)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(done).tolist()
        if ended:
            final_obs = info["final_obs"]
            ends = unbatch_infos(info.get("final_info", {}), ended)
            for i, end in zip(ended, ends, strict=True):
                end["terminal_observation"] = final_obs[i]
                end["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i] = end
        return obs, np.asarray(reward, dtype=np.float32), done, infos

    def close(self) -> None:
        self.vector_env.close()

    def _indices(self, indices: int | Iterable[int] | None) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: int | Iterable[int] | None = None) -> list[Any]:
        """The vector env's attribute, once per index (the sub-envs share one object)."""
        return [getattr(self.vector_env, attr_name)] * len(self._indices(indices))

    def set_attr(
        self, attr_name: str, value: Any, indices: int | Iterable[int] | None = None
    ) -> None:
        setattr(self.vector_env, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: int | Iterable[int] | None = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        method = getattr(self.vector_env, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: int | Iterable[int] | None = None
    ) -> list[bool]:
        return [False] * len(self._indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


class BatchedProcedureVecEnv(SB3VecEnv):
    """``n_envs`` slots of :class:`agent.env.ProcedureEnv`'s task over one batched plant, for SB3.

    :class:`agent.env.ProcedureVectorEnv` in same-step autoreset behind :class:`SB3VecEnv`.
    ``seed`` (or :meth:`seed`) applies at the next :meth:`reset`: slot i draws its scenarios
    like the single env seeded with ``seed + i``, so the same seed gives the same sequence of
    episodes and, for the same actions, the same transitions.
    """

    def __init__(
        self,
        spec: EnvSpec,
        n_envs: int = 64,
        seed: int | None = None,
        plant: PlantDefinition | None = None,
    ) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        super().__init__(
            ProcedureVectorEnv(n_envs, spec, autoreset_mode=AutoresetMode.SAME_STEP, plant=plant)
        )
        if seed is not None:
            self.seed(seed)

    @property
    def procedure_env(self) -> ProcedureVectorEnv:
        env = self.vector_env
        assert isinstance(env, ProcedureVectorEnv)  # set in __init__
        return env

    @property
    def task(self) -> EnvSpec:
        """The env spec every slot runs."""
        return self.procedure_env.task

    @property
    def episodes(self) -> int:
        """Episodes ended since construction."""
        return self.procedure_env.episodes

    @property
    def batch(self) -> EpisodeBatch:
        """The episode slots over the one plant."""
        return self.procedure_env._batch

    def observe(self) -> NDArray[np.float32]:
        """The current observations (n_envs, d)."""
        return self.batch.observe()
