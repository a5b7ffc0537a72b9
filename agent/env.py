"""The gymnasium envs: one plant and one malfunction episode, or a batch of them on one plant.

:class:`ProcedureEnv` is the single env (``gymnasium.make``); :class:`ProcedureVectorEnv` is its
vector counterpart (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``), which
advances every sub-env in one call of the batched simulator. Both import gymnasium and the
simulator only (no torch, no stable-baselines3).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from opsynth.agent.config import load
from opsynth.agent.episodes import EpisodeBatch, StartStates, resolve_definition, warm_up
from opsynth.agent.errors import SpecError
from opsynth.agent.spec import EnvSpec
from opsynth.simulator.plants import PlantDefinition

BoolArray = NDArray[np.bool_]


def resolve_spec(spec: EnvSpec | Mapping[str, Any] | str | None) -> EnvSpec:
    """An :class:`EnvSpec` from itself, its JSON form, a registered env id or None (default)."""
    if spec is None:
        return EnvSpec()
    if isinstance(spec, EnvSpec):
        return spec
    if isinstance(spec, str):
        from opsynth.agent.registration import spec_for

        return spec_for(spec)
    return load(EnvSpec, spec, "env spec")


def spaces_for(
    spec: EnvSpec, plant: PlantDefinition | str | None = None
) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of ``spec``, shared by the env and the vector env
    (``plant``: the plant to run, default the spec's from the registry)."""
    probe = EpisodeBatch(spec, plant)
    obs = spaces.Box(
        probe.obs_low.astype(np.float32), probe.obs_high.astype(np.float32), dtype=np.float32
    )
    act = spaces.Box(-1.0, 1.0, shape=(len(spec.elements),), dtype=np.float32)
    return obs, act


class ProcedureEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Recover a plant from a malfunction by manipulating chosen elements.

    ## Description

    A malfunction of the spec's plant (by default the VAM feed section and MAL03, the fresh
    ethylene supply pressure change of the seed paper; any registered plant, e.g. the whole
    VAM plant ``vam-plant``, through ``spec.scenario.plant``) begins; the plant's PID runs
    alone for ``start_min`` minutes, then the procedure starts. Each step is one simulated
    minute: the agent sets the values of the manipulated elements (the planner's choice,
    e.g. PC130.SV), the plant (with its PID loops) runs for a minute, and the reward says how
    close the target sensor stayed to its normal value.

    ## Action Space

    ``Box(-1, 1, (k,), float32)``, one entry per element of ``spec.elements`` in order. Entry
    j maps linearly onto the element's range ``lo..hi``; the value actually set moves at most
    ``max_step`` (display unit per step) from the current one, then is clipped to the range.
    Controller outputs (``PC130.MV``, ``LC130.MV``) are set with their controller in MAN
    (switched bumplessly at the procedure start).

    ## Observation Space

    ``Box(float32)`` of the sensor tags ``spec.observations``, each as (value − normal) /
    (half the instrument span, from the plant's signal table), bounded to the span. Default
    on the feed section (the seed's seven):

    | Num | Observation | Unit   | Min    | Max   |
    |-----|-------------|--------|--------|-------|
    | 0   | FI101.PV    | kmol/h | -0.668 | 1.332 |
    | 1   | PC130.PV    | MPaG   | -1.045 | 0.955 |
    | 2   | PC130.SV    | MPaG   | -1.045 | 0.955 |
    | 3   | PC130.MV    | %      | -1     | 1     |
    | 4   | LC130.PV    | %      | -1.4   | 0.6   |
    | 5   | LC130.SV    | %      | -1.4   | 0.6   |
    | 6   | LC130.MV    | %      | -1     | 1     |

    With ``time_feature`` one more entry, the fraction of the episode elapsed (0 to 1).

    ## Rewards

    From the objective (``spec.objective``) on the readings at the end of each minute: the
    seed's ``max(0, 1 − a·|s − σ|)`` on the target (PC130.PV, σ = 0.784 MPaG, a = 50 /MPa), so
    30 steps total at most 30; optionally minus ``alarm_weight`` × the alarm-approach degree
    and, on a trip, ``trip_penalty``.

    ## Starting State

    The plant at its procedure start: normal operation until the malfunction's onset, then
    ``start_min`` minutes of PID alone. The scenario parameters are fixed or drawn uniformly
    from ``spec.scenario.ranges`` with the env's own ``np_random``; ``reset(options={"params":
    {...}})`` fixes them for one episode.

    ## Episode End

    Terminated when the plant trips (on the feed section: loop pressure above 0.864 MPaG, or
    V130 level outside 10-90 %; on another plant its own trips). Truncated after
    ``spec.episode_minutes`` (30) steps by the env itself; the registration's
    ``max_episode_steps`` (the ``TimeLimit`` of ``gym.make``) is the same number, read from
    the same spec.

    ## Arguments

    ``gym.make("opsynth:opsynth/Mal03Step-v0")`` (importing ``opsynth`` registers the ids):
    MAL03, step to 1.2, procedure at onset; ``"opsynth:opsynth/Mal03Ramp-v0"``: magnitude
    0.9-1.2, ramp 0-30 min, start 0-60 min, sampled per episode. ``ProcedureEnv(spec)`` takes
    any :class:`agent.spec.EnvSpec`, its JSON form (:func:`opsynth.agent.config.dump`) or a
    registered id, and ``plant`` (a definition to run instead of the registry's for the
    spec's plant id, e.g. the feed section on a model of its own).

    ## Version History

    * v0: initial version (seed paper's experiments, seven observations, one-minute steps);
      the env truncates at ``episode_minutes`` itself (before, only the ``TimeLimit`` did);
      any plant of the registry (the feed section's behaviour unchanged).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        spec: EnvSpec | Mapping[str, Any] | str | None = None,
        render_mode: str | None = None,
        plant: PlantDefinition | None = None,
    ) -> None:
        self.task = resolve_spec(spec)
        self.render_mode = render_mode
        self.definition = resolve_definition(plant, self.task.plant)
        obs_space, act_space = spaces_for(self.task, self.definition)
        self.observation_space = obs_space  # type: ignore[assignment]
        self.action_space = act_space  # type: ignore[assignment]
        self._batch = EpisodeBatch(self.task, self.definition)
        self._params: dict[str, float] = {}
        self._total = 0.0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        if options and "params" in options:
            self._params = self.task.scenario.definition().resolve(options["params"])
        else:
            self._params = self.task.scenario.sample(self.np_random, 1)[0]
        self._batch.begin(warm_up(self.task.scenario.name, [self._params], self.definition))
        self._total = 0.0
        return self._get_obs(), self._get_info()

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self._batch.apply(np.asarray(action, dtype=float)[None, :])
        outcome = self._batch.advance()
        reward = float(outcome.reward[0])
        self._total += reward
        terminated = bool(outcome.terminated[0])
        truncated = not terminated and int(self._batch.steps[0]) >= self.task.episode_minutes
        return self._get_obs(), reward, terminated, truncated, self._get_info()

    def _get_obs(self) -> NDArray[np.float32]:
        return self._batch.observe()[0]

    def _get_info(self) -> dict[str, Any]:
        readings = self._batch.readings
        return {
            "t_min": int(self._batch.steps[0]),
            "params": dict(self._params),
            "values": {
                e.tag: float(self._batch.values[0, j]) for j, e in enumerate(self.task.elements)
            },
            "target": float(readings[self.task.objective.target][0]),
            "tripped": bool(self._batch.tripped[0]),
            "total_reward": self._total,
        }


def _batched(columns: Mapping[str, Any], present: BoolArray) -> dict[str, Any]:
    """Per-slot columns as a gymnasium vector info: each key's array (zero where not
    ``present``) beside its ``_key`` mask, nested mappings likewise (what
    ``VectorEnv._add_info`` builds one sub-env at a time)."""
    out: dict[str, Any] = {}
    everywhere = bool(present.all())
    for key, column in columns.items():
        if isinstance(column, Mapping):
            out[key] = _batched(column, present)
        else:
            arr = np.asarray(column)
            out[key] = arr if everywhere else np.where(present, arr, np.zeros((), arr.dtype))
        out[f"_{key}"] = present.copy()
    return out


class ProcedureVectorEnv(gym.vector.VectorEnv[NDArray[np.float32], NDArray[np.float32], Any]):
    """``num_envs`` sub-envs of :class:`ProcedureEnv`'s task advanced together on ONE plant.

    The gymnasium ``VectorEnv`` behind ``gym.make_vec(id, num_envs, vectorization_mode=
    "vector_entry_point")``: ``reset`` / ``step`` return batched observations (num_envs, d),
    rewards, terminated and truncated flags (num_envs,) and a dict info whose keys are those of
    :class:`ProcedureEnv`'s info, batched as gymnasium's ``SyncVectorEnv`` batches them (each
    key's array beside its ``_key`` mask). Sub-env i is the single env seeded with
    ``seed + i`` (or ``seed[i]``): the same scenario draws, from its own generator, and the same
    transitions (up to floating-point rounding), but one simulator call steps them all.

    Autoreset (``metadata["autoreset_mode"]``, https://farama.org/Vector-Autoreset-Mode):

    * ``AutoresetMode.NEXT_STEP`` (default, gymnasium's own default, which its observation
      wrappers require): the step that ends an episode returns its last observation; the next
      step ignores that sub-env's action and returns the first observation of a new episode
      with reward 0 and both flags False.
    * ``AutoresetMode.SAME_STEP`` (what stable-baselines3 expects; see
      :class:`agent.vec_env.SB3VecEnv`): the ending step already returns the new episode's
      first observation; the last one is ``info["final_obs"][i]`` and the last info
      ``info["final_info"]`` (masked by ``info["_final_obs"]``).

    A fixed scenario is warmed up once and its start state reused; a randomized one is warmed
    up for all the sub-envs that start an episode together, in one batch.
    ``reset(options={"params": {...}})`` fixes the scenario parameters of every sub-env's
    next episode, as it does for the single env.

    Arguments: ``num_envs`` (>= 1), ``spec`` (an :class:`EnvSpec`, its JSON form or a
    registered id), ``max_episode_steps`` (passed by ``make_vec`` from the registration; must
    equal ``spec.episode_minutes``), ``autoreset_mode``, ``render_mode`` (None only), ``plant``
    (as for :class:`ProcedureEnv`).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - gymnasium's convention
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 64,
        spec: EnvSpec | Mapping[str, Any] | str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        plant: PlantDefinition | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise SpecError(f"vector env: num_envs must be an integer >= 1, got {num_envs!r}")
        self.task = resolve_spec(spec)
        if max_episode_steps is not None and max_episode_steps != self.task.episode_minutes:
            raise SpecError(
                f"vector env: max_episode_steps={max_episode_steps} differs from the spec's "
                f"episode_minutes={self.task.episode_minutes}; the episode length is the spec's: "
                "pass spec=EnvSpec(..., episode_minutes=N) instead"
            )
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise SpecError(
                f"vector env: autoreset_mode {autoreset_mode!r} is not supported; valid: "
                "AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP"
            )
        if render_mode is not None:
            raise SpecError(f"vector env: render_mode {render_mode!r}; this env renders nothing")
        self.num_envs = num_envs
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.definition = resolve_definition(plant, self.task.plant)
        obs_space, act_space = spaces_for(self.task, self.definition)
        self.single_observation_space = obs_space
        self.single_action_space = act_space
        self.observation_space = batch_space(obs_space, num_envs)
        self.action_space = batch_space(act_space, num_envs)
        self._batch = EpisodeBatch(self.task, self.definition)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._fixed: StartStates | None = None
        self._params_option: dict[str, float] | None = None
        self._param_columns: dict[str, NDArray[np.float64]] | None = None
        self._returns = np.zeros(num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._all = np.ones(num_envs, dtype=bool)
        self.episodes = 0  # episodes ended since construction

    # ----- start states -----------------------------------------------------------------
    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random()[0]
        return rng

    def _starts(self, slots: Sequence[int] | NDArray[np.int64]) -> StartStates:
        """Start states for the episodes beginning in ``slots``, each drawn with its slot's
        generator (as :meth:`ProcedureEnv.reset` draws with its ``np_random``)."""
        scenario = self.task.scenario
        count = len(slots)
        if self._params_option is not None:
            params = [dict(self._params_option) for _ in range(count)]
            self._params_option = None
            return warm_up(scenario.name, params, self.definition)
        if not scenario.randomized:
            if self._fixed is None:
                self._fixed = warm_up(
                    scenario.name, scenario.sample(self._rng(0), 1), self.definition
                )
            return self._fixed.take(np.zeros(count, dtype=np.int64))
        params = [scenario.sample(self._rng(int(i)), 1)[0] for i in slots]
        return warm_up(scenario.name, params, self.definition)

    def _begin(self, batch: EpisodeBatch, starts: StartStates) -> None:
        batch.begin(starts)
        self._param_columns = None

    def _restart(self, batch: EpisodeBatch, slots: NDArray[np.int64], starts: StartStates) -> None:
        batch.restart(slots, starts)
        self._param_columns = None

    # ----- info ---------------------------------------------------------------------------
    def _info(self, present: BoolArray) -> dict[str, Any]:
        """:class:`ProcedureEnv`'s info keys for the ``present`` sub-envs, batched."""
        batch = self._batch
        if self._param_columns is None:  # the slots' parameters change at episode starts only
            names = list(batch.params[0]) if batch.params else []
            self._param_columns = {k: np.array([float(p[k]) for p in batch.params]) for k in names}
        columns = {
            "t_min": batch.steps.copy(),
            "params": {k: v.copy() for k, v in self._param_columns.items()},
            "values": {e.tag: batch.values[:, j].copy() for j, e in enumerate(self.task.elements)},
            "target": np.asarray(batch.readings[self.task.objective.target], dtype=float),
            "tripped": batch.tripped,
            "total_reward": self._returns.copy(),
        }
        return _batched(columns, present)

    # ----- VectorEnv API ------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode in every sub-env; ``seed`` int s seeds sub-env i with s + i."""
        if isinstance(seed, int):
            super().reset(seed=seed)
            seeds: list[int | None] = [seed + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise SpecError(
                    f"vector env: {len(seeds)} seeds for num_envs={self.num_envs}; "
                    "pass one seed per sub-env or a single int"
                )
        for i, s in enumerate(seeds):
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
        if options and "params" in options:
            self._params_option = self.task.scenario.definition().resolve(options["params"])
        self._begin(self._batch, self._starts(np.arange(self.num_envs)))
        self._returns[:] = 0.0
        self._autoreset[:] = False
        return self._batch.observe(), self._info(self._all)

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], BoolArray, BoolArray, dict[str, Any]]:
        """One simulated minute for every sub-env; actions (num_envs, k) in [-1, 1]."""
        n = self.num_envs
        batch = self._batch
        a = np.asarray(actions, dtype=float)
        k = len(self.task.elements)
        if a.size != n * k:
            raise SpecError(
                f"vector env: actions of shape {a.shape}; expected ({n}, {k}) = (num_envs, "
                "elements), each in [-1, 1]"
            )
        a = a.reshape(n, k)
        restart = self._autoreset.copy()  # NEXT_STEP: episodes that ended at the last step
        if restart.all():
            self._begin(batch, self._starts(np.arange(n)))
            self._returns[:] = 0.0
            self._autoreset[:] = False
            none = np.zeros(n, dtype=bool)
            return batch.observe(), np.zeros(n), none, none.copy(), self._info(self._all)
        batch.apply(a)
        out = batch.advance()
        reward = np.asarray(out.reward, dtype=float).copy()
        terminated = out.terminated.copy()
        truncated = (batch.steps >= self.task.episode_minutes) & ~terminated
        self._returns += reward
        if restart.any():
            slots = np.flatnonzero(restart)
            self._restart(batch, slots, self._starts(slots))
            reward[slots] = 0.0
            terminated[slots] = False
            truncated[slots] = False
            self._returns[slots] = 0.0
        ended = terminated | truncated
        self.episodes += int(ended.sum())
        if self.autoreset_mode is AutoresetMode.NEXT_STEP or not ended.any():
            self._autoreset = ended
            return batch.observe(), reward, terminated, truncated, self._info(self._all)
        # SAME_STEP: the last observation and info go into the info, the new episode begins
        slots = np.flatnonzero(ended)
        last_obs = batch.observe()
        final_info = self._info(ended)
        final_obs = np.full(n, None, dtype=object)
        for i in slots:
            final_obs[i] = last_obs[i]
        if len(slots) == n:
            self._begin(batch, self._starts(slots))
        else:
            self._restart(batch, slots, self._starts(slots))
        self._returns[slots] = 0.0
        info = self._info(self._all)
        info.update(
            final_obs=final_obs, _final_obs=ended, final_info=final_info, _final_info=ended.copy()
        )
        return batch.observe(), reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        self._batch.plant = None
