"""The gymnasium env: one plant, one malfunction episode, the planner's elements as actions."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from opsynth.agent.config import load
from opsynth.agent.episodes import EpisodeBatch, warm_up
from opsynth.agent.spec import EnvSpec
from opsynth.simulator import FeedSectionModel, get_scenario


def spaces_for(spec: EnvSpec) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of ``spec``, shared by the env and the VecEnv."""
    probe = EpisodeBatch(spec)
    obs = spaces.Box(
        probe.obs_low.astype(np.float32), probe.obs_high.astype(np.float32), dtype=np.float32
    )
    act = spaces.Box(-1.0, 1.0, shape=(len(spec.elements),), dtype=np.float32)
    return obs, act


class ProcedureEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Recover the VAM feed section from a malfunction by manipulating chosen elements.

    ## Description

    A malfunction of the feed section (by default MAL03, the fresh ethylene supply pressure
    change of the seed paper) begins; the plant's PID runs alone for ``start_min`` minutes,
    then the procedure starts. Each step is one simulated minute: the agent sets the values
    of the manipulated elements (the planner's choice, e.g. PC130.SV), the plant (with its
    PID loops) runs for a minute, and the reward says how close the target sensor stayed to
    its normal value.

    ## Action Space

    ``Box(-1, 1, (k,), float32)``, one entry per element of ``spec.elements`` in order. Entry
    j maps linearly onto the element's range ``lo..hi``; the value actually set moves at most
    ``max_step`` (display unit per step) from the current one, then is clipped to the range.
    Controller outputs (``PC130.MV``, ``LC130.MV``) are set with their controller in MAN
    (switched bumplessly at the procedure start).

    ## Observation Space

    ``Box(float32)`` of the sensor tags ``spec.observations``, each as (value − normal) /
    (half the instrument span), bounded to the span. Default (the seed's seven):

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

    Terminated when the plant trips (loop pressure above 0.864 MPaG, or V130 level outside
    10-90 %). Truncated by the ``TimeLimit`` of the registration after ``episode_minutes``
    (30) steps.

    ## Arguments

    After ``import agent`` (which registers the ids):
    ``gym.make("opsynth/Mal03Step-v0")`` (MAL03, step to 1.2, procedure at onset) or
    ``gym.make("opsynth/Mal03Ramp-v0")`` (magnitude 0.9-1.2, ramp 0-30 min, start 0-60 min,
    sampled per episode). ``ProcedureEnv(spec)`` takes any :class:`agent.spec.EnvSpec` (or
    its JSON form, :func:`opsynth.agent.config.dump`).

    ## Version History

    * v0: initial version (seed paper's experiments, seven observations, one-minute steps).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        spec: EnvSpec | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        model: FeedSectionModel | None = None,
    ) -> None:
        if spec is None:
            spec = EnvSpec()
        self.task = spec if isinstance(spec, EnvSpec) else load(EnvSpec, spec, "env spec")
        self.render_mode = render_mode
        self.model = model or FeedSectionModel()
        obs_space, act_space = spaces_for(self.task)
        self.observation_space = obs_space  # type: ignore[assignment]
        self.action_space = act_space  # type: ignore[assignment]
        self._batch = EpisodeBatch(self.task, self.model)
        self._params: dict[str, float] = {}
        self._total = 0.0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        if options and "params" in options:
            self._params = get_scenario(self.task.scenario.name).resolve(options["params"])
        else:
            self._params = self.task.scenario.sample(self.np_random, 1)[0]
        self._batch.begin(warm_up(self.task.scenario.name, [self._params], self.model))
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
        return self._get_obs(), reward, terminated, False, self._get_info()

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
