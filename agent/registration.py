"""The registered env ids (the seed's two experiments), the spec behind each, their registration.

Registration uses string entry points only, so it imports gymnasium and the spec module but no
torch or stable-baselines3: ``import opsynth`` registers the ids (that is what makes
``gym.make("opsynth:opsynth/Mal03Step-v0")`` work), and so does ``import opsynth.agent``.
"""

from __future__ import annotations

import gymnasium as gym

from opsynth.agent.errors import SpecError
from opsynth.agent.spec import EnvSpec, ScenarioSpace

MAL03_STEP_ID = "opsynth/Mal03Step-v0"
MAL03_RAMP_ID = "opsynth/Mal03Ramp-v0"
EPISODE_MINUTES = 30  # the seed's episode: 30 one-minute steps after the procedure start
ENTRY_POINT = "opsynth.agent.env:ProcedureEnv"
VECTOR_ENTRY_POINT = "opsynth.agent.env:ProcedureVectorEnv"


def mal03_step_spec() -> EnvSpec:
    """The seed's simple case: supply pressure steps to 120 % at the procedure start."""
    return EnvSpec(
        ScenarioSpace("mal03", {"magnitude": 1.2, "ramp_min": 0.0, "start_min": 0.0}),
        episode_minutes=EPISODE_MINUTES,
    )


def mal03_ramp_spec() -> EnvSpec:
    """The seed's variable case: magnitude 0.9-1.2, ramp 0-30 min, start 0-60 min per episode."""
    return EnvSpec(
        ScenarioSpace(
            "mal03",
            ranges={"magnitude": (0.9, 1.2), "ramp_min": (0.0, 30.0), "start_min": (0.0, 60.0)},
        ),
        episode_minutes=EPISODE_MINUTES,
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
    """Register the ids with gymnasium (idempotent: an id already registered is left alone).

    Each id gets the single env (``entry_point``, for ``gym.make`` and the sync/async vector
    modes) and the batched one (``vector_entry_point``, for ``gym.make_vec(...,
    vectorization_mode="vector_entry_point")``); ``kwargs`` name the spec by its id, and
    ``max_episode_steps`` is that spec's ``episode_minutes``, the length at which the envs
    truncate by themselves.
    """
    for env_id in ENV_IDS:
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=spec_for(env_id).episode_minutes,
            kwargs={"spec": env_id},
        )
