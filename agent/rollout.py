"""Whole episodes over a batch of start states: PID alone, open-loop values, or a policy.

Every rollout runs ``spec.episode_minutes`` one-minute steps for all plants at once and
records every tag, the element values and the objective's reward. After a trip the plant
is still integrated (so trajectories keep their length) but the episode is over: later
rewards count 0, as in the env. ``plant`` (a definition) replaces the registry's plant of
the spec's id, e.g. the feed section on a model of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from opsynth.agent.episodes import EpisodeBatch, StartStates, StepOutcome
from opsynth.agent.spec import EnvSpec
from opsynth.simulator.plants import PlantDefinition

FloatArray = NDArray[np.float64]

# A policy over a batch: observations (m, d) -> actions (m, k) in [-1, 1].
BatchPolicy = Callable[[NDArray[np.float32]], NDArray[np.floating]]


@dataclass(frozen=True)
class BatchRollout:
    """``m`` episodes of ``T`` steps: arrays indexed [plant, minute].

    ``signals[tag]`` has shape (m, T + 1) (minute 0 = procedure start); ``values`` (m, T, k)
    holds the element values in force during minute t → t + 1 (None for PID alone);
    ``reward`` (m, T) is scored at the end of each minute and is 0 after a trip.
    """

    t_min: FloatArray
    signals: dict[str, FloatArray]
    values: FloatArray | None
    reward: FloatArray
    tripped: NDArray[np.bool_]
    trip_step: NDArray[np.int64]  # step (1-based minute) of the trip, 0 if none
    observations: NDArray[np.float32]  # (m, T + 1, d)

    @property
    def total_reward(self) -> FloatArray:
        return np.asarray(self.reward.sum(axis=1))


class Recorder:
    """The per-minute record of an :class:`EpisodeBatch` run over ``T`` minutes: every reading,
    the reward (0 after a trip), the trip minute and the observation, from the batch's state
    at the start (:meth:`record` after each ``advance``, :meth:`rollout` at the end)."""

    def __init__(self, batch: EpisodeBatch, T: int, m: int) -> None:
        self.batch = batch
        self.signals = {tag: np.empty((m, T + 1)) for tag in batch.readings}
        for tag, v in batch.readings.items():
            self.signals[tag][:, 0] = v
        self.obs = np.empty((m, T + 1, len(batch.obs_low)), dtype=np.float32)
        self.obs[:, 0] = batch.observe()
        self.reward = np.zeros((m, T))
        self.alive = np.ones(m, dtype=bool)
        self.trip_step = np.zeros(m, dtype=np.int64)
        self.T = T

    def record(self, t: int, out: StepOutcome) -> None:
        """Minute ``t``'s outcome (``out`` of the batch's advance)."""
        self.reward[:, t] = np.where(self.alive, out.reward, 0.0)
        self.trip_step[self.alive & out.new_trip] = t + 1
        self.alive &= ~out.terminated
        for tag, v in out.readings.items():
            self.signals[tag][:, t + 1] = v
        self.obs[:, t + 1] = self.batch.observe()

    def rollout(self, values: FloatArray | None) -> BatchRollout:
        return BatchRollout(
            np.arange(self.T + 1, dtype=float),
            self.signals,
            values,
            self.reward,
            self.trip_step > 0,
            self.trip_step,
            self.obs,
        )


def _run(
    spec: EnvSpec,
    starts: StartStates,
    choose: Callable[[int, EpisodeBatch], FloatArray] | None,
    plant: PlantDefinition | None,
) -> BatchRollout:
    batch = EpisodeBatch(spec, plant)
    batch.begin(starts, manipulate=choose is not None)
    T, m = spec.episode_minutes, starts.m
    rec = Recorder(batch, T, m)
    values = np.empty((m, T, len(spec.elements))) if choose is not None else None
    for t in range(T):
        if choose is not None and values is not None:
            values[:, t] = batch.set_values(choose(t, batch))
        rec.record(t, batch.advance())
    return rec.rollout(values)


def run_pid(
    spec: EnvSpec, starts: StartStates, plant: PlantDefinition | None = None
) -> BatchRollout:
    """The plant's PID alone, set points held at normal (no element is touched)."""
    return _run(spec, starts, None, plant)


def run_values(
    spec: EnvSpec,
    starts: StartStates,
    values: FloatArray,
    plant: PlantDefinition | None = None,
) -> BatchRollout:
    """Open loop: ``values`` (m, T, k) set at the start of each minute (rate limits and
    ranges still apply)."""
    v = np.asarray(values, dtype=float)
    expected = (starts.m, spec.episode_minutes, len(spec.elements))
    if v.shape != expected:
        raise ValueError(f"values must have shape {expected}, got {v.shape}")
    return _run(spec, starts, lambda t, b: v[:, t], plant)


def run_policy(
    spec: EnvSpec,
    starts: StartStates,
    policy: BatchPolicy,
    plant: PlantDefinition | None = None,
) -> BatchRollout:
    """Closed loop: ``policy(observations)`` chooses the actions once a minute."""
    return _run(
        spec,
        starts,
        lambda t, b: b.action_values(np.asarray(policy(b.observe()), dtype=float)),
        plant,
    )
