"""The registered env ids (the seed's two experiments) and the spec behind each."""

from __future__ import annotations

import gymnasium as gym

from opsynth.agent.config import dump
from opsynth.agent.errors import SpecError
from opsynth.agent.spec import EnvSpec, ScenarioSpace

MAL03_STEP_ID = "opsynth/Mal03Step-v0"
MAL03_RAMP_ID = "opsynth/Mal03Ramp-v0"
EPISODE_MINUTES = 30


def mal03_step_spec() -> EnvSpec:
    """The seed's simple case: supply pressure steps to 120 % at the procedure start."""
    return EnvSpec(ScenarioSpace("mal03", {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0}))


def mal03_ramp_spec() -> EnvSpec:
    """The seed's variable case: magnitude 0.9-1.2, ramp 0-30 min, start 0-60 min per episode."""
    return EnvSpec(
        ScenarioSpace(
            "mal03",
            ranges={"magnitude": (0.9, 1.2), "ramp_min": (0.0, 30.0), "start_min": (0.0, 60.0)},
        ),
        time_feature=True,
    )


def spec_for(env_id: str) -> EnvSpec:
    """The :class:`EnvSpec` of a registered id; raises SpecError listing the valid ids."""
    specs = {MAL03_STEP_ID: mal03_step_spec, MAL03_RAMP_ID: mal03_ramp_spec}
    if env_id not in specs:
        raise SpecError(f"unknown env id {env_id!r}; valid: {', '.join(specs)}")
    return specs[env_id]()


ENV_IDS: tuple[str, ...] = (MAL03_STEP_ID, MAL03_RAMP_ID)


def register_envs() -> None:
    """Register the ids with gymnasium (idempotent); the time limit is added here."""
    for env_id in ENV_IDS:
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="opsynth.agent.env:ProcedureEnv",
            max_episode_steps=EPISODE_MINUTES,
            kwargs={"spec": dump(spec_for(env_id))},
        )
