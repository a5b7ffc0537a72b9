"""PPO learns the values of a procedure against the simulator; PID and oracle baselines."""

from opsynth.agent.errors import AgentError, RunError, SpecError
from opsynth.agent.registration import (
    ENV_IDS,
    MAL03_RAMP_ID,
    MAL03_STEP_ID,
    register_envs,
    spec_for,
)
from opsynth.agent.spec import (
    Element,
    EnvSpec,
    Objective,
    ScenarioSpace,
    all_elements,
    default_elements,
)

register_envs()

__all__ = [
    "ENV_IDS",
    "MAL03_RAMP_ID",
    "MAL03_STEP_ID",
    "AgentError",
    "Element",
    "EnvSpec",
    "Objective",
    "RunError",
    "ScenarioSpace",
    "SpecError",
    "all_elements",
    "default_elements",
    "register_envs",
    "spec_for",
]
